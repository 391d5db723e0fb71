"""``python -m gmss_ros.nodes <player|coupling|bounds> [--ros-args ...]``: a node, signal-safe from the first ms.

Unlike ``python -m gmss_ros.nodes.<node>``, which imports rclpy and numpy before any
handler exists, this installs the SIGINT/SIGTERM handlers first
(:func:`gmss_ros.nodes.launch.launch`).
"""
import sys

from gmss_ros.nodes.launch import launch

if __name__ == "__main__":
    _NODES = ("player", "coupling", "bounds")
    if len(sys.argv) < 2 or sys.argv[1] not in _NODES:
        print(f"usage: python -m gmss_ros.nodes {{{','.join(_NODES)}}} [-h] [--ros-args ...]", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(launch(sys.argv[1], [sys.argv[1], *sys.argv[2:]]))
