"""Build a force bag from CSV or ``.npy`` force histories (``gmss make-bag``).

Two inputs are accepted:

- physical forces ``F_J`` at the LV forcing DOFs (``forces=``) together with the
  LV mode shapes at those DOFs ``Phi_Jl`` (``phi_force=``, shape ``(n_J, L)``);
  the modal forces are ``F_l = Phi_lJ F_J`` (i.e. ``modal = forces @ phi_force``)
  and both are written (``/lv/modal_force`` and ``/lv/force``);
- modal forces ``F_l`` directly (``modal=``), written to ``/lv/modal_force`` only.

File formats
------------
CSV (``.csv``/``.txt``): comma separated, one sample per line; blank lines and
lines starting with ``#`` are ignored; an optional first row of column names
(header) is recognised by containing a non-numeric field.  ``.npy``: a 2-D
(or 1-D = one column) numeric array, no pickles.

Columns are matched by name, never by position
-----------------------------------------------
Every column is named, by the file's header row or, for a file without one (any ``.npy``, a bare CSV), by
``columns=`` (``--columns time,n200_d1,...``, every column like a header row).  ``--columns model-order``
states explicitly that the channels are the model's forcing DOFs / modes in the model's order (after the
time column, if any).  A file whose columns nothing names is refused.  Then:

- the **time** column is the one named like a time (``t``, ``time``, ``Time [s]``, ``time_s``; any position),
  required unless ``sample_rate`` is given, refused with it;
- **physical forces** (``forces=``): the other columns are matched by name to the launch vehicle's forcing
  DOF labels (its ``forcing``; the LV model is ``phi_force`` as a ``.yaml``, or ``lv`` with a bare matrix,
  whose rows are the forcing DOFs in the model's order and whose columns its modes): any order is accepted
  and written in the model's order; a column that is not a forcing DOF is refused by name, a forcing DOF
  without a column is named.  Without an LV model nothing names the forcing DOFs: refused;
- **modal forces** (``modal=``): the same against the LV's mode labels when an LV model is given; without one,
  the names are taken as they are (the consumers check them against their model by name, in order);
- a ``phi_force`` CSV header names the modes (its columns): matched by name to the LV's mode labels.

Time base: strictly increasing and uniform by the one rule of :mod:`gmss_ros.io.force_bag_rules`
(every step within ``TIME_TOLERANCE = 1e-3`` of ``dt``, the nodes' check), else the
file is refused with the measured jitter and what to do.  Times printed with too few
decimals (e.g. 6 decimals at 3 kHz: 0.2 % jitter) are snapped to their uniform grid
only on request (``uniform_time=True``, ``--uniform-time``; logged and stored in the
metadata).  Nothing is resampled.  With ``sample_rate`` every column is a channel
and ``t = t0 + k / sample_rate``.

Values: the force-bag rule's value check (finite, ``|value| <= VALUE_LIMIT`` = 1e100 N) on the forces as read
(naming file, line and column) and on the modal forces they give.  A bare matrix / headerless file without an
LV model is refused (there is nothing to name the modes).  Messages name the command-line options
(``--sample-rate``); the keyword arguments of :func:`make_bag` are the same names with underscores.

Units: s, N (modal forces in N, modal).  Every validation error is a
``ValueError`` naming the file, line and column (1-based) and the problem;
nothing is written unless all inputs are valid (see
:func:`gmss_ros.io.bag.write_force_bag`, which is atomic).
"""
from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gmss_ros.io import force_bag_rules as rules
from gmss_ros.io.bag import DEFAULT_BLOCK_SIZE, write_force_bag

__all__ = ["Table", "load_table", "load_phi_force", "make_bag"]



def _looks_like_time(name: str) -> bool:
    """True for header names such as ``t``, ``time``, ``Time [s]``, ``time_s``."""
    low = name.strip().lower()
    return low == "t" or low.startswith("time") or low.startswith("t [") or low.startswith("t(")


@dataclass
class Table:
    """A numeric table read from CSV or ``.npy``.

    Attributes
    ----------
    path : pathlib.Path
        Source file.
    names : list of str or None
        Header names (CSV with a header row), else ``None``.
    data : numpy.ndarray, shape (n, n_columns)
        Values.
    lines : numpy.ndarray of int, shape (n,)
        1-based CSV line number of each row (``.npy``: 1-based row number).
    row_word : str
        ``"line"`` for CSV, ``"row"`` for ``.npy`` (used in error messages).
    """

    path: Path
    names: list[str] | None
    data: np.ndarray
    lines: np.ndarray
    row_word: str
    #: Most decimals printed in column 1 (CSV in fixed-point notation), ``None`` if unknown (exponents, ``.npy``).
    first_column_decimals: int | None = None

    def where(self, row: int, col: int | None = None) -> str:
        """Human-readable location ``"<file>: line L, column C ('name')"`` (1-based)."""
        s = f"{self.path}: {self.row_word} {int(self.lines[row])}"
        if col is not None:
            s += f", column {col + 1}"
            if self.names is not None:
                s += f" ({self.names[col]!r})"
        return s


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _read_csv(path: Path) -> Table:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text CSV file ({exc.reason} at byte {exc.start})") from None
    names: list[str] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    width: int | None = None
    width_line = 0
    decimals: int | None = 0
    for lineno, fields in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not fields or all(not f.strip() for f in fields):
            continue
        if fields[0].lstrip().startswith("#"):
            continue
        fields = [f.strip() for f in fields]
        if width is None:
            width, width_line = len(fields), lineno
            if not all(_is_number(f) for f in fields):
                for j, name in enumerate(fields):
                    if not name:
                        raise ValueError(f"{path}: line {lineno}, column {j + 1}: empty column name in header")
                if len(set(fields)) != len(fields):
                    raise ValueError(f"{path}: line {lineno}: duplicate column names in header {fields}")
                names = fields
                continue
        if len(fields) != width:
            raise ValueError(
                f"{path}: line {lineno}: ragged row with {len(fields)} fields, expected {width} "
                f"(as on line {width_line})"
            )
        row: list[float] = []
        for j, f in enumerate(fields):
            label = f" ({names[j]!r})" if names else ""
            if not f:
                raise ValueError(f"{path}: line {lineno}, column {j + 1}{label}: empty field")
            try:
                x = float(f)
            except ValueError:
                raise ValueError(f"{path}: line {lineno}, column {j + 1}{label}: cannot parse {f!r} as a number") from None
            if not math.isfinite(x):
                raise ValueError(f"{path}: line {lineno}, column {j + 1}{label}: value {f!r} is not finite")
            row.append(x)
        if decimals is not None:
            f0 = fields[0]
            decimals = None if ("e" in f0.lower() or not f0.replace(".", "", 1).lstrip("+-").isdigit()) else \
                max(decimals, len(f0.split(".", 1)[1]) if "." in f0 else 0)
        rows.append(row)
        lines.append(lineno)
    if not rows:
        raise ValueError(f"{path}: no data rows" + (" (only a header)" if names else " (file is empty)"))
    return Table(path, names, np.asarray(rows, dtype=np.float64), np.asarray(lines, dtype=np.int64), "line", decimals)


def _read_npy(path: Path) -> Table:
    try:
        arr = np.load(path, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 - numpy raises several types for bad files
        raise ValueError(f"{path}: not a valid .npy array file ({exc})") from None
    if not isinstance(arr, np.ndarray) or arr.dtype.names is not None or arr.dtype.kind not in "biuf":
        raise ValueError(f"{path}: expected a plain numeric array, got dtype {getattr(arr, 'dtype', type(arr))}")
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{path}: expected a 1-D or 2-D array, got shape {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{path}: no data rows (array shape {arr.shape})")
    data = arr.astype(np.float64)
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = (int(x) for x in np.argwhere(bad)[0])
        raise ValueError(f"{path}: row {i + 1}, column {j + 1}: value {data[i, j]} is not finite")
    return Table(path, None, data, np.arange(1, data.shape[0] + 1, dtype=np.int64), "row")


def load_table(path: str | os.PathLike, what: str = "file") -> Table:
    """Read a numeric table from a CSV (``.csv``/``.txt``) or ``.npy`` file.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, in messages (``"--forces file"``).

    Returns
    -------
    Table

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Unsupported extension, ragged rows, unparsable or non-finite values,
        empty file; the message names file, line and column.
    """
    from gmss_ros.io.yaml_input import require_file

    p = Path(path)
    if not (p.exists() or p.is_symlink()):
        raise FileNotFoundError(f"{p}: {what} not found")
    require_file(p, what)
    suffix = p.suffix.lower()
    if suffix in (".csv", ".txt"):
        return _read_csv(p)
    if suffix == ".npy":
        return _read_npy(p)
    raise ValueError(f"{p}: unsupported file type {p.suffix!r} (expected .csv, .txt or .npy)")


def load_phi_force(path: str | os.PathLike) -> tuple[np.ndarray, list[str] | None]:
    """``(phi_force, mode names or None)``; see :func:`_load_phi_force`."""
    phi, names, _ = _load_phi_force(path)
    return phi, names


def _load_phi_force(path: str | os.PathLike) -> tuple[np.ndarray, list[str] | None, Any]:
    """Read LV mode shapes at the forcing DOFs ``Phi_Jl``, shape ``(n_J, L)``.

    Parameters
    ----------
    path : path-like
        CSV (optional header row = modal channel names), ``.npy``, ``.npz``
        with an array named ``phi_force``, or a launch-vehicle model file (``.yaml``,
        :func:`gmss_ros.io.models.load_launch_vehicle`: its ``phi_force`` and mode labels).

    Returns
    -------
    phi_force : numpy.ndarray, shape (n_J, L)
    names : list of str or None
        Modal channel names (LV model: its mode labels; CSV: the header).
    lv : LaunchVehicle or None
        The model, when ``path`` is a launch-vehicle file.
    """
    p = Path(path)
    if p.suffix.lower() in (".yaml", ".yml"):
        from gmss_ros.io.models import load_launch_vehicle

        lv = load_launch_vehicle(p)
        if lv.phi_force is None:
            raise ValueError(f"{p}: the launch-vehicle model has no phi_force (mode shapes at the forcing DOFs)")
        return np.asarray(lv.phi_force, dtype=np.float64), list(lv.mode_labels), lv
    if p.suffix.lower() == ".npz":
        if not (p.exists() or p.is_symlink()):
            raise FileNotFoundError(f"{p}: --phi-force file not found")
        from gmss_ros.io.yaml_input import require_file

        require_file(p, "--phi-force file")
        try:
            with np.load(p, allow_pickle=False) as z:
                if "phi_force" not in z:
                    raise ValueError(f"{p}: no array named 'phi_force' (arrays: {sorted(z.files)})")
                phi = np.asarray(z["phi_force"], dtype=np.float64)
        except ValueError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f"{p}: not a valid .npz file ({exc})") from None
        if phi.ndim != 2 or 0 in phi.shape:
            raise ValueError(f"{p}: phi_force must be a non-empty 2-D (n_J, L) array, got shape {phi.shape}")
        if not np.all(np.isfinite(phi)):
            i, j = (int(x) for x in np.argwhere(~np.isfinite(phi))[0])
            raise ValueError(f"{p}: phi_force[{i}, {j}] is {phi[i, j]} (must be finite)")
        return phi, None, None
    tab = load_table(p, "--phi-force file")
    return tab.data, tab.names, None


#: ``--columns model-order``: the channel columns are the model's forcing DOFs (``--forces``) or modes (``--modal``)
#: in the model's order, after the time column when there is one.
MODEL_ORDER = "model-order"


def parse_columns(text: str) -> list[str] | str:
    """``--columns`` text -> a list of column names, or :data:`MODEL_ORDER`.

    Raises
    ------
    ValueError
        Empty names or a name given twice.
    """
    t = str(text).strip()
    if t == MODEL_ORDER:
        return MODEL_ORDER
    names = [x.strip() for x in t.split(",")]
    if not t or any(not x for x in names):
        raise ValueError(f"--columns {text!r}: expected comma-separated column names (e.g. time,n200_d1,n200_d2) or "
                         f"{MODEL_ORDER!r}; an empty name is not allowed")
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ValueError(f"--columns: column name(s) {', '.join(map(repr, dup))} given twice")
    return names


def _quoted(names: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(repr(n) for n in names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


@dataclass
class _Columns:
    """Where the time and the channels are in a table (0-based column indices)."""

    time: int | None
    channels: list[int]
    names: list[str]


def _resolve_columns(tab: Table, labels: Sequence[str] | None, *, what: str, whose: str, sample_rate: Any,
                     columns: Sequence[str] | str | None) -> tuple[Table, _Columns]:
    """Name every column (header row or ``--columns``) and match the channels to ``labels`` by name.

    Parameters
    ----------
    tab : Table
    labels : sequence of str or None
        The model's names of the channels (LV forcing DOFs or mode labels), in the model's order; ``None`` when no
        model names them (the names are then taken as they are).
    what : str
        ``"forcing DOF"`` or ``"mode"`` (messages).
    whose : str
        ``"launch vehicle <name>"`` (messages).
    sample_rate : float or None
        With ``--sample-rate`` there is no time column.
    columns : list of str, ``"model-order"`` or None
        ``--columns``.

    Returns
    -------
    (Table, _Columns)
        The table with its column names (from ``--columns`` when given) and the column of the time and of each
        channel, the channels in ``labels`` order when ``labels`` is given.
    """
    n_cols = tab.data.shape[1]
    has_time = sample_rate is None
    if columns is not None:
        if tab.names is not None:
            raise ValueError(f"{tab.path}: has a header row naming its columns; --columns is only for a file without "
                             "one (drop --columns, or the header row)")
        if columns == MODEL_ORDER:
            if labels is None:
                raise ValueError(f"--columns {MODEL_ORDER}: no launch-vehicle model gives the order (give --lv LV.yaml"
                                 ", or the model file as --phi-force)")
            names = (["time"] if has_time else []) + list(labels)
            if len(names) != n_cols:
                raise ValueError(
                    f"{tab.path}: {n_cols} column(s), but --columns {MODEL_ORDER} means "
                    f"{'the time and ' if has_time else ''}the {len(labels)} {what}s of {whose} "
                    f"({len(names)} columns{'; with --sample-rate there is no time column' if not has_time else ''})")
        else:
            names = list(columns)
            if len(names) != n_cols:
                raise ValueError(f"{tab.path}: --columns names {len(names)} column(s), the file has {n_cols} "
                                 f"(--columns names every column, like a header row: {_quoted(names, 4)})")
        tab = dataclasses.replace(tab, names=names)
    elif tab.names is None:
        example = ",".join((["time"] if has_time else []) + list((labels or ["<name>"])[:2])) + ",..."
        kind = "a CSV file without a header row" if tab.row_word == "line" else "a .npy array (it has no header)"
        raise ValueError(
            f"{tab.path}: {kind}: nothing names its columns, and columns are matched by name, never by position: "
            f"add a header row, or give --columns {example}" + (f" (or --columns {MODEL_ORDER} if they are the {what}s "
                                                                f"of {whose} in its order)" if labels else ""))
    names = list(tab.names)
    times = [j for j, n in enumerate(names) if _looks_like_time(n)]
    if not has_time and times:
        raise ValueError(f"{tab.path}: column {times[0] + 1} is named {names[times[0]]!r} (a time column) but "
                         "--sample-rate was also given; give either a time column or --sample-rate")
    if has_time:
        if not times:
            if n_cols < 2:
                raise ValueError(f"{tab.path}: {n_cols} column(s); without --sample-rate the file needs a time column "
                                 "(s) and at least one channel")
            raise ValueError(f"{tab.path}: no time column (a column named time, t, 'time [s]', ...) among "
                             f"{_quoted(names, 4)}; name it, or give --sample-rate if the file has none")
        if len(times) > 1:
            raise ValueError(f"{tab.path}: {len(times)} time columns ({_quoted([names[j] for j in times])}); keep one")
    t_col = times[0] if has_time else None
    chans = [j for j in range(n_cols) if j != t_col]
    if not chans:
        raise ValueError(f"{tab.path}: only a time column; at least one channel is needed")
    chan_names = [names[j] for j in chans]
    if labels is None:
        return tab, _Columns(t_col, chans, chan_names)
    want = list(labels)
    extra = [n for n in chan_names if n not in want]
    missing = [lab for lab in want if lab not in chan_names]
    if extra or missing:
        parts = []
        if extra:
            parts.append(f"column{'s' if len(extra) > 1 else ''} {_quoted(extra)} "
                         f"{'are not' if len(extra) > 1 else 'is not a'} {what}{'s' if len(extra) > 1 else ''} of "
                         f"{whose}")
        if missing:
            parts.append(f"its {what}{'s' if len(missing) > 1 else ''} {_quoted(missing)} "
                         f"{'have' if len(missing) > 1 else 'has'} no column")
        raise ValueError(f"{tab.path}: {'; '.join(parts)} (columns are matched by name to the {len(want)} {what}s "
                         f"of {whose}: {_quoted(want, 6)})")
    order = [chans[chan_names.index(lab)] for lab in want]
    return tab, _Columns(t_col, order, want)


def _check_time_options(sample_rate: Any, t0: Any, uniform_time: bool) -> None:
    """``--sample-rate``, ``--t0``, ``--uniform-time`` on their own (before any file is read)."""
    if sample_rate is None:
        return
    if isinstance(sample_rate, bool) or not (isinstance(sample_rate, (int, float)) and math.isfinite(sample_rate)
                                             and sample_rate > 0):
        raise ValueError(f"--sample-rate must be a finite number > 0 Hz, got {sample_rate!r}")
    if isinstance(t0, bool) or not isinstance(t0, (int, float)) or not math.isfinite(t0):
        raise ValueError(f"--t0 must be a finite time (s), got {t0!r}")
    if uniform_time:
        raise ValueError("--uniform-time applies to a time column; with --sample-rate the times are uniform already")


def _time_base(tab: Table, cols: _Columns, sample_rate: float | None, t0: float, *, uniform_time: bool = False,
               log: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """(times, channel values in ``cols`` order) of a table, the time base validated."""
    values = tab.data[:, cols.channels]
    if sample_rate is not None:
        _check_time_options(sample_rate, t0, uniform_time)
        times = t0 + np.arange(tab.data.shape[0], dtype=np.float64) / float(sample_rate)
        # the grid itself must pass the rule in float64 (a huge --t0 leaves no room for the steps)
        rules.validate_force_event(times, [], source=f"{tab.path}: --sample-rate {sample_rate!r} Hz with --t0 {t0!r} s")
        return times, values
    c = cols.time
    times = tab.data[:, c]
    hint = f" (column {c + 1} is the time because no --sample-rate was given)"
    if times.shape[0] < 2:
        raise ValueError(f"{tab.path}: only one sample; the sample rate cannot be derived from the time column{hint}")
    with np.errstate(over="ignore", invalid="ignore"):
        dt = np.diff(times)
    bad = np.flatnonzero(~(dt > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise ValueError(
            f"{tab.where(k, c)}: time {float(times[k])!r} s is not greater than the previous time "
            f"{float(times[k - 1])!r} s (times must be strictly increasing){hint}"
        )
    if uniform_time:
        if c != 0:
            raise ValueError(f"{tab.path}: --uniform-time needs the time in column 1 (it is column {c + 1})")
        snapped = rules.uniform_grid_from_printed_times(times, tab.first_column_decimals, source=f"{tab.path}: column 1")
        shift = float(np.max(np.abs(snapped - times)))
        if log is not None:
            log(f"{tab.path}: --uniform-time: the time column ({tab.first_column_decimals} decimals) taken as the "
                f"uniform grid {snapped[0]:.9g} s + k / {(len(times) - 1) / (snapped[-1] - snapped[0]):.9g} Hz "
                f"(largest shift {shift:.3g} s, within the printed rounding); channel values unchanged")
        times = snapped
    else:
        rate, dt_mean = rules.measure_rate(times, source=str(tab.path))
        try:
            rules.validate_force_event(times, [], source=str(tab.path))
        except ValueError as exc:
            dev = np.abs(dt - dt_mean)
            k = int(np.argmax(dev)) + 1
            need = math.ceil(math.log10(rate / rules.TIME_TOLERANCE) - 1e-9)
            what = str(exc).split(": ", 1)[1].split("; the tolerance")[0]
            raise ValueError(
                f"{tab.where(k, c)}: {what}, more than the tolerance {rules.TIME_TOLERANCE:.0e} of dt (the nodes' "
                f"time_tolerance): print the times with at least {need} decimals, or pass --uniform-time if "
                "they are uniform times rounded in print, or drop the time column and give --sample-rate; nothing is "
                "resampled"
            ) from None
    return times, values


def _check_input_values(tab: Table, cols: _Columns, times: np.ndarray, values: np.ndarray) -> None:
    """The force-bag rule's value check on the channels as read, naming the file, line and column."""
    problem = rules.value_problem(times, values, cols.names)
    if problem is not None:
        i, j = rules.first_value_violation(values)
        raise ValueError(f"{tab.where(i, cols.channels[j])}: {problem}")


def _match_phi_columns(phi: np.ndarray, names: list[str] | None, lv_model: Any, where: str) -> np.ndarray:
    """The columns of a ``--phi-force`` matrix in the LV's mode order: by the CSV header's names when it has one."""
    if names is None or lv_model is None:
        return phi
    labels = list(lv_model.mode_labels)
    extra = [n for n in names if n not in labels]
    missing = [lab for lab in labels if lab not in names]
    if extra or missing:
        parts = ([f"column(s) {_quoted(extra)} are not modes of launch vehicle {lv_model.name}"] if extra else []) + \
                ([f"its mode(s) {_quoted(missing)} have no column"] if missing else [])
        raise ValueError(f"{where}: {'; '.join(parts)} (the header of a phi_force CSV names the modes: matched by "
                         "name to the LV's mode labels)")
    return phi[:, [names.index(lab) for lab in labels]]


def make_bag(
    output: str | os.PathLike,
    *,
    forces: str | os.PathLike | None = None,
    phi_force: str | os.PathLike | None = None,
    modal: str | os.PathLike | None = None,
    sample_rate: float | None = None,
    t0: float = 0.0,
    block_size: int = DEFAULT_BLOCK_SIZE,
    source: str | None = None,
    description: str | None = None,
    overwrite: bool = False,
    lv: str | os.PathLike | None = None,
    uniform_time: bool = False,
    log: Any = None,
    columns: Sequence[str] | str | None = None,
) -> Path:
    """Validate input files and write a force bag (``gmss make-bag``; the messages name its options).

    Parameters
    ----------
    output : path-like
        Bag directory to create.
    forces : path-like, optional
        Physical forces ``F_J`` (N), CSV or ``.npy``; requires ``phi_force``.  Columns are matched by name to the
        launch vehicle's forcing DOF labels (module docstring).
    phi_force : path-like, optional
        ``Phi_Jl`` (n_J, L): the launch-vehicle model file (``.yaml``), or a matrix (CSV, ``.npy`` or ``.npz``
        with key ``phi_force``) together with ``lv``, its rows the LV's forcing DOFs in the model's order.
    modal : path-like, optional
        Modal forces ``F_l`` (N) directly, CSV or ``.npy`` (exclusive with ``forces``).
    sample_rate : float, optional
        Hz; if given the files have no time column and ``t = t0 + k/sample_rate``.
    t0 : float
        Time of the first sample (s) when ``sample_rate`` is given.
    block_size : int
        Samples per bag message.
    source, description : str, optional
        Stored in the event metadata (``source`` defaults to the input file name).
    overwrite : bool
        Replace an existing bag (only a bag directory: see :func:`gmss_ros.io.bag.check_replaceable_bag`).
    lv : path-like, optional
        Launch-vehicle model file: names the channels (forcing DOFs, modes) the columns are matched to.
    uniform_time : bool
        Take a printed time column as the rounding of a uniform grid (refused if it is farther off than its
        printed precision explains); logged through ``log`` and stored in the metadata.
    log : callable, optional
        ``log(str)`` for notes (the ``uniform_time`` snap).
    columns : sequence of str or ``"model-order"``, optional
        Names of the columns of a file without a header row (every column, like a header row), or
        ``"model-order"``: the channels are the LV's forcing DOFs / modes in the model's order (after the time
        column when there is one).

    Returns
    -------
    pathlib.Path
        The bag directory.

    Raises
    ------
    ValueError
        Invalid combination of arguments or invalid file contents (the message
        names file, line, column and problem).
    FileNotFoundError, FileExistsError
        Missing input / existing output without ``overwrite``.
    """
    if (forces is None) == (modal is None):
        raise ValueError("give exactly one of --forces (physical forces F_J, with --phi-force) or --modal (modal "
                         "forces F_l)")
    if not str(os.fspath(output)).strip():
        raise ValueError("output: the bag path is empty; name the bag directory to create")
    if isinstance(block_size, bool) or not isinstance(block_size, (int, np.integer)) or block_size < 1:
        raise ValueError(f"--block-size must be an integer >= 1 (samples per message), got {block_size!r}")
    if isinstance(columns, str):
        columns = parse_columns(columns)
    _check_time_options(sample_rate, t0, uniform_time)
    out_abs = Path(os.path.abspath(output))
    if (out_abs.exists() or out_abs.is_symlink()) and not overwrite:
        raise FileExistsError(f"{output} exists already (--overwrite replaces it, if it is a bag)")
    meta: dict[str, Any] = {"created_by": "gmss_ros.io.make_bag"}
    lv_model = None
    if lv is not None:
        if phi_force is not None and Path(phi_force).suffix.lower() in (".yaml", ".yml"):
            raise ValueError(f"give the launch-vehicle model once: --phi-force {phi_force} is a model file already "
                             f"(drop --lv {lv})")
        from gmss_ros.io.models import load_launch_vehicle

        lv_model = load_launch_vehicle(lv)
    why = "(the coupling node requires the LV model's mode labels): give --lv LV.yaml, the launch-vehicle model"
    with np.errstate(all="ignore"):  # nothing printed as a numpy warning: every value is checked by the rule
        if forces is not None:
            if phi_force is None:
                raise ValueError("--forces given without --phi-force (needed to compute the modal forces "
                                 "F_l = Phi_lJ F_J)")
            tab = load_table(forces, "--forces file")
            phi, phi_names, phi_lv = _load_phi_force(phi_force)
            if phi_lv is not None:
                lv_model = phi_lv
            if lv_model is None:
                if phi_names is None:
                    raise ValueError(f"{phi_force}: a bare matrix has no mode labels to name the modal channels {why} "
                                     "the matrix belongs to, or that model file as --phi-force")
                raise ValueError(f"{tab.path}: the force columns are matched by name to the launch vehicle's forcing "
                                 f"DOF labels, and no launch-vehicle model names them: give the model file as "
                                 f"--phi-force LV.yaml, or --lv LV.yaml with the matrix {phi_force}")
            forcing = list(lv_model.force_labels or []) if lv_model.phi_force is not None else []
            if not forcing:
                raise ValueError(f"{lv}: launch vehicle {lv_model.name} has no 'forcing' labels (the forcing DOFs the "
                                 f"rows of {phi_force} are): the force columns cannot be matched by name")
            if phi.shape[0] != len(forcing):
                raise ValueError(f"{phi_force}: {phi.shape[0]} row(s), but launch vehicle {lv_model.name} has "
                                 f"{len(forcing)} forcing DOFs ({_quoted(forcing, 6)}): a phi_force matrix has one row "
                                 "per forcing DOF, in the model's order")
            if phi.shape[1] != lv_model.n_modes:
                raise ValueError(f"{phi_force}: {phi.shape[1]} column(s) (modes), but launch vehicle {lv_model.name} "
                                 f"({lv}) has {lv_model.n_modes} modes")
            phi = _match_phi_columns(phi, phi_names if phi_lv is None else None, lv_model, str(phi_force))
            whose = f"launch vehicle {lv_model.name}"
            tab, cols = _resolve_columns(tab, forcing, what="forcing DOF", whose=whose, sample_rate=sample_rate,
                                         columns=columns)
            times, f_j = _time_base(tab, cols, sample_rate, t0, uniform_time=uniform_time, log=log)
            _check_input_values(tab, cols, times, f_j)
            q = f_j @ phi
            mod_names = list(lv_model.mode_labels)
            problem = rules.value_problem(times, q, mod_names)
            if problem is not None:
                i, _ = rules.first_value_violation(q)
                raise ValueError(f"{tab.where(i)}: the modal force F_l = Phi_lJ F_J of these forces (with {phi_force})"
                                 f" breaks the force-bag rule: {problem}")
            meta["input"] = {"forces": str(forces), "phi_force": str(phi_force)}
            meta["source"] = source if source is not None else Path(forces).name
            physical, phys = f_j, list(cols.names)
            where = str(phi_force)
        else:
            if phi_force is not None:
                raise ValueError("--phi-force is only used with --forces (modal forces are given directly)")
            tab = load_table(modal, "--modal file")
            labels = list(lv_model.mode_labels) if lv_model is not None else None
            whose = f"launch vehicle {lv_model.name}" if lv_model is not None else "the launch vehicle"
            tab, cols = _resolve_columns(tab, labels, what="mode", whose=whose, sample_rate=sample_rate,
                                         columns=columns)
            times, q = _time_base(tab, cols, sample_rate, t0, uniform_time=uniform_time, log=log)
            _check_input_values(tab, cols, times, q)
            mod_names = list(cols.names)
            meta["input"] = {"modal": str(modal)}
            meta["source"] = source if source is not None else Path(modal).name
            physical, phys = None, None
            where = str(tab.path)
    if lv is not None:
        meta["input"]["launch_vehicle"] = str(lv)
    if columns is not None:
        meta["input"]["columns"] = columns if isinstance(columns, str) else list(columns)
    if uniform_time:
        meta["time_base"] = "time column snapped to its uniform grid (--uniform-time)"
    # the one rule, with the LV model when there is one: count and names of the modal channels
    rules.validate_force_event(times, mod_names, lv_model, source=where)
    if description is not None:
        meta["description"] = description
    return write_force_bag(
        output,
        times,
        q,
        modal_channels=mod_names,
        physical_force=physical,
        physical_channels=phys,
        block_size=block_size,
        metadata=meta,
        overwrite=overwrite,
    )
