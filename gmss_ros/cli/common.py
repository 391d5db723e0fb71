"""What the ``gmss`` verbs share: the parser classes, :class:`CLIError`, the shared option groups, progress.

Standard library (and :mod:`gmss_ros.inputs`, itself standard library at import) only, so that
building a verb's parser imports nothing heavy.
"""
from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gmss_ros import exit_codes, inputs

__all__ = ["PROG", "CLIError", "Parser", "Formatter", "add_debug", "add_models", "add_gmss", "add_quiet", "coverage_type",
           "Progress", "warn", "display", "bound_options", "load_models", "load_inputs", "analyse"]

PROG = "gmss"
#: Path relative to the working directory when shorter (messages, titles).
display = inputs.display_path


class CLIError(Exception):
    """A failure reported as one ``gmss <cmd>: error: ...`` line with exit ``code``.

    ``usage``: the command line itself is wrong (argparse's errors, options that do not go
    together): the line then ends with ``(see 'gmss <cmd> --help')``.
    """

    def __init__(self, message: str, code: int = exit_codes.BAD_INPUT, *, usage: bool = False) -> None:
        super().__init__(message)
        self.code = code
        self.usage = usage


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line (raised, printed by :func:`gmss_ros.cli.main`)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(message, exit_codes.USAGE, usage=True)


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Keep the description and epilog as written; show meaningful defaults."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        if ("%(default)" in h or not action.option_strings or action.default is None or action.default is False
                or action.default == argparse.SUPPRESS
                or isinstance(action, (argparse._HelpAction, argparse._VersionAction))):
            return h
        return h + " (default: %(default)s)"


# ============================================================== option types
def _tunings(text: str) -> list[float]:
    """``"0,0.05,-0.05"`` -> [0.0, 0.05, -0.05]; each shift finite and > -1."""
    out = []
    for p in (p.strip() for p in text.split(",")):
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


#: The coverages of calibrated design values (gmss_ros.dynamics.options.COVERAGES, written out: test_cli checks).
COVERAGES = (0.95, 0.99)


def coverage_type(text: str) -> float | None:
    """``0.95`` / ``0.99`` (also ``95%`` / ``99%``) or ``none`` (off)."""
    t = text.strip().lower()
    if t in ("none", "off"):
        return None
    try:
        v = float(t[:-1]) / 100.0 if t.endswith("%") else float(t)
    except ValueError:
        v = math.nan
    for c in COVERAGES:
        if abs(v - c) < 1e-12:
            return c
    raise argparse.ArgumentTypeError(f"{text!r}: a coverage is 0.95 or 0.99 (the calibrated coverages of the "
                                     "validation campaign, docs/validation.md) or none")


def _dofs(text: str) -> Any:
    """``paper``, ``all`` or comma-separated output DOF labels."""
    t = text.strip()
    if t in ("paper", "all"):
        return t
    labs = [x.strip() for x in t.split(",") if x.strip()]
    if not labs:
        raise argparse.ArgumentTypeError("expected 'paper', 'all' or labels like n1_d1,n1_d2")
    return labs


# ============================================================== shared options
def add_debug(p: argparse.ArgumentParser) -> None:
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the full traceback on errors")


def add_models(p: argparse.ArgumentParser, *, bag: bool) -> None:
    g = p.add_argument_group("models and forces")
    if bag:
        g.add_argument("--bag", metavar="B", help="force bag (rosbag2 directory or .mcap with /lv/modal_force); "
                       "default: the shipped bags/galileo_liftoff, or the event of --params")
    g.add_argument("--params", metavar="P", help="ROS 2 parameters file naming spacecraft, launch_vehicle and "
                   "(optional) event models (default: config/galileo.yaml)")
    g.add_argument("--sc", metavar="S", help="spacecraft model file (with --lv, instead of --params)")
    g.add_argument("--lv", metavar="L", help="launch-vehicle model file (with --sc)")


def add_gmss(p: argparse.ArgumentParser) -> None:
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
    g.add_argument("--coverage", type=coverage_type, default=None, metavar="P",
                   help="calibrated design values beside the bounds: factor x bound for coverage P (0.95 or 0.99) "
                        "of the validation campaign, per output class; the verdict compares with them "
                        "(default none: the bounds alone)")


def add_quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


# ============================================================== running
class Progress:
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


def warn(cmd: str, msg: str) -> None:
    """``gmss <cmd>: warning: <msg>`` on stderr, one line."""
    print(f"{PROG} {cmd}: warning: {' '.join(str(msg).split())}", file=sys.stderr)


def bound_options(args: argparse.Namespace) -> Any:
    """The :class:`~gmss_ros.dynamics.options.BoundOptions` of the GMSS options (``--method``, ``--tunings``,
    ``--bound``, ``--payload``, ``--coverage``)."""
    from gmss_ros.dynamics.options import BoundOptions

    return BoundOptions(tunings=tuple(args.tunings), method=args.method, bound_rule=args.bound_rule,
                        payload=getattr(args, "payload", "unloaded"), coverage=getattr(args, "coverage", None))


def load_models(args: argparse.Namespace) -> inputs.Models:
    """:func:`gmss_ros.inputs.load_models` of ``--params`` / ``--sc --lv`` (options that do not go together: usage)."""
    try:
        return inputs.load_models(params=args.params, sc=args.sc, lv=args.lv)
    except inputs.OptionError as exc:
        raise CLIError(str(exc), exit_codes.USAGE, usage=True) from None


def load_inputs(args: argparse.Namespace, bag: Any = None) -> inputs.Inputs:
    """:func:`gmss_ros.inputs.load_inputs` of the model options and ``bag`` (default ``--bag``)."""
    try:
        return inputs.load_inputs(params=args.params, sc=args.sc, lv=args.lv,
                                  bag=bag if bag is not None else getattr(args, "bag", None))
    except inputs.OptionError as exc:
        raise CLIError(str(exc), exit_codes.USAGE, usage=True) from None


def analyse(args: argparse.Namespace, inp: inputs.Inputs, cmd: str, keep_history: bool,
            quantities: Any = ("acceleration",)) -> Any:
    """:func:`gmss_ros.report.run_analysis` of ``inp`` with the GMSS options, a progress bar and the warnings shown."""
    from gmss_ros.report import run_analysis

    opts = bound_options(args)
    prog = Progress(int(len(inp.times)), f"gmss {cmd}", args.quiet)
    try:
        a = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, modal_channels=inp.modal_channels,
                         physical_force=inp.physical_force, physical_channels=inp.physical_channels,
                         dofs=args.dofs, options=opts, keep_history=keep_history, progress=prog,
                         source=inp.source, model_files=inp.model_files, quantities=quantities, paper=inp.example)
    finally:
        prog.close()
    for w in [*inp.notes, *a.warnings]:
        warn(cmd, w)
    a.warnings = [*inp.notes, *a.warnings]
    return a
