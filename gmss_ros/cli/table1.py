"""``gmss table1``: the paper's Table 1 (coupled transient vs GMSS bound) of a force record, offline."""
from __future__ import annotations

import argparse
import json
import time

from gmss_ros import exit_codes
from gmss_ros.cli import common

NAME = "table1"
HELP = "Table 1: coupled transient vs GMSS bound (offline, no ROS)"
DESCRIPTION = ("Offline GMSS analysis of a force record: the paper's Table 1 (transient vs shock-spectra "
               "acceleration in g at the spacecraft DOFs) plus the ratio.")
EPILOG = """\
examples:
  gmss table1                                   # shipped Galileo bag + config/galileo.yaml
  gmss table1 --json > table1.json              # rows as JSON (node, dof, transient_g, bound_g, ratio, ...)
  gmss table1 --quantity interface_force        # interface forces on the SC (N), Eq. 11 bounded as Eqs. 33/34
  gmss table1 --quantity member_load --json     # member loads (N / N m), Eqs. 33-34
  gmss table1 --bag my_event --params my.yaml   # your force bag and models
  gmss table1 --params config/galileo.yaml      # the event named in the parameters file (no bag)
  gmss table1 --sc sc.yaml --lv lv.yaml --bag B --method exact --tunings 0,0.1,-0.1

Transient: peak |acceleration| of the exact coupled transient; shock spectra: the GMSS
bound (envelope over the tunings); ratio = bound / transient, shown only where the
transient reaches the ratio floor (1 % of the largest transient, and 0.005 g). The
paper's Table 1 columns are printed for reference beside the shipped example only (it
re-creates the paper's model, values differ). The last line is the verdict over every
output of the model (all DOFs 1-3, interface forces, member loads; the bounds node's
levels): OK, WARN (bound < transient) or ERROR (non-finite, above --design-limit-g).
Progress goes to stderr, results to stdout.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    common.add_models(p, bag=True)
    common.add_gmss(p)
    p.add_argument("--quantity", choices=("acceleration", "interface_force", "member_load"), default="acceleration",
                   help="what to compare: SC accelerations (g), interface forces on the SC (Eq. 11) or member "
                        "loads (Eq. 33), N / N m")
    p.add_argument("--json", action="store_true", help="print the rows as a JSON list instead of the table")
    common.add_quiet(p)


def main(args: argparse.Namespace) -> int:
    """Print the comparison of one quantity (text or ``--json``) and the verdict over every output."""
    from gmss_ros.report.analysis import verdict_line
    from gmss_ros.report.tables import header_lines, json_rows, shows_paper, table1_text

    t0 = time.perf_counter()
    q = args.quantity
    inp = common.load_inputs(args)
    if q == "member_load" and inp.sc.member_coefficients is None:
        raise common.CLIError(f"--quantity member_load: spacecraft {inp.sc.name} "
                              f"({inp.model_files.get('spacecraft', inp.models)}) "
                              "has no members (no 'members' / member_coefficients in its model file)")
    # every quantity, whatever is shown: the verdict line covers every output (as the bounds node's summary)
    a = common.analyse(args, inp, NAME, keep_history=False, quantities="all")
    if args.json:
        print(json.dumps(json_rows(a, q), indent=1))
        return exit_codes.OK
    print("\n".join(header_lines(a, inp.source, inp.models, q, args.design_limit_g)))
    print()
    print(table1_text(a, q))
    print()
    print(f"{verdict_line(a, q, args.design_limit_g)}; computed in {time.perf_counter() - t0:.1f} s.")
    if q == "acceleration" and shows_paper(a):
        print("Paper columns: the paper's Table 1, for reference (the shipped example re-creates its model).")
    return exit_codes.OK
