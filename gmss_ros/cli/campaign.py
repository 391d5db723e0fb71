"""``gmss campaign CAMPAIGN.yaml``: run a load campaign (:mod:`gmss_ros.campaign`), write its envelope and report.

Exit status: 0 every case ran; 1 some cases failed (the others' results, the envelope over
them, marked INCOMPLETE, and the report are written); 2 bad input (campaign file, models,
missing bags, options), before any case starts; 130 interrupted (Ctrl-C: one line, the
finished cases kept, the envelope and report not written).
"""
from __future__ import annotations

import argparse
import errno
import os
import re
import sys
import time
from pathlib import Path

from gmss_ros import exit_codes
from gmss_ros.cli import common

NAME = "campaign"
HELP = "load campaign: many events x payloads on Dask, enveloped, HTML report"
DESCRIPTION = ("Run every (event, payload) case of a campaign file with the 'gmss table1' analysis (plus interface "
               "forces and member loads) on a local Dask cluster, an existing one or serially, and write per-case "
               "results, the envelope over the cases and an HTML report (gmss_ros.campaign).")
EPILOG = """\
examples:
  gmss campaign campaign.yaml                          # local Dask cluster, one worker process per core
  gmss campaign campaign.yaml --scheduler none         # serially in this process
  gmss campaign campaign.yaml --scheduler tcp://127.0.0.1:8786   # an existing dask.distributed scheduler
  gmss campaign campaign.yaml -o results --rerun       # recompute every case
  make campaign                                        # the example: 20 liftoff events x 2 payloads

Writes DIR/cases/<case>.json as each case finishes (a rerun skips finished cases with the
same inputs), then DIR/cases.csv, envelope.csv/.json, srs_envelope.csv and report.html.
"""

_ADDRESS = re.compile(r"^(tcp|tls|ucx|inproc)://\S+$")


def _scheduler(text: str) -> str:
    t = text.strip()
    if t in ("local", "none") or _ADDRESS.match(t):
        return t
    raise argparse.ArgumentTypeError(f"{text!r}: expected 'local', 'none' or a scheduler address like "
                                     "tcp://127.0.0.1:8786")


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n}: need at least 1 worker")
    return n


def _os_reason(exc: OSError) -> str:
    """``strerror`` and the file of an OSError, one line (naming a file that is in the way of a directory)."""
    why = exc.strerror or " ".join(str(exc).split())
    if exc.errno == errno.ENOTDIR and exc.filename is not None:
        for parent in Path(exc.filename).parents:  # name the file that is in the way
            if parent.exists():
                if not parent.is_dir():
                    return f"{parent} is a file, not a directory"
                break
    return f"{why} ({exc.filename})" if exc.filename is not None else why


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", metavar="CAMPAIGN.yaml", help="campaign file (kind: campaign)")
    p.add_argument("-o", "--output", metavar="DIR",
                   help="output directory (default: 'results' beside the campaign file)")
    p.add_argument("--scheduler", type=_scheduler, default="local", metavar="S",
                   help="'local' (a loopback-only dask.distributed LocalCluster, one worker process per core), "
                        "'none' (serial, no Dask) or an existing scheduler's address tcp://host:port")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--rerun", action="store_true", help="recompute cases that already finished")
    common.add_quiet(p)


def main(args: argparse.Namespace) -> int:
    """Run the campaign (see the module docstring for the exit status)."""
    if args.scheduler == "none" and "numpy" not in sys.modules:
        # the serial run computes like a worker of the local cluster (distributed's nanny sets these to 1):
        # one BLAS thread (multi-threaded GEMM stalls on shared cores, docs/design.md), the same floats
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
    from gmss_ros.campaign import load_campaign
    from gmss_ros.campaign.envelope import envelope, outside_envelope, srs_envelope
    from gmss_ros.campaign.report import write_report
    from gmss_ros.campaign.scheduler import run_cases
    from gmss_ros.campaign.store import ResultStore
    from gmss_ros.campaign.summary import format_envelope, verdict_line, write_tables

    t0 = time.perf_counter()
    camp = load_campaign(args.campaign)  # a CampaignError (ValueError): one line, exit 2
    out = Path(args.output) if args.output else camp.path.resolve().parent / "results"
    if out.exists() and not out.is_dir():
        raise common.CLIError(f"{out}: output exists and is not a directory")
    try:
        ResultStore(out).prepare()  # before any case: a directory problem is named as one (not the scheduler's)
    except OSError as exc:
        raise common.CLIError(f"-o {out}: cannot create the output directory: {_os_reason(exc)}") from None
    for n in camp.notes:
        print(f"gmss campaign: warning: {n}", file=sys.stderr)
    print(f"Campaign: {camp.path} ({camp.name}): {len(camp.events)} events x {len(camp.payloads)} payloads = "
          f"{len(camp.cases)} cases -> {out}", file=sys.stderr)
    try:
        runr = run_cases(camp.cases, out, scheduler=args.scheduler, n_workers=args.workers, quiet=args.quiet,
                         rerun=args.rerun)
    except KeyboardInterrupt:
        store = ResultStore(out)
        done = sum(1 for spec in camp.cases if store.finished(spec) is not None)
        print(f"gmss campaign: interrupted: {done} of {len(camp.cases)} cases finished and kept in {store.cases_dir} "
              "(the same command computes only the others); envelope and report not written", file=sys.stderr)
        return exit_codes.INTERRUPTED
    except OSError as exc:
        if exc.filename is not None:  # a file could not be written (disk full, permissions): not the scheduler
            raise common.CLIError(f"-o {out}: cannot write the results: {_os_reason(exc)}; the cases "
                                  f"finished before are kept in {out / 'cases'}") from None
        # e.g. the scheduler address does not answer
        raise common.CLIError(f"--scheduler {args.scheduler}: {' '.join(str(exc).split())}") from None
    results = runr.results
    failed = [r for r in results if r["status"] != "ok"]
    complete = not failed and len(results) == len(camp.cases)
    env, srs_env = envelope(results), srs_envelope(results)
    info = {"campaign file": str(camp.path), "cases": len(camp.cases), "ran now": len(runr.computed) + len(runr.failed),
            "reused (finished before)": len(runr.reused), "failed": len(failed), "scheduler": runr.scheduler,
            "wall time of the run, s": round(runr.elapsed_s, 2),
            "GMSS options": ", ".join(f"{k}={v}" for k, v in camp.options.items())}
    write_tables(out, results, env, srs_env, complete=complete, info=info)
    rep = write_report(out / "report.html", title=f"Load campaign {camp.name}", results=results, env=env,
                       srs_env=srs_env, complete=complete, info=info)
    print(format_envelope(env, complete))
    for r in failed:
        print(f"gmss campaign: error: case {r['case_id']} failed: {r['error']}", file=sys.stderr)
    verdict = verdict_line(env, complete, outside_envelope(results))
    print(f"{len(camp.cases)} cases: {len(runr.computed)} computed, {len(runr.reused)} reused, {len(failed)} failed "
          f"({runr.scheduler}, {runr.elapsed_s:.1f} s); {verdict}; wrote {rep} ({time.perf_counter() - t0:.1f} s in all)")
    return exit_codes.FAILURE if failed else exit_codes.OK
