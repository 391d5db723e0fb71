"""Per-case result files of a campaign: written atomically as cases finish, reused by reruns.

Layout of the output directory::

    cases/<case_id>.json    one per finished case (status ok or failed), written by the client
                            process as the case's result arrives, and already by the worker when it
                            shares this filesystem (temporary file + rename: a file that exists is
                            complete; the client does not rewrite identical bytes)
    attempts/<case_id>.<pid>.<ns>   an empty marker per attempt started (workers write them when
                            they share the filesystem; used to count retries)
    cases.csv, envelope.csv, envelope.json, srs_envelope.csv, report.html   (the summary, at the end)

The case files are JSON (floats written by ``repr``: they read back bit for bit), one
object per case: ``case_id``, ``status``, ``error``, ``spec``, ``fingerprint``, ``rows``
(quantity, label, unit, transient, bound, bound_a, bound_b, ratio), ``srs``, ``meta``,
``notes``, ``elapsed_s``, ``worker``.  A case whose file has ``status: ok`` and the
fingerprint of the current inputs (:meth:`CaseSpec.fingerprint`) is not run again;
failed cases are.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from gmss_ros.io.atomic import replace_atomically

from .spec import CaseSpec

__all__ = ["ResultStore"]


class ResultStore:
    """The output directory of a campaign."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.cases_dir = self.root / "cases"
        self.attempts_dir = self.root / "attempts"

    def prepare(self) -> None:
        """Create the directories."""
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        self.attempts_dir.mkdir(parents=True, exist_ok=True)

    def path(self, case_id: str) -> Path:
        """The result file of a case."""
        return self.cases_dir / f"{case_id}.json"

    def read(self, case_id: str) -> dict | None:
        """A stored result, or None (missing or unreadable: the case runs again)."""
        try:
            return json.loads(self.path(case_id).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def finished(self, spec: CaseSpec) -> dict | None:
        """The stored result of ``spec`` if it finished OK with the current inputs."""
        r = self.read(spec.case_id)
        if r is not None and r.get("status") == "ok" and r.get("fingerprint") == spec.fingerprint():
            return r
        return None

    def write(self, result: dict) -> Path:
        """Write a case result atomically (temporary file in the same directory, then rename), unless the
        file already holds exactly these bytes (a worker on this filesystem wrote it: it is left untouched)."""
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        target = self.path(result["case_id"])
        data = json.dumps(result, indent=None, allow_nan=False).encode("utf-8")
        try:
            if target.read_bytes() == data:
                return target
        except OSError:
            pass
        return replace_atomically(target, data)

    def attempts(self, case_id: str) -> int:
        """Attempts started for a case (markers in ``attempts/``)."""
        if not self.attempts_dir.is_dir():
            return 0
        return sum(1 for p in self.attempts_dir.iterdir() if p.name.rsplit(".", 2)[0] == case_id)

    def clear_attempts(self, case_ids: Iterable[str]) -> None:
        """Remove the attempt markers of cases about to run (each run counts its own)."""
        ids = set(case_ids)
        if not self.attempts_dir.is_dir():
            return
        for p in self.attempts_dir.iterdir():
            if p.name.rsplit(".", 2)[0] in ids:
                try:
                    p.unlink()
                except OSError:
                    pass
