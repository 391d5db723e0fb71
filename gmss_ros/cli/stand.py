"""``gmss stand``: coupling and bounds (and a player) as supervised child processes (:mod:`gmss_ros.stand`)."""
from __future__ import annotations

import argparse
from pathlib import Path

from gmss_ros import exit_codes as ec

NAME = "stand"
HELP = "start coupling and bounds (and a player) as supervised processes, like a launch file"
DESCRIPTION = ("Start the coupling and bounds nodes (and, with --bag, the player) as child processes with their "
               "output prefixed per node; wait until they are matched; stop them all on Ctrl-C; report a node "
               "that dies (exit code, last log lines) and exit non-zero.")
EPILOG = """\
examples:
  gmss stand --params-file config/galileo.yaml                             # coupling + bounds; Ctrl-C stops
  gmss stand --params-file config/galileo.yaml --bag bags/galileo_liftoff  # and the player, once matched
  gmss stand --params-file my.yaml --bag my_event --rate 0 --once          # one run: exit status = verdict
  gmss stand --params-file my.yaml --bag a --bag b --runs 3 --rate 0 --once  # 6 runs, nodes kept; worst verdict
  gmss stand --params-file my.yaml -p design_limit_g:=3.0 -p bounds.publish_rate:=5.0
exit status: 0 every node stopped cleanly (Ctrl-C), 1 a node died or was not matched, 2 bad input (nothing
started); with --once the end-of-bag summary decides (gmss_ros.exit_codes):
""" + "\n".join(f"  {c:<4}{ec.CODES[c]}" for c in (ec.OK, ec.FINAL_WARN, ec.FINAL_ERROR, ec.NOT_FINAL, ec.FAILURE,
                                                   ec.USAGE, ec.INTERRUPTED)) + "\n"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gmss_ros.stand import StandOptions

    d = StandOptions(Path())
    parser.add_argument("--params-file", type=Path, required=True, metavar="FILE",
                        help="ROS 2 parameters file naming the models (e.g. config/galileo.yaml), given to every node")
    parser.add_argument("--bag", type=Path, action="append", default=None,
                        help="also start the player on this force bag, once coupling and bounds are matched; "
                             "repeated: the bags are played in a row without restarting the nodes")
    parser.add_argument("--runs", type=int, default=d.runs, metavar="N",
                        help="play the bag(s) N times in a row; between runs the nodes are deactivated and "
                             "activated again (models kept); with --once the exit status is the worst run's")
    parser.add_argument("--rate", type=float, default=d.rate,
                        help="player speed (1 = real time, 0 = as fast as the nodes take it); with --bag")
    parser.add_argument("-p", "--param", dest="params", action="append", default=None, metavar="[NODE.]NAME:=VALUE",
                        help="a parameter for every node that declares NAME (or for NODE only); repeatable")
    parser.add_argument("--domain-id", type=int, default=d.domain_id,
                        help="ROS_DOMAIN_ID of the nodes (default: the exported ROS_DOMAIN_ID, else 0)")
    parser.add_argument("--once", action="store_true",
                        help="with --bag: stop everything after the end-of-bag summary; the exit status says what it "
                             "was (0 only for final with every row OK; see below)")
    parser.add_argument("--live", type=int, nargs="?", const=8765, default=d.live, metavar="PORT",
                        help="also serve the pipeline to Foxglove (gmss live) on PORT (default 8765; 0: any free "
                             "port), started and matched before the player, which waits for it too")
    parser.add_argument("--live-host", default=d.live_host, metavar="ADDR",
                        help="address the live view binds (with --live; loopback by default)")
    parser.add_argument("--live-wait", type=float, default=d.live_wait, metavar="S",
                        help="with --live and --bag: wait up to S s for a viewer to connect before the player starts "
                             "(0: play at once)")
    parser.add_argument("--ready-timeout", type=float, default=d.ready_timeout,
                        help="give up when the nodes are not matched after this many s")
    parser.add_argument("--stop-timeout", type=float, default=d.stop_timeout,
                        help="on Ctrl-C: s to wait after SIGINT before SIGTERM (then SIGKILL 5 s later)")


def main(args: argparse.Namespace) -> int:
    """Run the stand; its exit code (see the epilog)."""
    from gmss_ros.stand import StandOptions, run_stand

    return run_stand(StandOptions(
        params_file=args.params_file, bag=(args.bag or [None])[0], bags=tuple((args.bag or [])[1:]),
        runs=args.runs, rate=args.rate, param_rules=tuple(args.params or ()),
        domain_id=args.domain_id, once=args.once, live=args.live, live_host=args.live_host, live_wait=args.live_wait,
        ready_timeout=args.ready_timeout, stop_timeout=args.stop_timeout))
