"""``gmss make-bag``: a force bag from CSV/.npy force histories (:func:`gmss_ros.io.make_bag.make_bag`)."""
from __future__ import annotations

import argparse
import os
import sys

from gmss_ros import exit_codes

NAME = "make-bag"
HELP = "force bag from CSV/.npy force histories"
DESCRIPTION = "Build a force bag (rosbag2/MCAP, /lv/modal_force + /lv/force) from CSV or .npy force histories."
EPILOG = """\
examples:
  gmss make-bag my_event --forces forces.csv --phi-force my_lv.yaml  # header time,n200_d1,...: matched by name
  gmss make-bag my_event --forces forces.csv --phi-force phi_J.npy --lv my_lv.yaml   # bare matrix: labels from the LV
  gmss make-bag my_event --modal modal.npy --sample-rate 5000 --lv my_lv.yaml --columns model-order
  gmss make-bag my_event --forces f.npy --phi-force my_lv.yaml --columns time,n200_d3,n200_d1,n200_d2
  gmss table1 --bag my_event --params my.yaml                        # then analyse it

Columns are matched by name, never by position: a header row or --columns names them.
"""


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The ``make-bag`` options (the keyword arguments of :func:`~gmss_ros.io.make_bag.make_bag`)."""
    from gmss_ros.io.bag import DEFAULT_BLOCK_SIZE

    parser.add_argument("output", help="bag directory to create (rosbag2 layout: metadata.yaml + .mcap)")
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--forces", metavar="FILE", help="physical forces F_J (N): CSV or .npy, columns named like the "
                     "LV's forcing DOFs (n200_d1, ...; any order); needs --phi-force")
    src.add_argument("--modal", metavar="FILE", help="modal forces F_l (N): CSV or .npy")
    parser.add_argument("--phi-force", metavar="FILE", help="LV mode shapes at the force DOFs Phi_Jl (n_J, L): CSV, "
                        ".npy, .npz, or a launch-vehicle model .yaml")
    parser.add_argument("--sample-rate", type=float, metavar="HZ",
                        help="sample rate; if given the files have no time column (default: the column named time, "
                             "t or 'time [s]' holds the time in s)")
    parser.add_argument("--t0", type=float, default=0.0, metavar="S", help="time of the first sample with --sample-rate")
    parser.add_argument("--block-size", type=int, default=DEFAULT_BLOCK_SIZE, metavar="N", help="samples per message")
    parser.add_argument("--source", help="event source description stored in the bag (default: input file name)")
    parser.add_argument("--description", help="free-text description stored in the bag")
    parser.add_argument("--lv", metavar="LV.yaml",
                        help="launch-vehicle model (with a bare --phi-force matrix or --modal): the columns are "
                             "matched by name to its forcing DOFs / mode labels")
    parser.add_argument("--uniform-time", action="store_true",
                        help="the time column holds uniform times rounded in print (e.g. 6 decimals at 3 kHz): take "
                             "them as their uniform grid (checked against the printed precision, logged)")
    parser.add_argument("--columns", metavar="NAMES",
                        help="names of the columns of a file without a header row (a .npy, a bare CSV), every "
                             "column like a header row, e.g. time,n200_d1,n200_d2,n200_d3; or 'model-order': the "
                             "channels are the LV model's forcing DOFs (--forces) or modes (--modal) in its order, "
                             "after the time column if any")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing bag (only a bag directory)")
    return parser


def main(args: argparse.Namespace) -> int:
    """Write the bag; 0 with a summary line on stdout, 2 on invalid input (one ``error:`` line, no bag written)."""
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.make_bag import make_bag

    # absolute before writing: replacing a bag that contains the working directory leaves the cwd deleted
    out_abs = os.path.abspath(args.output) if str(args.output).strip() else args.output
    try:
        path = make_bag(args.output, forces=args.forces, phi_force=args.phi_force, modal=args.modal,
                        sample_rate=args.sample_rate, t0=args.t0, block_size=args.block_size, source=args.source,
                        description=args.description, overwrite=args.overwrite, lv=args.lv,
                        uniform_time=args.uniform_time, log=lambda m: print(f"gmss make-bag: note: {m}"),
                        columns=args.columns)
    except (ValueError, TypeError, OSError) as exc:
        print(f"gmss make-bag: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    bag = read_force_bag(out_abs)
    rate = bag.sample_rate
    print(f"wrote {path}: {bag.n_samples} samples" + (f" at {rate:.6g} Hz" if rate else "")
          + f", {len(bag.channels)} modal channel(s)"
          + (f", {len(bag.physical_channels)} force channel(s)" if bag.physical_channels else ""))
    return exit_codes.OK
