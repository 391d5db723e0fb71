"""pytest support for stand set-ups: an isolated ROS context and domain, the nodes as processes, the summary.

Installed with the package as the pytest plugin ``gmss_ros`` (``pytest11`` entry point,
:mod:`gmss_ros.testing.plugin`), which gives every test these fixtures:

``ros_env``
    :class:`RosEnv`: its own ``rclpy.Context`` on a ROS domain id leased exclusively on this
    machine (from the pytest option ``--ros-domains LO-HI``, else ``$GMSS_TEST_DOMAINS``, else an
    exported ``ROS_DOMAIN_ID`` alone, else 120..229), ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``;
    ``collector(topic)``,
    ``spin_until(predicate)``, ``call(srv_type, name)``, ``subprocess_env()``.
``gmss_pipeline``
    ``gmss_pipeline(params, bag=None, *, rate=0.0, coupling=None, bounds=None, player=None)``
    starts coupling and bounds as processes with the params file, waits until they are
    matched, plays ``bag`` (if given) once both nodes are listening, and returns the
    :class:`GmssPipeline` (``final()``: the first end state the bounds node publishes, ``summaries()``,
    ``errors()``, ``play()``, node logs);
    every process is stopped cleanly at the end of the test.
``gmss_nodes`` (module scope)
    ``gmss_nodes(params, *, coupling=None, bounds=None)`` starts coupling and bounds once per test module as
    managed nodes (configured once) and returns the :class:`ManagedPipeline`: ``run(bag, rate=0.0)`` plays a bag in
    a fresh run (deactivate/activate, no restart) and returns its end-of-bag :class:`Summary`;
    ``reconfigure(bounds={"spacecraft": ...})`` loads other models in the same processes.

A user's test::

    from gmss_ros.testing import OK

    def test_my_event(gmss_pipeline):
        summary = gmss_pipeline("config/my_stand.yaml", "bags/my_event").final()
        assert summary.state == "final"
        assert summary.worst_level == OK

Importing this package is cheap (its names load on first use), so the plugin costs nothing
in test runs that do not use it.
"""
from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "RosEnv", "Collector", "DomainLease", "DOMAIN_MIN", "DOMAIN_MAX", "isolate_environment", "inputs_matched",
    "GmssPipeline", "Summary", "Level", "OK", "WARN", "ERROR", "STALE", "END_STATES", "example_params",
    "example_bag", "NodeProcess", "ManagedPipeline",
]

_WHERE = {
    **{n: "gmss_ros.testing._ros" for n in ("RosEnv", "Collector", "DomainLease", "DOMAIN_MIN", "DOMAIN_MAX",
                                           "isolate_environment", "inputs_matched")},
    **{n: "gmss_ros.testing.pipeline" for n in ("GmssPipeline", "Summary", "Level", "OK", "WARN", "ERROR", "STALE",
                                               "END_STATES", "example_params", "example_bag")},
    "NodeProcess": "gmss_ros.process",
    "ManagedPipeline": "gmss_ros.testing.managed",
}


def __getattr__(name: str) -> Any:
    try:
        module = _WHERE[name]
    except KeyError:
        raise AttributeError(f"module 'gmss_ros.testing' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
