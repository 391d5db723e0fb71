"""The envelope over a campaign's cases, per output.

For every output (quantity, label) found in the case results:

* ``transient`` = max over cases of the case's transient peak, and the case that gives it;
* ``bound`` = max over cases of the case's GMSS design bound, and the case that gives it;
* ``conservatism`` = envelope bound / envelope transient (the paper's "overall average
  factor of 1.5 ... as one seeks design values that envelope the requirements of multiple
  design events" is the mean of this over the outputs);
* ``level``: the worst over the cases of the case's own level (bound against transient of the
  same case, :func:`gmss_ros.dynamics.monitor.output_level`, the bounds node's rule), with the
  cases whose bound was below their transient (``not_bounded``).  An output is OK only when
  every case bounded it: the envelope bound can exceed the envelope transient (they may come
  from different cases) while one case's bound is below that case's transient.  An output whose
  cases did not all succeed is never reported as OK either.

Maxima are taken over the stored numbers themselves (no arithmetic), so the envelope
equals the max over per-case ``gmss table1`` rows exactly.  Ties go to the first case in
campaign order.  The SRS envelope is the max over cases per frequency and DOF.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

__all__ = ["EnvelopeRow", "envelope", "outside_envelope", "srs_envelope", "ratio_matrix", "mean_conservatism"]


@dataclass(frozen=True)
class EnvelopeRow:
    """Envelope of one output over the cases.

    Attributes
    ----------
    quantity, label, unit : str
    transient : float
        Max over cases of the transient peak (unit of the rows: g, N or N m).
    transient_case : str
        Case id of that maximum.
    bound : float or None
        Max over cases of the GMSS design bound (None: no bound for this quantity).
    bound_case : str or None
    conservatism : float or None
        ``bound / transient``.
    min_case_ratio : float or None
        Smallest per-case ratio (bound / transient of the same case).
    min_ratio_case : str or None
    n_cases : int
        Cases that gave this output.
    level : str or None
        Worst per-case level (``ok``, ``warn``, ``error``: :func:`gmss_ros.dynamics.monitor.output_level`);
        None without a bound.
    not_bounded : tuple of str
        Cases whose level is not ``ok`` (bound below the transient), in campaign order.
    governing_case : str or None
        The case that governs the warning: the worst level, then the smallest ratio (None when OK).
    governing_ratio : float or None
        Its ratio (bound / transient of that case).
    calibrated, calibrated_case : float or None, str or None
        With a campaign ``coverage``: max over cases of the calibrated value (factor x bound) and its case; None
        when the output's class has no calibrated value (or without a coverage).  The level then compares each
        case's transient with that case's calibrated value (:func:`~gmss_ros.dynamics.monitor.output_level`).
    coverage : float or None
        The coverage of the calibrated values (None: off).
    factor : float or None
        The factor applied (the same in every case of a class).
    """

    quantity: str
    label: str
    unit: str
    transient: float
    transient_case: str
    bound: float | None
    bound_case: str | None
    conservatism: float | None
    min_case_ratio: float | None
    min_ratio_case: str | None
    n_cases: int
    level: str | None = None
    not_bounded: tuple = ()
    governing_case: str | None = None
    governing_ratio: float | None = None
    calibrated: float | None = None
    calibrated_case: str | None = None
    coverage: float | None = None
    factor: float | None = None

    @property
    def bounded(self) -> bool | None:
        """Envelope bound >= envelope transient (None without a bound); see :attr:`bounded_in_every_case`."""
        return None if self.bound is None else self.bound >= self.transient

    @property
    def bounded_in_every_case(self) -> bool | None:
        """Every case's bound >= that case's transient (None without a bound): the condition of an OK."""
        return None if self.bound is None else self.level == "ok"


def envelope(results: Sequence[dict]) -> list[EnvelopeRow]:
    """Envelope rows, in the order outputs first appear (quantity, then label order of the cases).

    Parameters
    ----------
    results : sequence of dict
        Case results with ``status == "ok"`` (:func:`gmss_ros.campaign.case.run_case`), in
        campaign order.
    """
    from gmss_ros.dynamics.monitor import LEVELS, output_level, worst_level  # (numpy: not at import of the package)

    acc: dict = {}
    for res in results:
        if res.get("status") != "ok":
            continue
        cid = res["case_id"]
        for r in res["rows"]:
            key = (r["quantity"], r["label"])
            e = acc.get(key)
            if e is None:
                e = acc[key] = {"unit": r["unit"], "transient": -math.inf, "transient_case": None, "bound": None,
                                "bound_case": None, "min_ratio": None, "min_ratio_case": None, "n": 0,
                                "level": None, "not_bounded": [], "worst": None, "calibrated": None,
                                "calibrated_case": None, "coverage": None, "factor": None}
            e["n"] += 1
            if r["bound"] is not None:
                lvl, _ = output_level(r["transient"], r["bound"], calibrated=r.get("calibrated"),
                                      coverage=r.get("coverage"))
                if lvl != "ok":
                    e["not_bounded"].append(cid)
                # the governing case of a warning: the worst level, then the smallest ratio, then campaign order
                rank = (LEVELS.index(lvl), -(r["ratio"] if r["ratio"] is not None else math.inf))
                if e["level"] is None or rank > e["worst"][0]:
                    e["worst"] = (rank, cid, r["ratio"])
                e["level"] = worst_level([lvl, e["level"] or "ok"])
            if r.get("coverage") is not None:
                e["coverage"], e["factor"] = r["coverage"], r.get("factor")
                c = r.get("calibrated")
                if c is not None and (e["calibrated"] is None or c > e["calibrated"]):
                    e["calibrated"], e["calibrated_case"] = c, cid
            if r["transient"] > e["transient"]:
                e["transient"], e["transient_case"] = r["transient"], cid
            if r["bound"] is not None and (e["bound"] is None or r["bound"] > e["bound"]):
                e["bound"], e["bound_case"] = r["bound"], cid
            if r["ratio"] is not None and (e["min_ratio"] is None or r["ratio"] < e["min_ratio"]):
                e["min_ratio"], e["min_ratio_case"] = r["ratio"], cid
    out = []
    for (q, lab), e in acc.items():
        cons = None
        if e["bound"] is not None and e["transient"] > 0:
            cons = e["bound"] / e["transient"]
        out.append(EnvelopeRow(quantity=q, label=lab, unit=e["unit"], transient=e["transient"],
                               transient_case=e["transient_case"], bound=e["bound"], bound_case=e["bound_case"],
                               conservatism=cons, min_case_ratio=e["min_ratio"], min_ratio_case=e["min_ratio_case"],
                               n_cases=e["n"], level=e["level"], not_bounded=tuple(e["not_bounded"]),
                               governing_case=e["worst"][1] if e["not_bounded"] else None,
                               governing_ratio=e["worst"][2] if e["not_bounded"] else None,
                               calibrated=e["calibrated"], calibrated_case=e["calibrated_case"],
                               coverage=e["coverage"], factor=e["factor"]))
    return out


def outside_envelope(results: Sequence[dict]) -> list[dict]:
    """Outputs of the model outside the envelope (not among the campaign's ``dofs``/``outputs``) that some case
    did not bound (the cases' ``outside`` lists, :func:`gmss_ros.campaign.case.run_case`).

    Returns
    -------
    list of dict
        In order of first appearance: ``quantity``, ``label``, ``unit``, ``level`` (worst), ``cases`` (ids, campaign
        order), ``governing_case`` and ``governing_ratio`` (worst level, then smallest ratio).
    """
    from gmss_ros.dynamics.monitor import LEVELS, worst_level

    acc: dict = {}
    for res in results:
        if res.get("status") != "ok":
            continue
        for x in res.get("outside") or ():
            key = (x["quantity"], x["label"])
            e = acc.setdefault(key, {"quantity": x["quantity"], "label": x["label"], "unit": x["unit"], "level": "ok",
                                     "cases": [], "governing_case": None, "governing_ratio": None, "_rank": None})
            e["cases"].append(res["case_id"])
            rank = (LEVELS.index(x["level"]), -(x["ratio"] if x["ratio"] is not None else math.inf))
            if e["_rank"] is None or rank > e["_rank"]:
                e.update(_rank=rank, governing_case=res["case_id"], governing_ratio=x["ratio"])
            e["level"] = worst_level([e["level"], x["level"]])
    return [{k: v for k, v in e.items() if k != "_rank"} for e in acc.values()]


def mean_conservatism(rows: Sequence[EnvelopeRow]) -> dict:
    """Quantity -> mean envelope conservatism over its outputs with a bound."""
    by: dict = {}
    for r in rows:
        if r.conservatism is not None:
            by.setdefault(r.quantity, []).append(r.conservatism)
    return {q: sum(v) / len(v) for q, v in by.items()}


def ratio_matrix(results: Sequence[dict], quantity: str) -> tuple[list, list, list]:
    """Per-case ratios of one quantity: (case ids, labels, ratios[case][label] or None)."""
    ok = [r for r in results if r.get("status") == "ok"]
    labels: list = []
    for res in ok:
        for r in res["rows"]:
            if r["quantity"] == quantity and r["label"] not in labels:
                labels.append(r["label"])
    mat = []
    for res in ok:
        m = {r["label"]: r["ratio"] for r in res["rows"] if r["quantity"] == quantity}
        mat.append([m.get(lab) for lab in labels])
    return [r["case_id"] for r in ok], labels, mat


def srs_envelope(results: Sequence[dict]) -> dict | None:
    """Max over cases of the acceleration SRS per frequency and DOF (g), with the governing case.

    Returns
    -------
    dict or None
        ``frequency_hz`` (F,), ``labels``, ``values_g`` (labels x F), ``cases`` (labels x
        F case ids), ``q``; None when no case has an SRS.  Cases whose frequency grid
        differs from the first one's (another sample rate) are enveloped where they share
        frequencies.
    """
    ok = [r for r in results if r.get("status") == "ok" and r.get("srs")]
    if not ok:
        return None
    freq = list(ok[0]["srs"]["frequency_hz"])
    labels: list = []
    for res in ok:
        for lab in res["srs"]["labels"]:
            if lab not in labels:
                labels.append(lab)
    vals = [[-math.inf] * len(freq) for _ in labels]
    cases = [[None] * len(freq) for _ in labels]
    fidx = {f: k for k, f in enumerate(freq)}
    for res in ok:
        s = res["srs"]
        cols = [fidx.get(f) for f in s["frequency_hz"]]
        for lab, series in zip(s["labels"], s["values_g"]):
            i = labels.index(lab)
            for k, v in zip(cols, series):
                if k is not None and v > vals[i][k]:
                    vals[i][k], cases[i][k] = v, res["case_id"]
    vals = [[None if not math.isfinite(v) else v for v in row] for row in vals]
    return {"frequency_hz": freq, "labels": labels, "values_g": vals, "cases": cases, "q": ok[0]["srs"]["q"]}
