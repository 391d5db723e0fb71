#!/usr/bin/env python3
"""Regenerate the Galileo example (the paper's numerical example) deterministically.

Usage::

    python tools/make_galileo.py --out config                 # model files
    python tools/make_galileo.py --out config --bag bags/galileo_liftoff   # + example bag
    python tools/make_galileo.py --retune                     # re-run the frequency root finds

The models are built by :mod:`tools.examples.galileo` (see ``docs/example.md``).
The tuned stiffness factors are constants of that module; ``--retune`` repeats the
two root finds and reports how far the constants are from the fresh roots.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a source checkout without installing
    sys.path.insert(0, str(ROOT))

from tools.examples import galileo  # noqa: E402


def _retune() -> int:
    sc = galileo.tune_spacecraft()
    lv = galileo.tune_launch_vehicle()
    rows = [
        ("SC_STIFFNESS_SCALE", galileo.SC_STIFFNESS_SCALE, sc[0]),
        ("SC_AXIAL_FACTOR", galileo.SC_AXIAL_FACTOR, sc[1]),
        ("LV_STIFFNESS_SCALE", galileo.LV_STIFFNESS_SCALE, lv[0]),
        ("LV_JOINT_FACTOR", galileo.LV_JOINT_FACTOR, lv[1]),
    ]
    worst = 0.0
    for name, const, root in rows:
        rel = abs(const - root) / abs(root)
        worst = max(worst, rel)
        print(f"{name:20s} constant {const:.13g}  root {float(root):.13g}  rel. diff {rel:.2e}")
    # the LV root is defined to ~1e-9 only (round-off of its lowest eigenvalues)
    return 0 if worst < 1e-8 else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="directory for the model files (e.g. config)")
    ap.add_argument("--bag", type=Path, help="also write the example bag (a rosbag2 directory) here")
    ap.add_argument("--retune", action="store_true", help="repeat the root finds and compare with the constants")
    args = ap.parse_args(argv)
    if not (args.out or args.bag or args.retune):
        ap.error("nothing to do: give --out, --bag and/or --retune")
    status = 0
    if args.retune:
        status = _retune()
    example = galileo.build_example() if (args.out or args.bag) else None
    if args.out:
        for name, path in galileo.write_model_files(args.out, example=example).items():
            print(f"wrote {path}")
    if args.bag:
        path = galileo.write_example_bag(args.bag, example=example)
        print(f"wrote {path}")
    return status


if __name__ == "__main__":
    sys.exit(main())
