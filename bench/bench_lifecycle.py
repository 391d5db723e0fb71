#!/usr/bin/env python3
"""Time per additional stand run: lifecycle transitions of the managed nodes vs a fresh start of the processes.

For one parameters file (default the paper's ``config/galileo.yaml``; ``--params out/cla/cla.yaml`` for the CLA-size
case of ``tools/make_cla_case.py``), each measured until coupling and bounds are up again *and matched* (the bounds
node's ``bounds: inputs`` status counts coupling's ``/sc/acceleration``: what a stand waits for before it plays;
that status comes every 1/``publish_rate`` = 0.5 s, which bounds the transitions' figures from below):

* ``fresh``: start both processes (``autostart`` true, as ``ros2 run``) -> matched; then stopped (SIGINT);
* ``deactivate/activate``: a new run with the same models (``gmss stand --runs``, the plugin's ``gmss_nodes``);
* ``cleanup/configure``: a new run with the models loaded again (another model: ``ManagedPipeline.reconfigure``).

The playback itself is the same in every case and not included.  Medians of ``--repeat`` runs, one process pair
for the transitions; the coupling node's modal-decomposition cache (``cache_dir`` auto) is on in every case, as a
stand runs it (``--no-cache``: off, the integrator's eigen-decompositions computed at every configure/start).

Usage::

    .venv/bin/python bench/bench_lifecycle.py [--params FILE] [--repeat N] [--no-cache]
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", str(ROOT / "log" / "ros"))

from gmss_ros.process import NodeProcess  # noqa: E402
from gmss_ros.supervisor import Supervisor  # noqa: E402
from gmss_ros.testing._ros import RosEnv  # noqa: E402

PARAMS = ROOT / "config" / "galileo.yaml"


class Bench:
    def __init__(self, env: RosEnv, params: Path, extra: list[str], log_dir: Path) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from gmss_ros.nodes import topics

        self.env, self.params, self.extra, self.log_dir = env, params, extra, log_dir
        self.diag = env.collector(topics.DIAGNOSTICS, DiagnosticArray, topics.DIAGNOSTICS_DEPTH)
        self.n = 0

    def start(self, autostart: bool) -> list[NodeProcess]:
        procs = []
        for node in ("coupling", "bounds"):
            self.n += 1
            args = ["--params-file", str(self.params), *self.extra, "-p", f"autostart:={str(autostart).lower()}"]
            procs.append(NodeProcess(node, node, args, self.env.subprocess_env(),
                                     log_path=self.log_dir / f"{node}.{self.n}.log", how="module"))
        return procs

    def matched(self, since: int, timeout: float = 300.0) -> None:
        def ok() -> bool:
            for m in self.diag.messages[since:]:
                for st in m.status:
                    if st.name == "bounds: inputs" and any(
                            kv.key == "response_publishers" and kv.value not in ("0", "") for kv in st.values):
                        return True
            return False

        if not self.env.spin_until(ok, timeout):
            raise SystemExit("coupling and bounds not matched")

    def fresh(self) -> float:
        since = len(self.diag.messages)
        t0 = time.monotonic()
        procs = self.start(True)
        self.matched(since)
        dt = time.monotonic() - t0
        for p in procs:
            p.stop(signal.SIGINT, 20.0)
        self.env.spin_for(1.0)  # the stopped nodes leave the graph
        return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=PARAMS)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-cache", action="store_true", help="coupling's cache_dir:='' (no decomposition cache)")
    args = ap.parse_args(argv)
    env = RosEnv()
    load = os.getloadavg()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            extra = []
            if args.no_cache:  # (bounds declares no cache_dir: coupling's own section of a second params file)
                nocache = Path(tmp) / "nocache.yaml"
                nocache.write_text("coupling:\n  ros__parameters:\n    cache_dir: ''\n")
                extra = ["--params-file", str(nocache)]
            b = Bench(env, args.params.resolve(), extra, Path(tmp))
            fresh = [b.fresh() for _ in range(args.repeat)]
            procs = b.start(False)
            sup = Supervisor(env.probe, lambda pred, t: env.spin_until(pred, t))
            if sup.wait_state(["coupling", "bounds"], "unconfigured", 120.0):
                raise SystemExit("the nodes did not come up")
            since = len(b.diag.messages)
            t0 = time.monotonic()
            sup.change_all("configure", timeout=300.0)
            t_conf = time.monotonic() - t0
            sup.change_all("activate")
            b.matched(since)
            t_first = time.monotonic() - t0
            react, reconf, react_tr, reconf_tr = [], [], [], []
            # (a status counts once the transitions returned: an earlier one may still be the previous run's)
            for _ in range(args.repeat):
                t0 = time.monotonic()
                sup.change_all("deactivate")
                sup.change_all("activate")
                react_tr.append(time.monotonic() - t0)
                b.matched(len(b.diag.messages))
                react.append(time.monotonic() - t0)
            for _ in range(args.repeat):
                t0 = time.monotonic()
                for tr in ("deactivate", "cleanup", "configure", "activate"):
                    sup.change_all(tr, timeout=300.0)
                reconf_tr.append(time.monotonic() - t0)
                b.matched(len(b.diag.messages))
                reconf.append(time.monotonic() - t0)
            sup.close()
            for p in procs:
                p.stop(signal.SIGINT, 20.0)
    finally:
        env.close()
    med = statistics.median
    print(f"params {args.params} ({'no decomposition cache' if args.no_cache else 'cache_dir auto'}); "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start; medians of {args.repeat}, s")
    print(f"  fresh start of both processes -> matched   {med(fresh):7.2f}  (min {min(fresh):.2f}, max {max(fresh):.2f})")
    print(f"  first configure (both nodes)               {t_conf:7.2f}  (then activate -> matched: {t_first:.2f})")
    print(f"  deactivate/activate -> matched             {med(react):7.2f}  (min {min(react):.2f}, max {max(react):.2f}; "
          f"the transitions alone {med(react_tr):.3f})")
    print(f"  deactivate/cleanup/configure/activate      {med(reconf):7.2f}  (min {min(reconf):.2f}, max {max(reconf):.2f}; "
          f"the transitions alone {med(reconf_tr):.3f})")
    print(f"  ratio fresh / (deactivate/activate)        {med(fresh) / med(react):7.1f}x")
    print(f"  ratio fresh / (cleanup/configure)          {med(fresh) / med(reconf):7.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
