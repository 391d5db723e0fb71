"""``gmss import-op4``: spacecraft and launch-vehicle models from NASTRAN OUTPUT4 (``.op4``) matrices.

Spacecraft providers deliver Craig-Bampton models, launch-vehicle providers free-free modal
models, as OP4 matrices plus a DOF map.  This module reads them with pyyeti's
``nastran.op4`` reader (ASCII and binary, either endianness, single or double precision,
dense or sparse "bigmat" records; the reader of NASA-style coupled-loads practice) and
writes the package's own model files (YAML + ``.npz``, :mod:`gmss_ros.io.models`), which
it then loads with the same loader as every other model and checks, so an imported model
*is* a YAML+npz model: the nodes, ``gmss table1`` and ``gmss report`` read it as such.

The DOF map (``format: op4`` YAML)
----------------------------------
Spacecraft (Craig-Bampton: b-set = the Ī interface DOFs first, then the S modal DOFs)::

    kind: spacecraft
    format: op4
    format_version: 1
    name: my_sc
    units: {length: m, mass: kg, force: N, time: s, angle: rad}   # SI only
    op4: my_sc.op4                        # relative to this file (or --op4 on the command line)
    matrices: {mass: MAA, stiffness: KAA, damping: BAA, dtm: DTM, ltm: LTM}   # names in the OP4
    interface: [n6_d1, ...]               # the b-set DOFs: first Ī rows/columns of MAA, KAA
    dofs: [n1_d1, ...]                    # rows of DTM (displacement/acceleration recovery)
    members: [{label: leg6_axial, units: N}, ...]   # rows of LTM (member loads)
    nodes: {6: [0.0, 1.6, 0.0], ...}      # interface geometry (Eq. 7 mass check)
    damping: {zeta_s: 0.01}               # when the OP4 has no damping matrix

``MAA = [m_ii m_is; m_si I]`` (Eq. 2-3: the boundary partition is the full interface mass,
the modal partition the identity), ``KAA = blockdiag(k_ii, ω_s²)``, optional
``BAA = blockdiag(c_ii, 2 ζ_s ω_s)``, ``DTM = [φ_ai φ_as]`` (n_out x (Ī+S)), optional
``LTM`` (n_members x (Ī+S)): member loads per Craig-Bampton coordinate; the package's
member coefficients C_ba (Eq. 33, per output DOF) are solved from ``C_ba DTM = LTM``, which
needs the members' DOFs among the DTM rows (checked).  A ``member_coefficients`` name
instead of ``ltm`` takes C_ba (n_members x n_out) as it is.

Launch vehicle (free-free modes, Eq. 8-9)::

    kind: launch_vehicle
    format: op4
    format_version: 1
    units: {...}
    op4: my_lv.op4
    matrices: {mass: MAA, stiffness: KAA, damping: BAA, phi_interface: PHII, phi_force: PHIJ}
    modes: [R1, ..., N1, ...]             # optional: default R1..R<r>, N1..N<e>
    interface: [n6_d1, ...]               # rows of PHII (= the spacecraft's interface, same order)
    forcing: [n200_d1, ...]               # rows of PHIJ
    damping: {elastic: 0.01}              # when the OP4 has no damping matrix
    rigid_below_hz: 0.001                 # |f| below this is a rigid-body mode (ω = 0)

Matrix names are case-insensitive (OP4 stores them upper case, pyyeti reads them lower).
Defaults: ``MAA``, ``KAA``, ``BAA`` (used when present), ``DTM``, ``LTM`` (used when
present); ``PHII``, ``PHIJ`` (used when present).

Errors
------
Every problem is a :class:`ValueError` whose one-line message names the file and the matrix
(or map field): an unreadable or truncated OP4, a matrix the map names but the file does not
hold (with the names it does hold), a wrong shape, NaN/Inf, a non-symmetric mass or
stiffness (with the largest asymmetry), an identity/diagonal partition that is not one.
"""
from __future__ import annotations

import importlib.util
import os
import re
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["ImportResult", "import_op4", "read_op4"]

#: Relative tolerances of the structure checks (symmetry, identity, zero coupling partitions).
SYM_RTOL = 1e-9
_SC_DEFAULTS = {"mass": "MAA", "stiffness": "KAA", "damping": "BAA", "dtm": "DTM", "ltm": "LTM"}
_LV_DEFAULTS = {"mass": "MAA", "stiffness": "KAA", "damping": "BAA", "phi_interface": "PHII", "phi_force": "PHIJ"}
_OPTIONAL = {"damping", "ltm", "phi_force", "member_coefficients"}


# ============================================================== reading
def _pyyeti_op4():
    """pyyeti's ``nastran/op4.py`` loaded as a module of its own.

    ``import pyyeti.nastran.op4`` runs ``pyyeti.nastran.__init__``, which imports the bulk-data,
    OP2 and plotting modules (pandas, matplotlib.pyplot: ~5 s) and pyyeti's numpy print
    options; op4.py itself needs numpy, scipy.sparse and ``pyyeti.guitools`` only.  Falls back
    to the normal import if the file cannot be loaded on its own.
    """
    name = "gmss_ros._pyyeti_op4"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec("pyyeti")
    if spec is None or spec.origin is None:
        raise ValueError("pyyeti is not installed: 'pip install -r requirements.txt' (pyyeti reads the OP4 files)")
    path = Path(spec.origin).parent / "nastran" / "op4.py"
    try:
        s = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(s)
        s.loader.exec_module(mod)
    except Exception:  # noqa: BLE001 - a changed pyyeti layout: the regular (slow) import
        from pyyeti.nastran import op4 as mod
    sys.modules[name] = mod
    return mod


def read_op4(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """All matrices of an OP4 file (ASCII or binary), upper-case name -> float64 ndarray.

    Raises
    ------
    ValueError
        ``<file>: ...`` naming the matrix being read when the file is truncated or corrupt.
    """
    import warnings

    op4 = _pyyeti_op4()
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: OP4 file not found")
    if p.stat().st_size == 0:
        raise ValueError(f"{p}: empty file (not an OP4 file)")
    names: list = []
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # pyyeti warns (and goes on) on some damaged records
            names, sizes, _forms, _types = op4.dir(str(p), verbose=False)
    except Exception as exc:  # noqa: BLE001 - any failure of the directory scan: damaged file
        where = _where_broken(p)
        if where is not None:
            raise ValueError(f"{p}: matrix {where}: truncated or corrupt ({_reason(exc)})") from None
        raise ValueError(f"{p}: not a readable OP4 file ({_reason(exc)})") from None
    if not names:
        raise ValueError(f"{p}: no matrix found (not an OP4 file)")
    out: dict[str, np.ndarray] = {}
    try:  # one pass over the file; a failure is located below, matrix by matrix
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            every = op4.read(str(p), None, into="dct", justmatrix=True, sparse=False)
    except Exception:  # noqa: BLE001
        every = None
    if every is None or len(every) != len(names):
        every = {}
        for name in names:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    every[name] = op4.read(str(p), [name], into="dct", justmatrix=True, sparse=False)[name]
            except Exception as exc:  # noqa: BLE001
                raise ValueError(f"{p}: matrix {name.upper()}: truncated or corrupt ({_reason(exc)})") from None
    for name, size in zip(names, sizes):
        mat = every[name]
        mat = np.asarray(mat.toarray() if hasattr(mat, "toarray") else mat)
        if mat.shape != tuple(size):
            raise ValueError(f"{p}: matrix {name.upper()}: truncated or corrupt (header says {tuple(size)}, "
                             f"read {mat.shape})")
        if np.iscomplexobj(mat):
            raise ValueError(f"{p}: matrix {name.upper()}: complex; a structural model matrix must be real")
        out[name.upper()] = np.ascontiguousarray(mat, dtype=np.float64)
    _check_complete(p, names, sizes)
    return out


_ASCII_HEADER = re.compile(rb"^\s*(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s*([A-Za-z][A-Za-z0-9_]{0,7})", re.M)


def _headers(p: Path) -> tuple[bool, list[tuple[str, int, int]]]:
    """(ascii?, [(NAME, ncol, offset of the matrix's data)]) of the matrix headers found in the file.

    Only used to say *which* matrix a damaged file breaks in (pyyeti reads the numbers).
    ASCII: the header lines ``ncol nrow form type NAME fmt``; binary: the 24-byte Fortran
    header records (4 int32 + 8-character name) found walking the record markers.
    """
    raw = p.read_bytes()
    ascii_file = bool(raw[:1]) and raw[:40].strip()[:1].isdigit() and b"\x00" not in raw[:64]
    out: list[tuple[str, int, int]] = []
    if ascii_file:
        for mt in _ASCII_HEADER.finditer(raw):
            out.append((mt.group(5).decode().upper(), int(mt.group(1)), mt.end()))
        return True, out
    for endian in ("<", ">"):
        pos, found = 0, []
        while pos + 4 <= len(raw):
            (n,) = struct.unpack_from(endian + "i", raw, pos)
            if n <= 0 or pos + 8 + n > len(raw):
                break
            if n == 24:
                ncol, _nrow, _form, _typ = struct.unpack_from(endian + "4i", raw, pos + 4)
                name = raw[pos + 20:pos + 28].decode("ascii", "replace").strip()
                if name[:1].isalpha():
                    found.append((name.upper(), ncol, pos + 8 + n))
            pos += 8 + n
        if found:
            return False, found
    return False, out


def _check_complete(p: Path, names: list, sizes: list) -> None:
    """An ASCII OP4 cut inside a matrix's end record still reads: check each matrix's end record is there.

    Each matrix ends with the record ``ncol+1 1 1`` and one value line (pyyeti's and Nastran's
    writers); a file that ends before it was cut.
    """
    ascii_file, heads = _headers(p)
    if not ascii_file or not heads:
        return
    text = p.read_bytes()
    for k, (name, ncol, start) in enumerate(heads):
        end = heads[k + 1][2] if k + 1 < len(heads) else len(text)
        body = text[start:end]
        tail = re.search(rb"^\s*%d\s+1\s+1\s*\r?\n\s*\S+" % (ncol + 1), body, re.M)
        if tail is None:
            raise ValueError(f"{p}: matrix {name}: truncated (its end record is missing: the file was cut)")


def _where_broken(p: Path) -> str | None:
    """The name of the matrix a damaged file breaks in (the last header found), or None."""
    try:
        _, heads = _headers(p)
    except (OSError, struct.error):
        return None
    return heads[-1][0] if heads else None


def _reason(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


# ============================================================== map helpers
def _matrix_names(path: Path, data: Mapping, defaults: dict) -> dict[str, str]:
    names = dict(defaults)
    given = data.get("matrices", {})
    if given is None:
        given = {}
    if not isinstance(given, Mapping):
        raise ValueError(f"{path}: field 'matrices': expected a mapping role -> OP4 matrix name")
    allowed = set(defaults) | ({"member_coefficients"} if "dtm" in defaults else set())
    for k, v in given.items():
        if k not in allowed:
            raise ValueError(f"{path}: field 'matrices.{k}': unknown role (known: {', '.join(sorted(allowed))})")
        if not isinstance(v, str) or not v:
            raise ValueError(f"{path}: field 'matrices.{k}': expected an OP4 matrix name, got {v!r}")
        names[k] = v.upper()
    if "member_coefficients" in given:
        if "ltm" in given:
            raise ValueError(f"{path}: field 'matrices': give 'ltm' or 'member_coefficients', not both")
        names.pop("ltm", None)
    return names


class _Mats:
    """The OP4 matrices by role, with errors naming the OP4 file and the matrix."""

    def __init__(self, op4_path: Path, mats: dict, names: dict, map_path: Path) -> None:
        self.path, self.mats, self.names, self.map_path = op4_path, mats, names, map_path

    def has(self, role: str) -> bool:
        return role in self.names and self.names[role] in self.mats

    def get(self, role: str, shape: tuple, *, required: bool = True) -> np.ndarray | None:
        name = self.names.get(role)
        if name is None or name not in self.mats:
            if not required:
                return None
            held = ", ".join(sorted(self.mats)) or "none"
            raise ValueError(f"{self.path}: matrix {name}: not in the file (the {role} matrix named by "
                             f"{self.map_path.name}; the file holds {held})")
        a = self.mats[name]
        want = tuple(shape)
        if a.ndim != 2 or any(w is not None and w != s for w, s in zip(want, a.shape)):
            txt = "(" + ", ".join("any" if w is None else str(w) for w in want) + ")"
            raise ValueError(f"{self.path}: matrix {name}: expected shape {txt} ({role}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            i, j = (int(x) for x in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"{self.path}: matrix {name}: entry ({i + 1}, {j + 1}) is {a[i, j]} (must be finite)")
        return a

    def symmetric(self, role: str, n: int | None, *, required: bool = True) -> np.ndarray | None:
        a = self.get(role, (n, n), required=required)
        if a is None:
            return None
        if a.shape[0] != a.shape[1]:
            raise ValueError(f"{self.path}: matrix {self.names[role]}: {role} must be square, got {a.shape}")
        scale = float(np.max(np.abs(a))) if a.size else 0.0
        d = np.abs(a - a.T)
        if a.size and float(d.max()) > SYM_RTOL * max(scale, 1e-300):
            i, j = (int(x) for x in np.unravel_index(int(np.argmax(d)), d.shape))
            raise ValueError(f"{self.path}: matrix {self.names[role]}: {role} is not symmetric: entry ({i + 1}, "
                             f"{j + 1}) = {a[i, j]:.6g} but ({j + 1}, {i + 1}) = {a[j, i]:.6g} (relative "
                             f"asymmetry {float(d.max()) / scale:.3g} > {SYM_RTOL:g})")
        return a

    def fail(self, role: str, what: str) -> ValueError:
        return ValueError(f"{self.path}: matrix {self.names[role]}: {what}")


def _zero_block(m: _Mats, role: str, block: np.ndarray, full: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(full))), 1e-300)
    if block.size and float(np.max(np.abs(block))) > SYM_RTOL * scale:
        raise m.fail(role, f"{what} must be zero (largest |entry| {float(np.max(np.abs(block))):.6g}, "
                     f"{float(np.max(np.abs(block))) / scale:.3g} of the largest entry)")


def _diag_block(m: _Mats, role: str, block: np.ndarray, full: np.ndarray, what: str) -> np.ndarray:
    off = block - np.diag(np.diag(block))
    _zero_block(m, role, off, full, f"{what} must be diagonal: its off-diagonal entries")
    return np.diag(block).copy()


# ============================================================== the import
@dataclass
class ImportResult:
    """What :func:`import_op4` built.

    Attributes
    ----------
    kind : str
        ``"spacecraft"`` or ``"launch_vehicle"``.
    model : Spacecraft or LaunchVehicle
        Loaded back from the written YAML + npz by :mod:`gmss_ros.io.models`.
    yaml_path, npz_path : Path
        The written model files.
    check : ModelCheck or None
        The spacecraft model check (``None`` for a launch vehicle).
    lines : list of str
        The launch-vehicle summary (modes, rigid modes, frequency range, rigid mass).
    matrices : dict
        Every matrix read from the OP4 file (upper-case name -> ndarray).
    notes : list of str
    written : bool
        Whether ``yaml_path`` and ``npz_path`` were written.
    """

    kind: str
    model: Any
    yaml_path: Path
    npz_path: Path
    check: Any = None
    lines: list = field(default_factory=list)
    matrices: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    written: bool = False


def _read_map(map_path: Path) -> dict:
    from gmss_ros.io.yaml_input import read_yaml

    data = read_yaml(map_path, "DOF map")
    if not isinstance(data, dict):
        raise ValueError(f"{map_path}: expected a YAML mapping (the OP4 DOF map)")
    if data.get("format") != "op4":
        raise ValueError(f"{map_path}: field 'format': expected 'op4', got {data.get('format')!r}")
    if data.get("kind") not in ("spacecraft", "launch_vehicle"):
        raise ValueError(f"{map_path}: field 'kind': expected 'spacecraft' or 'launch_vehicle', "
                         f"got {data.get('kind')!r}")
    return data


def import_op4(map_path: str | os.PathLike, out_yaml: str | os.PathLike, *, op4_path: str | os.PathLike | None = None,
               overwrite: bool = False, keep_failed: bool = False) -> ImportResult:
    """Read an OP4 model with its DOF map, write it as YAML + npz, load it back and check it.

    Parameters
    ----------
    map_path : path-like
        The DOF map (``format: op4`` YAML, module docstring).
    out_yaml : path-like
        The model file to write (``.yaml``); the matrices go to the ``.npz`` of the same stem.
    op4_path : path-like, optional
        The OP4 file (default: the map's ``op4`` field, relative to the map).
    overwrite : bool
        Replace existing output files.
    keep_failed : bool
        Write the files even when the spacecraft model check fails.

    Returns
    -------
    ImportResult
        ``check.ok`` False for a spacecraft whose model check failed; ``written`` says whether
        the files were written (always, except after a failed check without ``keep_failed``).

    Raises
    ------
    ValueError
        One line naming the file and the matrix or field.
    """
    from gmss_ros.io import models as mio

    mp = Path(map_path)
    data = _read_map(mp)
    kind = data["kind"]
    if op4_path is None:
        ref = data.get("op4")
        if not isinstance(ref, str) or not ref:
            raise ValueError(f"{mp}: missing field 'op4' (the OP4 file; or give it with --op4)")
        op = Path(ref) if Path(ref).is_absolute() else mp.parent / ref
    else:
        op = Path(op4_path)
    out = Path(out_yaml)
    if out.suffix not in (".yaml", ".yml"):
        raise ValueError(f"{out}: the imported model is a YAML file: give a name ending in .yaml")
    npz = out.with_suffix(".npz")
    for f in (out, npz):
        if f.exists() and not overwrite:
            raise ValueError(f"{f}: exists (pass --overwrite to replace it)")
    if out.resolve() == mp.resolve():
        raise ValueError(f"{out}: would overwrite the DOF map itself")
    # the map's units and labels are checked by the model loader on the written file; the units first, here,
    # so that a non-SI map fails before anything is read
    units = data.get("units")
    probe = {"kind": kind, "format_version": data.get("format_version"), "units": units}
    _check_header(mp, probe, kind)
    mats = read_op4(op)
    if kind == "spacecraft":
        doc, arrays, notes = _spacecraft(mp, op, data, mats)
    else:
        doc, arrays, notes = _launch_vehicle(mp, op, data, mats)
    doc["matrices"] = npz.name
    # written, loaded back and checked in a staging directory beside the output; moved into place only when the
    # check passes (or keep_failed): a failed import never replaces a model file that was there
    import shutil
    import tempfile

    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".gmss-import-", dir=out.parent))
    try:
        s_yaml, s_npz = stage / out.name, stage / npz.name
        _write_model(s_yaml, s_npz, doc, arrays, mp, op)
        try:
            if kind == "spacecraft":
                model = mio.load_spacecraft(s_yaml)
            else:
                model = mio.load_launch_vehicle(s_yaml)
        except ValueError as exc:
            # every field of the written YAML comes from the DOF map and every array from the OP4 file: name
            # those (what the user can fix), not the output file or its staging copy
            raise ValueError(str(exc).replace(str(s_npz), str(op)).replace(str(s_yaml), str(mp))) from None
        res = ImportResult(kind, model, out, npz, matrices=mats, notes=notes)
        if kind == "spacecraft":
            res.check = model.check()
        else:
            res.lines = _lv_summary(model)
        res.written = res.check is None or res.check.ok or keep_failed
        if res.written:
            os.replace(s_npz, npz)
            os.replace(s_yaml, out)
        return res
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _check_header(mp: Path, probe: dict, kind: str) -> None:
    import tempfile

    import yaml

    from gmss_ros.io import models as mio

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / mp.name
        f.write_text(yaml.safe_dump(probe), encoding="utf-8")
        try:
            mio.read_model_yaml(f, kind)
        except ValueError as exc:
            raise ValueError(str(exc).replace(str(f), str(mp))) from None


def _labels(mp: Path, data: Mapping, key: str, required: bool = True) -> list | None:
    v = data.get(key)
    if v is None:
        if required:
            raise ValueError(f"{mp}: missing field '{key}'")
        return None
    if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
        raise ValueError(f"{mp}: field '{key}': expected a non-empty list of labels")
    return list(v)


def _common(data: Mapping, kind: str) -> dict:
    doc = {"kind": kind, "format_version": 1, "name": data.get("name"), "units": data.get("units")}
    if doc["name"] is None:
        doc.pop("name")
    return doc


def _spacecraft(mp: Path, op: Path, data: Mapping, mats: dict) -> tuple[dict, dict, list]:
    names = _matrix_names(mp, data, _SC_DEFAULTS)
    m = _Mats(op, mats, names, mp)
    iface = _labels(mp, data, "interface")
    n_i = len(iface)
    maa = m.symmetric("mass", None)
    n = maa.shape[0]
    if n <= n_i:
        raise m.fail("mass", f"{n}x{n}, but the map lists {n_i} interface DOFs: a Craig-Bampton mass has the "
                     "interface DOFs first, then at least one modal DOF")
    s = n - n_i
    kaa = m.symmetric("stiffness", n)
    baa = m.symmetric("damping", n, required=False)
    m_ii, m_is, m_qq = maa[:n_i, :n_i], maa[:n_i, n_i:], maa[n_i:, n_i:]
    _zero_block(m, "mass", m_qq - np.eye(s), maa, "the modal partition minus the identity (mass-normalised "
                "fixed-interface modes)")
    k_ii = kaa[:n_i, :n_i]
    _zero_block(m, "stiffness", kaa[:n_i, n_i:], kaa, "the interface/modal coupling partition")
    lam = _diag_block(m, "stiffness", kaa[n_i:, n_i:], kaa, "the modal partition")
    if np.any(lam <= 0):
        k = int(np.argmin(lam))
        raise m.fail("stiffness", f"modal eigenvalue {k + 1} (row {n_i + k + 1}) is {lam[k]:.6g}: fixed-interface "
                     "modes must have omega^2 > 0")
    omega = np.sqrt(lam)
    notes = []
    doc = _common(data, "spacecraft")
    doc["representation"] = "craig_bampton"
    arrays = {"m_ii": m_ii, "m_is": m_is, "k_ii": k_ii, "omega_s": omega}
    if baa is not None:
        if "damping" in data:
            raise ValueError(f"{mp}: field 'damping': the OP4 holds the damping matrix {names['damping']}: "
                             "give one of them")
        _zero_block(m, "damping", baa[:n_i, n_i:], baa, "the interface/modal coupling partition")
        b = _diag_block(m, "damping", baa[n_i:, n_i:], baa, "the modal partition")
        zeta = b / (2.0 * omega)
        _check_zeta(m, zeta, n_i)
        arrays["c_ii"] = baa[:n_i, :n_i]
        doc["damping"] = {"zeta_s": [float(z) for z in zeta]}
        notes.append(f"damping from {names['damping']}: zeta_s {zeta.min():.4g}..{zeta.max():.4g}")
    else:
        if "damping" not in data:
            raise ValueError(f"{mp}: missing field 'damping' (damping.zeta_s; the OP4 holds no damping matrix "
                             f"{names['damping']})")
        doc["damping"] = data["damping"]
    doc["interface"] = iface
    dofs = _labels(mp, data, "dofs", required=False)
    if dofs is not None:
        dtm = m.get("dtm", (len(dofs), n))
        arrays["phi_ai"], arrays["phi_as"] = dtm[:, :n_i], dtm[:, n_i:]
        doc["dofs"] = dofs
    elif m.has("dtm"):
        raise ValueError(f"{mp}: missing field 'dofs' (the labels of the rows of {names['dtm']})")
    else:
        dtm = None
    members = data.get("members")
    if members is not None:
        if dtm is None:
            raise ValueError(f"{mp}: field 'members': member loads need the output DOFs ('dofs' and the DTM)")
        n_m = len(members) if isinstance(members, list) else 0
        if "member_coefficients" in names:
            arrays["member_coefficients"] = m.get("member_coefficients", (n_m, len(dofs)))
        else:
            ltm = m.get("ltm", (n_m, n))
            c_ba, resid = _solve_members(dtm, ltm)
            if resid > 1e-8:
                raise m.fail("ltm", f"member loads are not a combination of the {names['dtm']} output DOFs "
                             f"(relative residual {resid:.3g}): add the members' end DOFs to the DTM rows")
            arrays["member_coefficients"] = c_ba
            notes.append(f"member coefficients C_ba solved from {names['ltm']} = C_ba {names['dtm']} "
                         f"(relative residual {resid:.2g})")
        doc["members"] = members
    elif m.has("ltm") and "ltm" in (data.get("matrices") or {}):
        raise ValueError(f"{mp}: missing field 'members' (labels and units of the rows of {names['ltm']})")
    elif m.has("ltm"):
        notes.append(f"{names['ltm']} not used: the map lists no 'members' (their labels and units)")
    for key in ("nodes", "description"):
        if key in data:
            doc[key] = data[key]
    return doc, arrays, notes


def _solve_members(dtm: np.ndarray, ltm: np.ndarray) -> tuple[np.ndarray, float]:
    """C_ba with C_ba DTM = LTM (least squares, minimum norm) and the relative residual."""
    c_t, *_ = np.linalg.lstsq(dtm.T, ltm.T, rcond=None)
    c_ba = c_t.T
    scale = max(float(np.linalg.norm(ltm)), 1e-300)
    return c_ba, float(np.linalg.norm(c_ba @ dtm - ltm)) / scale


def _launch_vehicle(mp: Path, op: Path, data: Mapping, mats: dict) -> tuple[dict, dict, list]:
    names = _matrix_names(mp, data, _LV_DEFAULTS)
    m = _Mats(op, mats, names, mp)
    maa = m.symmetric("mass", None)
    n = maa.shape[0]
    kaa = m.symmetric("stiffness", n)
    lam = _diag_block(m, "stiffness", kaa, kaa, "the modal stiffness")
    f_rigid = data.get("rigid_below_hz", 1e-3)
    if isinstance(f_rigid, bool) or not isinstance(f_rigid, (int, float)) or not f_rigid >= 0:
        raise ValueError(f"{mp}: field 'rigid_below_hz': expected a number >= 0, got {f_rigid!r}")
    w_rigid = 2 * np.pi * float(f_rigid)
    if np.any(lam < -(w_rigid ** 2)):
        k = int(np.argmin(lam))
        raise m.fail("stiffness", f"mode {k + 1} has omega^2 = {lam[k]:.6g} < 0 (below -(2 pi rigid_below_hz)^2)")
    omega = np.sqrt(np.maximum(lam, 0.0))
    rigid = omega < w_rigid
    omega[rigid] = 0.0
    el = ~rigid
    # Eq. 9: blockdiag(M_RR, I): the elastic modes are mass-normalised and uncoupled from everything
    mel = maa[np.ix_(el, el)]
    _zero_block(m, "mass", mel - np.eye(int(el.sum())), maa, "the elastic partition minus the identity "
                "(mass-normalised elastic modes)")
    _zero_block(m, "mass", maa[np.ix_(rigid, el)], maa, "the rigid/elastic coupling partition")
    notes = [f"{int(rigid.sum())} rigid-body modes (|f| < {f_rigid:g} Hz), {int(el.sum())} elastic"]
    modes = _labels(mp, data, "modes", required=False)
    if modes is None:
        modes = [f"R{k + 1}" for k in range(int(rigid.sum()))] + [f"N{k + 1}" for k in range(int(el.sum()))]
        if not np.all(np.diff(rigid.astype(int)) <= 0):
            raise ValueError(f"{mp}: missing field 'modes': the rigid-body modes are not first in "
                             f"{names['stiffness']}, so the default labels R1.., N1.. do not apply")
    iface = _labels(mp, data, "interface")
    phi_i = m.get("phi_interface", (len(iface), n))
    forcing = _labels(mp, data, "forcing", required=False)
    arrays = {"modal_mass": maa, "omega": omega, "phi_interface": phi_i}
    if forcing is not None:
        arrays["phi_force"] = m.get("phi_force", (len(forcing), n))
    doc = _common(data, "launch_vehicle")
    doc.update(representation="modal", modes=modes, interface=iface)
    if forcing is not None:
        doc["forcing"] = forcing
    baa = m.symmetric("damping", n, required=False)
    if baa is not None:
        if "damping" in data:
            raise ValueError(f"{mp}: field 'damping': the OP4 holds the damping matrix {names['damping']}: "
                             "give one of them")
        b = _diag_block(m, "damping", baa, baa, "the modal damping")
        if np.any(np.abs(b[rigid]) > SYM_RTOL * max(float(np.max(np.abs(b))), 1e-300)):
            raise m.fail("damping", "rigid-body modes carry no damping (Eq. 8)")
        zeta = b[el] / (2.0 * omega[el])
        _check_zeta(m, zeta, 0, np.flatnonzero(el))
        doc["damping"] = {"rigid": 0.0, "elastic": [float(z) for z in zeta]}
        notes.append(f"damping from {names['damping']}: zeta {zeta.min():.4g}..{zeta.max():.4g}")
    else:
        if "damping" not in data:
            raise ValueError(f"{mp}: missing field 'damping' (damping.elastic; the OP4 holds no damping matrix "
                             f"{names['damping']})")
        doc["damping"] = data["damping"]
    for key in ("nodes", "description"):
        if key in data:
            doc[key] = data[key]
    return doc, arrays, notes


def _check_zeta(m: Any, zeta: np.ndarray, offset: int, modes: np.ndarray | None = None) -> None:
    """Damping ratios from the damping matrix must lie in [0, 1) (the model loader's rule, said of the OP4)."""
    bad = np.flatnonzero(~((zeta >= 0) & (zeta < 1)))
    if bad.size:
        k = int(bad[0])
        mode = int(modes[k]) if modes is not None else k
        raise m.fail("damping", f"mode {mode + 1} (row {offset + mode + 1}) has damping ratio {zeta[k]:.6g}: "
                     "modal damping ratios must be in [0, 1)")


def _write_model(out: Path, npz: Path, doc: dict, arrays: dict, mp: Path, op: Path) -> None:
    """The YAML + npz pair, each written to a temporary name and renamed into place."""
    import yaml

    out.parent.mkdir(parents=True, exist_ok=True)
    head = (f"# Imported by 'gmss import-op4' from {op.name} with the DOF map {mp.name}.\n"
            "# Matrices in the .npz: the OP4 partitions as read (float64); omega = sqrt of the modal stiffness;\n"
            "# member_coefficients solved from LTM = C_ba DTM (when the map gives an LTM).\n")
    tmp_npz = npz.with_name(f".{npz.stem}.tmp{os.getpid()}.npz")
    tmp_yaml = out.with_name(f".{out.name}.tmp{os.getpid()}")
    try:
        np.savez(tmp_npz, **{k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()})
        tmp_yaml.write_text(head + yaml.safe_dump(doc, sort_keys=False, width=110, default_flow_style=None), encoding="utf-8")
        os.replace(tmp_npz, npz)
        os.replace(tmp_yaml, out)
    finally:
        tmp_npz.unlink(missing_ok=True)
        tmp_yaml.unlink(missing_ok=True)


def _lv_summary(lv: Any) -> list[str]:
    f = lv.omega / (2 * np.pi)
    el = f[~lv.rigid]
    lines = [f"Launch vehicle {lv.name}: {lv.n_modes} modes, {int(lv.rigid.sum())} rigid-body, {el.size} elastic"
             + (f" ({el.min():.4g}-{el.max():.4g} Hz)" if el.size else ""),
             f"interface DOFs: {len(lv.interface_labels)}; forcing DOFs: "
             f"{0 if lv.phi_force is None else lv.phi_force.shape[0]}"]
    mrr = lv.modal_mass[np.ix_(lv.rigid, lv.rigid)]
    if mrr.size:
        w = np.linalg.eigvalsh(mrr)
        lines.append(f"rigid-body modal mass M_RR: eigenvalues {w.min():.6g}..{w.max():.6g}"
                     + (" (positive definite)" if w.min() > 0 else " (NOT positive definite)"))
    return lines
