"""The likely cause named when no subscriber matched (gmss_ros.nodes.discovery_hint), case by case.

The cases themselves are produced for real across network namespaces in test_multihost.py
(test_discovery_mistakes_are_named); here every branch, with the environment as a stand engineer sets it.
"""
from __future__ import annotations

from gmss_ros.nodes.discovery_hint import discovery_hint, other_nodes


def test_visible_nodes_mean_the_consumers_are_missing_not_discovery():
    hint = discovery_hint(["/probe", "/coupling"], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert "discovery works" in hint and "/coupling, /probe" in hint and "start the coupling and bounds" in hint


def test_localhost_range_never_reaches_other_hosts():
    hint = discovery_hint([], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost", "ROS_DOMAIN_ID": "7"})
    assert "LOCALHOST never discovers other hosts" in hint and "ROS_STATIC_PEERS" in hint
    assert "ROS_DOMAIN_ID=7" in hint


def test_static_peers_that_do_not_answer_are_named_with_the_ports():
    hint = discovery_hint([], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "10.0.0.2; 10.0.0.3",
                               "ROS_DOMAIN_ID": "18"})
    assert "ROS_STATIC_PEERS=10.0.0.2;10.0.0.3" in hint
    assert "UDP 11900-12149" in hint  # 7400 + 250 * 18 (RTPS port mapping)
    assert "ROS_DOMAIN_ID=18" in hint


def test_subnet_without_peers_points_at_multicast():
    hint = discovery_hint([], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert "multicast" in hint and "ROS_STATIC_PEERS=<" in hint and "ROS_DOMAIN_ID=0" in hint
    assert "unset (SUBNET)" in discovery_hint([], {})


def test_discovery_off():
    assert "disables discovery" in discovery_hint([], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"})


def test_other_nodes_excludes_the_node_itself():
    class FakeNode:
        def get_fully_qualified_name(self):
            return "/player"

        def get_node_names_and_namespaces(self):
            return [("player", "/"), ("bounds", "/"), ("coupling", "/stand")]

    assert other_nodes(FakeNode()) == ["/bounds", "/stand/coupling"]
