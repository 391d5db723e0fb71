"""ROS-free structural-dynamics core of gmss_ros (numpy/scipy only).

Substructures (:class:`Spacecraft`, :class:`LaunchVehicle`), coupling and removal
(:func:`couple`, Eqs. 10-13), exact streaming integration and data recovery
(Eqs. 10, 11, 28, 30, 33).  Equation numbers refer to the GMSS paper in
``shared/reference/gmss-indeterminate-interface.txt``.
"""
from .basedrive import SDOFPeakTracker, sdof_peaks
from .bounds import G0, GMSSBounds, LVAloneStatistics, bounds_from_statistics, gmss_bounds, relative_displacement_bound
from .coupling import CoupledSystem, couple
from .gmss_pair import (
    MU_FLOOR,
    CoupledRoots,
    ExactPeak,
    GmssBound,
    PairParameters,
    ResponseBounds,
    coupled_roots,
    gmss_spectra,
    pair_matrices,
    pair_state_matrix,
    response_d1d2,
    rigid_principal_axes,
    exact_peak,
    gmss_bound,
    gmss_bound_eq23,
    pair_parameters,
    pair_parameters_from,
    response_bounds,
    response_eq16,
    response_exact,
)
from .launch_vehicle import LaunchVehicle
from .lv_alone import LVAloneResponse, initial_velocity, lv_alone_response
from .modelcheck import ModelCheck, check_spacecraft
from .monitor import GMSSMonitor, Row, run_record
from .options import BoundOptions
from .recovery import StreamingIntegrator, TransientResult
from .rigid import COMPONENTS, mass_properties, rigid_body_modes
from .spacecraft import Spacecraft
from .srs import SRSPeaks, SRSStream, srs, srs_coefficients
from .table1 import Table1, table1

__all__ = [
    "G0",
    "GMSSMonitor",
    "BoundOptions",
    "Row",
    "run_record",
    "LVAloneStatistics",
    "SDOFPeakTracker",
    "bounds_from_statistics",
    "GMSSBounds",
    "LVAloneResponse",
    "ModelCheck",
    "PairParameters",
    "MU_FLOOR",
    "CoupledRoots",
    "ExactPeak",
    "GmssBound",
    "ResponseBounds",
    "gmss_spectra",
    "pair_matrices",
    "pair_state_matrix",
    "response_d1d2",
    "rigid_principal_axes",
    "Table1",
    "check_spacecraft",
    "coupled_roots",
    "exact_peak",
    "gmss_bound",
    "gmss_bound_eq23",
    "gmss_bounds",
    "initial_velocity",
    "lv_alone_response",
    "pair_parameters",
    "pair_parameters_from",
    "relative_displacement_bound",
    "response_bounds",
    "response_eq16",
    "response_exact",
    "sdof_peaks",
    "srs",
    "srs_coefficients",
    "SRSPeaks",
    "SRSStream",
    "table1",
    "COMPONENTS",
    "CoupledSystem",
    "LaunchVehicle",
    "Spacecraft",
    "StreamingIntegrator",
    "TransientResult",
    "couple",
    "mass_properties",
    "rigid_body_modes",
]
