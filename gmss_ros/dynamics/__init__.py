"""ROS-free structural-dynamics core of gmss_ros (numpy/scipy, numba kernels).

Substructures (:class:`Spacecraft`, :class:`LaunchVehicle`), coupling and removal
(:func:`couple`, Eqs. 10-13), exact streaming integration and data recovery
(Eqs. 10, 11, 28, 30, 33), the GMSS bounds (Eqs. 14-34: :func:`gmss_bounds`,
:class:`GMSSMonitor`, :func:`table1`) and the shock response spectrum (:func:`srs`).
Equation numbers refer to the GMSS paper in
``shared/reference/gmss-indeterminate-interface.txt``.  The names below are the
public API (README, DEVELOPERS.md "Core API"); the building blocks (mode pairs of
:mod:`.gmss_pair`, base-drive peaks of :mod:`.basedrive`, ...) are imported from
their modules.
"""
from .bounds import G0, GMSSBounds, LVAloneStatistics, gmss_bounds
from .coupling import CoupledSystem, couple
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneResponse, lv_alone_response
from .monitor import GMSSMonitor, Row, run_record
from .options import BoundOptions
from .recovery import StreamingIntegrator, TransientResult
from .spacecraft import Spacecraft
from .srs import SRSPeaks, SRSStream, srs
from .table1 import Table1, table1

# not part of the API, still importable here for existing callers (tests, bench, examples)
from .bounds import relative_displacement_bound  # noqa: F401  isort: skip
from .lv_alone import initial_velocity  # noqa: F401  isort: skip
from .rigid import rigid_body_modes  # noqa: F401  isort: skip

__all__ = [
    "CoupledSystem",
    "G0",
    "BoundOptions",
    "Row",
    "run_record",
    "GMSSBounds",
    "GMSSMonitor",
    "LVAloneResponse",
    "LVAloneStatistics",
    "LaunchVehicle",
    "SRSPeaks",
    "SRSStream",
    "Spacecraft",
    "StreamingIntegrator",
    "Table1",
    "TransientResult",
    "couple",
    "gmss_bounds",
    "lv_alone_response",
    "srs",
    "table1",
]
