"""``gmss demo``: the ROS 2 pipeline on the shipped example, recorded (:func:`gmss_ros.demo.run_demo`)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

NAME = "demo"
HELP = "run the ROS 2 pipeline on the shipped example (player, coupling, bounds)"
DESCRIPTION = "Run the ROS 2 nodes on the shipped Galileo example and record a run directory."
EPILOG = """\
examples:
  gmss demo                                  # shipped Galileo bag through player -> coupling -> bounds
  gmss demo --out runs/liftoff --rate 1      # real-time playback into a chosen run directory
  gmss report runs/liftoff -o report         # then: HTML report, ROS run checked against offline
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gmss_ros.demo import DOMAIN_RANGE, DemoOptions

    d = DemoOptions()
    parser.add_argument("--bag", type=Path, default=d.bag,
                        help="force bag to play (default: the shipped bags/galileo_liftoff; generated if missing)")
    parser.add_argument("--params", type=Path, default=d.params,
                        help="ROS 2 parameters file naming the models (default: config/galileo.yaml)")
    parser.add_argument("--out", type=Path, default=d.out,
                        help="run directory (default: runs/<UTC timestamp> in the current directory)")
    parser.add_argument("--domain-id", type=int, default=d.domain_id,
                        help="ROS_DOMAIN_ID of the pipeline (default: the exported ROS_DOMAIN_ID, else a free "
                             f"id in {DOMAIN_RANGE[0]}..{DOMAIN_RANGE[1]})")
    parser.add_argument("--rate", type=float, default=d.rate,
                        help="playback speed (1 = real time, 0 = as fast as the nodes go)")
    parser.add_argument("--publish-rate", type=float, default=d.publish_rate, help="bounds node publication rate, Hz")
    parser.add_argument("--timeout", type=float, default=d.timeout, help="give up after this many s")


def main(args: argparse.Namespace) -> int:
    """Run the demo; its exit code (see :mod:`gmss_ros.demo`)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_LOG_DIR", str(Path.cwd() / "log" / "ros"))
    from gmss_ros.demo import DemoOptions, run_demo

    return run_demo(DemoOptions(bag=args.bag, params=args.params, out=args.out, domain_id=args.domain_id,
                                rate=args.rate, publish_rate=args.publish_rate, timeout=args.timeout))
