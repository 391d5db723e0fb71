"""The managed (lifecycle) side of the coupling and bounds nodes: one base class, :class:`ManagedNode`.

A :class:`ManagedNode` is an ``rclpy.lifecycle.LifecycleNode`` (the standard ``lifecycle_msgs`` services
``~/change_state``, ``~/get_state``, ... and the ``~/transition_event`` topic) whose transitions call four hooks of
the node:

* ``configure``: :meth:`ManagedNode.setup` -- parameters read and validated, models loaded and checked, the heavy
  numerics built.  Bad input (``ValueError``/``OSError``, e.g. :class:`~gmss_ros.nodes.params.NodeConfigError`)
  makes the transition fail with the node's one-line reason: logged, published latched on
  ``~/transition_failure`` (:data:`FAILURE_TOPIC`, ``std_msgs/String``), the node stays ``unconfigured`` and
  :meth:`ManagedNode.release` drops what was half-built;
* ``activate``: :meth:`ManagedNode.start` -- the publishers, subscriptions and timers of a run are created;
* ``deactivate``: :meth:`ManagedNode.stop` -- the run ends (the node says how), its endpoints are destroyed;
* ``cleanup``: :meth:`ManagedNode.release` -- the models are dropped; the node can be configured again, with
  other parameters.  ``shutdown`` from any state stops and releases what is there.

Parameters: every parameter of the node's table (:mod:`gmss_ros.nodes.params`) is declared at construction; those
the table marks read-only can be changed (``ros2 param set``, ``SetParameters``) only while the node is
``unconfigured`` and take effect at the next ``configure``.  ``autostart`` (default true) runs configure and
activate at start-up (:meth:`ManagedNode.autostart`): a failing configure then raises its reason (the process
reports it in one line and exits 2, as a plain node would); with ``autostart:=false`` the node waits ``unconfigured`` for a
supervisor (``gmss stand``, ``ros2 lifecycle set``).

The state names and the transition bookkeeping are :class:`Lifecycle`'s (ROS-free).
"""
from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from std_msgs.msg import String

from gmss_ros.nodes._common import declare_parameters
from gmss_ros.nodes.launch import ShutdownRequest, rcl_error, run_node
from gmss_ros.nodes.params import NodeConfigError, NodeInfo
from gmss_ros.nodes.topics import TRANSITION_FAILURE, latched_qos

__all__ = ["FAILURE_TOPIC", "STATES", "Lifecycle", "ManagedNode", "parameter_values", "run_managed"]

#: Latched topic (relative to the node) carrying the reason of the last failed transition.
FAILURE_TOPIC = TRANSITION_FAILURE
#: The primary states of a managed node (lifecycle_msgs/msg/State labels).
STATES = ("unconfigured", "inactive", "active", "finalized")

_SUCCESS, _FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class Lifecycle:
    """The node's primary state as its transitions leave it, and the reason of the last failure (ROS-free).

    Attributes
    ----------
    state : str
        One of :data:`STATES`.
    failure : str
        The one-line reason of the last failed transition ('' after a success).
    runs : int
        Activations so far.
    """

    def __init__(self) -> None:
        self.state = "unconfigured"
        self.failure = ""
        self.runs = 0

    def done(self, transition: str) -> None:
        """A transition succeeded: the state it leads to."""
        self.failure = ""
        self.state = {"configure": "inactive", "activate": "active", "deactivate": "inactive",
                      "cleanup": "unconfigured", "shutdown": "finalized"}[transition]
        if transition == "activate":
            self.runs += 1

    def failed(self, transition: str, reason: str) -> str:
        """A transition failed (the state is unchanged; a failed configure leaves ``unconfigured``): the line."""
        self.failure = " ".join(str(reason).split()) or f"{transition} failed"
        return self.failure

    def may_change(self, read_only: bool) -> bool:
        """Can a parameter be changed now (a read-only one only while ``unconfigured``)?"""
        return not read_only or self.state == "unconfigured"


def parameter_values(node: Any, info: NodeInfo) -> dict[str, Any]:
    """The current values of every parameter of ``info`` (``[]`` for an unset ``string[]``)."""
    out: dict[str, Any] = {}
    for p in info.parameters:
        try:
            value = node.get_parameter(p.name).value
        except ParameterUninitializedException:
            value = None
        out[p.name] = [str(v) for v in (value or []) if str(v)] if p.string_array else value
    return out


class ManagedNode(LifecycleNode):
    """A lifecycle node whose transitions call :meth:`setup`, :meth:`start`, :meth:`stop`, :meth:`release`.

    Parameters
    ----------
    node_name : str
    info : NodeInfo
        The node's parameter table (declared here, all of it).
    args : sequence of str, optional
        The process command line (``--params-file`` directories for relative model paths).
    **kwargs
        Passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``, ``parameter_overrides``).

    Raises
    ------
    NodeConfigError, rclpy.exceptions.ParameterException
        An override the node cannot declare (unknown name, wrong type, out of range): a supervisor could not fix it.
    """

    def __init__(self, node_name: str, info: NodeInfo, *, args: Sequence[str] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.info, self.args = info, args
        self.lifecycle = Lifecycle()
        self.autostarting = False
        self.unexpected: Exception | None = None  # the last transition's exception that was not bad input
        declare_parameters(self, info, read_only=False)  # read-only ones are guarded by the lifecycle below
        self._read_only = {p.name for p in info.parameters if p.read_only}
        self.add_on_set_parameters_callback(self._guard_parameters)
        self._pub_failure = self.create_publisher(String, FAILURE_TOPIC, latched_qos())
        self._run_entities: list[Any] = []
        self._guard_change_state()

    def _guard_change_state(self) -> None:
        """A ``ChangeState`` request by an id not valid in the current state: refused (``success`` false, one
        warning), not an ``RCLError`` out of rclpy's service callback that would end the process."""
        service = self._service_change_state  # (rclpy's lifecycle service; its callback raises for such an id)
        inner, error = service.callback, rcl_error()

        def change_state(request, response):
            try:
                return inner(request, response)
            except error:
                self.get_logger().warning(f"transition {request.transition.id or request.transition.label!r} "
                                          f"refused: not valid in state {self.lifecycle.state}")
                response.success = False
                return response

        service.callback = change_state

    def run_entity(self, entity: Any) -> Any:
        """Register a publisher, subscription or timer of the run (destroyed by :meth:`end_entities`); return it."""
        self._run_entities.append(entity)
        return entity

    def live(self, callback: Any) -> Any:
        """``callback`` called only while the node is active: a message or a tick the executor queued before a
        deactivate (its endpoint destroyed since) is dropped.  The signature is kept (rclpy reads it)."""
        def run(*args: Any) -> Any:
            if self.lifecycle.state == "active":
                return callback(*args)
            return None

        run.__signature__ = inspect.signature(callback)
        return run

    def end_entities(self) -> None:
        """Destroy the run's publishers, subscriptions and timers (:meth:`run_entity`), newest first."""
        while self._run_entities:
            e = self._run_entities.pop()
            kind = type(e).__name__
            if kind == "Timer":
                e.cancel()
                self.destroy_timer(e)
            elif kind == "Subscription":
                self.destroy_subscription(e)
            else:
                self.destroy_publisher(e)

    # ------------------------------------------------------------------ the hooks (the node's)

    def setup(self, prm: dict[str, Any]) -> None:
        """``configure``: build everything heavy from the parameters ``prm``; raise ``ValueError`` on bad input."""

    def start(self) -> None:
        """``activate``: create the run's endpoints and timers."""

    def stop(self, why: str) -> None:
        """``deactivate`` (or ``shutdown`` while active): end the run (``why``), destroy its endpoints."""

    def release(self) -> None:
        """``cleanup`` (or ``shutdown``, or a failed ``configure``): drop the models; safe to call twice."""

    # ------------------------------------------------------------------ the transitions

    def _guard_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name in self._read_only and not self.lifecycle.may_change(True):
                return SetParametersResult(successful=False, reason=(
                    f"{p.name} can be changed only while {self.get_name()} is unconfigured (it is "
                    f"{self.lifecycle.state}: deactivate and clean it up first)"))
        return SetParametersResult(successful=True)

    def _fail(self, transition: str, reason: str) -> TransitionCallbackReturn:
        line = self.lifecycle.failed(transition, reason)
        if not self.autostarting:  # (at autostart the process reports it, once)
            self.get_logger().error(f"{transition} failed: {line}")
        self._pub_failure.publish(String(data=line))
        return _FAILURE

    def _unexpected_failure(self, transition: str, exc: Exception) -> TransitionCallbackReturn:
        """An exception that is not bad input (a missing module, a bug): kept for :meth:`autostart` to raise, and
        reported with its type -- rclpy would swallow it and say nothing of it."""
        self.unexpected = exc
        return self._fail(transition, f"unexpected {type(exc).__name__}: {exc}")

    def on_configure(self, state) -> TransitionCallbackReturn:
        self.unexpected = None
        try:
            self.setup(parameter_values(self, self.info))
        except (ValueError, OSError) as exc:
            self.release()
            return self._fail("configure", str(exc))
        except Exception as exc:  # noqa: BLE001 - reported, see _unexpected_failure
            self.release()
            return self._unexpected_failure("configure", exc)
        self.lifecycle.done("configure")
        return _SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        try:
            self.start()
        except (ValueError, OSError) as exc:
            self.end_entities()
            return self._fail("activate", str(exc))
        except Exception as exc:  # noqa: BLE001
            self.end_entities()
            return self._unexpected_failure("activate", exc)
        self.lifecycle.done("activate")
        return super().on_activate(state)

    def _ending(self, transition: str, *steps: Any) -> TransitionCallbackReturn:
        """Run the ``steps`` of an ending transition; an exception is logged with its type and sends the node
        through error processing (:meth:`on_error`: released, ``unconfigured``) instead of rclpy's silent ERROR."""
        try:
            for step in steps:
                step()
        except Exception as exc:  # noqa: BLE001
            self.lifecycle.failed(transition, f"unexpected {type(exc).__name__}: {exc}")
            self.get_logger().error(f"{transition} failed: {self.lifecycle.failure}")
            self._pub_failure.publish(String(data=self.lifecycle.failure))
            return TransitionCallbackReturn.ERROR
        self.lifecycle.done(transition)
        return _SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        ret = self._ending("deactivate", lambda: self.stop("deactivated"))
        return super().on_deactivate(state) if ret == _SUCCESS else ret

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        return self._ending("cleanup", self.release)

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        active = self.lifecycle.state == "active"
        return self._ending("shutdown", lambda: self.stop("shut down") if active else None, self.release)

    def on_error(self, state) -> TransitionCallbackReturn:
        """After an unexpected exception in a transition: the run's endpoints and the models released, back to
        ``unconfigured`` (logged in one line)."""
        self.get_logger().error(f"error processing after a transition from {state.label}: models released")
        try:
            self.end_entities()
            self.release()
        except Exception as exc:  # noqa: BLE001 - released as far as it goes
            self.get_logger().error(f"releasing failed: {type(exc).__name__}: {exc}")
        self.lifecycle.state = "unconfigured"
        return _SUCCESS

    def destroy_node(self) -> None:
        """The process ends (a signal): the run's endpoints and the models released, then the node destroyed
        (no end state is published: the stream was cut, not ended; a ``shutdown`` transition publishes it)."""
        self.end_entities()
        if self.lifecycle.state != "finalized":
            self.release()
        super().destroy_node()


    def autostart(self) -> None:
        """With the ``autostart`` parameter: configure and activate now (the end of the node's constructor).

        Raises
        ------
        NodeConfigError
            ``configure`` (or ``activate``) failed on bad input: its one-line reason (not logged: the process logs
            it); the node is destroyed.  An unexpected exception (a missing module) is raised as it came.
        """
        if not self.get_parameter("autostart").value:
            self.get_logger().info("autostart is false: unconfigured, waiting for a lifecycle transition")
            return
        self.autostarting = True
        try:
            for name, trigger in (("configure", self.trigger_configure), ("activate", self.trigger_activate)):
                if trigger() != _SUCCESS:
                    reason = self.lifecycle.failure or f"{name} failed"
                    self.destroy_node()
                    if self.unexpected is not None:  # not bad input: what a plain node's start-up raised
                        raise self.unexpected
                    raise NodeConfigError(reason)
        finally:
            self.autostarting = False


def run_managed(node_class: type, name: str, argv: list[str], shutdown: ShutdownRequest | None = None) -> int:
    """Run a managed node as a process (:func:`~gmss_ros.nodes.launch.run_node`) until a signal or until a
    ``shutdown`` transition finalized it (exit 0)."""
    return run_node(lambda ctx: node_class(context=ctx, args=argv), name=name, args=argv, shutdown=shutdown,
                    done=lambda node: node.lifecycle.state == "finalized")
