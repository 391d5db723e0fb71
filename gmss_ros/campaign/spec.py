"""What a campaign case is, by reference: :class:`CaseSpec`, the few hundred bytes a scheduler ships per task.

The spec names its files (absolute paths) and options; :meth:`CaseSpec.fingerprint` tells a
stored result that is still valid (same spec, same input files) from one to recompute.
Standard library only.
"""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = ["CaseSpec"]

#: The matrices/data file a model or event YAML names (top-level key; read without parsing the YAML).
_DATA_REF = re.compile(r"^(matrices|data):[ \t]*(\S+)[ \t]*$", re.MULTILINE)


@dataclass(frozen=True)
class CaseSpec:
    """Everything a case needs, by reference: what a scheduler ships per task.

    Attributes
    ----------
    case_id : str
        ``<event>__<payload>`` (``__<lv>`` with several LVs); names the result file.
    event, payload, launch_vehicle : str
        Names from the campaign file.
    force_kind : {"bag", "event"}
    force_path, sc_path, lv_path : str
        Absolute paths (the workers must see the same files).
    options : tuple of (str, value)
        :class:`~gmss_ros.dynamics.options.BoundOptions` fields.
    dofs : str or tuple of str
        As ``gmss table1 --dofs``.
    outputs : tuple of str
    srs : tuple of (str, value)
        q, f_min, f_max, points_per_octave.
    """

    case_id: str
    event: str
    payload: str
    launch_vehicle: str
    force_kind: str
    force_path: str
    sc_path: str
    lv_path: str
    options: tuple
    dofs: Any
    outputs: tuple
    srs: tuple

    def to_dict(self) -> dict:
        """JSON-ready dict (lists for tuples)."""
        d = asdict(self)
        d["options"] = dict(self.options)
        d["srs"] = dict(self.srs)
        d["dofs"] = self.dofs if isinstance(self.dofs, str) else list(self.dofs)
        d["outputs"] = list(self.outputs)
        return d

    def input_files(self) -> list[Path]:
        """The files the case reads: force bag/event, model YAMLs and the matrices they name."""
        files: list[Path] = []
        fp = Path(self.force_path)
        if fp.is_dir():
            files += sorted(x for x in fp.iterdir() if x.is_file())
        else:
            files.append(fp)
        for y in (self.sc_path, self.lv_path) + ((self.force_path,) if self.force_kind == "event" else ()):
            yp = Path(y)
            if yp not in files:
                files.append(yp)
            try:
                text = yp.read_text(encoding="utf-8")
            except OSError:
                continue  # the case itself reports unreadable files
            for m in _DATA_REF.finditer(text):
                files.append(yp.parent / m.group(2).strip("'\""))
        return files

    def fingerprint(self) -> str:
        """sha256 of the spec and of (name, size, mtime_ns) of every input file.

        A stored result is reused only when its fingerprint equals the current one: a
        changed option, model or bag reruns the case.
        """
        h = hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode())
        for f in self.input_files():
            try:
                st = f.stat()
                h.update(f"{f}|{st.st_size}|{st.st_mtime_ns}".encode())
            except OSError:
                h.update(f"{f}|missing".encode())
        return h.hexdigest()
