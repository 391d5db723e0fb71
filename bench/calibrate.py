#!/usr/bin/env python3
"""Calibrated design values from a validation run: the factor on the GMSS bound per output class for 95 % and
99 % coverage, chosen by leave-one-family-out cross-validation (the rule: :mod:`bench.validation.calibration`).

Usage::

    .venv/bin/python bench/calibrate.py bench/validation                 # tables; writes bench/validation/calibration.json
    .venv/bin/python bench/calibrate.py bench/validation --ship          # also gmss_ros/data/gmss_calibration.json
    .venv/bin/python bench/calibrate.py bench/validation --docs docs/validation.md   # rewrite the doc's table

``bench/validate.py --ship`` runs it on the campaign it has just written.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench.validation import calibration as C  # noqa: E402
from bench.validation.lab import to_jsonable  # noqa: E402
from gmss_ros.dynamics.calibration import CALIBRATION_PATH  # noqa: E402


def run(run_dir: Path, *, ship: bool = False, docs: Path | None = None, command: str = "") -> dict:
    """Calibrate from ``run_dir`` (outputs.npz, summary.json), write ``run_dir/calibration.json`` (and the package
    file with ``ship``, the doc section with ``docs``); returns the file's content."""
    d = C.load_outputs(run_dir / "outputs.npz")
    summary = json.loads((run_dir / "summary.json").read_text())
    cal = to_jsonable(C.build_file(d, summary, command))
    text = json.dumps(cal, indent=1) + "\n"
    (run_dir / "calibration.json").write_text(text)
    print(f"wrote {run_dir / 'calibration.json'}")
    if ship:
        CALIBRATION_PATH.write_text(text)
        print(f"wrote {CALIBRATION_PATH}")
    if docs is not None:
        docs.write_text(C.replace_doc_section(docs.read_text(), C.doc_section(cal)))
        print(f"wrote the calibration table of {docs}")
    return cal


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="directory of a validation run (outputs.npz, summary.json)")
    ap.add_argument("--ship", action="store_true", help="also write gmss_ros/data/gmss_calibration.json")
    ap.add_argument("--docs", type=Path, metavar="MD", help="rewrite the generated calibration table of MD")
    args = ap.parse_args(argv)
    for name in ("outputs.npz", "summary.json"):
        if not (args.run / name).is_file():
            print(f"calibrate: {args.run / name}: no such file (run bench/validate.py --out {args.run} first)",
                  file=sys.stderr)
            return 2
    command = " ".join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:]))
    cal = run(args.run, ship=args.ship, docs=args.docs, command=command)
    print()
    print(C.doc_section(cal))
    return 0


if __name__ == "__main__":
    sys.exit(main())
