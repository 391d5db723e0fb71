"""``gmss frequencies``: coupled, launch-vehicle-alone and spacecraft fixed-interface natural frequencies."""
from __future__ import annotations

import argparse
import json

from gmss_ros import exit_codes
from gmss_ros.cli import common

NAME = "frequencies"
HELP = "coupled / launch-vehicle / spacecraft natural frequencies"
DESCRIPTION = ("Natural frequencies of the coupled system, the launch vehicle alone and the spacecraft "
               "with its interface fixed.")
EPILOG = """\
examples:
  gmss frequencies                               # Galileo example
  gmss frequencies --params my.yaml --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    common.add_models(p, bag=False)
    p.add_argument("--json", action="store_true", help="print the frequencies as JSON")


def main(args: argparse.Namespace) -> int:
    """Print the three frequency lists side by side (or as JSON)."""
    import numpy as np

    from gmss_ros.dynamics import couple

    m = common.load_models(args)
    sc, lv = m.spacecraft, m.launch_vehicle
    fc = np.sort(couple(lv, sc).frequencies_hz())
    flv = np.sort(lv.omega / (2 * np.pi))
    fsc = np.asarray(sc.frequencies_hz)
    if args.json:
        print(json.dumps({"coupled_hz": fc.tolist(), "launch_vehicle_hz": flv.tolist(),
                          "spacecraft_fixed_interface_hz": fsc.tolist(), "models": m.files}, indent=1))
        return exit_codes.OK
    print(f"Models: {m.description} (spacecraft {sc.name}, launch vehicle {lv.name})")
    print(f"{'mode':>4s} {'coupled [Hz]':>13s} {'LV alone [Hz]':>14s} {'SC fixed-if [Hz]':>17s}")

    def cell(v: np.ndarray, k: int, w: int) -> str:
        if k >= v.size:
            return " " * w
        return f"{'rigid':>{w}s}" if v[k] < 1e-3 else f"{v[k]:{w}.3f}"

    for k in range(max(fc.size, flv.size, fsc.size)):
        print(f"{k + 1:4d} {cell(fc, k, 13)} {cell(flv, k, 14)} {cell(fsc, k, 17)}".rstrip())
    return exit_codes.OK
