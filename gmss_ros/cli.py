"""The ``gmss`` command: offline GMSS analysis, reports, model checks, bags and the ROS demo.

Commands
--------
``gmss table1``       Table 1 of the paper (coupled transient vs GMSS bound) from a force
                      bag or an event, no ROS needed.
``gmss report``       HTML report with figures from a force bag or a ``gmss demo`` run.
``gmss check-model``  Model-check report of a spacecraft model file.
``gmss frequencies``  Coupled, launch-vehicle and spacecraft natural frequencies.
``gmss make-bag``     Force bag from CSV/.npy force histories (:mod:`gmss_ros.io.make_bag`).
``gmss demo``         The ROS 2 pipeline on the shipped example (:mod:`gmss_ros.demo`).
``gmss campaign``     Many events x payload variants on Dask, enveloped (:mod:`gmss_ros.campaign`).

Errors are one line on stderr, ``gmss <command>: error: <what and where>``, with exit
code 2 for usage errors and 1 for failures; ``--debug`` shows the traceback instead.
Entry point: :func:`main` (console script ``gmss``; also ``python -m gmss_ros.cli``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from gmss_ros._paths import EXAMPLE_PARAMS, SOURCE_ROOT, shipped_bag
from gmss_ros import exit_codes as _exit

__all__ = ["main", "build_parser", "CLIError"]

PROG = "gmss"
#: 0 ok; 1 a model check that FAILED (the check ran); 2 bad input: usage, or a file/field that is missing or wrong
EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
EXIT_BAD_INPUT = EXIT_USAGE


class CLIError(Exception):
    """A failure reported as one ``gmss <cmd>: error: ...`` line with exit ``code``."""

    def __init__(self, message: str, code: int = EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.code = code


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line (raised, printed by :func:`main`)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(message, EXIT_USAGE)


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keep the description and epilog as written; show meaningful defaults."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        if ("%(default)" in h or not action.option_strings or action.default is None or action.default is False
                or action.default == argparse.SUPPRESS
                or isinstance(action, (argparse._HelpAction, argparse._VersionAction))):
            return h
        return h + " (default: %(default)s)"


# ============================================================== locating files
def default_params() -> Path:
    """``config/galileo.yaml`` of the source tree or an installed share directory."""
    from gmss_ros.io.models import resolve_model_path

    p = resolve_model_path(EXAMPLE_PARAMS)
    if p.is_file():
        return p
    raise CLIError(f"{p}: default parameters file not found (give --params or --sc/--lv)")


def _existing_file(value: str, what: str, hint: str) -> Path:
    """A user-given model/params path; relative names are also looked up in config/."""
    from gmss_ros.io.models import resolve_model_path

    p = Path(value).expanduser()
    if p.is_file():
        return p
    if p.exists():
        raise CLIError(f"{p}: {what} is not a file")
    alt = resolve_model_path(value)
    if not p.is_absolute() and alt.is_file():
        return alt
    raise CLIError(f"{p}: {what} not found ({hint})")


def _display(p: Path | str) -> str:
    """Path relative to the working directory when shorter (for messages and titles)."""
    p = Path(p)
    try:
        rel = os.path.relpath(p)
        return rel if len(rel) < len(str(p)) else str(p)
    except ValueError:
        return str(p)


# ============================================================== inputs
@dataclass
class Inputs:
    """Models and force record of an offline run, with where they came from."""

    sc: Any
    lv: Any
    times: Any
    modal_force: Any
    modal_channels: list | None
    physical_force: Any
    physical_channels: list | None
    source: str
    model_files: dict = field(default_factory=dict)
    models: str = ""
    notes: list = field(default_factory=list)
    #: the shipped Galileo example (its models and its bag or event): only then are the paper's columns shown
    example: bool = False


def _same_files(a: Any, b: Any) -> bool:
    try:
        return a is not None and b is not None and Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def _shipped_models() -> dict:
    """Resolved paths of the shipped example's files (parameters, models, event), or {} when not installed."""
    from gmss_ros.io.models import load_model_set

    try:
        pp = default_params()
        return {"parameters": pp.resolve(), **{k: Path(v).resolve() for k, v in load_model_set(pp).files.items()}}
    except (CLIError, ValueError, OSError):
        return {}


def _is_example(raw: dict, bag: Any) -> bool:
    """Are the inputs the shipped example: its spacecraft and LV files, and its bag (or its event)?"""
    ref = _shipped_models()
    if not ref or not all(_same_files(raw.get(k), ref.get(k)) for k in ("spacecraft", "launch_vehicle")):
        return False
    if bag is not None:
        return any(_same_files(bag, shipped_bag(installed_first=f)) for f in (False, True))
    return _same_files(raw.get("event"), ref.get("event"))


def _load_models(args: argparse.Namespace) -> tuple[Any, Any, Any, dict, str, bool]:
    """(sc, lv, event or None, files, description, explicit) from --params / --sc --lv / default."""
    from gmss_ros.io import models as mio

    params = getattr(args, "params", None)
    sc_path, lv_path = getattr(args, "sc", None), getattr(args, "lv", None)
    if params and (sc_path or lv_path):
        raise CLIError("--params and --sc/--lv are alternatives: give one of them", EXIT_USAGE)
    if bool(sc_path) != bool(lv_path):
        raise CLIError("--sc and --lv go together (or use --params P for a parameters file naming both)",
                       EXIT_USAGE)
    if sc_path:
        sp = _existing_file(sc_path, "spacecraft model file", "a YAML file with kind: spacecraft")
        lp = _existing_file(lv_path, "launch-vehicle model file", "a YAML file with kind: launch_vehicle")
        sc = mio.load_spacecraft(sp)
        lv = mio.load_launch_vehicle(lp)
        try:
            mio.check_interfaces(sc, lv, sc_source=_display(sp), lv_source=_display(lp))
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        files = {"spacecraft": _display(sp), "launch_vehicle": _display(lp)}
        args._raw_files = {"spacecraft": sp, "launch_vehicle": lp}
        return sc, lv, None, files, f"{_display(sp)} + {_display(lp)}", True
    explicit = bool(params)
    pp = (_existing_file(params, "parameters file", "a ROS 2 parameters file naming spacecraft, launch_vehicle "
                         "and optionally event, e.g. config/galileo.yaml") if explicit else default_params())
    ms = mio.load_model_set(pp)
    args._raw_files = {"parameters": pp, **ms.files}
    files = {"parameters": _display(pp), **{k: _display(v) for k, v in ms.files.items()}}
    return ms.spacecraft, ms.launch_vehicle, ms.event, files, _display(pp), explicit


def _read_bag(path: Path) -> Any:
    from gmss_ros.io.bag import read_force_bag

    if not path.exists():
        raise CLIError(f"{path}: bag not found (expected a rosbag2 bag directory or .mcap file with "
                       "/lv/modal_force; make one with 'gmss make-bag')")
    return read_force_bag(path)


def event_modal_force(lv: Any, times: Any, force: Any, channels: Any, *, source: str) -> Any:
    """F_l = Phi_lJ F_J of an event's physical forces, both checked by the force-bag rule's values first.

    Raises
    ------
    ValueError
        ``<source>: force: ...`` / ``<source>: modal force ...`` (non-finite, ``|value| > VALUE_LIMIT``).
    """
    import numpy as np

    from gmss_ros.io.force_bag_rules import check_values

    check_values(times, force, list(channels), source=f"{source}: force")
    with np.errstate(all="ignore"):  # checked just below: no numpy warning reaches the user
        modal = lv.modal_force_from(force)
    check_values(times, modal, list(lv.mode_labels), source=f"{source}: modal force F_l = Phi_lJ F_J")
    return modal


#: Largest difference between a bag's /lv/modal_force and Phi_lJ F_J of its /lv/force, relative to the largest
#: |Phi_lJ F_J|: round-off of the product (two BLAS kernels, any summation order) is ~1e-15.
FORCE_CONSISTENCY_RTOL = 1e-9


def _check_bag_forces(b: Any, lv: Any, source: str) -> None:
    """A bag's modal forces are Phi_lJ F_J of its physical forces, with the channels matched by name to the LV's
    forcing DOFs (a bag made by positional column mapping, e.g. by make-bag before columns were matched by name,
    carries other modal forces than its /lv/force says: refused, never analysed)."""
    import numpy as np

    if b.physical_force is None or lv.phi_force is None or not lv.force_labels:
        return
    names = list(b.physical_channels or [])
    if sorted(names) != sorted(lv.force_labels) or len(names) != len(set(names)):
        return  # not this LV's forcing DOFs by name: nothing to check against (the modal channels were checked)
    with np.errstate(all="ignore"):  # both are finite and <= VALUE_LIMIT (the reader checked)
        expected = b.physical_force[:, [names.index(lab) for lab in lv.force_labels]] @ lv.phi_force
        scale = float(np.max(np.abs(expected))) if expected.size else 0.0
        diff = np.abs(b.modal_force - expected)
    worst = float(np.max(diff)) if diff.size else 0.0
    if worst > FORCE_CONSISTENCY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
        rel = f"{worst / scale:.2g} x the largest |Phi_lJ F_J|" if scale else "Phi_lJ F_J is 0"
        raise ValueError(f"{source}: /lv/modal_force is not Phi_lJ F_J of the bag's /lv/force (forcing DOFs "
                         f"{', '.join(names)} matched by name): mode {lv.mode_labels[j]} at t={float(b.times[i]):.9g} "
                         f"s differs by {worst:.3g} N ({rel}); the bag was made for another phi_force or with its "
                         "columns mapped by position: remake it with 'gmss make-bag'")


def load_inputs(args: argparse.Namespace, bag: str | Path | None = None) -> Inputs:
    """Resolve models and forces from the common options.

    Forces: ``bag`` (or ``--bag``); else the event of an explicit parameters file;
    else, with no model options at all, the shipped bag (or, if it is not installed,
    the event of ``config/galileo.yaml``).
    """
    import numpy as np

    bag = bag if bag is not None else getattr(args, "bag", None)
    if bag is not None and not Path(bag).exists():
        _read_bag(Path(bag))  # fails fast, before the models are loaded
    sc, lv, event, files, models, explicit = _load_models(args)
    notes = []
    if bag is None and not explicit:
        bag = shipped_bag()
        if bag is None and event is None:
            raise CLIError("the shipped example bag bags/galileo_liftoff is not installed: give --bag B")
    if bag is not None:
        b = _read_bag(Path(bag))
        if b.integrity_notice:
            notes.append(b.integrity_notice)
        # the one rule of a valid force event (gmss_ros.io.force_bag_rules), against these models' LV
        from gmss_ros.io.force_bag_rules import validate_force_event

        try:
            validate_force_event(b.times, b.channels, lv, source=f"{b.path} (for {lv.name}, "
                                 f"{files.get('launch_vehicle', models)})")
        except ValueError as exc:
            raise CLIError(f"{exc}: the bag was made for other models (give them with --params or --sc/--lv)") from None
        _check_bag_forces(b, lv, f"{b.path} (for {lv.name}, {files.get('launch_vehicle', models)})")
        dur = float(b.times[-1] - b.times[0])
        src = f"{_display(b.path)} ({b.n_samples} samples, {dur:.6g} s at {b.sample_rate:.6g} Hz)"
        return Inputs(sc, lv, b.times, b.modal_force, list(b.channels), b.physical_force,
                      None if b.physical_channels is None else list(b.physical_channels), src,
                      {**files, "force_bag": _display(b.path)}, models, notes,
                      example=_is_example(getattr(args, "_raw_files", {}), b.path))
    if event is None:
        what = "the models from --sc/--lv carry" if "parameters" not in files else f"{files['parameters']} names"
        raise CLIError(f"no force record: {what} no event; give --bag B (a force bag, see 'gmss make-bag')")
    times, force, channels = event
    modal = event_modal_force(lv, times, force, channels, source=f"event {files.get('event', '?')}")
    dt = (times[-1] - times[0]) / (times.size - 1)
    src = f"event {files.get('event', '?')} ({times.size} samples, {times[-1] - times[0]:.6g} s at {1 / dt:.6g} Hz)"
    return Inputs(sc, lv, np.asarray(times), modal, None, force, list(channels), src, files, models, notes,
                  example=_is_example(getattr(args, "_raw_files", {}), None))


# ============================================================== option types
def _tunings(text: str) -> list[float]:
    """``"0,0.05,-0.05"`` -> [0.0, 0.05, -0.05]; each shift finite and > -1."""
    parts = [p.strip() for p in text.split(",")]
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{p!r} is not a number: expected comma-separated relative frequency shifts, e.g. 0,0.05,-0.05"
            ) from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{p!r} is not a finite relative frequency shift")
        if v <= -1.0:
            raise argparse.ArgumentTypeError(
                f"{v:g} would make the spacecraft frequencies zero or negative: each relative shift must be "
                "> -1 (e.g. -0.05 for -5 %)")
        out.append(v)
    return out


def _design_limit(text: str) -> float:
    """A design limit in g: a finite number >= 0 (0 = none)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (a design limit load in g, 0 = none)") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: a design limit load in g must be finite and >= 0 (0 = none)")
    return v


def _dofs(text: str) -> Any:
    """``paper``, ``all`` or comma-separated output DOF labels."""
    t = text.strip()
    if t in ("paper", "all"):
        return t
    labs = [x.strip() for x in t.split(",") if x.strip()]
    if not labs:
        raise argparse.ArgumentTypeError("expected 'paper', 'all' or labels like n1_d1,n1_d2")
    return labs


def _fix_negative_values(argv: list[str]) -> list[str]:
    """``--tunings -0.05,0.05`` -> ``--tunings=-0.05,0.05`` (argparse would take it for an option)."""
    out = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--tunings" and i + 1 < len(argv) and argv[i + 1].startswith("-") and argv[i + 1][1:2].isdigit():
            out.append(f"--tunings={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


# ============================================================== shared options
def _add_debug(p: argparse.ArgumentParser) -> None:
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the full traceback on errors")


def _add_models(p: argparse.ArgumentParser, *, bag: bool) -> None:
    g = p.add_argument_group("models and forces")
    if bag:
        g.add_argument("--bag", metavar="B", help="force bag (rosbag2 directory or .mcap with /lv/modal_force); "
                       "default: the shipped bags/galileo_liftoff, or the event of --params")
    g.add_argument("--params", metavar="P", help="ROS 2 parameters file naming spacecraft, launch_vehicle and "
                   "(optional) event models (default: config/galileo.yaml)")
    g.add_argument("--sc", metavar="S", help="spacecraft model file (with --lv, instead of --params)")
    g.add_argument("--lv", metavar="L", help="launch-vehicle model file (with --sc)")


def _add_gmss(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("GMSS options")
    # the choices of gmss_ros.dynamics.options.BoundOptions, written out: importing gmss_ros.dynamics would make
    # --help take seconds (test_cli checks that they agree)
    g.add_argument("--method", choices=("eq22", "eq23", "exact"), default="eq22",
                   help="pair bound: Eqs. 20-22, closed form Eq. 23, or the exact peak of Eq. 16")
    g.add_argument("--tunings", type=_tunings, default="0,0.05,-0.05", metavar="T1,T2,...",
                   help="relative shifts of the SC frequencies enveloped by the bound (0.05 = +5 %%)")
    g.add_argument("--bound", dest="bound_rule", choices=("eq31", "eq32", "max", "min"), default="eq31",
                   help="acceleration bound of the 'shock spectra' column")
    g.add_argument("--payload", choices=("unloaded", "interface_mass", "rigid"), default="unloaded",
                   help="LV-alone analysis: unloaded LV, SC condensed to its interface, or SC as a rigid body")
    g.add_argument("--dofs", type=_dofs, default="paper", metavar="D",
                   help="output DOFs: 'paper' (nodes 1-3, DOFs 1-3), 'all' (every node, DOFs 1-3) or labels "
                        "n1_d1,n2_d3,...")
    g.add_argument("--design-limit-g", type=_design_limit, default=0.0, metavar="G",
                   help="design limit load, g (0 = none): an acceleration above it is ERROR in the verdict, as the "
                        "bounds node's design_limit_g")


def _add_quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


# ============================================================== progress
class _Progress:
    """tqdm bar on stderr, shown only when the run lasts more than ``delay`` s."""

    def __init__(self, total: int, desc: str, quiet: bool, delay: float = 2.0, unit: str = "sample") -> None:
        self.bar = None
        if not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, unit_scale=unit == "sample", file=sys.stderr,
                            delay=delay, leave=False, dynamic_ncols=True)

    def __call__(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def bound_options(args: argparse.Namespace) -> Any:
    """The :class:`~gmss_ros.dynamics.options.BoundOptions` of the GMSS options (``--method``, ``--tunings``, ``--bound``)."""
    from gmss_ros.dynamics.options import BoundOptions

    return BoundOptions(tunings=tuple(args.tunings), method=args.method, bound_rule=args.bound_rule,
                        payload=getattr(args, "payload", "unloaded"))


def _analyse(args: argparse.Namespace, inp: Inputs, cmd: str, keep_history: bool,
             quantities: Any = ("acceleration",)) -> Any:
    from gmss_ros.report import run_analysis

    opts = bound_options(args)
    n = int(len(inp.times))
    prog = _Progress(n, f"gmss {cmd}", args.quiet)
    try:
        a = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, modal_channels=inp.modal_channels,
                         physical_force=inp.physical_force, physical_channels=inp.physical_channels,
                         dofs=args.dofs, options=opts, keep_history=keep_history, progress=prog, source=inp.source,
                         model_files=inp.model_files, quantities=quantities, paper=inp.example)
    finally:
        prog.close()
    for w in [*inp.notes, *a.warnings]:
        _warn(cmd, w)
    a.warnings = [*inp.notes, *a.warnings]
    return a


def _warn(cmd: str, msg: str) -> None:
    print(f"{PROG} {cmd}: warning: {' '.join(str(msg).split())}", file=sys.stderr)


# ============================================================== table1
_TABLE1_EPILOG = """\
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


def _fmt_table(a: Any, quantity: str = "acceleration") -> str:
    """The table of ``quantity``; the paper's columns only beside the shipped example (``a.paper``)."""
    from gmss_ros.dynamics.monitor import RATIO_FLOOR, RATIO_FLOOR_G, shown_ratio
    from gmss_ros.report import PAPER_TABLE1

    tbl = a.tables.get(quantity, a.table)
    if quantity != "acceleration":
        return tbl.format()
    rows = tbl.rows
    floor = tbl.ratio_floor
    paper = a.paper and any(r["label"] in PAPER_TABLE1 for r in rows)
    head = (f"{'Node':>4s} {'DOF':>4s} {'Transient':>10s} {'Shock spectra':>14s} {'Ratio':>6s} {'Eq.31':>7s} "
            f"{'Eq.32':>7s}")
    if paper:
        head += f"   {'Paper tr.':>9s} {'Paper s.s.':>10s}"
    lines = ["Comparison of the transient and generalized shock spectra (acceleration in g's)", head]
    last = object()
    for r in rows:
        node = "" if r["node"] == last else (str(r["node"]) if r["node"] is not None else r["label"])
        last = r["node"]
        dof = "" if r["dof"] is None else str(r["dof"])
        ratio = shown_ratio(r, floor)
        line = (f"{node:>4s} {dof:>4s} {r['transient_g']:10.2f} {r['bound_g']:14.2f} "
                f"{'—' if ratio is None else f'{ratio:.2f}':>6s} {r['eq31_g']:7.2f} {r['eq32_g']:7.2f}")
        if paper and r["label"] in PAPER_TABLE1:
            pt, ps = PAPER_TABLE1[r["label"]]
            line += f"   {pt:9.2f} {ps:10.2f}"
        lines.append(line)
    if any(shown_ratio(r, floor) is None for r in rows):
        lines.append(f"— : transient below {floor:.3g} g (the ratio floor: {100 * RATIO_FLOOR:g} % of the largest "
                     f"transient, at least {RATIO_FLOOR_G:g} g); the ratio of two near-zero values is not shown")
    return "\n".join(lines)


def _summary(a: Any, quantity: str | None = "acceleration", design_limit_g: float = 0.0) -> str:
    """The verdict line of ``gmss table1`` / ``gmss report`` (:func:`gmss_ros.report.analysis.verdict_line`)."""
    from gmss_ros.report.analysis import verdict_line

    return verdict_line(a, quantity, design_limit_g)


def _json_rows(a: Any, quantity: str = "acceleration") -> list:
    """Rows of ``quantity`` as JSON-ready dicts: non-finite floats -> null; a ratio below the floor -> null with
    ``ratio_note`` saying why."""
    from gmss_ros.dynamics.monitor import shown_ratio

    tbl = a.tables.get(quantity, a.table)
    floor = tbl.ratio_floor
    out = []
    labels = list(a.spacecraft.labels)
    for r in tbl.to_data():
        if quantity == "acceleration" and tbl.governing is not None and tbl.t_peak is not None:
            k = labels.index(r["label"])  # governing tuning and time of peak, as in the report's table
            r = {**r, "tuning": float(tbl.governing[k]), "t_peak": float(tbl.t_peak[k])}
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
        if shown_ratio(r, floor) is None:
            d["ratio"] = None
            d["ratio_note"] = (f"transient below the ratio floor {floor:.6g} "
                               f"{'g' if quantity == 'acceleration' else d.get('unit', '')}".rstrip()
                               + ": the ratio of two near-zero values is not meaningful")
        out.append(d)
    return out


def run_table1(args: argparse.Namespace) -> int:
    """``gmss table1``: print the comparison of one quantity (text or ``--json``)."""
    from gmss_ros.report import PAPER_TABLE1

    t0 = time.perf_counter()
    q = args.quantity
    inp = load_inputs(args)
    if q == "member_load" and inp.sc.member_coefficients is None:
        raise CLIError(f"--quantity member_load: spacecraft {inp.sc.name} ({inp.model_files.get('spacecraft', inp.models)}) "
                       "has no members (no 'members' / member_coefficients in its model file)")
    # every quantity, whatever is shown: the verdict line covers every output (as the bounds node's summary)
    a = _analyse(args, inp, "table1", keep_history=False, quantities="all")
    if args.json:
        print(json.dumps(_json_rows(a, q), indent=1))
        return EXIT_OK
    meta = a.table.meta
    tun = ", ".join(f"{100 * x:+g} %" if x else "0" for x in meta["tunings"])
    print(f"Forces:  {inp.source}")
    print(f"Models:  {inp.models} (spacecraft {inp.sc.name}, launch vehicle {inp.lv.name})")
    col = a.table.bound_rule if q == "acceleration" else {
        "eq31": "eq34 (modal acceleration, as eq31)", "eq32": "eq33 (modal displacement, as eq32)"}.get(
        a.table.bound_rule, f"{a.table.bound_rule} of eq33/eq34")
    limit = f", design limit {args.design_limit_g:g} g" if args.design_limit_g > 0 else ""
    print(f"GMSS:    method {meta['method']}, tunings {tun}, shock spectra = {col} envelope{limit}")
    print()
    print(_fmt_table(a, q))
    print()
    print(f"{_summary(a, q, args.design_limit_g)}; computed in {time.perf_counter() - t0:.1f} s.")
    if q == "acceleration" and a.paper and any(r["label"] in PAPER_TABLE1 for r in a.table.rows):
        print("Paper columns: the paper's Table 1, for reference (the shipped example re-creates its model).")
    return EXIT_OK


def _build_table1(p: argparse.ArgumentParser) -> None:
    _add_models(p, bag=True)
    _add_gmss(p)
    p.add_argument("--quantity", choices=("acceleration", "interface_force", "member_load"), default="acceleration",
                   help="what to compare: SC accelerations (g), interface forces on the SC (Eq. 11) or member "
                        "loads (Eq. 33), N / N m")
    p.add_argument("--json", action="store_true", help="print the rows as a JSON list instead of the table")
    _add_quiet(p)


# ============================================================== report
_REPORT_EPILOG = """\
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


def _run_dir_bag(run: Any) -> Path:
    """The input force bag named by a run directory's ``run.json``."""
    info_path = run.path / "run.json"
    bag = run.info.get("bag")
    if not isinstance(bag, str) or not bag:
        raise CLIError(f"{info_path}: missing field 'bag' (the input force bag of the run)")
    cands = [Path(bag)] if Path(bag).is_absolute() else [run.path / bag, Path(bag), SOURCE_ROOT / bag]
    for c in cands:
        if c.exists():
            return c
    raise CLIError(f"{info_path}: field 'bag': {bag} not found (looked in {', '.join(map(str, cands))})")


def run_report(args: argparse.Namespace) -> int:
    """``gmss report``: offline analysis of a bag or run directory -> DIR/index.html."""
    from gmss_ros.report import write_report

    t0 = time.perf_counter()
    src = Path(args.input) if args.input else None
    extra = {}
    if src is not None and not src.exists():
        raise CLIError(f"{src}: not found (expected a force bag or a 'gmss demo' run directory)")
    run = None
    if src is not None and src.is_dir() and (src / "run.json").is_file():
        from gmss_ros.report import read_run

        run = read_run(src)
        extra["Run directory"] = _display(src)
        params = run.info.get("params")
        if isinstance(params, str) and params and not (args.params or args.sc or args.lv):
            args.params = params if Path(params).is_absolute() else str(src / params)
        src = _run_dir_bag(run)
        if run.info.get("state") != "final":
            _warn("report", f"run {_display(run.path)} ended in state {run.info.get('state')!r}"
                  + (f" ({run.info['error']})" if run.info.get("error") else ""))
        for pr in run.problems:
            _warn("report", pr)
    spec = None
    if args.spec is not None:
        from gmss_ros.report import read_spec

        try:
            spec = read_spec(_existing_file(args.spec, "spec file", "a CSV of frequency_hz, level"))
        except ValueError as exc:
            raise CLIError(str(exc)) from None
    inp = load_inputs(args, bag=src)
    a = _analyse(args, inp, "report", keep_history=True, quantities="all")
    cmd = "gmss report " + " ".join(_quote(x) for x in args._argv)
    from gmss_ros.report import REPORT_STEPS

    prog = _Progress(REPORT_STEPS, "gmss report: figures", args.quiet, delay=1.0, unit="step")
    try:
        index = write_report(a, args.output, embed=args.embed, command=cmd, extra=extra, run=run, progress=prog,
                             spec=spec, design_limit_g=args.design_limit_g)
    finally:
        prog.close()
    print(f"wrote {_display(index)} ({_summary(a, None, args.design_limit_g)}; {time.perf_counter() - t0:.1f} s)")
    if spec is not None:
        _print_spec_check(Path(args.output) / "spec_check.json", spec)
    return EXIT_OK


def _print_spec_check(path: Path, spec: Any) -> None:
    """One line on stdout: does the SRS stay below the spec (``spec_check.json`` of the report)?"""
    try:
        exceed = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    bad = [e for e in exceed if e["exceeds"]]
    name = Path(spec.source).name
    if not any(e["n_checked"] for e in exceed):
        _warn("report", f"spec {name}: its range {spec.freq[0]:g}-{spec.freq[-1]:g} Hz does not overlap the SRS "
                        "frequencies: nothing checked")
    elif bad:
        worst = max(bad, key=lambda e: e["worst_ratio"])
        print(f"spec {name}: SRS exceeds the spec at {len(bad)} of {len(exceed)} DOFs ("
              f"{', '.join(e['label'] for e in bad)}; worst {worst['label']} {worst['worst_ratio']:.2f}x at "
              f"{worst['at_hz']:.3g} Hz)")
    else:
        print(f"spec {name}: SRS below the spec at all {len(exceed)} DOFs")


def _quote(x: str) -> str:
    import shlex

    return shlex.quote(x)


def _build_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", nargs="?", metavar="RUN_OR_BAG",
                   help="force bag or 'gmss demo' run directory (default: the shipped bags/galileo_liftoff)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="report directory (created)")
    _add_models(p, bag=False)
    _add_gmss(p)
    p.add_argument("--embed", action="store_true", help="embed the PNGs in index.html (one portable file)")
    p.add_argument("--spec", metavar="FILE", help="SRS spec curve, CSV of frequency_hz, level (m/s^2; g when the "
                                                  "header names the level column _g): overlaid and checked")
    _add_quiet(p)


# ============================================================== check-model
_CHECK_EPILOG = """\
examples:
  gmss check-model config/galileo_sc.yaml
  gmss check-model config/galileo.yaml          # the spacecraft of a parameters file
  gmss check-model my_sc.yaml --json

Checks symmetry/definiteness, k_ii rank, free-free rigid-body modes, mass/CG/inertia
and effective-mass fractions. Exit status 1 when the check fails.
"""


def run_check_model(args: argparse.Namespace) -> int:
    """``gmss check-model FILE``: print the model-check report; exit 1 if it fails."""
    from gmss_ros.io import models as mio

    p = _existing_file(args.file, "model file", "a spacecraft model YAML file, e.g. config/galileo_sc.yaml")
    _, data = mio.read_model_yaml(p)
    kind = data.get("kind")
    if kind is None and any(isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
        pp, params = mio.ros_parameters(p)
        if not isinstance(params.get("spacecraft"), str):
            raise CLIError(f"{p}: missing field 'ros__parameters.spacecraft'")
        p = mio.resolve_model_path(params["spacecraft"], pp.parent)
        kind = "spacecraft"
    if kind != "spacecraft":
        raise CLIError(f"{p}: field 'kind': {kind!r}; check-model checks spacecraft models (kind: spacecraft)")
    sc = mio.load_spacecraft(p)
    rep = sc.check()
    if args.json:
        print(json.dumps({"file": str(p), **rep.to_dict()}, indent=1))
    else:
        print(f"File: {_display(p)}")
        print(str(rep))
    if not rep.ok:
        print(f"{PROG} check-model: error: {_display(p)}: model check FAILED ({'; '.join(rep.errors)})",
              file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def _build_check_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="spacecraft model YAML file (or a parameters file naming one)")
    p.add_argument("--json", action="store_true", help="print the check as JSON")


# ============================================================== frequencies
_FREQ_EPILOG = """\
examples:
  gmss frequencies                               # Galileo example
  gmss frequencies --params my.yaml --json
"""


def run_frequencies(args: argparse.Namespace) -> int:
    """``gmss frequencies``: coupled, LV-alone and SC fixed-interface natural frequencies."""
    import numpy as np

    from gmss_ros.dynamics import couple

    sc, lv, _, files, models, _ = _load_models(args)
    fc = np.sort(couple(lv, sc).frequencies_hz())
    flv = np.sort(lv.omega / (2 * np.pi))
    fsc = np.asarray(sc.frequencies_hz)
    if args.json:
        print(json.dumps({"coupled_hz": fc.tolist(), "launch_vehicle_hz": flv.tolist(),
                          "spacecraft_fixed_interface_hz": fsc.tolist(), "models": files}, indent=1))
        return EXIT_OK
    print(f"Models: {models} (spacecraft {sc.name}, launch vehicle {lv.name})")
    print(f"{'mode':>4s} {'coupled [Hz]':>13s} {'LV alone [Hz]':>14s} {'SC fixed-if [Hz]':>17s}")

    def cell(v: np.ndarray, k: int, w: int) -> str:
        if k >= v.size:
            return " " * w
        return f"{'rigid':>{w}s}" if v[k] < 1e-3 else f"{v[k]:{w}.3f}"

    for k in range(max(fc.size, flv.size, fsc.size)):
        print(f"{k + 1:4d} {cell(fc, k, 13)} {cell(flv, k, 14)} {cell(fsc, k, 17)}".rstrip())
    return EXIT_OK


def _build_frequencies(p: argparse.ArgumentParser) -> None:
    _add_models(p, bag=False)
    p.add_argument("--json", action="store_true", help="print the frequencies as JSON")


# ============================================================== delegated commands
_MAKE_BAG_EPILOG = """\
examples:
  gmss make-bag my_event --forces forces.csv --phi-force my_lv.yaml  # header time,n200_d1,...: matched by name
  gmss make-bag my_event --forces forces.csv --phi-force phi_J.npy --lv my_lv.yaml   # bare matrix: labels from the LV
  gmss make-bag my_event --modal modal.npy --sample-rate 5000 --lv my_lv.yaml --columns model-order
  gmss make-bag my_event --forces f.npy --phi-force my_lv.yaml --columns time,n200_d3,n200_d1,n200_d2
  gmss table1 --bag my_event --params my.yaml                        # then analyse it

Columns are matched by name, never by position: a header row or --columns names them.
"""

_DEMO_EPILOG = """\
examples:
  gmss demo                                  # shipped Galileo bag through player -> coupling -> bounds
  gmss demo --out runs/liftoff --rate 1      # real-time playback into a chosen run directory
  gmss report runs/liftoff -o report         # then: HTML report, ROS run checked against offline
"""


def _build_make_bag(p: argparse.ArgumentParser) -> None:
    from gmss_ros.io.make_bag import add_make_bag_arguments

    add_make_bag_arguments(p)


def run_make_bag(args: argparse.Namespace) -> int:
    """``gmss make-bag``: delegated to :func:`gmss_ros.io.make_bag.run_make_bag`."""
    from gmss_ros.io.make_bag import run_make_bag as run

    return int(run(args))


def _demo_module():
    try:
        import gmss_ros.demo as demo
    except ModuleNotFoundError as exc:
        if exc.name == "gmss_ros.demo":
            raise CLIError("not available yet: gmss_ros.demo is not part of this checkout "
                           "(use 'gmss table1' / 'gmss report' for the offline analysis)") from None
        raise
    return demo


def _build_demo(p: argparse.ArgumentParser) -> None:
    try:
        demo = _demo_module()
    except CLIError:
        p.description = (p.description or "") + " (not available yet in this checkout)"
        return
    demo.add_demo_arguments(p)


def run_demo(args: argparse.Namespace) -> int:
    """``gmss demo``: delegated to :func:`gmss_ros.demo.run_demo`."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_LOG_DIR", str(Path.cwd() / "log" / "ros"))
    return int(_demo_module().run_demo(args))


_STAND_EPILOG = """\
examples:
  gmss stand --params-file config/galileo.yaml                             # coupling + bounds; Ctrl-C stops
  gmss stand --params-file config/galileo.yaml --bag bags/galileo_liftoff  # and the player, once matched
  gmss stand --params-file my.yaml --bag my_event --rate 0 --once          # one run: exit status = verdict
  gmss stand --params-file my.yaml -p design_limit_g:=3.0 -p bounds.publish_rate:=5.0
exit status: 0 every node stopped cleanly (Ctrl-C), 1 a node died or was not matched, 2 bad input (nothing
started); with --once the end-of-bag summary decides (gmss_ros.exit_codes):
""" + "\n".join(f"  {c:<4}{_exit.CODES[c]}" for c in (_exit.OK, _exit.FINAL_WARN, _exit.FINAL_ERROR, _exit.NOT_FINAL,
                                                      _exit.FAILURE, _exit.USAGE, _exit.INTERRUPTED)) + "\n"


def _build_stand(p: argparse.ArgumentParser) -> None:
    from gmss_ros.stand import add_stand_arguments

    add_stand_arguments(p)


def run_stand(args: argparse.Namespace) -> int:
    """``gmss stand``: delegated to :func:`gmss_ros.stand.run_stand`."""
    from gmss_ros.stand import run_stand as run

    return int(run(args))


# ============================================================== export / import-op4 (gmss_ros.io.export, .op4)
def _build_export(p: argparse.ArgumentParser) -> None:
    from gmss_ros.io.export import add_export_arguments

    add_export_arguments(p)


def run_export(args: argparse.Namespace) -> int:
    """``gmss export``: delegated to :func:`gmss_ros.io.export.run_export`."""
    from gmss_ros.io.export import run_export as run

    return int(run(args))


def _build_import_op4(p: argparse.ArgumentParser) -> None:
    from gmss_ros.io.op4 import add_import_arguments

    add_import_arguments(p)


def run_import_op4(args: argparse.Namespace) -> int:
    """``gmss import-op4``: delegated to :func:`gmss_ros.io.op4.run_import`."""
    from gmss_ros.io.op4 import run_import

    return int(run_import(args))


_EXPORT_EPILOG = """\
examples:
  gmss demo --out runs/liftoff && gmss export runs/liftoff     # -> runs/liftoff/plot.mcap
  gmss export runs/liftoff -o liftoff_plot.mcap --layout liftoff_layout.json
  gmss export bags/galileo_liftoff -o inputs.mcap               # a force bag: the inputs only

Open the .mcap in Foxglove (Open local file), then Layouts > Import from file: the shipped
layout (printed below the export; gmss_ros/data/foxglove_galileo.json) or --layout's. In
PlotJuggler: File > Load data, pick the .mcap: the fields appear as /sc/acceleration/n1_d1, ...
Every message is stamped in event time (log time = publish time = header.stamp).
"""


_IMPORT_EPILOG = """\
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


def _build_live(p: argparse.ArgumentParser) -> None:
    from gmss_ros.live import add_live_arguments

    add_live_arguments(p)


def run_live(args: argparse.Namespace) -> int:
    """``gmss live``: delegated to :func:`gmss_ros.live.run_live`."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_LOG_DIR", str(Path.cwd() / "log" / "ros"))
    from gmss_ros.live import run_live as run

    return int(run(args))


_LIVE_EPILOG = """\
examples:
  gmss live &                       # ws://127.0.0.1:8765; then Foxglove: Open connection > Foxglove WebSocket
  gmss live --domain-id 42 & gmss demo --domain-id 42     # start it first: the demo counts it
  gmss stand --params-file config/galileo.yaml --bag bags/galileo_liftoff --live   # started by the stand

Serves the running pipeline per sample in event time (the channels of 'gmss export' except
/gmss/bounds_final, which only the export has; plot /gmss/bounds live), without holding it back.
A viewer connected before the event gets every sample and summary; a drop (a viewer more than
--backlog messages behind, or blocks the bridge's --queue overwrote) is reported to the viewers
and in this log. gmss stand and gmss demo count a running gmss live among the player's
subscribers; a player started by hand needs wait_for_subscribers:="['/lv/modal_force:3', '/lv/force:1']".

protocol: the WebSocket subprotocol foxglove.sdk.v1 only (foxglove-sdk 0.30.3, as foxglove_bridge 3.x);
a client offering only foxglove.websocket.v1 is refused (HTTP 400). Connect: the Foxglove app releases
that connect to foxglove_bridge 3.x, @foxglove/ws-protocol 0.8.0 with a socket opened for
foxglove.sdk.v1 (checked). Refused: Lichtblick 1.21 and earlier, older Foxglove Studio. Details:
docs/outputs.md. Load the layout gmss_ros/data/foxglove_galileo.json.
"""


# ============================================================== parser
@dataclass(frozen=True)
class _Command:
    name: str
    help: str
    description: str
    epilog: str
    build: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: tuple = (
    _Command("demo", "run the ROS 2 pipeline on the shipped example (player, coupling, bounds)",
             "Run the ROS 2 nodes on the shipped Galileo example and record a run directory.",
             _DEMO_EPILOG, _build_demo, run_demo),
    _Command("table1", "Table 1: coupled transient vs GMSS bound (offline, no ROS)",
             "Offline GMSS analysis of a force record: the paper's Table 1 (transient vs shock-spectra "
             "acceleration in g at the spacecraft DOFs) plus the ratio.", _TABLE1_EPILOG, _build_table1, run_table1),
    _Command("report", "HTML report with figures from a force bag or a demo run",
             "Offline analysis of a force bag (or of the input bag of a 'gmss demo' run) written as an HTML "
             "report: Table 1 chart, accelerations vs bounds, SRS, forces, coupled modes, models.",
             _REPORT_EPILOG, _build_report, run_report),
    _Command("check-model", "model-check report of a spacecraft model file",
             "Print the model-check report of a spacecraft model file.", _CHECK_EPILOG, _build_check_model,
             run_check_model),
    _Command("frequencies", "coupled / launch-vehicle / spacecraft natural frequencies",
             "Natural frequencies of the coupled system, the launch vehicle alone and the spacecraft "
             "with its interface fixed.", _FREQ_EPILOG, _build_frequencies, run_frequencies),
    _Command("make-bag", "force bag from CSV/.npy force histories",
             "Build a force bag (rosbag2/MCAP, /lv/modal_force + /lv/force) from CSV or .npy force histories.",
             _MAKE_BAG_EPILOG, _build_make_bag, run_make_bag),
    _Command("stand", "start coupling and bounds (and a player) as supervised processes, like a launch file",
             "Start the coupling and bounds nodes (and, with --bag, the player) as child processes with their "
             "output prefixed per node; wait until they are matched; stop them all on Ctrl-C; report a node "
             "that dies (exit code, last log lines) and exit non-zero.", _STAND_EPILOG, _build_stand, run_stand),
    _Command("export", "a run as one message per sample in event time (Foxglove, PlotJuggler)",
             "Export a 'gmss demo' run (or a bag) to one MCAP file with one message per sample, stamped in "
             "event time, with named float64 fields that Foxglove and PlotJuggler plot: SC accelerations, "
             "interface forces, member loads, the inputs, GMSS bounds, SRS envelopes, Table 1 and diagnostics.",
             _EXPORT_EPILOG, _build_export, run_export),
    _Command("import-op4", "spacecraft / launch-vehicle model from NASTRAN OP4 matrices + DOF map",
             "Read a Craig-Bampton spacecraft or a free-free launch-vehicle model from NASTRAN OUTPUT4 "
             "matrices (ASCII or binary, read with pyyeti) and a DOF map, write it as a YAML + npz model "
             "file and run the model check on it.",
             _IMPORT_EPILOG, _build_import_op4, run_import_op4),
    _Command("live", "serve the running pipeline to Foxglove over WebSocket (foxglove-sdk)",
             "Subscribe to the pipeline's topics and serve them per sample in event time to Foxglove "
             "(WebSocket, loopback by default): SC accelerations, running GMSS bounds, envelopes, Table 1.",
             _LIVE_EPILOG, _build_live, run_live),
    _Command("campaign", "load campaign: many events x payloads on Dask, enveloped, HTML report",
             "Run every (event, payload) case of a campaign file with the 'gmss table1' analysis (plus interface "
             "forces and member loads) on a local Dask cluster, an existing one or serially, and write per-case "
             "results, the envelope over the cases and an HTML report (gmss_ros.campaign).",
             __import__("gmss_ros.campaign.command", fromlist=["EPILOG"]).EPILOG,
             lambda p: __import__("gmss_ros.campaign.command", fromlist=["add_arguments"]).add_arguments(p),
             lambda a: __import__("gmss_ros.campaign.command", fromlist=["run"]).run(a)),
)

_MAIN_EPILOG = """\
quick start (from a clone, no ROS needed):
  gmss table1                    # Table 1 of the shipped Galileo example
  gmss report -o report          # then open report/index.html
  gmss check-model config/galileo_sc.yaml
  gmss demo                      # the same through the ROS 2 nodes

'gmss <command> --help' shows each command's options and examples.
"""


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("gmss_ros")
    except Exception:  # pragma: no cover - not installed
        return "unknown"


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``gmss`` parser; only ``command``'s options are built (others list their help).

    Parameters
    ----------
    command : str, optional
        Sub-command whose arguments to add (building them may import heavier modules);
        ``"*"`` builds every command.
    """
    import textwrap

    parser = _Parser(prog=PROG, formatter_class=_Formatter, epilog=_MAIN_EPILOG,
                     description="gmss_ros: spacecraft loads with generalized modal shock spectra (GMSS).")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="<command>", title="commands", parser_class=_Parser)
    for c in COMMANDS:
        p = sub.add_parser(c.name, help=c.help, description=textwrap.fill(c.description, 88), epilog=c.epilog,
                           formatter_class=_Formatter)
        p.set_defaults(_run=c.run, _cmd=c.name)
        if command in (c.name, "*"):
            c.build(p)
            _add_debug(p)
    return parser


def _find_command(argv: Sequence[str]) -> str | None:
    names = {c.name for c in COMMANDS}
    for a in argv:
        if a in names:
            return a
        if not a.startswith("-"):
            return None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``gmss``; returns the exit status (0 ok, 1 a model check that failed or an internal error, 2 bad input).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    argv = _fix_negative_values(argv)
    cmd = _find_command(argv)
    debug = "--debug" in argv
    label = f"{PROG} {cmd}" if cmd else PROG
    old_show = warnings.showwarning
    if not debug:
        def _show(message: Any, *_a: Any, **_k: Any) -> None:
            print(f"{label}: warning: {' '.join(str(message).split())}", file=sys.stderr)

        warnings.showwarning = _show  # type: ignore[assignment]
    try:
        parser = build_parser(cmd)
        args = parser.parse_args(argv)
        debug = bool(getattr(args, "debug", False))
        if getattr(args, "_run", None) is None:
            raise CLIError("missing command (one of: " + ", ".join(c.name for c in COMMANDS)
                           + f"); see '{PROG} --help'", EXIT_USAGE)
        args._argv = argv[argv.index(cmd) + 1:] if cmd in argv else []
        return int(args._run(args))
    except CLIError as exc:
        if debug:
            raise
        hint = f" (see '{label} --help')" if exc.code == EXIT_USAGE and "--help" not in str(exc) else ""
        print(f"{label}: error: {_one_line(exc)}{hint}", file=sys.stderr)
        return exc.code
    except BrokenPipeError:  # e.g. `gmss table1 | head`: the reader left, not an error
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return EXIT_OK
    except (ValueError, TypeError, OSError) as exc:  # bad input: a file or field that is missing or wrong
        if debug:
            raise
        print(f"{label}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{label}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: still one line, the traceback with --debug
        if debug:
            raise
        print(f"{label}: error: internal error {type(exc).__name__}: {_one_line(exc)} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        warnings.showwarning = old_show


def _one_line(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    if isinstance(exc, FileNotFoundError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{exc.filename}: {msg}"
    return msg or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
