"""The campaign file: events x payloads (x launch vehicles) and the GMSS options, validated once.

A campaign file (YAML, ``kind: campaign``) names

* ``launch_vehicle`` (one LV model file) or ``launch_vehicles`` (name -> file);
* ``payloads``: spacecraft variants, name -> spacecraft model file;
* ``events``: a list whose items are a glob pattern over bag directories (string), or a
  mapping ``{bag: B}`` / ``{glob: PATTERN}`` / ``{event: EVENT_FILE}`` with an optional
  ``name`` and ``launch_vehicle`` (the LV name the forces were made for; required when
  there are several LVs);
* ``gmss``: the :class:`~gmss_ros.dynamics.options.BoundOptions` fields (``method``,
  ``tunings``, ``weights``, ``interface``, ``payload``, ``bound_rule``, ``coupling_tol``, ``coverage``: the
  calibrated design values, 0.95 or 0.99, whose envelope the verdict compares with) and ``dofs`` (``paper``, ``all`` or a list of labels, as ``gmss table1 --dofs``);
* ``outputs``: any of ``acceleration``, ``interface_force``, ``member_load`` (default all);
* ``srs``: ``q``, ``f_min``, ``f_max``, ``points_per_octave`` of the SRS envelope.

Relative paths are relative to the campaign file's directory; model names are also
looked up in the package's ``config/`` (as ``gmss table1 --sc/--lv``).  Every case is one
(event, payload) pair with the event's LV.  :func:`load_campaign` checks everything that
can be checked without running a case — unknown keys, missing files, globs that match
nothing, model files that do not load, and a payload whose interface labels differ from
its LV's (:func:`gmss_ros.io.models.check_interfaces`) — and raises one
:class:`CampaignError` line naming the file and the field.  Bag contents are read by the
cases (a corrupt bag fails its case only).
"""
from __future__ import annotations

import difflib
import glob as _glob
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .spec import CaseSpec

__all__ = ["Campaign", "CampaignError", "OUTPUTS", "load_campaign", "with_coverage"]

FORMAT_VERSION = 1
#: Output quantities a case computes.
OUTPUTS = ("acceleration", "interface_force", "member_load")

_TOP_KEYS = ("kind", "format_version", "name", "description", "launch_vehicle", "launch_vehicles", "payloads",
             "events", "gmss", "outputs", "srs")
_EVENT_KEYS = ("name", "bag", "glob", "event", "launch_vehicle", "description")
_GMSS_KEYS = ("method", "tunings", "weights", "interface", "payload", "bound_rule", "coupling_tol", "coverage", "dofs")
_SRS_KEYS = ("q", "f_min", "f_max", "points_per_octave")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


class CampaignError(ValueError):
    """A campaign file problem: one line naming the file and the field."""


@dataclass
class Campaign:
    """A validated campaign: its cases and where they came from.

    Attributes
    ----------
    path : Path
        The campaign file.
    name : str
    cases : list of CaseSpec
        In file order: events outer, payloads inner.
    payloads, launch_vehicles : dict
        Name -> resolved model file.
    events : list of dict
        ``name``, ``kind`` (bag/event), ``path``, ``launch_vehicle`` per event.
    options : dict
        The ``gmss`` section as given (BoundOptions fields and ``dofs``).
    outputs : tuple of str
    srs : dict
    """

    path: Path
    name: str
    description: str
    cases: list
    payloads: dict
    launch_vehicles: dict
    events: list
    options: dict
    outputs: tuple
    srs: dict
    notes: list = field(default_factory=list)


def _err(path: Path, where: str, what: str) -> CampaignError:
    return CampaignError(f"{path}: {where}: {what}")


def _check_keys(path: Path, where: str, data: Mapping, known: tuple) -> None:
    for k in data:
        if k not in known:
            close = difflib.get_close_matches(str(k), known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(known)})"
            raise _err(path, f"{where}{k}" if where else str(k), f"unknown key{hint}")


def _resolve(base: Path, value: Any, path: Path, where: str, what: str, *, model: bool) -> Path:
    if not isinstance(value, str) or not value:
        raise _err(path, where, f"expected a file path (string), got {value!r}")
    p = Path(value).expanduser()
    cand = p if p.is_absolute() else base / p
    if cand.exists():
        return cand.resolve()
    if model and not p.is_absolute():
        from gmss_ros.io.models import resolve_model_path

        alt = resolve_model_path(value)
        if alt.is_file():
            return alt.resolve()
    raise _err(path, where, f"{what} {cand} not found")


def _name_ok(path: Path, where: str, name: Any) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise _err(path, where, f"name {name!r} must be letters, digits, '_', '.', '+' or '-' (it names files)")
    return name


def _is_bag(p: Path) -> bool:
    return (p.is_dir() and (p / "metadata.yaml").is_file()) or (p.is_file() and p.suffix == ".mcap")


def _srs(path: Path, data: Any) -> dict:
    out = {"q": 10.0, "f_min": 5.0, "f_max": 500.0, "points_per_octave": 6}
    if data is None:
        return out
    if not isinstance(data, dict):
        raise _err(path, "srs", f"expected a mapping ({', '.join(_SRS_KEYS)}), got {data!r}")
    _check_keys(path, "srs.", data, _SRS_KEYS)
    for k, v in data.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise _err(path, f"srs.{k}", f"expected a positive number, got {v!r}")
        out[k] = int(v) if k == "points_per_octave" else float(v)
    if out["f_max"] <= out["f_min"]:
        raise _err(path, "srs.f_max", f"must exceed f_min ({out['f_min']:g} Hz)")
    return out


def _options(path: Path, data: Any) -> dict:
    from gmss_ros.dynamics.options import BoundOptions

    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _err(path, "gmss", f"expected a mapping of GMSS options, got {data!r}")
    _check_keys(path, "gmss.", data, _GMSS_KEYS)
    opts = {k: v for k, v in data.items() if k != "dofs"}
    if "tunings" in opts:
        t = opts["tunings"]
        if not isinstance(t, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in t):
            raise _err(path, "gmss.tunings", f"expected a list of numbers, got {t!r}")
        opts["tunings"] = tuple(float(x) for x in t)
    try:
        BoundOptions(**opts)
    except (TypeError, ValueError) as exc:
        raise CampaignError(f"{path}: gmss.{exc}") from None
    _check_factors(path, opts.get("coverage"))
    dofs = data.get("dofs", "paper")
    if not (dofs in ("paper", "all") or (isinstance(dofs, list) and dofs and all(isinstance(d, str) for d in dofs))):
        raise _err(path, "gmss.dofs", f"expected 'paper', 'all' or a list of labels, got {dofs!r}")
    return {**opts, "dofs": dofs}


def load_campaign(path: str | Path, *, check_models: bool = True) -> Campaign:
    """Read and validate a campaign file.

    Parameters
    ----------
    path : str or Path
    check_models : bool
        Load every model file and check each payload's interface against its LVs.

    Returns
    -------
    Campaign

    Raises
    ------
    CampaignError
        One line naming the file and the field (the ``gmss campaign`` exit code 2).
    """
    from gmss_ros.io.yaml_input import format_version_problem, read_yaml

    p = Path(path)
    try:
        data = read_yaml(p, "campaign file")
    except ValueError as exc:
        raise CampaignError(str(exc)) from None
    if not isinstance(data, dict):
        raise CampaignError(f"{p}: expected a YAML mapping at the top level")
    _check_keys(p, "", data, _TOP_KEYS)
    if data.get("kind") != "campaign":
        raise _err(p, "kind", f"expected 'campaign', got {data.get('kind')!r}")
    problem = format_version_problem(data.get("format_version"), FORMAT_VERSION)
    if problem:
        raise _err(p, "format_version", problem)
    base = p.resolve().parent
    name = _name_ok(p, "name", data.get("name", p.stem))

    # launch vehicles
    if ("launch_vehicle" in data) == ("launch_vehicles" in data):
        raise _err(p, "launch_vehicle", "give exactly one of 'launch_vehicle' (a file) or 'launch_vehicles' "
                   "(name -> file)")
    if "launch_vehicle" in data:
        lvp = _resolve(base, data["launch_vehicle"], p, "launch_vehicle", "launch-vehicle model file", model=True)
        lvs = {"lv": lvp}
    else:
        raw = data["launch_vehicles"]
        if not isinstance(raw, dict) or not raw:
            raise _err(p, "launch_vehicles", "expected a non-empty mapping name -> model file")
        lvs = {_name_ok(p, f"launch_vehicles.{k}", k): _resolve(base, v, p, f"launch_vehicles.{k}",
                                                                  "launch-vehicle model file", model=True)
               for k, v in raw.items()}
    # payloads
    raw = data.get("payloads")
    if not isinstance(raw, dict) or not raw:
        raise _err(p, "payloads", "expected a non-empty mapping name -> spacecraft model file")
    payloads = {_name_ok(p, f"payloads.{k}", k): _resolve(base, v, p, f"payloads.{k}", "spacecraft model file",
                                                            model=True) for k, v in raw.items()}
    # events
    raw = data.get("events")
    if not isinstance(raw, list) or not raw:
        raise _err(p, "events", "expected a non-empty list of bags, glob patterns or {bag|glob|event: ...}")
    events: list = []
    for i, item in enumerate(raw):
        where = f"events[{i}]"
        entry = {"glob": item} if isinstance(item, str) else item
        if not isinstance(entry, dict):
            raise _err(p, where, f"expected a glob pattern or a mapping, got {item!r}")
        _check_keys(p, f"{where}.", entry, _EVENT_KEYS)
        kinds = [k for k in ("bag", "glob", "event") if k in entry]
        if len(kinds) != 1:
            raise _err(p, where, "give exactly one of 'bag', 'glob' or 'event'")
        kind = kinds[0]
        lv_name = entry.get("launch_vehicle")
        if lv_name is None:
            if len(lvs) > 1:
                raise _err(p, f"{where}.launch_vehicle", f"required with several launch vehicles "
                           f"({', '.join(lvs)}): the LV the forces were made for")
            lv_name = next(iter(lvs))
        elif lv_name not in lvs:
            raise _err(p, f"{where}.launch_vehicle", f"{lv_name!r} is not in launch_vehicles ({', '.join(lvs)})")
        if kind == "glob":
            pat = entry["glob"]
            if not isinstance(pat, str) or not pat:
                raise _err(p, f"{where}.glob", f"expected a glob pattern, got {pat!r}")
            full = pat if Path(pat).is_absolute() else str(base / pat)
            hits = sorted(Path(h) for h in _glob.glob(full))
            bags = [h for h in hits if _is_bag(h)]
            if not bags:
                raise _err(p, f"{where}.glob" if isinstance(item, dict) else where,
                           f"{full} matches no force bag (a directory with metadata.yaml, or a .mcap file)")
            if "name" in entry:
                raise _err(p, f"{where}.name", "a glob names its events after the bags (remove 'name')")
            for b in bags:
                events.append({"name": _name_ok(p, where, b.stem if b.is_file() else b.name), "kind": "bag",
                               "path": b.resolve(), "launch_vehicle": lv_name, "where": where})
            continue
        if kind == "bag":
            b = _resolve(base, entry["bag"], p, f"{where}.bag", "force bag", model=False)
            if not _is_bag(b):
                raise _err(p, f"{where}.bag", f"{b} is not a force bag (a directory with metadata.yaml, or a .mcap "
                           "file; make one with 'gmss make-bag')")
            default = b.stem if b.is_file() else b.name
        else:
            b = _resolve(base, entry["event"], p, f"{where}.event", "event file", model=True)
            default = b.stem
        events.append({"name": _name_ok(p, f"{where}.name", entry.get("name", default)), "kind": kind,
                       "path": b, "launch_vehicle": lv_name, "where": where})
    seen: dict = {}
    for ev in events:
        if ev["name"] in seen:
            raise _err(p, ev["where"], f"event name {ev['name']!r} given twice (also {seen[ev['name']]}): "
                       "give each event a unique 'name'")
        seen[ev["name"]] = ev["where"]

    options = _options(p, data.get("gmss"))
    outs = data.get("outputs", list(OUTPUTS))
    if not isinstance(outs, list) or not outs or any(o not in OUTPUTS for o in outs):
        raise _err(p, "outputs", f"expected a list of {', '.join(OUTPUTS)}, got {outs!r}")
    srs = _srs(p, data.get("srs"))
    notes: list = []
    if check_models:
        notes = _check_models(p, payloads, lvs, events, options, tuple(outs))

    cases = []
    multi_lv = len(lvs) > 1
    for ev in events:
        for pname, sc_path in payloads.items():
            cid = f"{ev['name']}__{pname}" + (f"__{ev['launch_vehicle']}" if multi_lv else "")
            cases.append(CaseSpec(case_id=cid, event=ev["name"], payload=pname, launch_vehicle=ev["launch_vehicle"],
                                  force_kind=ev["kind"], force_path=str(ev["path"]), sc_path=str(sc_path),
                                  lv_path=str(lvs[ev["launch_vehicle"]]),
                                  options=tuple(sorted((k, v) for k, v in options.items() if k != "dofs")),
                                  dofs=options["dofs"] if isinstance(options["dofs"], str) else tuple(options["dofs"]),
                                  outputs=tuple(outs), srs=tuple(sorted(srs.items()))))
    return Campaign(path=p, name=name, description=str(data.get("description", "")), cases=cases,
                    payloads=payloads, launch_vehicles=lvs, events=events, options=options, outputs=tuple(outs),
                    srs=srs, notes=notes)


def _check_models(path: Path, payloads: dict, lvs: dict, events: list, options: dict, outputs: tuple) -> list:
    """Load every model once; each payload against every LV its events use; dofs per payload."""
    from gmss_ros.io import models as mio
    from gmss_ros.report.analysis import resolve_dofs

    notes = []
    used_lvs = {ev["launch_vehicle"] for ev in events}
    lv_models = {}
    for k in used_lvs:
        try:
            lv_models[k] = mio.load_launch_vehicle(lvs[k])
        except ValueError as exc:
            raise CampaignError(f"{path}: launch vehicle {k!r}: {' '.join(str(exc).split())}") from None
    for pname, sp in payloads.items():
        try:
            sc = mio.load_spacecraft(sp)
        except ValueError as exc:
            raise CampaignError(f"{path}: payloads.{pname}: {' '.join(str(exc).split())}") from None
        for k in sorted(used_lvs):
            try:
                mio.check_interfaces(sc, lv_models[k], sc_source=sp, lv_source=lvs[k])
            except ValueError as exc:
                raise CampaignError(f"{path}: payloads.{pname}: {exc}") from None
        try:
            resolve_dofs(sc, options["dofs"])
        except ValueError as exc:
            raise CampaignError(f"{path}: gmss.{exc} (payload {pname!r})") from None
        if "member_load" in outputs and sc.member_coefficients is None:
            notes.append(f"payload {pname!r} ({sp.name}) has no member coefficients: no member loads for it")
    return notes


def _check_factors(path: Path, coverage: Any) -> None:
    """With a coverage, the factors file must be readable before any case starts (else every case would fail)."""
    if coverage is None:
        return
    from gmss_ros.dynamics.calibration import load_calibration

    try:
        load_calibration()
    except ValueError as exc:
        raise CampaignError(f"{path}: gmss.coverage: {exc}") from None


def with_coverage(camp: Campaign, coverage: float | None) -> Campaign:
    """``camp`` with ``gmss.coverage`` replaced (None: off): every case's options (and so its fingerprint) with it."""
    import dataclasses

    from gmss_ros.dynamics.options import check_coverage

    cov = check_coverage(coverage)
    _check_factors(camp.path, cov)
    options = {k: v for k, v in camp.options.items() if k != "coverage"} | ({} if cov is None else {"coverage": cov})
    cases = [dataclasses.replace(c, options=tuple(sorted((k, v) for k, v in options.items() if k != "dofs")))
             for c in camp.cases]
    return dataclasses.replace(camp, options=options, cases=cases)
