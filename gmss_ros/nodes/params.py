"""The nodes' parameter tables: the types (:class:`ParamSpec`, :class:`NodeInfo`) and one table per node.

Each node declares exactly the parameters of its table (:func:`gmss_ros.nodes._common.declare_parameters`);
``--help`` (:func:`format_help`) and ``docs/nodes.md`` (:func:`format_markdown`, ``tools/gen_node_docs.py``) are
generated from the same tables, and :func:`known_names` -- the union of the three tables, rclpy's own parameters
and :data:`FILE_ONLY` -- is what a ``/**`` section of a parameters file shared by the nodes may contain.  Standard
library only (``--help`` and the parameter checks run before rclpy and numpy are imported).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gmss_ros._paths import default_bag
from gmss_ros.nodes import topics as T

__all__ = ["NodeConfigError", "ParamSpec", "NodeInfo", "format_help", "format_markdown", "PLAYER", "COUPLING", "BOUNDS", "NODES", "FILE_ONLY", "RCLPY_PARAMETERS", "known_names"]


class NodeConfigError(ValueError):
    """Bad node input (parameters, files): reported as one log line, exit code 2."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter a node declares.

    Parameters
    ----------
    name : str
    default : bool, int, float, str, list or callable
        Default value; its type fixes the parameter type (an ``int`` makes an integer
        parameter).  A callable is evaluated when the parameter is declared (e.g. a
        path found at run time); ``shown`` is then what ``--help`` prints.
    description : str
        Meaning, with the unit.
    read_only : bool
        Refuse changes after start-up.
    min_value, max_value : number, optional
        Inclusive range (both or neither).
    step : number
        Range step (0 = continuous).
    constraints : str
        Free-text ``additional_constraints``.
    string_array : bool
        A ``string[]`` parameter whose default is ``[]`` (rclpy cannot infer the type of ``[]``).
    shown : str
        Default as printed by ``--help`` (default: the value).
    """

    name: str
    default: Any
    description: str
    read_only: bool = True
    min_value: float | int | None = None
    max_value: float | int | None = None
    step: float | int = 0
    constraints: str = ""
    string_array: bool = False
    shown: str = ""

    @property
    def type_name(self) -> str:
        """ROS parameter type as ``--help`` prints it (``double``, ``string[]``, ...)."""
        if self.string_array:
            return "string[]"
        d = self.default
        if callable(d):
            return "string"
        if isinstance(d, list):
            inner = {bool: "bool", int: "integer", float: "double", str: "string"}.get(type(d[0]), "?") if d else "?"
            return f"{inner}[]"
        return {bool: "bool", int: "integer", float: "double", str: "string"}.get(type(d), type(d).__name__)

    def default_text(self) -> str:
        """The default as ``--help`` prints it."""
        if self.shown:
            return self.shown
        d = self.default
        if isinstance(d, bool):
            return "true" if d else "false"
        if isinstance(d, float):
            return f"{d:g}"
        if isinstance(d, str):
            return repr(d) if d == "" else d
        if isinstance(d, list):
            return "[" + ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in d) + "]"
        return str(d)

    def range_text(self) -> str:
        """``[lo, hi]`` or ``""``."""
        if self.min_value is None:
            return ""
        hi = "inf" if self.max_value is not None and self.max_value >= 1e9 else f"{self.max_value:g}"
        return f" [{self.min_value:g}, {hi}]"


@dataclass(frozen=True)
class NodeInfo:
    """What ``--help`` says about a node, and the parameters it declares.

    Parameters
    ----------
    name : str
        Executable and default node name.
    summary : str
        First line of ``--help`` (what the node does).
    details : str
        A few more lines (exit codes, services, ...).
    topics : tuple of (str, str, str, str)
        ``(direction, topic, type, meaning)``, direction ``pub``/``sub``/``srv``.
    parameters : tuple of ParamSpec
        Every parameter the node declares (the node declares exactly these).
    example : str
        A command line.
    """

    name: str
    summary: str
    details: str
    topics: tuple[tuple[str, str, str, str], ...]
    parameters: tuple[ParamSpec, ...]
    example: str = ""

    def names(self) -> list[str]:
        """Names of the declared parameters, in table order."""
        return [p.name for p in self.parameters]


def format_help(info: NodeInfo) -> str:
    """The ``--help`` text of a node, generated from its :class:`NodeInfo`."""
    out = [info.summary, ""]
    if info.details:
        out += [info.details, ""]
    out += [f"usage: {info.name} [-h] [--ros-args [-p NAME:=VALUE]... [--params-file FILE]...]", ""]
    out.append("topics:")
    w = max(len(t[1]) for t in info.topics)
    tw = max(len(t[2]) for t in info.topics)
    for direction, topic, typ, text in info.topics:
        out.append(f"  {direction:<3} {topic:<{w}}  {typ:<{tw}}  {text}")
    out += ["", "parameters (type, default; ro = read-only after start-up; unknown names are rejected):"]
    nw = max(len(p.name) for p in info.parameters)
    yw = max(len(p.type_name) for p in info.parameters)
    dw = min(24, max(len(p.default_text()) for p in info.parameters))
    for p in info.parameters:
        ro = "ro" if p.read_only else "  "
        out.append(f"  {p.name:<{nw}}  {p.type_name:<{yw}}  {p.default_text():<{dw}}  {ro}  {p.description}"
                   f"{p.range_text()}")
    out.append("  (and rclpy's own: use_sim_time, start_type_description_service)")
    if info.example:
        out += ["", f"example: {info.example}"]
    return "\n".join(out)


def format_markdown(info: NodeInfo) -> str:
    """The node's topics and parameters as Markdown tables (``docs/nodes.md``), from its :class:`NodeInfo`.

    The same table generates ``--help`` (:func:`format_help`) and the node declares exactly its
    parameters, so the documentation cannot drift from the code (``tools/gen_node_docs.py``
    writes the file; a test checks it is current).
    """
    def cell(text: str) -> str:
        return " ".join(str(text).split()).replace("|", "\\|")

    out = [f"## {info.name}", "", cell(info.summary), ""]
    if info.details:
        out += [cell(info.details), ""]
    out += ["| | topic | type | content |", "|---|---|---|---|"]
    out += [f"| {d} | `{t}` | {cell(typ)} | {cell(text)} |" for d, t, typ, text in info.topics]
    out += ["", "| parameter | type | default | meaning |", "|---|---|---|---|"]
    for prm in info.parameters:
        extra = ([f"range {prm.range_text().strip()}"] if prm.range_text() else []) + \
            ([] if prm.read_only else ["changeable at run time"])
        more = f" ({'; '.join(extra)})" if extra else ""
        out.append(f"| `{prm.name}` | {prm.type_name} | `{cell(prm.default_text())}` | {cell(prm.description)}{more} |")
    if info.example:
        out += ["", f"Example: `{info.example}`"]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- the tables

_MAX = 1e9  # upper bound of the open-ended ranges


PLAYER = NodeInfo(
    name="player",
    summary=f"Player node: replays {T.MODAL_FORCE} (and {T.FORCE}) from a force bag, every sample exactly once.",
    details="Services ~/pause, ~/resume, ~/step (std_srvs/Trigger). Exit 0 at the end of the bag (never with\n"
            "loop) or on SIGINT/SIGTERM, 2 on bad input (bag, parameters, params file), 3 when nobody subscribed\n"
            "within wait_timeout, 1 on an unexpected error.",
    topics=(
        ("pub", T.MODAL_FORCE, "Float64MultiArray", "LV modal force blocks, N"),
        ("pub", T.FORCE, "Float64MultiArray", "physical force blocks (when the bag has them), N"),
        ("pub", T.EVENT_INFO, "String (JSON)", "sample rate, channels, units, playback window, event id; latched"),
        ("pub", T.STATUS, "String (JSON)", "state waiting/playing/paused/done, counts; latched"),
        ("pub", T.CLOCK, "rosgraph_msgs/Clock", "bag time, with publish_clock"),
    ),
    parameters=(
        ParamSpec("bag", default_bag, "Force bag to play: rosbag2 directory or .mcap file",
                  shown="shipped galileo_liftoff"),
        ParamSpec("rate", 1.0, "Playback speed factor (1 = real time); 0 = as fast as the subscribers take it",
                  read_only=False, min_value=0.0, max_value=_MAX),
        ParamSpec("start_offset", 0.0, "Start this many s after the first sample", min_value=0.0, max_value=_MAX),
        ParamSpec("duration", 0.0, "Play this many s of the bag (0 = to the end)", min_value=0.0, max_value=_MAX),
        ParamSpec("loop", False, "Restart at the end of the bag instead of exiting"),
        ParamSpec("delay", 0.0, "Wait this many s (wall clock) before the first block", min_value=0.0, max_value=_MAX),
        ParamSpec("publish_clock", False, f"Publish rosgraph_msgs/Clock on {T.CLOCK} (bag log time) for use_sim_time nodes"),
        ParamSpec("start_paused", False, "Start paused (use ~/resume or ~/step)"),
        ParamSpec("wait_for_subscribers", [T.MODAL_FORCE],
                  "Topics that must each have a matched subscription before playback starts; 'topic:N' = N "
                  "subscriptions; ['none'] = play without waiting",
                  constraints="entries 'topic' or 'topic:N' with N >= 1, or the single entry 'none'",
                  string_array=True),
        ParamSpec("wait_timeout", 60.0, "Give up (exit code 3, nothing published) when wait_for_subscribers is not "
                  "met after this many s (0 = wait forever)", min_value=0.0, max_value=_MAX),
        ParamSpec("block_size", 0, "Samples per published block (0 = the blocks recorded in the bag)",
                  min_value=0, max_value=10**9),
    ),
    example="player --ros-args -p bag:=bags/galileo_liftoff -p rate:=1.0",
)

#: The models and the stream checks: the same parameters, with the same meaning, in coupling and bounds.
_MODELS_AND_STREAM = (
    ParamSpec("spacecraft", "", "Spacecraft model YAML file"),
    ParamSpec("launch_vehicle", "", "Launch-vehicle model YAML file"),
    ParamSpec("model_dir", "", "Base directory of relative model paths (default: the params file's)"),
    ParamSpec("dt", 0.0, f"Sample interval of {T.MODAL_FORCE}, s (0 = from {T.EVENT_INFO} or the first block)",
              min_value=0.0, max_value=_MAX),
    ParamSpec("time_tolerance", 1e-3, "Allowed sample-time deviation from t_prev + dt, as a fraction of dt",
              min_value=0.0, max_value=0.5),
    ParamSpec("check_channel_names", True, "Require the input channel names to equal the LV mode labels"),
)

#: The managed-node parameter of coupling and bounds (gmss_ros.nodes.managed).
_LIFECYCLE = (
    ParamSpec("autostart", True, "Configure and activate at start-up (a failing configure: one line, exit 2); false = "
                                 "start unconfigured and wait for lifecycle transitions from a supervisor"),
)

#: What --help says of a managed node's transitions.
_MANAGED = ("Managed (lifecycle) node: lifecycle_msgs services ~/change_state, ~/get_state, ... and\n"
            "~/transition_event; configure loads the models (a failure: the reason on ~/transition_failure, the\n"
            "node stays unconfigured), activate starts the data flow, deactivate ends the run, cleanup releases the\n"
            "models; ro parameters can be changed while unconfigured.")

COUPLING = NodeInfo(
    name="coupling",
    summary="Coupling node: LV modal forces in, coupled spacecraft responses out (Eqs. 10-12, 30, 11, 33).",
    details="Relative model paths: against model_dir, each --params-file's directory, config/ and the installed\n"
            "share/gmss_ros/config. Bad blocks and time gaps are reported on /diagnostics. Exit 0 on\n"
            "SIGINT/SIGTERM, 2 on bad models, parameters or params file (nothing published).\n" + _MANAGED,
    topics=(
        ("sub", T.MODAL_FORCE, "Float64MultiArray", "LV modal force blocks, N"),
        ("sub", T.EVENT_INFO, "String (JSON)", "sample rate (latched)"),
        ("pub", T.ACCELERATION, "Float64MultiArray", "SC absolute accelerations (Eq. 30), m/s^2"),
        ("pub", T.INTERFACE_FORCE, "Float64MultiArray", "interface forces (Eq. 11), N"),
        ("pub", T.MEMBER_LOAD, "Float64MultiArray", "member loads (Eq. 33), when the model has them"),
        ("pub", T.DIAGNOSTICS, "DiagnosticArray", "stream health, periodically and on events"),
        ("pub", T.TRANSITION_FAILURE, "String", "reason of the last failed transition; latched"),
    ),
    parameters=(
        *_MODELS_AND_STREAM,
        ParamSpec("diagnostics_period", 1.0, "Period of the /diagnostics status, s", min_value=0.01, max_value=3600.0),
        ParamSpec("cache_dir", "auto", "Directory of the cached modal decomposition (warm start; keyed by a hash of "
                                       "the coupled matrices, checked before use): auto = $XDG_CACHE_HOME/gmss_ros "
                                       "(~/.cache/gmss_ros), '' = no cache"),
        *_LIFECYCLE,
    ),
    example="coupling --ros-args --params-file config/galileo.yaml",
)

BOUNDS = NodeInfo(
    name="bounds",
    summary="Bounds node: running GMSS bounds, SRS envelopes and the Table-1 summary of a load event.",
    details="At the player's end-of-bag marker it publishes the final summary (= gmss table1 on the same bag).\n"
            "Deactivate mid-bag: the summary ends incomplete (no_data: nothing came), never final.\n"
            "Exit 0 on SIGINT/SIGTERM, 2 on bad models, options or params file (nothing published).\n" + _MANAGED,
    topics=(
        ("sub", T.MODAL_FORCE, "Float64MultiArray", "LV modal force blocks, N"),
        ("sub", T.ACCELERATION, "Float64MultiArray", "coupled SC accelerations, m/s^2"),
        ("sub", T.INTERFACE_FORCE, "Float64MultiArray", "coupled interface forces (Eq. 11), N"),
        ("sub", T.MEMBER_LOAD, "Float64MultiArray", "coupled member loads (Eq. 33), N / N m, with members"),
        ("sub", T.STATUS, "String (JSON)", "end-of-bag marker (latched)"),
        ("sub", T.EVENT_INFO, "String (JSON)", "sample rate (latched)"),
        ("pub", T.SUMMARY, "DiagnosticArray", "Table 1, one status per DOF, then per interface DOF and "
                                                    "member (loads, N / N m); latched"),
        ("pub", T.BOUNDS, "Float64MultiArray", "transient, Eq. 31, Eq. 32 per output DOF, m/s^2; latched"),
        ("pub", T.ENVELOPE, "Float64MultiArray", "running SRS envelopes, m/s^2; latched"),
        ("pub", T.DIAGNOSTICS, "DiagnosticArray", "the summary and stream health"),
        ("pub", T.TRANSITION_FAILURE, "String", "reason of the last failed transition; latched"),
    ),
    parameters=(
        *_MODELS_AND_STREAM,
        ParamSpec("tunings", [0.0, 0.05, -0.05], "Relative SC frequency shifts enveloped by the bounds"),
        ParamSpec("method", "eq22", "GMSS pair bound (see gmss_ros.dynamics.bounds)"),
        ParamSpec("weights", "calibrated", "Modal weights W_sl (Eq. 25)"),
        ParamSpec("interface", "lv_alone", "Interface acceleration bound (Eq. 26/27)"),
        ParamSpec("payload", "unloaded", "LV-alone configuration: unloaded | interface_mass | rigid (the SC as the rigid body of its m_ii, Eq. 7)"),
        ParamSpec("bound_rule", "eq31", "Design bound: eq31 | eq32 | max | min"),
        ParamSpec("coverage", 0.0, "Calibrated design values: 0.95 | 0.99 (factor x bound per output class, from the "
                  "validation campaign; the level compares the transient with them) | 0 = off"),
        ParamSpec("dofs", [], "Summary DOF labels (default every n<node>_d1..3)", string_array=True),
        ParamSpec("design_limit_g", 0.0, "Design limit load, g (0 = none): a transient above it is ERROR",
                  read_only=False, min_value=0.0, max_value=_MAX),
        ParamSpec("publish_rate", 2.0, "Publication rate of the running results, Hz", min_value=0.01, max_value=1000.0),
        ParamSpec("srs_q", 10.0, "SRS amplification factor Q", min_value=0.51, max_value=1000.0),
        ParamSpec("srs_f_min", 0.5, "Lowest SRS frequency, Hz (below the lowest coupled mode)", min_value=1e-6, max_value=_MAX),
        ParamSpec("srs_f_max", 500.0, "Highest SRS frequency, Hz", min_value=1e-6, max_value=_MAX),
        ParamSpec("srs_points_per_octave", 6, "SRS frequencies per octave (0 = no envelope)", min_value=0, max_value=96),
        ParamSpec("srs_intersample", False, "Exact inter-sample SRS peaks (slower)"),
        ParamSpec("final_timeout", 10.0, "Wait for missing samples after the end of the bag, s (then the summary "
                  "is 'incomplete', or 'no_data' when nothing arrived)", read_only=False, min_value=0.0,
                  max_value=_MAX),
        ParamSpec("stall_timeout", 5.0, "Report 'stalled' after this many s without data before the end of the bag "
                  "(player stopped or killed); after it, a pass with rejected blocks ends 'incomplete' this long "
                  "after its last block", read_only=False, min_value=0.1, max_value=_MAX),
        ParamSpec("threads", 0, "Threads of the GMSS force side (base-drive kernels); 0 = auto: the cores this "
                  "process may run on (os.sched_getaffinity) when the grid has >= 50,000 oscillators (tunings x SC "
                  "x LV modes), else 1", min_value=0, max_value=256),
        ParamSpec("lag_limit", 0.5, "Report 'lagging' (WARN on /diagnostics, reason and notes of the summary) when "
                  "a received block waits longer than this for the monitor, s; cleared below half of it",
                  read_only=False, min_value=0.01, max_value=_MAX),
        *_LIFECYCLE,
    ),
    example="bounds --ros-args --params-file config/galileo.yaml -p design_limit_g:=3.0",
)

NODES: dict[str, NodeInfo] = {n.name: n for n in (PLAYER, COUPLING, BOUNDS)}

#: Keys a shared (``/**``) section of a gmss_ros parameters file may carry although no node declares them:
#: ``event`` names the force event that ``gmss table1 --params`` reads (config/galileo.yaml).
FILE_ONLY: tuple[str, ...] = ("event",)

#: Parameters rclpy declares on every node itself.
RCLPY_PARAMETERS: tuple[str, ...] = ("use_sim_time", "start_type_description_service")


def known_names() -> set[str]:
    """Every parameter name of the package: the three tables, :data:`FILE_ONLY` and rclpy's own."""
    names = {p.name for info in NODES.values() for p in info.parameters}
    return names | set(FILE_ONLY) | set(RCLPY_PARAMETERS)
