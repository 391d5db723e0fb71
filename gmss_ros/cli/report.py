"""``gmss report``: the offline analysis of a force bag (or of a ``gmss demo`` run's bag) as an HTML report."""
from __future__ import annotations

import argparse
import json
import shlex
import time
from pathlib import Path
from typing import Any

from gmss_ros import exit_codes, inputs
from gmss_ros.cli import common

NAME = "report"
HELP = "HTML report with figures from a force bag or a demo run"
DESCRIPTION = ("Offline analysis of a force bag (or of the input bag of a 'gmss demo' run) written as an HTML "
               "report: Table 1 chart, accelerations vs bounds, SRS, forces, coupled modes, models.")
EPILOG = """\
examples:
  gmss report -o report                          # the shipped Galileo bag
  gmss report bags/galileo_liftoff -o report     # a force bag (rosbag2 directory or .mcap)
  gmss report runs/demo_20250101 -o report       # a run directory written by 'gmss demo'
  gmss report my_event --params my.yaml -o out --embed
  gmss report -o report --spec my_spec.csv       # overlay and check an SRS spec (frequency_hz,level_g)

Writes DIR/index.html (open it in a browser; no network needed), the PNG figures it
shows (table1, accelerations, interface_force, member_load, srs, forces), table1.json/.txt,
table1_<load>.json, srs.csv (m/s^2, the /gmss/envelope grid) and, with --spec,
spec_check.json.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", nargs="?", metavar="RUN_OR_BAG",
                   help="force bag or 'gmss demo' run directory (default: the shipped bags/galileo_liftoff)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="report directory (created)")
    common.add_models(p, bag=False)
    common.add_gmss(p)
    p.add_argument("--embed", action="store_true", help="embed the PNGs in index.html (one portable file)")
    p.add_argument("--spec", metavar="FILE", help="SRS spec curve, CSV of frequency_hz, level (m/s^2; g when the "
                                                  "header names the level column _g): overlaid and checked")
    common.add_quiet(p)


def main(args: argparse.Namespace) -> int:
    """Offline analysis of a bag or run directory -> DIR/index.html; one line on stdout."""
    from gmss_ros.report import REPORT_STEPS, read_spec, write_report
    from gmss_ros.report.analysis import verdict_line

    t0 = time.perf_counter()
    src = Path(args.input) if args.input else None
    extra = {}
    if src is not None and not src.exists():
        raise common.CLIError(f"{src}: not found (expected a force bag or a 'gmss demo' run directory)")
    run = None
    if src is not None and src.is_dir() and (src / "run.json").is_file():
        from gmss_ros.report import read_run

        run = read_run(src)
        extra["Run directory"] = common.display(src)
        params = run.info.get("params")
        if isinstance(params, str) and params and not (args.params or args.sc or args.lv):
            args.params = params if Path(params).is_absolute() else str(src / params)
        src = inputs.run_bag(run.path, run.info)
        if run.info.get("state") != "final":
            common.warn(NAME, f"run {common.display(run.path)} ended in state {run.info.get('state')!r}"
                        + (f" ({run.info['error']})" if run.info.get("error") else ""))
        for pr in run.problems:
            common.warn(NAME, pr)
    spec = None
    if args.spec is not None:
        spec = read_spec(inputs.existing_file(args.spec, "spec file", "a CSV of frequency_hz, level"))
    inp = common.load_inputs(args, bag=src)
    a = common.analyse(args, inp, NAME, keep_history=True, quantities="all")
    cmd = "gmss report " + " ".join(shlex.quote(x) for x in args._argv)
    prog = common.Progress(REPORT_STEPS, "gmss report: figures", args.quiet, delay=1.0, unit="step")
    try:
        index = write_report(a, args.output, embed=args.embed, command=cmd, extra=extra, run=run, progress=prog,
                             spec=spec, design_limit_g=args.design_limit_g)
    finally:
        prog.close()
    print(f"wrote {common.display(index)} ({verdict_line(a, None, args.design_limit_g)}; "
          f"{time.perf_counter() - t0:.1f} s)")
    from gmss_ros.report.tables import calibration_footer

    notes = dict.fromkeys(ln for tbl in a.tables.values() for ln in calibration_footer(tbl))
    if notes:  # which factor was applied to which class, and why (with --coverage)
        print("\n".join(notes))
    if spec is not None:
        _print_spec_check(Path(args.output) / "spec_check.json", spec)
    return exit_codes.OK


def _print_spec_check(path: Path, spec: Any) -> None:
    """One line on stdout: does the SRS stay below the spec (``spec_check.json`` of the report)?"""
    try:
        exceed = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    bad = [e for e in exceed if e["exceeds"]]
    name = Path(spec.source).name
    if not any(e["n_checked"] for e in exceed):
        common.warn(NAME, f"spec {name}: its range {spec.freq[0]:g}-{spec.freq[-1]:g} Hz does not overlap the SRS "
                          "frequencies: nothing checked")
    elif bad:
        worst = max(bad, key=lambda e: e["worst_ratio"])
        print(f"spec {name}: SRS exceeds the spec at {len(bad)} of {len(exceed)} DOFs ("
              f"{', '.join(e['label'] for e in bad)}; worst {worst['label']} {worst['worst_ratio']:.2f}x at "
              f"{worst['at_hz']:.3g} Hz)")
    else:
        print(f"spec {name}: SRS below the spec at all {len(exceed)} DOFs")
