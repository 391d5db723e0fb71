"""The ``gmss_ros`` pytest plugin (entry point ``pytest11``): fixtures ``ros_env``, ``gmss_pipeline`` and
``gmss_nodes`` (module scope).

See :mod:`gmss_ros.testing`.  This module imports neither rclpy nor numpy: the fixtures import
them when a test uses them.
"""
from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

_PIPELINES = pytest.StashKey[list]()


def pytest_addoption(parser: pytest.Parser) -> None:
    from gmss_ros._domains import TEST_DOMAINS, TEST_DOMAINS_ENV

    parser.getgroup("gmss_ros").addoption(
        "--ros-domains", metavar="LO-HI", default=None,
        help=f"ROS domain ids the ros_env / gmss_pipeline fixtures lease from (LO-HI or one id; sets "
             f"${TEST_DOMAINS_ENV} for the session; default: ${TEST_DOMAINS_ENV}, else the exported ROS_DOMAIN_ID, "
             f"else {TEST_DOMAINS[0]}-{TEST_DOMAINS[1]})")


def pytest_configure(config: pytest.Config) -> None:
    # rclpy's type support imports lark, whose DeprecationWarnings are noise in every ROS test
    config.addinivalue_line("filterwarnings", "ignore::DeprecationWarning:lark.*")
    config.addinivalue_line("filterwarnings", "ignore:module 'sre_:DeprecationWarning")
    from gmss_ros._domains import TEST_DOMAINS_ENV, domain_range_for_tests, parse_domain_range

    try:
        option = config.getoption("ros_domains", None)
        if option:
            parse_domain_range(option, "--ros-domains")
            os.environ[TEST_DOMAINS_ENV] = option  # (node processes and xdist workers inherit it)
        domain_range_for_tests()  # a bad GMSS_TEST_DOMAINS / ROS_DOMAIN_ID is one line now, not in every test
    except ValueError as exc:
        raise pytest.UsageError(str(exc)) from None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """A failed test that used ``gmss_pipeline`` gets the end of every node's log in its report."""
    outcome = yield
    report = outcome.get_result()
    pipes = item.stash.get(_PIPELINES, None)
    if pipes and report.failed:
        for pipe in pipes:
            report.sections.append(("gmss_ros node logs", pipe.logs()))


@pytest.fixture
def ros_env() -> Iterator[Any]:
    """An isolated :class:`gmss_ros.testing.RosEnv` (own context, leased domain id) for one test."""
    from gmss_ros.testing._ros import RosEnv

    env = RosEnv()
    try:
        yield env
    finally:
        env.close()


@pytest.fixture
def gmss_pipeline(ros_env: Any, tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Any]:
    """Start the package's nodes as processes: ``gmss_pipeline(params, bag=None, *, rate=0.0, ...)``.

    Parameters of the returned callable
    -----------------------------------
    params : path
        ROS 2 parameters file naming the models (given to coupling and bounds with ``--params-file``).
    bag : path, optional
        Force bag to play once both nodes are matched (:meth:`GmssPipeline.play`, ``handshake=True``).
    rate : float
        Playback speed (0 = as fast as the nodes take it).
    coupling, bounds, player : mapping or list of ``"NAME:=VALUE"``, optional
        Extra parameters per node.
    timeout : float
        s allowed for each start-up wait.

    Returns the started :class:`gmss_ros.testing.GmssPipeline` (its node logs are in
    ``<tmp_path>/gmss_nodes``, and their ends are added to the report of a failed test); every process
    is stopped (SIGINT, then SIGTERM/SIGKILL) at the end of the test.  One pipeline per test: the nodes of a second would share the domain.
    """
    from gmss_ros.testing.pipeline import GmssPipeline

    made: list[GmssPipeline] = []
    request.node.stash[_PIPELINES] = made

    def start(params: str | os.PathLike, bag: str | os.PathLike | None = None, *, rate: float = 0.0,
              coupling: Mapping[str, Any] | Sequence[str] | None = None,
              bounds: Mapping[str, Any] | Sequence[str] | None = None,
              player: Mapping[str, Any] | None = None, timeout: float = 60.0) -> GmssPipeline:
        if made:
            raise RuntimeError("gmss_pipeline: one pipeline per test (play more bags with pipeline.play(...))")
        if not Path(params).is_file():
            raise FileNotFoundError(f"gmss_pipeline: params file {params}: not found")
        if bag is not None and not Path(bag).exists():
            raise FileNotFoundError(f"gmss_pipeline: bag {bag}: not found")
        pipe = GmssPipeline(ros_env, tmp_path / "gmss_nodes", params)
        made.append(pipe)
        pipe.start_nodes(coupling=coupling, bounds=bounds, timeout=timeout)
        if bag is not None:
            pipe.play(bag, rate, timeout=timeout, **dict(player or {}))
        return pipe

    try:
        yield start
    finally:
        for pipe in made:
            pipe.stop()


@pytest.fixture(scope="module")
def gmss_nodes(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """coupling and bounds kept configured across the tests of one module: ``gmss_nodes(params, *, coupling=None,
    bounds=None, timeout=60.0)`` returns a :class:`gmss_ros.testing.ManagedPipeline`.

    The first call starts the two nodes (managed: configured and activated once) on the module's own domain id;
    later calls with the same arguments return the same pipeline, whose ``run(bag, rate=0.0, **player)`` plays a
    bag in a fresh run (deactivate/activate) and returns its end-of-bag summary; ``reconfigure(bounds={...})``
    changes a parameter fixed at configure (cleanup, configure), ``env`` is its :class:`RosEnv`.  The processes are
    stopped after the module's last test.
    """
    from gmss_ros.testing._ros import RosEnv
    from gmss_ros.testing.managed import ManagedPipeline

    state: dict[str, Any] = {}

    def start(params: str | os.PathLike, *, coupling: Mapping[str, Any] | None = None,
              bounds: Mapping[str, Any] | None = None, timeout: float = 60.0) -> Any:
        key = (str(Path(params).resolve()), repr(coupling), repr(bounds))
        if "pipe" in state:
            if state["key"] != key:
                raise RuntimeError("gmss_nodes: one pair of nodes per module (other parameters: "
                                   "pipeline.reconfigure(...))")
            return state["pipe"]
        if not Path(params).is_file():
            raise FileNotFoundError(f"gmss_nodes: params file {params}: not found")
        state["env"] = RosEnv()
        pipe = ManagedPipeline(state["env"], tmp_path_factory.mktemp("gmss_nodes"), params)
        state["pipe"], state["key"] = pipe, key
        pipe.start_nodes(coupling=coupling, bounds=bounds, timeout=timeout)
        return pipe

    try:
        yield start
    finally:
        if "pipe" in state:
            state["pipe"].stop()
        if "env" in state:
            state["env"].close()
