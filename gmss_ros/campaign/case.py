"""One campaign case: an (event, payload) pair run through the ``gmss table1`` code path.

:func:`run_case` is the task a scheduler runs.  It receives only a :class:`CaseSpec`
(file paths and options, a few hundred bytes), loads its own models and force record
and returns a small JSON-ready dict: one row per output (quantity, label, unit,
transient peak, GMSS bound, the two bound equations, ratio) and the SRS of the
spacecraft accelerations.

The accelerations are exactly those of ``gmss table1``: the same force-record loading
(:func:`gmss_ros.inputs.load_inputs`, i.e. the force-bag rule against the LV), the same
:func:`gmss_ros.report.run_analysis` call (blocks of ``DEFAULT_BLOCK`` samples through
:func:`gmss_ros.dynamics.monitor.run_record`), the same :class:`~gmss_ros.dynamics.Row`
values (g).  Interface forces (Eq. 11) and member loads (Eq. 33) are the rows of the same
run's load tables (:class:`~gmss_ros.dynamics.monitor.LoadRow`, exactly ``gmss table1 --quantity
interface_force|member_load``: transient peak, design bound by ``bound_rule`` (eq31 -> Eq. 34,
eq32 -> Eq. 33), and both bound equations), N / N m.

A case never raises: any error becomes ``status: "failed"`` with a one-line ``error``.
"""
from __future__ import annotations

import math
import os
import socket
import time
import warnings
from pathlib import Path
from typing import Any

from .spec import CaseSpec

__all__ = ["CaseSpec", "run_case", "compute_case", "UNITS"]

#: Unit of each quantity's rows.
UNITS = {"acceleration": "g", "interface_force": "N"}


def _finite(x: float) -> float | None:
    """JSON has no inf/NaN: None for them (a zero transient gives an infinite ratio)."""
    return float(x) if math.isfinite(x) else None


def _row(quantity: str, label: str, unit: str, transient: float, bound: float | None = None,
         bound_a: float | None = None, bound_b: float | None = None) -> dict:
    ratio = None if bound is None or not transient > 0 else bound / transient
    return {"quantity": quantity, "label": label, "unit": unit, "transient": float(transient),
            "bound": None if bound is None else float(bound), "bound_a": bound_a, "bound_b": bound_b,
            "ratio": None if ratio is None else _finite(ratio)}


def _calibration(r: Any, value_key: str) -> dict:
    """The calibrated value of a monitor row (``calibrated``, ``factor``, ``output_class``, ``coverage``, ``basis``):
    none when the campaign has no ``coverage`` (the rows are then exactly as without it)."""
    if r.get("coverage") is None:
        return {}
    v = r.get(value_key)
    return {"calibrated": None if v is None else float(v), "factor": r.get("factor"),
            "output_class": r.get("output_class"), "coverage": float(r["coverage"]), "basis": r.get("basis")}


def _load_forces(spec: CaseSpec) -> Any:
    """The force record as ``gmss table1`` loads it (bag) or from an event file, with the models."""
    from gmss_ros import inputs

    if spec.force_kind == "bag":
        return inputs.load_inputs(sc=spec.sc_path, lv=spec.lv_path, bag=spec.force_path)
    return inputs.load_event_inputs(spec.sc_path, spec.lv_path, spec.force_path)


def compute_case(spec: CaseSpec) -> dict:
    """Run the case (raises on errors); see :func:`run_case`."""
    import numpy as np

    from gmss_ros.dynamics import G0
    from gmss_ros.dynamics.options import BoundOptions
    from gmss_ros.report.analysis import run_analysis, srs_envelopes, srs_frequencies

    inp = _load_forces(spec)
    sc, lv = inp.sc, inp.lv
    opts = BoundOptions(**dict(spec.options))
    a = run_analysis(sc, lv, inp.times, inp.modal_force, modal_channels=inp.modal_channels,
                     physical_force=inp.physical_force, physical_channels=inp.physical_channels,
                     dofs=spec.dofs if isinstance(spec.dofs, str) else list(spec.dofs), options=opts,
                     keep_history=True, source=inp.source, model_files=inp.model_files)
    rows = []
    if "acceleration" in spec.outputs:
        for r in a.table.rows:
            rows.append({**_row("acceleration", r.label, "g", r.transient_g, r.bound_g, r.eq31_g, r.eq32_g),
                         **_calibration(r, "calibrated_g")})
    srs_out = None
    if "acceleration" in spec.outputs:
        s = dict(spec.srs)
        f = srs_frequencies(s["f_min"], s["f_max"], int(s["points_per_octave"]))
        freq, values = srs_envelopes(a, f, Q=s["q"])
        srs_out = {"q": s["q"], "frequency_hz": [float(x) for x in freq],
                   "labels": [r.label for r in a.table.rows],
                   "values_g": [[float(v) for v in col] for col in (np.asarray(values) / G0).T]}
    # loads: the same monitor rows as `gmss table1 --quantity interface_force|member_load` (Eqs. 11, 33, 34)
    for q in ("interface_force", "member_load"):
        if q in spec.outputs and q in a.tables:
            for r in a.tables[q].rows:
                rows.append({**_row(q, r["label"], r["unit"], float(r["transient"]), float(r["bound"]),
                                    float(r["eq33"]), float(r["eq34"])), **_calibration(r, "calibrated")})
    for r in rows:  # a load that cannot be trusted fails its case (JSON has no inf/NaN; never an OK row)
        bad = [k for k in ("transient", "bound", "bound_a", "bound_b", "calibrated")
               if r.get(k) is not None and not math.isfinite(r[k])]
        if bad:
            raise ValueError(f"{spec.force_path}: {r['quantity']} {r['label']}: {bad[0]} {r[bad[0]]!r} is not finite "
                             "(the forces overflow the analysis): not a valid load")
    # every other output of the model (the bounds node's default summary) that this case did not bound: the
    # campaign's `dofs`/`outputs` leave it out of the envelope, its verdict still names it (never a silent OK)
    from gmss_ros.dynamics.monitor import summary_levels
    from gmss_ros.dynamics.validation_status import LOAD_RULE

    listed = {(r["quantity"], r["label"]) for r in rows}
    outside = [{"quantity": x.quantity, "label": x.label, "unit": x.unit, "transient": _finite(x.transient),
                "bound": _finite(x.bound), "level": x.level,
                "ratio": _finite(x.bound / x.transient) if x.transient > 0 else None}
               for x in summary_levels(sc, a.tables) if x.level != "ok" and (x.quantity, x.label) not in listed]
    return {"rows": rows, "srs": srs_out, "outside": outside,
            "meta": {"dt": a.dt, "n_samples": int(a.times.size), "duration_s": float(a.times[-1] - a.times[0]),
                     "source": inp.source, "spacecraft": sc.name, "launch_vehicle_model": lv.name,
                     "bound_rule": opts.bound_rule, "load_bound_rule": LOAD_RULE[opts.bound_rule],
                     "tunings": list(map(float, a.table.meta["tunings"])), "method": a.table.meta["method"]},
            "notes": [*getattr(inp, "notes", []), *a.warnings]}


def run_case(spec: CaseSpec, attempts_dir: str | None = None, store_dir: str | None = None) -> dict:
    """The task: run one case, never raise.

    Parameters
    ----------
    spec : CaseSpec
    attempts_dir : str, optional
        If given, an empty marker ``<case_id>.<pid>.<ns>`` is created there when the
        attempt starts (so a rerun after a crashed worker can be counted).
    store_dir : str, optional
        The campaign's output directory (:class:`~gmss_ros.campaign.store.ResultStore`), used only
        where its ``cases/`` exists (a worker that shares the client's filesystem): the result is written
        there as soon as it is computed, and a case whose result is already there (status ``ok``,
        same fingerprint) is returned from it without computing it again (no attempt marker).  So
        a worker that dies after finishing a case and before its result reached the client (Dask
        then runs the task again) loses nothing finished.

    Returns
    -------
    dict
        ``case_id``, ``status`` ("ok" or "failed"), ``error`` (one line or None),
        ``rows``, ``srs``, ``meta``, ``notes``, ``elapsed_s``, ``cpu_s``, ``worker``
        (host:pid), ``fingerprint``, ``outside`` (the outputs of the model that are not among
        ``rows``, because of the campaign's ``dofs``/``outputs``, and that this case did not bound:
        quantity, label, unit, transient, bound, level, ratio).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    store = None
    if store_dir is not None:
        from .store import ResultStore

        store = ResultStore(store_dir)
        if not store.cases_dir.is_dir():
            store = None  # not this worker's filesystem: the client writes the result
        elif (stored := store.finished(spec)) is not None:
            return stored
    if attempts_dir is not None:
        try:
            Path(attempts_dir).mkdir(parents=True, exist_ok=True)
            (Path(attempts_dir) / f"{spec.case_id}.{os.getpid()}.{time.time_ns()}").touch()
        except OSError:
            pass
    out: dict = {"case_id": spec.case_id, "spec": spec.to_dict(), "fingerprint": spec.fingerprint(),
                 "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = compute_case(spec)
        res["notes"] = list(dict.fromkeys([*res["notes"], *(str(w.message) for w in caught)]))
        out.update(status="ok", error=None, **res)
    except Exception as exc:  # noqa: BLE001 - a failing case is reported, the campaign goes on
        out.update(status="failed", error=f"{type(exc).__name__}: {' '.join(str(exc).split())}", rows=[], srs=None,
                   meta={}, notes=[], outside=[])
    out["elapsed_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0  # this process's CPU meanwhile (all its threads)
    if store is not None and out["status"] == "ok":
        try:
            store.write(out)
        except (OSError, ValueError):
            pass  # the client writes it when the result arrives
    return out
