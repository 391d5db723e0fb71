"""Exit codes of the ``gmss`` commands and of the node processes, in one place.

A CI script tells the outcomes apart by the code alone.  Every command and node imports its
codes from here.  ``gmss stand --once`` returns :func:`summary_exit_code` of the bounds node's
end-of-bag summary; any other command that judges a summary or a Table 1 (e.g. a future
``gmss table1 --check``) must use the same names, and its ``--help`` can show :data:`HELP`.

====  ==================  ===========================================================================
code  name                meaning
====  ==================  ===========================================================================
0     ``OK``              done; for a verdict: summary ``final`` and every row OK (every transient
                          within its GMSS bound)
1     ``FAILURE``         the command itself failed (a node died, nothing matched, a timeout, a model
                          check that FAILED, a campaign case that failed)
2     ``USAGE``           bad input (file, field, option, model, bag): one line names it, nothing was
      ``BAD_INPUT``       run (one code: a wrong option and a wrong file are both the caller's to fix)
3     ``FINAL_WARN``      summary ``final``, worst row WARN: a transient above its GMSS bound (or a
                          load row without a complete stream)
4     ``FINAL_ERROR``     summary ``final``, worst row ERROR: a transient above ``design_limit_g``, or
                          a result that is not finite
5     ``NOT_FINAL``       the summary is not ``final`` (``incomplete``, ``partial``, ``stalled``,
                          ``no_data``): the loads are not the event's, nothing is claimed
130   ``INTERRUPTED``     stopped by Ctrl-C before an end state (the shell's 128 + SIGINT)
====  ==================  ===========================================================================

A node process (player, coupling, bounds) exits ``OK``, ``FAILURE`` or ``BAD_INPUT``; the
player also :data:`PLAYER_WAIT_TIMEOUT` (3: its ``wait_for_subscribers`` were not matched
within ``wait_timeout``, nothing published).  That 3 is a node's own code, never a verdict:
``gmss stand`` and ``gmss demo`` report a child's exit and return their own codes.
"""
from __future__ import annotations

__all__ = ["OK", "FAILURE", "USAGE", "BAD_INPUT", "FINAL_WARN", "FINAL_ERROR", "NOT_FINAL", "INTERRUPTED",
           "PLAYER_WAIT_TIMEOUT", "CODES", "HELP", "SEVERITY", "summary_exit_code", "worst"]

OK = 0
FAILURE = 1
USAGE = 2
#: The same code as :data:`USAGE`: a file or field that is missing or wrong.
BAD_INPUT = USAGE
FINAL_WARN = 3
FINAL_ERROR = 4
NOT_FINAL = 5
INTERRUPTED = 130
#: The player node's exit code when ``wait_for_subscribers`` was not matched within ``wait_timeout``.
PLAYER_WAIT_TIMEOUT = 3

#: code -> one-line meaning of the verdict commands (``gmss stand``'s ``--help`` and its last line).
CODES: dict[int, str] = {
    OK: "summary final, every row OK (every transient within its GMSS bound)",
    FAILURE: "the command failed (a node died, the nodes were not matched, a timeout)",
    USAGE: "bad input (params file, option, model, bag): one line names it, nothing was started",
    FINAL_WARN: "summary final, worst row WARN (a transient above its GMSS bound)",
    FINAL_ERROR: "summary final, worst row ERROR (a transient above design_limit_g, or a non-finite result)",
    NOT_FINAL: "summary not final (incomplete, partial, stalled, no_data): the loads are not the event's",
    INTERRUPTED: "interrupted (Ctrl-C) before the end-of-bag summary",
}

#: The exit-status paragraph of a command's ``--help``.
HELP = "exit status:\n" + "\n".join(f"  {code:<4} {text}" for code, text in CODES.items())


def summary_exit_code(state: str, worst_level: int) -> int:
    """The exit code of an end-of-bag summary.

    Parameters
    ----------
    state : str
        The summary's ``state`` (``final``, ``incomplete``, ``partial``, ``stalled``, ``no_data``).
    worst_level : int
        The highest ``diagnostic_msgs/DiagnosticStatus`` level of its rows (0 OK, 1 WARN, 2 ERROR, 3 STALE).

    Returns
    -------
    int
        :data:`OK` only for ``final`` with every row OK; :data:`FINAL_WARN` / :data:`FINAL_ERROR` for a
        ``final`` summary whose worst row is WARN / ERROR (or STALE); :data:`NOT_FINAL` for every other state.
    """
    if state != "final":
        return NOT_FINAL
    if worst_level <= 0:
        return OK
    return FINAL_WARN if worst_level == 1 else FINAL_ERROR


#: The codes from the best outcome to the worst (:func:`worst`): a verdict, then a failure of the command.
SEVERITY: tuple[int, ...] = (OK, FINAL_WARN, FINAL_ERROR, NOT_FINAL, FAILURE, USAGE, INTERRUPTED)


def worst(codes) -> int:
    """The worst of several exit codes (by :data:`SEVERITY`), e.g. of the runs of ``gmss stand --runs N``;
    :data:`OK` for none."""
    codes = list(codes)
    return max(codes, key=SEVERITY.index) if codes else OK
