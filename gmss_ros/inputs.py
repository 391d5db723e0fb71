"""The inputs of an offline analysis: model files and a force record -> models, forces, where they came from.

``gmss table1``, ``gmss report``, ``gmss frequencies`` and every campaign case start here:
:func:`load_models` (a ROS 2 parameters file, or a spacecraft and a launch-vehicle model file,
checked against each other by :func:`gmss_ros.io.models.check_interfaces`) and
:func:`load_inputs` (those models plus a force bag, or the event the parameters file names),
which applies the force-bag rule (:func:`gmss_ros.io.force_bag_rules.validate_force_event`)
against the models' launch vehicle and checks that a bag's ``/lv/modal_force`` is
``Phi_lJ F_J`` of its ``/lv/force`` (:func:`check_bag_forces`).  The result, :class:`Inputs`,
is what :func:`gmss_ros.report.run_analysis` takes.

Arguments are paths; every problem is an :class:`InputError` (a ``ValueError``) naming the
file or field and what is wrong.  The messages name the ``gmss`` options the keyword
arguments stand for (``--params``, ``--sc``/``--lv``, ``--bag``), as the commands show them.
Standard library at import (numpy and the model readers are imported when used).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gmss_ros._paths import EXAMPLE_PARAMS, SOURCE_ROOT, shipped_bag

__all__ = ["InputError", "OptionError", "BagMismatch", "Models", "Inputs", "FORCE_CONSISTENCY_RTOL",
           "DEFAULT_PARAMS", "display_path", "existing_file", "default_params", "load_models", "read_bag",
           "check_bag_forces", "event_modal_force", "load_inputs", "load_event_inputs", "run_bag"]

#: The parameters file used when none is given (``config/galileo.yaml``, the shipped example).
DEFAULT_PARAMS = EXAMPLE_PARAMS
#: Largest difference between a bag's /lv/modal_force and Phi_lJ F_J of its /lv/force, relative to the largest
#: |Phi_lJ F_J|: round-off of the product (two BLAS kernels, any summation order) is ~1e-15.
FORCE_CONSISTENCY_RTOL = 1e-9


class InputError(ValueError):
    """A model file, parameters file, bag or event that is missing or wrong (the message names it)."""


class OptionError(InputError):
    """Inputs that do not go together (a parameters file and model files, a spacecraft without its LV)."""


class BagMismatch(InputError):
    """A force bag that is not for these models (channels, forcing DOFs or its modal forces)."""


def display_path(p: Path | str) -> str:
    """Path relative to the working directory when shorter (for messages and titles)."""
    p = Path(p)
    try:
        rel = os.path.relpath(p)
        return rel if len(rel) < len(str(p)) else str(p)
    except ValueError:
        return str(p)


def existing_file(value: str | Path, what: str, hint: str) -> Path:
    """A user-given file; a relative name that is not here is also looked up in ``config/``.

    Raises
    ------
    InputError
        ``<path>: <what> not found (<hint>)`` or ``<path>: <what> is not a file``.
    """
    from gmss_ros.io.models import resolve_model_path

    p = Path(value).expanduser()
    if p.is_file():
        return p
    if p.exists():
        raise InputError(f"{p}: {what} is not a file")
    alt = resolve_model_path(value)
    if not p.is_absolute() and alt.is_file():
        return alt
    raise InputError(f"{p}: {what} not found ({hint})")


def default_params() -> Path:
    """``config/galileo.yaml`` of the source tree or an installed share directory."""
    from gmss_ros.io.models import resolve_model_path

    p = resolve_model_path(DEFAULT_PARAMS)
    if p.is_file():
        return p
    raise InputError(f"{p}: default parameters file not found (give --params or --sc/--lv)")


@dataclass
class Models:
    """The spacecraft and launch vehicle of an analysis, with the files they came from.

    Attributes
    ----------
    spacecraft, launch_vehicle
        :class:`~gmss_ros.dynamics.Spacecraft`, :class:`~gmss_ros.dynamics.LaunchVehicle`.
    event : tuple or None
        ``(times, force, channels)`` of the event the parameters file names, else None.
    files : dict
        Role (``parameters``, ``spacecraft``, ``launch_vehicle``, ``event``) -> path as displayed.
    description : str
        The parameters file, or ``<sc file> + <lv file>``.
    explicit : bool
        The models were given (not the default parameters file).
    sources : dict
        Role -> the path as resolved (to recognise the shipped example).
    """

    spacecraft: Any
    launch_vehicle: Any
    event: Any
    files: dict
    description: str
    explicit: bool
    sources: dict = field(default_factory=dict)


@dataclass
class Inputs:
    """Models and force record of an offline run, with where they came from."""

    sc: Any
    lv: Any
    times: Any
    modal_force: Any
    modal_channels: list | None
    physical_force: Any
    physical_channels: list | None
    source: str
    model_files: dict = field(default_factory=dict)
    models: str = ""
    notes: list = field(default_factory=list)
    #: the shipped Galileo example (its models and its bag or event): only then are the paper's columns shown
    example: bool = False


def load_models(*, params: str | Path | None = None, sc: str | Path | None = None,
                lv: str | Path | None = None) -> Models:
    """The models of ``params`` (a ROS 2 parameters file), of ``sc`` + ``lv``, or of ``config/galileo.yaml``.

    Raises
    ------
    OptionError
        ``params`` with ``sc``/``lv``, or one of ``sc``/``lv`` without the other.
    InputError
        A file that is missing, or models whose interfaces differ (ValueErrors of the model readers
        name the file and field).
    """
    from gmss_ros.io import models as mio

    if params and (sc or lv):
        raise OptionError("--params and --sc/--lv are alternatives: give one of them")
    if bool(sc) != bool(lv):
        raise OptionError("--sc and --lv go together (or use --params P for a parameters file naming both)")
    if sc:
        sp = existing_file(sc, "spacecraft model file", "a YAML file with kind: spacecraft")
        lp = existing_file(lv, "launch-vehicle model file", "a YAML file with kind: launch_vehicle")
        sc_model = mio.load_spacecraft(sp)
        lv_model = mio.load_launch_vehicle(lp)
        try:
            mio.check_interfaces(sc_model, lv_model, sc_source=display_path(sp), lv_source=display_path(lp))
        except ValueError as exc:
            raise InputError(str(exc)) from None
        files = {"spacecraft": display_path(sp), "launch_vehicle": display_path(lp)}
        return Models(sc_model, lv_model, None, files, f"{display_path(sp)} + {display_path(lp)}", True,
                      {"spacecraft": sp, "launch_vehicle": lp})
    explicit = bool(params)
    pp = (existing_file(params, "parameters file", "a ROS 2 parameters file naming spacecraft, launch_vehicle "
                        "and optionally event, e.g. config/galileo.yaml") if explicit else default_params())
    ms = mio.load_model_set(pp)
    files = {"parameters": display_path(pp), **{k: display_path(v) for k, v in ms.files.items()}}
    return Models(ms.spacecraft, ms.launch_vehicle, ms.event, files, display_path(pp), explicit,
                  {"parameters": pp, **ms.files})


def read_bag(path: str | Path) -> Any:
    """:func:`gmss_ros.io.bag.read_force_bag`, with a missing bag named as such."""
    from gmss_ros.io.bag import read_force_bag

    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: bag not found (expected a rosbag2 bag directory or .mcap file with "
                         "/lv/modal_force; make one with 'gmss make-bag')")
    return read_force_bag(path)


def event_modal_force(lv: Any, times: Any, force: Any, channels: Any, *, source: str) -> Any:
    """F_l = Phi_lJ F_J of an event's physical forces, both checked by the force-bag rule's values first.

    Raises
    ------
    ValueError
        ``<source>: force: ...`` / ``<source>: modal force ...`` (non-finite, ``|value| > VALUE_LIMIT``).
    """
    import numpy as np

    from gmss_ros.io.force_bag_rules import check_values

    check_values(times, force, list(channels), source=f"{source}: force")
    with np.errstate(all="ignore"):  # checked just below: no numpy warning reaches the user
        modal = lv.modal_force_from(force)
    check_values(times, modal, list(lv.mode_labels), source=f"{source}: modal force F_l = Phi_lJ F_J")
    return modal


def check_bag_forces(b: Any, lv: Any, source: str) -> None:
    """A bag's modal forces are Phi_lJ F_J of its physical forces, with the channels matched by name to the LV's
    forcing DOFs (a bag made by positional column mapping, e.g. by make-bag before columns were matched by name,
    carries other modal forces than its /lv/force says: refused, never analysed).

    Raises
    ------
    BagMismatch
        Naming the mode, time and difference (relative to :data:`FORCE_CONSISTENCY_RTOL`).
    """
    import numpy as np

    if b.physical_force is None or lv.phi_force is None or not lv.force_labels:
        return
    names = list(b.physical_channels or [])
    if sorted(names) != sorted(lv.force_labels) or len(names) != len(set(names)):
        return  # not this LV's forcing DOFs by name: nothing to check against (the modal channels were checked)
    with np.errstate(all="ignore"):  # both are finite and <= VALUE_LIMIT (the reader checked)
        expected = b.physical_force[:, [names.index(lab) for lab in lv.force_labels]] @ lv.phi_force
        scale = float(np.max(np.abs(expected))) if expected.size else 0.0
        diff = np.abs(b.modal_force - expected)
    worst = float(np.max(diff)) if diff.size else 0.0
    if worst > FORCE_CONSISTENCY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
        rel = f"{worst / scale:.2g} x the largest |Phi_lJ F_J|" if scale else "Phi_lJ F_J is 0"
        raise BagMismatch(f"{source}: /lv/modal_force is not Phi_lJ F_J of the bag's /lv/force (forcing DOFs "
                          f"{', '.join(names)} matched by name): mode {lv.mode_labels[j]} at t={float(b.times[i]):.9g} "
                          f"s differs by {worst:.3g} N ({rel}); the bag was made for another phi_force or with its "
                          "columns mapped by position: remake it with 'gmss make-bag'")


def _same_files(a: Any, b: Any) -> bool:
    try:
        return a is not None and b is not None and Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def _shipped_models() -> dict:
    """Resolved paths of the shipped example's files (parameters, models, event), or {} when not installed."""
    from gmss_ros.io.models import load_model_set

    try:
        pp = default_params()
        return {"parameters": pp.resolve(), **{k: Path(v).resolve() for k, v in load_model_set(pp).files.items()}}
    except (ValueError, OSError):
        return {}


def _is_example(sources: dict, bag: Any) -> bool:
    """Are the inputs the shipped example: its spacecraft and LV files, and its bag (or its event)?"""
    ref = _shipped_models()
    if not ref or not all(_same_files(sources.get(k), ref.get(k)) for k in ("spacecraft", "launch_vehicle")):
        return False
    if bag is not None:
        return any(_same_files(bag, shipped_bag(installed_first=f)) for f in (False, True))
    return _same_files(sources.get("event"), ref.get("event"))


def load_inputs(*, params: str | Path | None = None, sc: str | Path | None = None, lv: str | Path | None = None,
                bag: str | Path | None = None) -> Inputs:
    """Models (:func:`load_models`) and their force record.

    Forces: ``bag``; else the event of an explicit parameters file; else, with no model
    argument at all, the shipped bag (or, if it is not installed, the event of ``config/galileo.yaml``).

    Raises
    ------
    InputError
        A missing bag or record (checked before the models are loaded); :class:`OptionError`,
        :class:`BagMismatch` (a bag for other models, by the force-bag rule or its modal forces).
    """
    import numpy as np

    if bag is not None and not Path(bag).exists():
        read_bag(bag)  # fails fast, before the models are loaded
    m = load_models(params=params, sc=sc, lv=lv)
    sc_model, lv_model, files, models = m.spacecraft, m.launch_vehicle, m.files, m.description
    notes = []
    if bag is None and not m.explicit:
        bag = shipped_bag()
        if bag is None and m.event is None:
            raise InputError("the shipped example bag bags/galileo_liftoff is not installed: give --bag B")
    if bag is not None:
        b = read_bag(bag)
        if b.integrity_notice:
            notes.append(b.integrity_notice)
        # the one rule of a valid force event (gmss_ros.io.force_bag_rules), against these models' LV
        from gmss_ros.io.force_bag_rules import validate_force_event

        where = f"{b.path} (for {lv_model.name}, {files.get('launch_vehicle', models)})"
        try:
            validate_force_event(b.times, b.channels, lv_model, source=where)
        except ValueError as exc:
            raise BagMismatch(f"{exc}: the bag was made for other models (give them with --params or "
                              "--sc/--lv)") from None
        check_bag_forces(b, lv_model, where)
        dur = float(b.times[-1] - b.times[0])
        src = f"{display_path(b.path)} ({b.n_samples} samples, {dur:.6g} s at {b.sample_rate:.6g} Hz)"
        return Inputs(sc_model, lv_model, b.times, b.modal_force, list(b.channels), b.physical_force,
                      None if b.physical_channels is None else list(b.physical_channels), src,
                      {**files, "force_bag": display_path(b.path)}, models, notes,
                      example=_is_example(m.sources, b.path))
    if m.event is None:
        what = "the models from --sc/--lv carry" if "parameters" not in files else f"{files['parameters']} names"
        raise InputError(f"no force record: {what} no event; give --bag B (a force bag, see 'gmss make-bag')")
    times, force, channels = m.event
    modal = event_modal_force(lv_model, times, force, channels, source=f"event {files.get('event', '?')}")
    dt = (times[-1] - times[0]) / (times.size - 1)
    src = f"event {files.get('event', '?')} ({times.size} samples, {times[-1] - times[0]:.6g} s at {1 / dt:.6g} Hz)"
    return Inputs(sc_model, lv_model, np.asarray(times), modal, None, force, list(channels), src, files, models,
                  notes, example=_is_example(m.sources, None))


def load_event_inputs(sc: str | Path, lv: str | Path, event: str | Path) -> Inputs:
    """A spacecraft and a launch-vehicle model file with an event file (``kind: event``): a campaign's event case.

    Raises
    ------
    InputError
        The event's channels are not the LV's forcing DOFs (same labels, same order); the readers' and the
        force-bag rule's ValueErrors name the file and field.
    """
    import numpy as np

    from gmss_ros.io import models as mio

    sc_model = mio.load_spacecraft(sc)
    lv_model = mio.load_launch_vehicle(lv)
    mio.check_interfaces(sc_model, lv_model, sc_source=str(sc), lv_source=str(lv))
    times, force, channels = mio.load_event(event)
    if lv_model.force_labels and tuple(channels) != tuple(lv_model.force_labels):
        raise InputError(f"{event}: field 'channels': {list(channels)} are not the forcing DOFs of "
                         f"{lv} {list(lv_model.force_labels)} (same labels, same order required)")
    modal = event_modal_force(lv_model, times, force, channels, source=f"event {event}")
    return Inputs(sc_model, lv_model, np.asarray(times), modal, None, force, list(channels), f"event {event}",
                  {"event": str(event)})


def run_bag(run_path: str | Path, info: dict) -> Path:
    """The input force bag that a ``gmss demo`` run directory's ``run.json`` (``info``) names.

    Raises
    ------
    InputError
        ``run.json`` has no ``bag`` field, or the bag is not found (relative to the run directory, the
        working directory or the source checkout).
    """
    run_path = Path(run_path)
    info_path = run_path / "run.json"
    bag = info.get("bag")
    if not isinstance(bag, str) or not bag:
        raise InputError(f"{info_path}: missing field 'bag' (the input force bag of the run)")
    cands = [Path(bag)] if Path(bag).is_absolute() else [run_path / bag, Path(bag), SOURCE_ROOT / bag]
    for c in cands:
        if c.exists():
            return c
    raise InputError(f"{info_path}: field 'bag': {bag} not found (looked in {', '.join(map(str, cands))})")
