"""``gmss export``: a run (or a bag) as one message per sample in event time (:mod:`gmss_ros.io.export`)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from gmss_ros import exit_codes

NAME = "export"
HELP = "a run as one message per sample in event time (Foxglove, PlotJuggler)"
DESCRIPTION = ("Export a 'gmss demo' run (or a bag) to one MCAP file with one message per sample, stamped in "
               "event time, with named float64 fields that Foxglove and PlotJuggler plot: SC accelerations, "
               "interface forces, member loads, the inputs, GMSS bounds, SRS envelopes, Table 1 and diagnostics.")
EPILOG = """\
examples:
  gmss demo --out runs/liftoff && gmss export runs/liftoff     # -> runs/liftoff/plot.mcap
  gmss export runs/liftoff -o liftoff_plot.mcap --layout liftoff_layout.json
  gmss export bags/galileo_liftoff -o inputs.mcap               # a force bag: the inputs only

Open the .mcap in Foxglove (Open local file), then Layouts > Import from file: the shipped
layout (printed below the export; gmss_ros/data/foxglove_galileo.json) or --layout's. In
PlotJuggler: File > Load data, pick the .mcap: the fields appear as /sc/acceleration/n1_d1, ...
Every message is stamped in event time (log time = publish time = header.stamp).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="RUN", help="'gmss demo' run directory, rosbag2 bag directory or .mcap file")
    p.add_argument("-o", "--output", metavar="OUT.mcap",
                   help="MCAP file to write (default: RUN/plot.mcap for a run directory)")
    p.add_argument("--layout", metavar="FILE.json",
                   help="also write a Foxglove layout for this export's output DOFs")
    p.add_argument("--overwrite", action="store_true", help="replace an existing OUT.mcap")


def main(args: argparse.Namespace) -> int:
    """Write the export and print what it holds (messages and fields per topic, the Foxglove layout)."""
    from gmss_ros.io.export import export_recording, foxglove_layout, layout_path

    t0 = time.perf_counter()
    src = Path(args.input)
    if not src.exists():
        raise ValueError(f"{src}: not found (expected a 'gmss demo' run directory, a bag directory or .mcap)")
    if args.output:
        out = Path(args.output)
    elif src.is_dir() and (src / "run.json").is_file():
        out = src / "plot.mcap"
    else:
        raise ValueError(f"{src}: not a 'gmss demo' run directory: give the output file with -o OUT.mcap")
    res = export_recording(src, out, overwrite=args.overwrite)
    for n in res.notices:
        print(f"gmss export: warning: {n}", file=sys.stderr)
    total = sum(res.counts.values())
    print(f"wrote {out} ({total} messages in event time, {time.perf_counter() - t0:.1f} s)")
    for topic, n in res.counts.items():
        nf = len(res.fields.get(topic, {}))
        print(f"  {topic:22s} {n:7d} messages" + (f", {nf} fields" if nf else ""))
    if res.skipped:
        print("  not exported: " + "; ".join(res.skipped))
    if args.layout:
        acc = list(res.fields.get("/sc/acceleration", {}))
        pick = [f for f in acc if f.endswith("_d1")][:3] or acc[:3]
        lp = Path(args.layout)
        lp.write_text(json.dumps(foxglove_layout(pick), indent=2) + "\n", encoding="utf-8")
        print(f"Foxglove layout {lp} (Layouts > Import from file)")
    else:
        print(f"Foxglove layout of the example: {layout_path()} (Layouts > Import from file)")
    return exit_codes.OK
