"""Former home of the node launcher and the parameter-table types: re-exports :mod:`gmss_ros.nodes.launch` and
:mod:`gmss_ros.nodes.params` (``gmss_ros.nodes._startup:<node>`` console-script targets of older installs)."""
from gmss_ros.nodes.launch import (  # noqa: F401
    NodeConfigError,
    ShutdownRequest,
    bounds,
    check_ros_args,
    coupling,
    launch,
    load_params_file,
    override_names,
    parameter_names,
    player,
    ros_arg_sections,
    wants_help,
)
from gmss_ros.nodes.params import NodeInfo, ParamSpec, format_help, format_markdown  # noqa: F401
from gmss_ros.nodes.launch import load_params_file as _load_params_file  # noqa: F401 - the former names
from gmss_ros.nodes.launch import parameter_names as _flatten  # noqa: F401
