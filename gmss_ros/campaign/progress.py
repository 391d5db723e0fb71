"""The campaign progress bar: cases done / running / failed, elapsed and ETA (tqdm, on stderr)."""
from __future__ import annotations

import sys
from typing import TextIO

__all__ = ["CaseProgress"]


class CaseProgress:
    """A bar over the cases that run (reused cases are counted as skipped, not shown as work).

    Parameters
    ----------
    total : int
        Cases to run.
    skipped : int
        Finished cases reused from an earlier run.
    quiet : bool
        No bar at all.
    stream : file, optional
        Default ``sys.stderr``.
    """

    def __init__(self, total: int, skipped: int = 0, *, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.total, self.skipped = int(total), int(skipped)
        self.done = self.failed = self.running = 0
        self.bar = None
        if not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, desc="gmss campaign", unit="case", file=stream or sys.stderr,
                            dynamic_ncols=True, leave=True,
                            bar_format="{desc}: {n_fmt}/{total_fmt} cases |{bar}| {postfix} "
                                       "[{elapsed} elapsed, ETA {remaining}]")
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is not None:
            extra = f", skipped {self.skipped} (done earlier)" if self.skipped else ""
            self.bar.set_postfix_str(f"done {self.done}, running {self.running}, failed {self.failed}{extra}",
                                     refresh=False)

    def finished(self, ok: bool) -> None:
        """One case finished (``ok``) or failed."""
        if ok:
            self.done += 1
        else:
            self.failed += 1
        self._postfix()
        if self.bar is not None:
            self.bar.update(1)

    def set_running(self, n: int) -> None:
        """Cases executing now; also refreshes elapsed time and ETA."""
        self.running = int(n)
        self._postfix()
        if self.bar is not None:
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
