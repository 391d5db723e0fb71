"""``gmss_ros.nodes.topics``: one table of every topic, its message type and QoS, used by the nodes and the demo."""
import subprocess
import sys

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from gmss_ros.io import bag
from gmss_ros.nodes import topics
from gmss_ros.nodes.params import NODES


def test_the_bag_topics_are_the_nodes_topics():
    assert (bag.MODAL_FORCE_TOPIC, bag.FORCE_TOPIC, bag.EVENT_INFO_TOPIC) == (
        topics.MODAL_FORCE, topics.FORCE, topics.EVENT_INFO)


def test_every_topic_of_the_parameter_tables_is_in_the_table_with_its_type():
    for info in NODES.values():
        for kind, name, msgtype, _ in info.topics:
            if kind not in ("sub", "pub"):
                continue
            assert name in topics.TOPICS, (info.name, name)
            assert topics.TOPICS[name].msgtype.endswith("/" + msgtype.split()[0].split("/")[-1]), (name, msgtype)


def test_qos_kinds():
    blk = topics.qos(topics.MODAL_FORCE)
    assert (blk.history, blk.reliability, blk.durability) == (
        HistoryPolicy.KEEP_ALL, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    lat = topics.qos(topics.SUMMARY)
    assert (lat.history, lat.depth, lat.durability) == (HistoryPolicy.KEEP_LAST, 1, DurabilityPolicy.TRANSIENT_LOCAL)
    clk = topics.qos(topics.CLOCK)
    assert (clk.depth, clk.durability) == (1, DurabilityPolicy.VOLATILE)
    assert topics.qos(topics.DIAGNOSTICS) == topics.DIAGNOSTICS_DEPTH == 100
    with pytest.raises(ValueError, match="neither a topic"):
        topics.qos("/nope")


def test_the_demo_records_from_the_table():
    from gmss_ros.demo import RECORDED_TOPICS

    for name, (msgtype, kind) in RECORDED_TOPICS.items():
        assert (msgtype, kind) == (topics.TOPICS[name].msgtype, topics.TOPICS[name].kind)


def test_importing_the_topics_needs_no_rclpy():
    code = ("import sys, gmss_ros.nodes.topics; bad = [m for m in sys.modules if m.startswith(('rclpy', 'numpy'))]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
