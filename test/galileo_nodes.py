"""What the in-process node tests share: a short slice of the Galileo example, the end-of-bag summary of a
collector, and one event played through player -> coupling -> bounds in this process."""
from __future__ import annotations

from types import SimpleNamespace

from ros_helpers import REPO

SC_FILE, LV_FILE = REPO / "config" / "galileo_sc.yaml", REPO / "config" / "galileo_lv.yaml"
ACC = "/sc/acceleration"


def galileo_slice(i0: int = 2000, n: int = 1000) -> SimpleNamespace:
    """Galileo models and ``n`` samples (0.2 s by default) of its liftoff modal forces from sample ``i0``:
    ``sc``, ``lv``, ``t`` (from 0), ``F`` (modal forces), ``dt``, ``system`` (the coupled system)."""
    from gmss_ros.dynamics import couple
    from gmss_ros.io.models import load_model_set

    ms = load_model_set(REPO / "config" / "galileo.yaml")
    times, force, _ = ms.event
    lv, sc = ms.launch_vehicle, ms.spacecraft
    return SimpleNamespace(sc=sc, lv=lv, t=times[i0:i0 + n] - times[i0], F=force[i0:i0 + n] @ lv.phi_force,
                           dt=float(times[1] - times[0]), system=couple(lv, sc))


def model_parameters(**extra) -> list:
    """rclpy parameters naming the Galileo models, and ``extra`` ones."""
    from rclpy.parameter import Parameter

    return [Parameter("spacecraft", value=str(SC_FILE)), Parameter("launch_vehicle", value=str(LV_FILE))] + [
        Parameter(k, value=v) for k, v in extra.items()]


def final_rows(col):
    """The rows of the last end-of-bag (``final`` or ``incomplete``) summary a collector holds, or None."""
    from gmss_ros.nodes.bounds import summary_rows

    for m in reversed(col.messages):
        rows = summary_rows(m)
        if rows and rows[0]["state"] in ("final", "incomplete"):
            return rows
    return None


def play_in_process(ros_env, bag, **bounds_parameters) -> list:
    """``bag`` through a player, a coupling and a bounds node (``bounds_parameters`` added to the Galileo models) in
    this process, at rate 0 once both consumers are matched; the rows of the end-of-bag summary (loads included)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from gmss_ros.nodes._common import latched_qos
    from gmss_ros.nodes.bounds import BoundsNode, summary_rows
    from gmss_ros.nodes.coupling import CouplingNode
    from gmss_ros.nodes.player import Player

    coupling = ros_env.add(CouplingNode(context=ros_env.context, parameter_overrides=model_parameters()))
    ros_env.add(BoundsNode(context=ros_env.context, parameter_overrides=model_parameters(**bounds_parameters)))
    player = ros_env.add(
        Player(context=ros_env.context, parameter_overrides=[Parameter("bag", value=str(bag)),
                                                            Parameter("rate", value=0.0),
                                                            Parameter("start_paused", value=True)]))
    assert ros_env.spin_until(
        lambda: player._pub_modal.get_subscription_count() >= 2
        and coupling._pubs[ACC].get_subscription_count() >= 1, 10
    )
    summary = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos())
    assert ros_env.call(Trigger, "/player/resume").success
    assert ros_env.spin_until(lambda: final_rows(summary) is not None, 180), "no final summary"
    final_msg = next(m for m in reversed(summary.messages) if summary_rows(m) and summary_rows(m)[0]["state"]
                     in ("final", "incomplete"))
    return summary_rows(final_msg, None)
