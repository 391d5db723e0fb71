"""Where the package data is: ``config/`` (models), ``bags/`` (the example bag), ``gmss_ros/data/``.

One lookup for the source checkout (``config/``, ``bags/`` beside the ``gmss_ros``
package), the venv/prefix install (``<sys.prefix>/share/gmss_ros``) and colcon/ament
installs (``<prefix>/share/gmss_ros`` for every prefix in ``AMENT_PREFIX_PATH``); the
files of ``gmss_ros/data/`` (Fast DDS profiles, the Foxglove layout, the validation
summary) are installed inside the package itself (:func:`package_data`).
Standard library only (``gmss_ros.dynamics`` imports it).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["DATA_DIR", "EXAMPLE_BAG", "EXAMPLE_PARAMS", "SOURCE_ROOT", "default_bag", "find_data", "package_data", "share_dirs",
           "shipped_bag"]

#: Root of the source checkout (holds ``config/`` and ``bags/``).
SOURCE_ROOT = Path(__file__).resolve().parents[1]
#: The package's own data files (``gmss_ros/data``, setup.py's ``package_data``).
DATA_DIR = Path(__file__).resolve().parent / "data"
#: Name of the shipped example force bag in ``bags/``.
EXAMPLE_BAG = "galileo_liftoff"
#: The shipped example's ROS 2 parameters file in ``config/`` (naming its models and event).
EXAMPLE_PARAMS = "galileo.yaml"


def share_dirs(*, installed_first: bool = False) -> list[Path]:
    """Candidate roots of the package data, in lookup order.

    Parameters
    ----------
    installed_first : bool
        Put the installed share directories before the source checkout (default:
        the source checkout first).

    Returns
    -------
    list of Path
        The source checkout, ``<sys.prefix>/share/gmss_ros``, then
        ``<prefix>/share/gmss_ros`` for each ``AMENT_PREFIX_PATH`` entry.
    """
    installed = [Path(sys.prefix) / "share" / "gmss_ros"]
    for pre in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if pre:
            installed.append(Path(pre) / "share" / "gmss_ros")
    return [*installed, SOURCE_ROOT] if installed_first else [SOURCE_ROOT, *installed]


def find_data(*parts: str, installed_first: bool = False, kind: str = "any") -> Path | None:
    """The first ``root / parts`` that exists under :func:`share_dirs`, or None.

    Parameters
    ----------
    *parts : str
        Path below a data root, e.g. ``"config", "galileo.yaml"``.
    installed_first : bool
        See :func:`share_dirs`.
    kind : {"any", "file", "dir"}
        What must exist.
    """
    test = {"any": Path.exists, "file": Path.is_file, "dir": Path.is_dir}[kind]
    for root in share_dirs(installed_first=installed_first):
        cand = root.joinpath(*parts)
        if test(cand):
            return cand
    return None


def shipped_bag(*, installed_first: bool = False) -> Path | None:
    """The shipped example force bag ``bags/galileo_liftoff`` (a directory or ``.mcap``), or None."""
    for root in share_dirs(installed_first=installed_first):
        bags = root / "bags"
        for cand in (bags / EXAMPLE_BAG, bags / f"{EXAMPLE_BAG}.mcap", bags / EXAMPLE_BAG / f"{EXAMPLE_BAG}.mcap"):
            if cand.exists():
                return cand
    return None


def default_bag() -> str:
    """The player's default bag: the shipped example bag, installed share directories first, else the source
    checkout's ``bags/galileo_liftoff`` (returned even when missing, so that the error names it)."""
    bag = shipped_bag(installed_first=True)
    return str(bag if bag is not None else SOURCE_ROOT / "bags" / EXAMPLE_BAG)


def package_data(name: str) -> Path:
    """``gmss_ros/data/<name>`` of this installation (the file need not exist)."""
    return DATA_DIR / name
