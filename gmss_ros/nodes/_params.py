"""Former home of the parameter tables: re-exports :mod:`gmss_ros.nodes.params`."""
from gmss_ros.nodes.params import (  # noqa: F401
    BOUNDS,
    COUPLING,
    FILE_ONLY,
    NODES,
    PLAYER,
    RCLPY_PARAMETERS,
    known_names,
)
