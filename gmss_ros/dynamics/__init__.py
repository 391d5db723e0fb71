"""ROS-free structural-dynamics core of gmss_ros (numpy/scipy only).

Substructures (:class:`Spacecraft`, :class:`LaunchVehicle`), coupling and removal
(:func:`couple`, Eqs. 10-13), exact streaming integration and data recovery
(Eqs. 10, 11, 28, 30, 33).  Equation numbers refer to the GMSS paper in
``shared/reference/gmss-indeterminate-interface.txt``.
"""
from .coupling import CoupledSystem, couple
from .launch_vehicle import LaunchVehicle
from .recovery import StreamingIntegrator, TransientResult
from .rigid import COMPONENTS, mass_properties, rigid_body_modes
from .spacecraft import Spacecraft

__all__ = [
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
