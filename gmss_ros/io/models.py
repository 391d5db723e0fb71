"""Model files: YAML parameters + ``.npz`` matrices for spacecraft, launch vehicles and events.

Every model is a YAML file (names, units, damping, DOF labels, node coordinates, the
name of the ``.npz`` that holds its matrices) plus an ``.npz`` (float64 arrays).
Relative paths inside a YAML file are relative to that file's directory.  Units must
be SI (``m``, ``kg``, ``N``, ``s``, ``rad``); anything else is rejected rather than
converted.  DOF labels are ``n<node>_d<k>`` with k = 1..6 for x, y, z, rx, ry, rz.

Every problem (missing file, missing field, wrong type or shape, NaN/Inf, non-float
arrays, unknown units, inconsistent labels) raises :class:`ValueError` whose message
starts with the file and names the field.

Spacecraft (``kind: spacecraft``)
---------------------------------
``representation: physical`` — npz ``mass``, ``stiffness`` (n, n) over ``dofs`` (n
labels); ``interface``: the Ī interface DOF labels (order shared with the launch
vehicle); optional npz ``member_coefficients`` (n_members, n) with YAML ``members``
(``label``, ``units`` in {N, N m}); ``damping.zeta_s`` (scalar or S list); optional
``n_modes``.  Built with :meth:`Spacecraft.from_physical`.

``representation: craig_bampton`` — npz ``m_ii`` (Ī, Ī), ``m_is`` (Ī, S), ``k_ii``
(Ī, Ī), ``omega_s`` (S,) rad/s; optional ``c_ii``, ``m_ii_res``, ``phi_ai`` (n_out, Ī)
and ``phi_as`` (n_out, S) with YAML ``dofs`` (n_out output labels),
``member_coefficients`` (n_members, n_out).  Built with
:meth:`Spacecraft.from_craig_bampton`.

Launch vehicle (``kind: launch_vehicle``)
-----------------------------------------
npz ``modal_mass`` (L, L), ``omega`` (L,) rad/s, ``phi_interface`` (Ī, L), optional
``phi_force`` (n_J, L); YAML ``modes`` (L labels), ``interface`` (Ī labels),
``forcing`` (n_J labels), ``damping`` {``rigid``, ``elastic``} (scalar or per-mode).

Event (``kind: event``)
-----------------------
npz ``times`` (n,) s, strictly increasing, and ``force`` (n, C) N; YAML ``channels``
(C labels).

Model set
---------
A ROS 2 parameters file (``/**: ros__parameters: {spacecraft: ..., launch_vehicle:
..., event: ...}``), as passed to the nodes with ``--params-file``;
:func:`load_model_set` loads the three and checks that the spacecraft and launch
vehicle interface labels agree.
"""
from __future__ import annotations

import dataclasses
import re
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = [
    "SI_UNITS",
    "ModelSet",
    "check_interfaces",
    "load_event",
    "load_launch_vehicle",
    "load_model_set",
    "load_spacecraft",
    "parse_dof_label",
    "read_model_yaml",
    "resolve_model_path",
]

#: Accepted unit of each quantity (SI only).
SI_UNITS = {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"}
#: Quantities whose unit a model file must declare (the units its matrices are in): spacecraft and launch
#: vehicle matrices need mass (kg, kg m^2), length (m, N/m), force (N), time (s, rad/s) and angle (rad); an event
#: needs time and force.
REQUIRED_UNITS = {
    "spacecraft": ("length", "mass", "force", "time", "angle"),
    "launch_vehicle": ("length", "mass", "force", "time", "angle"),
    "event": ("time", "force"),
}
#: Accepted units of member loads.
MEMBER_UNITS = ("N", "N m")
_LABEL = re.compile(r"^n(\d+)_d([1-6])$")
_FORMAT_VERSION = 1


# ============================================================== small helpers
def _err(path: Path, field: str, what: str) -> ValueError:
    return ValueError(f"{path}: field '{field}': {what}")


def parse_dof_label(label: str) -> tuple[int, int]:
    """``"n12_d3"`` -> (12, 2): node id and component code 0..5 (x, y, z, rx, ry, rz).

    Raises
    ------
    ValueError
        If ``label`` is not of the form ``n<node>_d<1..6>``.
    """
    m = _LABEL.match(label) if isinstance(label, str) else None
    if m is None:
        raise ValueError(f"DOF label {label!r} is not of the form n<node>_d<1..6>")
    return int(m.group(1)), int(m.group(2)) - 1


def read_model_yaml(path: str | Path, kind: str | None = None) -> tuple[Path, dict]:
    """Read a model YAML file; check ``kind``, ``format_version`` and ``units`` (required, SI).

    Returns
    -------
    path : Path
        The resolved path.
    data : dict
        The parsed mapping.
    """
    from gmss_ros.io.yaml_input import format_version_problem, read_yaml

    p = Path(path)
    data = read_yaml(p, f"{kind.replace('_', '-')} model file" if kind else "model file")
    if not isinstance(data, dict):
        raise ValueError(f"{p}: expected a YAML mapping at the top level, got {type(data).__name__}")
    if kind is not None:
        got = _field(p, data, "kind")
        if got != kind:
            raise _err(p, "kind", f"expected {kind!r}, got {got!r}")
        problem = format_version_problem(_field(p, data, "format_version"), _FORMAT_VERSION)
        if problem:
            raise _err(p, "format_version", problem)
        units = _field(p, data, "units")
        if not isinstance(units, dict) or not units:
            raise _err(p, "units", f"expected a mapping of quantity -> unit, got {units!r}")
        for q, u in units.items():
            if q not in SI_UNITS:
                raise _err(p, f"units.{q}", f"unknown quantity (known: {', '.join(SI_UNITS)})")
            if u != SI_UNITS[q]:
                raise _err(p, f"units.{q}", f"unknown or non-SI unit {u!r} (expected {SI_UNITS[q]!r})")
        missing = [q for q in REQUIRED_UNITS.get(kind, ()) if q not in units]
        if missing:
            raise _err(p, f"units.{missing[0]}", f"not declared: a {kind} file must declare every unit its matrices "
                       f"use, all SI ({', '.join(f'{q}: {SI_UNITS[q]}' for q in REQUIRED_UNITS[kind])}); "
                       f"missing: {', '.join(missing)}")
    return p, data


def _field(path: Path, data: Mapping, name: str, default: Any = ...) -> Any:
    """``data[name]`` with dotted names; missing -> ValueError unless a default is given."""
    cur: Any = data
    for part in name.split("."):
        if not isinstance(cur, Mapping) or part not in cur:
            if default is not ...:
                return default
            raise ValueError(f"{path}: missing field '{name}'")
        cur = cur[part]
    return cur


def _labels(path: Path, data: Mapping, name: str, n: int | None = None, *, dof: bool = True,
            required: bool = True) -> tuple[str, ...] | None:
    value = _field(path, data, name, ... if required else None)
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _err(path, name, "expected a list of strings")
    if n is not None and len(value) != n:
        raise _err(path, name, f"expected {n} labels, got {len(value)}")
    if len(set(value)) != len(value):
        dup = next(v for v in value if value.count(v) > 1)
        raise _err(path, name, f"duplicate label {dup!r}")
    if dof:
        for v in value:
            try:
                parse_dof_label(v)
            except ValueError as exc:
                raise _err(path, name, str(exc)) from None
    return tuple(value)


def _number(path: Path, data: Mapping, name: str, default: Any = ..., *, lo: float | None = None,
            hi: float | None = None, integer: bool = False) -> Any:
    value = _field(path, data, name, default)
    if value is None:
        return None
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds):
        raise _err(path, name, f"expected {'an integer' if integer else 'a number'}, got {value!r}")
    if not np.isfinite(value):
        raise _err(path, name, f"must be finite, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise _err(path, name, f"must be in [{lo}, {hi}], got {value!r}")
    return value


def _damping(path: Path, data: Mapping, name: str, n: int) -> np.ndarray:
    value = _field(path, data, name)
    if isinstance(value, list):
        if len(value) != n:
            raise _err(path, name, f"expected a scalar or {n} values, got {len(value)}")
        arr = value
    else:
        arr = [value] * n
    for v in arr:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or not 0 <= v < 1:
            raise _err(path, name, f"damping ratios must be numbers in [0, 1), got {v!r}")
    return np.asarray(arr, dtype=float)


def _rel_path(path: Path, data: Mapping, name: str) -> Path:
    value = _field(path, data, name)
    if not isinstance(value, str) or not value:
        raise _err(path, name, f"expected a file name, got {value!r}")
    p = Path(value)
    return p if p.is_absolute() else path.parent / p


class _Npz:
    """Validated access to the float arrays of an ``.npz`` (messages name YAML file, npz and key)."""

    def __init__(self, yaml_path: Path, npz_path: Path) -> None:
        self.yaml_path = yaml_path
        self.path = npz_path
        if not npz_path.is_file():
            what = "is a directory, not a file" if npz_path.is_dir() else "not found"
            raise ValueError(f"{yaml_path}: matrices file {npz_path} {what}")
        try:
            with np.load(npz_path, allow_pickle=False) as z:
                self.arrays = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ValueError(f"{npz_path}: not a readable .npz file of plain arrays ({exc})") from None

    def has(self, key: str) -> bool:
        return key in self.arrays

    def get(self, key: str, shape: Sequence[int | None], *, required: bool = True) -> np.ndarray | None:
        if key not in self.arrays:
            if not required:
                return None
            raise ValueError(f"{self.path}: missing field '{key}' (named by {self.yaml_path.name})")
        arr = self.arrays[key]
        if arr.dtype.kind != "f":
            raise ValueError(f"{self.path}: field '{key}': expected a floating-point array, got dtype {arr.dtype}")
        want = tuple(shape)
        if arr.ndim != len(want) or any(w is not None and w != a for w, a in zip(want, arr.shape)):
            txt = "(" + ", ".join("any" if w is None else str(w) for w in want) + ")"
            raise ValueError(f"{self.path}: field '{key}': expected shape {txt}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise ValueError(f"{self.path}: field '{key}': contains NaN or Inf (first at index {bad})")
        return np.asarray(arr, dtype=np.float64)


def _nodes(path: Path, data: Mapping, required: bool = True) -> dict[int, np.ndarray] | None:
    value = _field(path, data, "nodes", ... if required else None)
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise _err(path, "nodes", "expected a mapping node id -> [x, y, z]")
    out = {}
    for k, xyz in value.items():
        if isinstance(k, bool) or not isinstance(k, int):
            raise _err(path, "nodes", f"node ids must be integers, got {k!r}")
        if (not isinstance(xyz, list) or len(xyz) != 3
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in xyz)
                or not all(np.isfinite(c) for c in xyz)):
            raise _err(path, f"nodes.{k}", f"expected [x, y, z] finite numbers (m), got {xyz!r}")
        out[k] = np.asarray(xyz, dtype=float)
    return out


def _geometry(path: Path, labels: Sequence[str], nodes: Mapping[int, np.ndarray] | None,
              field: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Coordinates (n, 3) and component codes (n,) of labelled DOFs (None without nodes)."""
    if nodes is None:
        return None, None
    coords, comps = [], []
    for lab in labels:
        node, comp = parse_dof_label(lab)
        if node not in nodes:
            raise _err(path, field, f"DOF {lab!r}: node {node} is not in 'nodes'")
        coords.append(nodes[node])
        comps.append(comp)
    return np.array(coords), np.array(comps, dtype=int)


def _wrap(path: Path, exc: Exception) -> ValueError:
    return ValueError(f"{path}: {exc}")


# ============================================================== spacecraft
def load_spacecraft(path: str | Path):
    """Load a spacecraft model file.

    Parameters
    ----------
    path : str or Path
        YAML file with ``kind: spacecraft`` (module docstring).

    Returns
    -------
    gmss_ros.dynamics.Spacecraft
        With ``labels`` (output DOF labels, e.g. ``"n1_d1"``), ``interface_labels``,
        interface geometry (when ``nodes`` are given) and member coefficients.

    Raises
    ------
    ValueError
        Naming the file and the field for every problem.
    """
    from gmss_ros.dynamics.spacecraft import Spacecraft

    p, data = read_model_yaml(path, "spacecraft")
    rep = _field(p, data, "representation")
    name = str(data.get("name", p.stem))
    nodes = _nodes(p, data, required=False)
    npz = _Npz(p, _rel_path(p, data, "matrices"))
    members = _member_labels(p, data)
    if rep == "physical":
        dofs = _labels(p, data, "dofs")
        n = len(dofs)
        iface = _labels(p, data, "interface")
        missing = [lab for lab in iface if lab not in dofs]
        if missing:
            raise _err(p, "interface", f"label {missing[0]!r} is not in 'dofs'")
        idx = [dofs.index(lab) for lab in iface]
        mass = npz.get("mass", (n, n))
        stiffness = npz.get("stiffness", (n, n))
        c_ba = npz.get("member_coefficients", (len(members or ()), n), required=members is not None)
        if c_ba is None and npz.has("member_coefficients"):
            raise _err(p, "members", "npz holds 'member_coefficients' but the YAML lists no 'members'")
        n_modes = _number(p, data, "n_modes", None, lo=0, hi=n - len(idx), integer=True)
        s = (n - len(idx)) if n_modes is None else n_modes
        zeta = _damping(p, data, "damping.zeta_s", s)
        coords, comps = _geometry(p, iface, nodes, "interface")
        try:
            return _with_member_units(Spacecraft.from_physical(
                mass, stiffness, idx, zeta=zeta, n_modes=n_modes, labels=dofs, interface_coords=coords,
                interface_components=comps, member_coefficients=c_ba,
                member_labels=None if members is None else [m[0] for m in members], name=name), members)
        except (ValueError, TypeError) as exc:
            raise _wrap(p, exc) from None
    if rep == "craig_bampton":
        iface = _labels(p, data, "interface")
        n_i = len(iface)
        m_ii = npz.get("m_ii", (n_i, n_i))
        m_is = npz.get("m_is", (n_i, None))
        s = m_is.shape[1]
        k_ii = npz.get("k_ii", (n_i, n_i))
        omega = npz.get("omega_s", (s,))
        c_ii = npz.get("c_ii", (n_i, n_i), required=False)
        res = npz.get("m_ii_res", (n_i, n_i), required=False)
        dofs = _labels(p, data, "dofs", required=False)
        phi_ai = phi_as = None
        if dofs is not None:
            phi_ai = npz.get("phi_ai", (len(dofs), n_i))
            phi_as = npz.get("phi_as", (len(dofs), s))
        elif npz.has("phi_ai") or npz.has("phi_as"):
            raise _err(p, "dofs", "required (output DOF labels) when the npz holds phi_ai / phi_as")
        n_out = len(dofs) if dofs is not None else n_i
        c_ba = npz.get("member_coefficients", (len(members or ()), n_out), required=members is not None)
        if c_ba is None and npz.has("member_coefficients"):
            raise _err(p, "members", "npz holds 'member_coefficients' but the YAML lists no 'members'")
        zeta = _damping(p, data, "damping.zeta_s", s)
        coords, comps = _geometry(p, iface, nodes, "interface")
        try:
            return _with_member_units(Spacecraft.from_craig_bampton(
                m_ii, m_is, k_ii, omega, zeta, c_ii=c_ii, phi_ai=phi_ai, phi_as=phi_as, m_ii_res=res,
                labels=dofs if dofs is not None else iface, interface_labels=iface, interface_coords=coords,
                interface_components=comps, member_coefficients=c_ba,
                member_labels=None if members is None else [m[0] for m in members], name=name), members)
        except (ValueError, TypeError) as exc:
            raise _wrap(p, exc) from None
    raise _err(p, "representation", f"expected 'physical' or 'craig_bampton', got {rep!r}")


def _with_member_units(sc: Any, members: list | None) -> Any:
    """The spacecraft with the YAML ``members[].units`` as ``member_units`` (loads in N / N m)."""
    return sc if members is None else dataclasses.replace(sc, member_units=tuple(u for _, u in members))


def _member_labels(path: Path, data: Mapping) -> list[tuple[str, str]] | None:
    value = data.get("members")
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise _err(path, "members", "expected a non-empty list of {label, units, description}")
    out = []
    for k, item in enumerate(value):
        if not isinstance(item, Mapping) or not isinstance(item.get("label"), str):
            raise _err(path, f"members[{k}].label", "missing or not a string")
        units = item.get("units")
        if units not in MEMBER_UNITS:
            raise _err(path, f"members[{k}].units", f"unknown unit {units!r} (expected one of {MEMBER_UNITS})")
        out.append((item["label"], units))
    labels = [m[0] for m in out]
    if len(set(labels)) != len(labels):
        raise _err(path, "members", "duplicate member labels")
    return out


# ============================================================== launch vehicle
def load_launch_vehicle(path: str | Path):
    """Load a launch-vehicle modal model file.

    Parameters
    ----------
    path : str or Path
        YAML file with ``kind: launch_vehicle`` (module docstring).

    Returns
    -------
    gmss_ros.dynamics.LaunchVehicle
        ``mode_labels`` from ``modes``, ``force_labels`` from ``forcing``,
        ``interface_labels`` from ``interface`` (check them against a spacecraft
        with :func:`check_interfaces`).

    Raises
    ------
    ValueError
        Naming the file and the field for every problem.
    """
    from gmss_ros.dynamics.launch_vehicle import LaunchVehicle

    p, data = read_model_yaml(path, "launch_vehicle")
    rep = _field(p, data, "representation", "modal")
    if rep != "modal":
        raise _err(p, "representation", f"expected 'modal', got {rep!r}")
    modes = _labels(p, data, "modes", dof=False)
    n = len(modes)
    iface = _labels(p, data, "interface")
    forcing = _labels(p, data, "forcing", required=False)
    npz = _Npz(p, _rel_path(p, data, "matrices"))
    modal_mass = npz.get("modal_mass", (n, n))
    omega = npz.get("omega", (n,))
    phi_i = npz.get("phi_interface", (len(iface), n))
    phi_j = npz.get("phi_force", (len(forcing), n), required=forcing is not None) if forcing else None
    if forcing is None and npz.has("phi_force"):
        raise _err(p, "forcing", "required (labels of the phi_force rows) when the npz holds phi_force")
    rigid = omega == 0.0
    n_rigid = _number(p, data, "n_rigid", None, lo=0, hi=n, integer=True)
    if n_rigid is not None and n_rigid != int(rigid.sum()):
        raise _err(p, "n_rigid", f"{n_rigid} but omega has {int(rigid.sum())} zero entries")
    n_el = _number(p, data, "n_elastic", None, lo=0, hi=n, integer=True)
    if n_el is not None and n_el != int((~rigid).sum()):
        raise _err(p, "n_elastic", f"{n_el} but omega has {int((~rigid).sum())} non-zero entries")
    zeta = np.zeros(n)
    zeta[~rigid] = _damping(p, data, "damping.elastic", int((~rigid).sum()))
    if rigid.any():
        zr = _damping(p, data, "damping.rigid", int(rigid.sum())) if "rigid" in data.get("damping", {}) else 0.0
        if np.any(zr != 0):
            raise _err(p, "damping.rigid", "rigid-body modes carry no damping (Eq. 8): must be 0")
    try:
        return LaunchVehicle(modal_mass, omega, zeta, phi_i, phi_force=phi_j, mode_labels=modes,
                             force_labels=forcing, interface_labels=iface, name=str(data.get("name", p.stem)))
    except (ValueError, TypeError) as exc:
        raise _wrap(p, exc) from None


def launch_vehicle_interface_labels(path: str | Path) -> tuple[str, ...]:
    """The interface DOF labels (rows of ``phi_interface``) of a launch-vehicle file."""
    p, data = read_model_yaml(path, "launch_vehicle")
    return _labels(p, data, "interface")


def check_interfaces(sc: Any, lv: Any, *, where: str | Path | None = None, sc_source: str | Path | None = None,
                     lv_source: str | Path | None = None) -> tuple[str, ...]:
    """Check that a spacecraft and a launch vehicle share their interface DOFs (same labels, same order).

    The rows of ``lv.phi_interface`` (Φ_iℓ, Eq. 10) are taken in the spacecraft's
    interface order, so the labels must match one to one.

    Parameters
    ----------
    sc : Spacecraft
    lv : LaunchVehicle
        With ``interface_labels`` (as :func:`load_launch_vehicle` sets them); without
        labels only the number of interface DOFs is checked.
    where : str or Path, optional
        Prefix of the message (e.g. the parameters file).
    sc_source, lv_source : str or Path, optional
        Names of the models in the message (default their ``name``).

    Returns
    -------
    tuple of str
        The interface labels.

    Raises
    ------
    ValueError
        ``[<where>: ]interface DOFs differ between <sc> [...] and <lv> [...] (same labels, same order required)``.
    """
    sc_if = tuple(sc.interface_labels)
    lv_if = tuple(getattr(lv, "interface_labels", ()) or ())
    same = sc_if == lv_if if lv_if else lv.phi_interface.shape[0] == sc.n_interface
    if not same:
        shown = list(lv_if) if lv_if else f"({lv.phi_interface.shape[0]} unlabelled rows)"
        head = f"{where}: " if where is not None else ""
        raise ValueError(f"{head}interface DOFs differ between {sc_source or sc.name} {list(sc_if)} and "
                         f"{lv_source or lv.name} {shown} (same labels, same order required)")
    return sc_if


# ============================================================== event
def load_event(path: str | Path) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Load a forcing event.

    Parameters
    ----------
    path : str or Path
        YAML file with ``kind: event`` (module docstring).

    Returns
    -------
    times : (n,) ndarray
        s, strictly increasing.
    force : (n, C) ndarray
        N.
    channels : tuple of str
        C labels of the force columns (the LV forcing DOFs, e.g. ``"n200_d1"``).
    """
    p, data = read_model_yaml(path, "event")
    channels = _labels(p, data, "channels")
    npz = _Npz(p, _rel_path(p, data, "data"))
    times = npz.get("times", (None,))
    if times.size < 2:
        raise ValueError(f"{npz.path}: field 'times': needs at least 2 samples, got {times.size}")
    if np.any(np.diff(times) <= 0):
        k = int(np.flatnonzero(np.diff(times) <= 0)[0])
        raise ValueError(f"{npz.path}: field 'times': not strictly increasing (sample {k + 1})")
    force = npz.get("force", (times.size, len(channels)))
    rate = _number(p, data, "sample_rate_hz", None, lo=0.0)
    if rate is not None:
        dt = np.diff(times)
        if np.max(np.abs(dt * rate - 1.0)) > 1e-6:
            raise _err(p, "sample_rate_hz", f"{rate} Hz does not match the sample spacing of 'times'")
    return times, force, channels


# ============================================================== model set
@dataclasses.dataclass(frozen=True)
class ModelSet:
    """The models a ROS 2 parameters file names.

    Attributes
    ----------
    path : Path
        The parameters file.
    parameters : dict
        Its ``ros__parameters`` (unresolved values).
    spacecraft : Spacecraft
    launch_vehicle : LaunchVehicle
    interface_labels : tuple of str
        The interface DOF labels (identical in both models).
    event : tuple (times, force, channels) or None
        From the ``event`` parameter, if present.
    files : dict
        Parameter name -> resolved path of every model file.
    """

    path: Path
    parameters: dict
    spacecraft: Any
    launch_vehicle: Any
    interface_labels: tuple
    event: tuple | None
    files: dict


def ros_parameters(path: str | Path, node: str | None = None) -> tuple[Path, dict]:
    """The ``ros__parameters`` mapping of a ROS 2 parameters file.

    Parameters
    ----------
    path : str or Path
    node : str, optional
        Node name; default the wildcard ``/**`` section (or the only section).
    """
    from gmss_ros.io.yaml_input import read_yaml

    p = Path(path)
    data = read_yaml(p, "parameters file")
    if not isinstance(data, dict) or not data:
        raise ValueError(f"{p}: expected a ROS 2 parameters file (mapping node -> ros__parameters)")
    keys = [node, node and ("/" + node.lstrip("/"))] if node else ["/**"]
    section = next((data[k] for k in keys if k and k in data), None)
    if section is None and len(data) == 1 and node is None:
        section = next(iter(data.values()))
    if section is None:
        raise ValueError(f"{p}: missing field '{keys[0]}' (node section holding ros__parameters)")
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ValueError(f"{p}: missing field '{keys[0]}.ros__parameters'")
    return p, section["ros__parameters"]


def resolve_model_path(value: str | Path, base_dir: str | Path | None = None) -> Path:
    """Resolve a model path from a parameter value.

    Absolute paths are returned as they are; a relative path is tried against
    ``base_dir`` (the parameters file's directory), then ``config/`` under every
    package-data root (:func:`gmss_ros._paths.share_dirs`: the source tree, the
    installed ``share/gmss_ros``); the first existing file wins (else the first
    candidate, so that the error names it).
    """
    from gmss_ros._paths import share_dirs

    v = Path(value)
    if v.is_absolute():
        return v
    candidates = []
    if base_dir is not None:
        candidates.append(Path(base_dir) / v)
    candidates += [root / "config" / v for root in share_dirs()]
    for c in candidates:
        if c.is_file():
            return c
    return candidates[0]


def load_model_set(path: str | Path, node: str | None = None) -> ModelSet:
    """Load the spacecraft, launch vehicle and (optional) event named by a parameters file.

    Parameters
    ----------
    path : str or Path
        ROS 2 parameters file, e.g. ``config/galileo.yaml``.
    node : str, optional
        Node section to read (default ``/**``).

    Raises
    ------
    ValueError
        Missing parameters or files, invalid models, or interface labels that differ
        between the spacecraft and the launch vehicle.
    """
    p, params = ros_parameters(path, node)
    files = {}
    for key in ("spacecraft", "launch_vehicle", "event"):
        if key not in params:
            if key == "event":
                continue
            raise ValueError(f"{p}: missing field 'ros__parameters.{key}'")
        if not isinstance(params[key], str) or not params[key]:
            raise ValueError(f"{p}: field 'ros__parameters.{key}': expected a file path, got {params[key]!r}")
        files[key] = resolve_model_path(params[key], p.parent)
    sc = load_spacecraft(files["spacecraft"])
    lv = load_launch_vehicle(files["launch_vehicle"])
    lv_if = check_interfaces(sc, lv, where=p, sc_source=files["spacecraft"].name,
                             lv_source=files["launch_vehicle"].name)
    event = None
    if "event" in files:
        event = load_event(files["event"])
        if lv.force_labels and tuple(event[2]) != tuple(lv.force_labels):
            raise ValueError(
                f"{p}: event channels {list(event[2])} of {files['event'].name} differ from the forcing DOFs "
                f"{list(lv.force_labels)} of {files['launch_vehicle'].name}")
    return ModelSet(path=p, parameters=dict(params), spacecraft=sc, launch_vehicle=lv,
                    interface_labels=tuple(lv_if), event=event, files=files)
