"""Model loading shared by the coupling and bounds nodes (ROS-free).

Relative model paths are resolved against ``model_dir``, then the directory of each
``--params-file`` given on the command line, then the installed ``share/gmss_ros/config``
and the source tree's ``config/`` (:func:`gmss_ros._paths.find_data`).
"""
from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from gmss_ros._paths import find_data
from gmss_ros.nodes.params import NodeConfigError

__all__ = ["params_file_dirs", "load_models"]


def params_file_dirs(args: Sequence[str] | None) -> list[Path]:
    """Directories of the ``--params-file`` arguments inside ``--ros-args`` (last first).

    Parameters
    ----------
    args : sequence of str or None
        Command line (``sys.argv`` when ``None``).

    Returns
    -------
    list of pathlib.Path
    """
    argv = list(sys.argv if args is None else args)
    out: list[Path] = []
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            out.append(Path(argv[i + 1]).expanduser().resolve().parent)
        elif a.startswith("--params-file="):
            out.append(Path(a.split("=", 1)[1]).expanduser().resolve().parent)
    return out[::-1]


def _resolve(name: str, value: str, base_dirs: Sequence[Path]) -> Path:
    """Resolve a model path parameter (see the module docstring); errors name the parameter."""
    from gmss_ros.io.models import resolve_model_path

    if not value:
        raise NodeConfigError(f"parameter '{name}' is empty: give the model YAML file (e.g. via --params-file)")
    p = Path(value).expanduser()
    if p.is_absolute():
        return p
    for d in base_dirs:
        if (d / p).is_file():
            return d / p
    found = find_data("config", str(p), installed_first=True, kind="file")
    if found is not None:
        return found
    cand = resolve_model_path(p, base_dirs[0] if base_dirs else None)
    if not cand.is_file():
        tried = ", ".join(str(d / p) for d in base_dirs) or str(cand)
        raise NodeConfigError(f"parameter '{name}': model file {value!r} not found (tried {tried})")
    return cand


def load_models(spacecraft: str, launch_vehicle: str, base_dirs: Sequence[Path] = ()):
    """Load and cross-check the spacecraft and launch-vehicle models named by node parameters.

    Parameters
    ----------
    spacecraft, launch_vehicle : str
        Parameter values (paths to model YAML files).
    base_dirs : sequence of Path
        Directories tried for relative paths, in order.

    Returns
    -------
    (Spacecraft, LaunchVehicle)

    Raises
    ------
    NodeConfigError
        Missing file, invalid model (the message names file and field), model-check
        errors, or interface DOFs that differ between the two models.
    """
    from gmss_ros.io.models import launch_vehicle_interface_labels, load_launch_vehicle, load_spacecraft

    sc_path = _resolve("spacecraft", spacecraft, base_dirs)
    lv_path = _resolve("launch_vehicle", launch_vehicle, base_dirs)
    try:
        sc = load_spacecraft(sc_path)
        lv = load_launch_vehicle(lv_path)
        lv_iface = tuple(launch_vehicle_interface_labels(lv_path))
    except ValueError as exc:
        raise NodeConfigError(str(exc)) from None
    if tuple(sc.interface_labels) != lv_iface:
        raise NodeConfigError(
            f"interface DOFs differ between {sc_path} {list(sc.interface_labels)} and {lv_path} {list(lv_iface)} "
            "(same labels, same order required)"
        )
    report = sc.check()
    if not report.ok:
        raise NodeConfigError(f"{sc_path}: model check failed: {'; '.join(report.errors)}")
    return sc, lv
