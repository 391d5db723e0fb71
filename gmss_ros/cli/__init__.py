"""The ``gmss`` command: offline GMSS analysis, reports, model checks, bags and the ROS pipeline.

One module per verb (``gmss_ros/cli/<verb>.py``: ``NAME``, ``HELP``, ``DESCRIPTION``,
``EPILOG``, ``add_arguments(parser)``, ``main(args) -> int``) over :mod:`.common`.  Building
the parser imports only the verbs' modules (standard library); a verb imports what it runs
when it runs, and what its parser needs only when its own parser is built.

Errors are one line on stderr, ``gmss <command>: error: <what and where>``, exit code 2 for
bad input (usage errors end with ``(see 'gmss <command> --help')``) and 1 for failures
(:mod:`gmss_ros.exit_codes`); ``--debug`` shows the traceback instead.  Entry point:
:func:`main` (console script ``gmss``; also ``python -m gmss_ros.cli``).
"""
from __future__ import annotations

import os
import sys
import textwrap
import warnings
from typing import Any, Sequence

from gmss_ros import exit_codes
from gmss_ros.cli import (campaign, check_model, demo, export, frequencies, import_op4, live, make_bag, report,
                          stand, table1)
from gmss_ros.cli.common import PROG, CLIError, Formatter, Parser, add_debug

__all__ = ["main", "build_parser", "CLIError", "VERBS"]

#: The verbs in the order ``gmss --help`` lists them.
VERBS = (demo, table1, report, check_model, frequencies, make_bag, stand, export, import_op4, live, campaign)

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


def build_parser(command: str | None = None) -> Parser:
    """The ``gmss`` parser; only ``command``'s options are built (others list their help).

    Parameters
    ----------
    command : str, optional
        Sub-command whose arguments to add (building them may import heavier modules);
        ``"*"`` builds every command.
    """
    parser = Parser(prog=PROG, formatter_class=Formatter, epilog=_MAIN_EPILOG,
                    description="gmss_ros: spacecraft loads with generalized modal shock spectra (GMSS).")
    parser.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="<command>", title="commands", parser_class=Parser)
    for verb in VERBS:
        p = sub.add_parser(verb.NAME, help=verb.HELP, description=textwrap.fill(verb.DESCRIPTION, 88),
                           epilog=verb.EPILOG, formatter_class=Formatter)
        p.set_defaults(_run=verb.main, _cmd=verb.NAME)
        if command in (verb.NAME, "*"):
            verb.add_arguments(p)
            add_debug(p)
    return parser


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


def _find_command(argv: Sequence[str]) -> str | None:
    names = {v.NAME for v in VERBS}
    for a in argv:
        if a in names:
            return a
        if not a.startswith("-"):
            return None
    return None


def _one_line(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    if isinstance(exc, FileNotFoundError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{exc.filename}: {msg}"
    return msg or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``gmss``; returns the exit status (:mod:`gmss_ros.exit_codes`: 0 ok, 1 failure, 2 bad input).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    argv = _fix_negative_values(list(sys.argv[1:] if argv is None else argv))
    cmd = _find_command(argv)
    debug = "--debug" in argv
    label = f"{PROG} {cmd}" if cmd else PROG
    old_show = warnings.showwarning
    if not debug:
        def _show(message: Any, *_a: Any, **_k: Any) -> None:
            print(f"{label}: warning: {' '.join(str(message).split())}", file=sys.stderr)

        warnings.showwarning = _show  # type: ignore[assignment]
    try:
        args = build_parser(cmd).parse_args(argv)
        debug = bool(getattr(args, "debug", False))
        if getattr(args, "_run", None) is None:
            raise CLIError("missing command (one of: " + ", ".join(v.NAME for v in VERBS)
                           + f"); see '{PROG} --help'", exit_codes.USAGE, usage=True)
        args._argv = argv[argv.index(cmd) + 1:] if cmd in argv else []
        return int(args._run(args))
    except CLIError as exc:
        if debug:
            raise
        hint = f" (see '{label} --help')" if exc.usage and "--help" not in str(exc) else ""
        print(f"{label}: error: {_one_line(exc)}{hint}", file=sys.stderr)
        return exc.code
    except BrokenPipeError:  # e.g. `gmss table1 | head`: the reader left, not an error
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return exit_codes.OK
    except (ValueError, TypeError, OSError) as exc:  # bad input: a file or field that is missing or wrong
        if debug:
            raise
        print(f"{label}: error: {_one_line(exc)}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    except KeyboardInterrupt:
        print(f"{label}: interrupted", file=sys.stderr)
        return exit_codes.INTERRUPTED
    except Exception as exc:  # a bug: still one line, the traceback with --debug
        if debug:
            raise
        print(f"{label}: error: internal error {type(exc).__name__}: {_one_line(exc)} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        return exit_codes.FAILURE
    finally:
        warnings.showwarning = old_show
