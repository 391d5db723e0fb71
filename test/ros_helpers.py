"""Test utilities for rclpy tests: the public pytest plugin's (:mod:`gmss_ros.testing`), re-exported.

The ``ros_env`` and ``gmss_pipeline`` fixtures come from the ``gmss_ros`` pytest plugin
(``pytest11`` entry point; ``test/conftest.py`` registers it when plugin autoloading is off).
This module sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_LOG_DIR=<repo>/log/ros``
for the whole test session on import (``test/conftest.py`` imports it first) and names the
checkout (``REPO``).
"""
from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", str(REPO / "log" / "ros"))
Path(os.environ["ROS_LOG_DIR"]).mkdir(parents=True, exist_ok=True)

from gmss_ros.testing._ros import (  # noqa: E402  (after the environment is set)
    DOMAIN_MAX,
    DOMAIN_MIN,
    Collector,
    DomainLease,
    RosEnv,
    inputs_matched,
)
from gmss_ros.testing.pipeline import GmssPipeline, Summary  # noqa: E402

__all__ = ["REPO", "DOMAIN_MIN", "DOMAIN_MAX", "Collector", "DomainLease", "RosEnv", "inputs_matched",
           "GmssPipeline", "Summary", "assert_rows_equal_to", "assert_no_claim", "wait_for_log", "bench_module"]


def assert_rows_equal_to(rows, ref, n) -> None:
    """``/gmss/summary`` rows equal to the offline Table 1 ``ref`` (1e-9), every one complete with ``n`` samples."""
    import pytest

    assert [r["label"] for r in rows] == [r["label"] for r in ref.rows]
    for r, want in zip(rows, ref.rows):
        assert r["force_samples"] == r["response_samples"] == str(n), r
        for k in ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g"):
            assert float(r[k]) == pytest.approx(want[k], rel=1e-9), (r["label"], k)


def assert_no_claim(rows) -> None:
    """A summary that is not the event's: not OK, no exceedance claimed, the reason given."""
    for r in rows:
        assert r["level"] == 1, r  # WARN: never OK, never an exceedance ERROR
        assert "exceeds" not in r.get("message", "") and r["reason"], r


def wait_for_log(log: Path, text: str, proc, timeout: float) -> None:
    """Wait until the file ``log`` of the running process ``proc`` (a ``subprocess.Popen``) contains ``text``; fail
    with the log when the process ends first or ``timeout`` s pass."""
    import time

    deadline = time.monotonic() + timeout
    while text not in log.read_text() and time.monotonic() < deadline:
        assert proc.poll() is None, log.read_text()
        time.sleep(0.1)
    assert text in log.read_text(), log.read_text()


def bench_module(name: str):
    """The module ``bench/<name>.py``, loaded from its file (the bench scripts import their siblings by name)."""
    import importlib.util

    path = REPO / "bench" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
