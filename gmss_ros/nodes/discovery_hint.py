"""Why a node found no peer: the likely DDS discovery cause, from the environment and what the graph shows.

Used by the player when its wait for subscribers times out (``wait_timeout``).  A stand of several hosts
fails to connect silently for a handful of reasons, each of which looks the same from the player: no
subscription ever matches.  Told apart here (ROS 2 Jazzy variables, rmw_fastrtps):

* other nodes are visible in the graph but none subscribes to the topic: discovery works; the consumers
  are not running (or run under another topic name / namespace);
* nothing visible, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: other hosts are never discovered;
* nothing visible, ``OFF``: discovery is disabled;
* nothing visible, ``SUBNET``/``SYSTEM_DEFAULT`` with ``ROS_STATIC_PEERS``: no participant answered at those
  addresses (host down, wrong address, firewall on the DDS UDP ports), or the other hosts use another
  ``ROS_DOMAIN_ID``;
* nothing visible, ``SUBNET`` without ``ROS_STATIC_PEERS``: discovery relies on multicast, which many stand
  networks (managed switches, VPNs, Wi-Fi) do not carry; or another ``ROS_DOMAIN_ID``.

Pure functions of their arguments (no rclpy import).
"""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

__all__ = ["discovery_hint", "other_nodes"]


def _dds_ports(domain_id: int) -> str:
    """The RTPS UDP ports of a domain: 7400 + 250 d (discovery multicast) up to the next domain's."""
    base = 7400 + 250 * domain_id
    return f"UDP {base}-{base + 249}"


def other_nodes(node) -> list[str]:
    """Fully qualified names of the nodes an rclpy ``node`` sees in the graph, itself excluded."""
    me = node.get_fully_qualified_name()
    names = (f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces())
    return sorted({n for n in names if n != me})


def discovery_hint(other_nodes: Sequence[str], environ: Mapping[str, str] | None = None) -> str:
    """One sentence naming the likely reason why no subscriber matched.

    Parameters
    ----------
    other_nodes : sequence of str
        Fully qualified names of the nodes this process sees in the ROS graph, itself excluded.
    environ : mapping, optional
        The environment (default ``os.environ``).
    """
    env = os.environ if environ is None else environ
    domain = (env.get("ROS_DOMAIN_ID") or "").strip() or "0"
    try:
        ports = _dds_ports(int(domain))
    except ValueError:
        ports = "the DDS UDP ports"
    same_domain = f"ROS_DOMAIN_ID={domain} (must be the same on every host)"
    if other_nodes:
        shown = ", ".join(sorted(other_nodes)[:6]) + (", ..." if len(other_nodes) > 6 else "")
        return (f"discovery works ({len(other_nodes)} other node(s) visible: {shown}) but none subscribes: start "
                "the coupling and bounds nodes (same topic names and namespace)")
    rng = (env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "").strip().upper()
    peers = [p.strip() for p in (env.get("ROS_STATIC_PEERS") or "").replace(",", ";").split(";") if p.strip()]
    if rng == "LOCALHOST":
        return ("no other node visible; ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST never discovers other hosts: on a "
                "stand of several hosts set SUBNET and ROS_STATIC_PEERS=<the other hosts' addresses> on every host; "
                f"{same_domain}")
    if rng == "OFF":
        return "no other node visible: ROS_AUTOMATIC_DISCOVERY_RANGE=OFF disables discovery (use SUBNET on a stand)"
    if peers:
        return (f"no other node visible: no participant answered at ROS_STATIC_PEERS={';'.join(peers)} (is the "
                f"analysis host up, at that address, with {ports} open?), or it uses another ROS_DOMAIN_ID: "
                f"{same_domain}")
    return (f"no other node visible, ROS_AUTOMATIC_DISCOVERY_RANGE={rng or 'unset (SUBNET)'} without ROS_STATIC_PEERS: "
            "discovery relies on multicast (239.255.0.1), which this network may not carry; set "
            f"ROS_STATIC_PEERS=<the other hosts' addresses> on every host; {same_domain}")
