"""coupling and bounds kept configured across tests: :class:`ManagedPipeline` (the ``gmss_nodes`` fixture).

The node processes start ``autostart:=false``; a :class:`gmss_ros.supervisor.Supervisor` configures and activates
them once.  Each :meth:`ManagedPipeline.run` is a fresh run on the same processes (deactivate, activate: the
models and the integrator are kept), so a module of 20 stand tests pays one start-up and one configure, not 20.
:meth:`ManagedPipeline.reconfigure` changes parameters the nodes fix at configure (another model) through
cleanup, ``SetParameters`` and configure, still without a restart.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

from gmss_ros.testing._ros import RosEnv
from gmss_ros.testing.pipeline import GmssPipeline, Summary

__all__ = ["ManagedPipeline"]

_NODES = ("coupling", "bounds")


def _rules(params: Mapping[str, Any] | Sequence[str] | None) -> list[str]:
    if params is None:
        return []
    if isinstance(params, Mapping):
        return [f"{k}:={v}" for k, v in params.items()]
    return list(params)


class ManagedPipeline(GmssPipeline):
    """A :class:`GmssPipeline` whose coupling and bounds are managed nodes driven by :attr:`supervisor`.

    Parameters as :class:`GmssPipeline`.  Attributes: ``supervisor`` (after :meth:`start_nodes`), ``runs`` (runs
    played so far).
    """

    def __init__(self, env: RosEnv, log_dir: str | os.PathLike, params: str | os.PathLike | None = None,
                 **kwargs: Any) -> None:
        super().__init__(env, log_dir, params, **kwargs)
        self.supervisor = None
        self.runs = 0

    def _matched(self, timeout: float) -> None:
        n = len(self.diagnostics.messages)

        def matched() -> bool:
            for m in self.diagnostics.messages[n:]:
                for st in m.status:
                    if st.name == "bounds: inputs":
                        kv = {k.key: k.value for k in st.values}
                        if kv.get("response_publishers", "0") not in ("0", ""):
                            return True
            return False

        assert self.env.spin_until(matched, timeout), f"coupling and bounds not matched:\n{self.logs()}"

    def start_nodes(self, *, coupling: Mapping[str, Any] | Sequence[str] | None = None,
                    bounds: Mapping[str, Any] | Sequence[str] | None = None, wait: str | None = "matched",
                    timeout: float = 60.0) -> tuple[Any, Any]:
        """Start coupling and bounds unconfigured, configure and activate both (``AssertionError`` with the node's
        reason when a transition fails), wait until they are matched."""
        from gmss_ros.supervisor import Supervisor

        c, b = super().start_nodes(coupling=[*_rules(coupling), "autostart:=false"],
                                   bounds=[*_rules(bounds), "autostart:=false"], wait=None)
        self.supervisor = Supervisor(self.env.probe, lambda pred, t: self.env.spin_until(pred, t))
        left = self.supervisor.wait_state(_NODES, "unconfigured", timeout)
        assert not left, f"{left} did not answer get_state within {timeout:g} s:\n{self.logs()}"
        self.supervisor.change_all("configure", timeout=timeout)
        self.supervisor.change_all("activate", timeout=timeout)
        if wait == "matched":
            self._matched(timeout)
        return c, b

    def new_run(self, timeout: float = 60.0) -> None:
        """End the current run (deactivate: its end state stays as published) and start a fresh one (activate)."""
        self.supervisor.change_all("deactivate", timeout=timeout)
        self.supervisor.change_all("activate", timeout=timeout)
        self._matched(timeout)

    def run(self, bag: str | os.PathLike, rate: float = 0.0, *, timeout: float = 120.0, **params: Any) -> Summary:
        """Play ``bag`` in a fresh run (:meth:`new_run` after the first) and return its end-of-bag summary (the
        player has exited when this returns: the next run sees nothing of it)."""
        if self.runs:
            self.new_run(timeout)
        player = self.play(bag, rate, name=f"player_{self.runs + 1}", timeout=timeout, **params)
        summary = self.final(timeout)
        assert self.env.spin_until(lambda: not player.running, timeout), player.log()
        assert player.returncode == 0, player.log()
        self.runs += 1
        return summary

    def reconfigure(self, *, coupling: Mapping[str, str] | None = None, bounds: Mapping[str, str] | None = None,
                    timeout: float = 60.0) -> None:
        """New values of parameters fixed at configure (string parameters: ``spacecraft``, ``method``, ...):
        deactivate, cleanup, ``SetParameters``, configure, activate -- the same processes."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        self.supervisor.change_all("deactivate", timeout=timeout)
        self.supervisor.change_all("cleanup", timeout=timeout)
        for node, values in (("coupling", coupling or {}), ("bounds", bounds or {})):
            if not values:
                continue
            req = SetParameters.Request(parameters=[
                Parameter(name=k, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(v)))
                for k, v in values.items()])
            res = self.env.call(SetParameters, f"/{node}/set_parameters", req, timeout=timeout)
            bad = [r.reason for r in res.results if not r.successful]
            assert not bad, f"{node}: {bad}"
        self.supervisor.change_all("configure", timeout=timeout)
        self.supervisor.change_all("activate", timeout=timeout)
        self._matched(timeout)

    def stop(self, *args: Any, **kwargs: Any) -> dict[str, int]:
        if self.supervisor is not None:
            self.supervisor.close()
            self.supervisor = None
        return super().stop(*args, **kwargs)
