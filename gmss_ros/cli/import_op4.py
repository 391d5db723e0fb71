"""``gmss import-op4``: a model from NASTRAN OP4 matrices and a DOF map (:func:`gmss_ros.io.op4.import_op4`)."""
from __future__ import annotations

import argparse
import json
import sys

from gmss_ros import exit_codes

NAME = "import-op4"
HELP = "spacecraft / launch-vehicle model from NASTRAN OP4 matrices + DOF map"
DESCRIPTION = ("Read a Craig-Bampton spacecraft or a free-free launch-vehicle model from NASTRAN OUTPUT4 "
               "matrices (ASCII or binary, read with pyyeti) and a DOF map, write it as a YAML + npz model "
               "file and run the model check on it.")
EPILOG = """\
examples:
  gmss import-op4 my_sc_op4.yaml -o my_sc.yaml          # Craig-Bampton SC: OP4 + DOF map -> YAML + npz, checked
  gmss import-op4 my_lv_op4.yaml -o my_lv.yaml --op4 delivery/lv_v3.op4
  gmss table1 --sc my_sc.yaml --lv my_lv.yaml           # then use them like any model file

The DOF map is a small YAML file (format: op4) naming the OP4 file, its matrices
(default MAA, KAA, BAA, DTM, LTM; launch vehicle MAA, KAA, BAA, PHII, PHIJ), the interface
DOF labels (the b-set, first rows of MAA/KAA), the DTM/LTM row labels and the units (SI).
See 'pydoc gmss_ros.io.op4' for every field. Exit status 1 when the model check fails
(nothing is written then, unless --keep-failed), 2 for a bad file.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("map", metavar="MAP", help="DOF map (YAML with format: op4 and kind: spacecraft|launch_vehicle)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.yaml",
                   help="model file to write (the matrices go to OUT.npz beside it)")
    p.add_argument("--op4", metavar="FILE", help="OP4 file (default: the map's 'op4' field)")
    p.add_argument("--overwrite", action="store_true", help="replace existing OUT.yaml / OUT.npz")
    p.add_argument("--keep-failed", action="store_true",
                   help="keep the written files when the spacecraft model check fails")
    p.add_argument("--json", action="store_true", help="print the model check as JSON")


def main(args: argparse.Namespace) -> int:
    """Read, write, load back, check; 0 ok, 1 check FAILED, 2 bad input (ValueError)."""
    import numpy as np

    from gmss_ros.io.op4 import import_op4

    res = import_op4(args.map, args.output, op4_path=args.op4, overwrite=args.overwrite,
                     keep_failed=args.keep_failed)
    mats = ", ".join(f"{k} {v.shape[0]}x{v.shape[1]}" for k, v in res.matrices.items())
    shapes = {k: list(v.shape) for k, v in res.matrices.items()}
    if res.kind == "spacecraft":
        rep = res.check
        if args.json:
            print(json.dumps({"file": str(res.yaml_path), "matrices": shapes, **rep.to_dict()}, indent=1))
        else:
            print(f"OP4: {mats}")
            for n in res.notes:
                print(n)
            print(str(rep))
        if not rep.ok:
            kept = f"written anyway: {res.yaml_path}" if res.written else "nothing written (--keep-failed writes it)"
            print(f"gmss import-op4: error: {res.yaml_path}: model check FAILED ({'; '.join(rep.errors)}); {kept}",
                  file=sys.stderr)
            return exit_codes.FAILURE
    else:
        if args.json:
            print(json.dumps({"file": str(res.yaml_path), "matrices": shapes, "frequencies_hz": (res.model.omega / (2 * np.pi)).tolist(),
                              "summary": res.lines}, indent=1))
        else:
            print(f"OP4: {mats}")
            for n in [*res.notes, *res.lines]:
                print(n)
    if not args.json:
        what = "loaded back and checked" if res.kind == "spacecraft" else "loaded back"
        print(f"wrote {res.yaml_path} + {res.npz_path.name} ({res.kind}, {what})")
    return exit_codes.OK
