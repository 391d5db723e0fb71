#!/usr/bin/env python3
"""Benchmark of the stand across hosts (network namespaces, ``test/netns.py``), beside the loopback.

Configurations (the example bag, 4 s at 5 kHz, 201 blocks of 100 samples; the three nodes as a user starts them):

* ``loopback``: player, coupling and bounds on one host, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (the
  package's ``fastdds_localhost.xml``), inside one namespace of its own (its own ``lo``);
* ``2 hosts``: player on host 0, coupling + bounds on host 1, ``SUBNET`` + ``ROS_STATIC_PEERS``, Fast DDS's
  default transports;
* ``2 hosts + profile``: the same with ``FASTRTPS_DEFAULT_PROFILES_FILE=gmss_ros/data/fastdds_network.xml``.

For each: rate 0 (as fast as the nodes go: wall time from the player's first block to the final summary,
samples/s and MB/s of force payload) and rate 1 (latency from the player's publication of a block to the
end of the bounds node's update for it, both from ``GMSS_TRACE`` trace points on the shared monotonic
clock: p50 / p99 / max).

``--outages 0.5 2 10 30``: at rate 1 on 2 hosts, the player's link down that long from t = 1.5 s of the
event; prints the end state, samples received, the time from link-up to the summary and the player's
peak RSS above its pre-event RSS (the publishers' history).

Usage (root; ~1 min per configuration, ~40 s per outage)::

    .venv/bin/python bench/bench_multihost.py [--repeat 3] [--outages 0.5 2 10 30] [--skip-throughput]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "test"):  # test/: the network-namespace lab (test/netns.py) the multi-host tests use
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from netns import Lab, StandRun, available, read_probe, wait_until  # noqa: E402
from gmss_ros.io.bag import read_force_bag  # noqa: E402

PARAMS = ROOT / "config" / "galileo.yaml"
BAG = ROOT / "bags" / "galileo_liftoff"
PROFILE = ROOT / "gmss_ros" / "data" / "fastdds_network.xml"




def _rss_kb(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _traces(trace_dir: Path, first_times: list[float]) -> tuple[dict[int, float], dict[float, float]]:
    """Player publication time per block index, bounds 'both inputs fed' time per block first-sample time."""
    pub, fed = {}, {"F": {}, "R": {}}
    for f in trace_dir.glob("*.trace"):
        for line in f.read_text().splitlines():
            t, _, _, what = line.split(" ", 3)
            if what.startswith("pub ") and f.name.startswith("player"):
                pub[int(what.split()[1])] = float(t)
            elif what.startswith("fed ") and f.name.startswith("bounds"):
                _, side, key = what.split()
                fed[side][float(key)] = float(t)
    done = {k: max(v, fed["R"][k]) for k, v in fed["F"].items() if k in fed["R"]}
    return pub, done


class Config:
    def __init__(self, name: str, n_hosts: int, player_host: int, local: bool, profile: bool) -> None:
        self.name, self.n_hosts, self.player_host, self.local, self.profile = name, n_hosts, player_host, local, profile


CONFIGS = [Config("loopback", 1, 0, True, False), Config("2 hosts", 2, 0, False, False),
           Config("2 hosts + profile", 2, 0, False, True)]


def long_bag(seconds: float, out: Path) -> Path:
    """The example record repeated to ``seconds`` of event (modal forces only), for outages inside the event."""
    from gmss_ros.io.bag import write_force_bag
    from gmss_ros.io.models import load_model_set

    fb = read_force_bag(BAG)
    reps = int(np.ceil(seconds / (fb.times.size / fb.sample_rate)))
    F = np.tile(fb.modal_force, (reps, 1))[: int(round(seconds * fb.sample_rate)) + 1]
    t = np.arange(F.shape[0]) / fb.sample_rate
    lv = load_model_set(PARAMS).launch_vehicle
    if out.exists():
        shutil.rmtree(out)
    return write_force_bag(out, t, F, modal_channels=list(lv.mode_labels), block_size=100)


def one_run(cfg: Config, rate: float, logs: Path, outage: float = 0.0, bag_path: Path = BAG) -> dict:
    """Start the nodes, play once, return the figures."""
    lab = Lab(cfg.n_hosts)
    run = StandRun(lab, logs, profile=str(PROFILE) if cfg.profile else None)
    trace_dir = Path(tempfile.mkdtemp(prefix="gmss18_trace_"))
    ana = cfg.n_hosts - 1
    extra = {"GMSS_TRACE": str(trace_dir)}
    if cfg.local:
        extra["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    try:
        run.start("coupling", ana, "coupling", ["--params-file", str(PARAMS)], **extra)
        run.start("bounds", ana, "bounds", ["--params-file", str(PARAMS)], **extra)
        probe = run.probe("probe", ana, **({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"} if cfg.local else {}))
        if not (run.wait_log("coupling", "coupled ", 120) and run.wait_log("bounds", "GMSS bounds of ", 120)):
            raise RuntimeError(f"nodes did not start: {logs}")
        p = run.start("player", cfg.player_host, "player",
                      ["-p", f"bag:={bag_path}", "-p", f"rate:={rate}", "-p", "wait_for_subscribers:=['/lv/modal_force:2']"],
                      **extra)
        status = lambda: read_probe(probe, "/player/status")  # noqa: E731
        if not wait_until(lambda: any(r["data"]["bag_time"] is not None for r in status()), 90, 0.01):
            raise RuntimeError(f"player did not start: {run.log('player')}")
        rss0 = _rss_kb(p.pid)
        peak = rss0
        t_up = None
        if outage > 0.0:
            wait_until(lambda: any((r["data"].get("bag_time") or 0) >= 1.5 for r in status()), 30, 0.01)
            lab.link_down(cfg.player_host)
            t_end = time.monotonic() + outage
            while time.monotonic() < t_end:
                peak = max(peak, _rss_kb(p.pid))
                time.sleep(0.05)
            lab.link_up(cfg.player_host)
            t_up = time.monotonic()

        def end():
            for r in read_probe(probe, "/gmss/summary"):
                if r["data"] and r["data"][0]["state"] in ("final", "partial", "incomplete", "no_data"):
                    return r
            return None

        deadline = time.monotonic() + 120
        rec = None
        if outage > 0.0:  # the end of the run: the player's exit (then the summary it leaves), or a final summary
            while time.monotonic() < deadline and p.poll() is None:
                peak = max(peak, _rss_kb(p.pid))
                time.sleep(0.05)
            time.sleep(2.0)
            finals = [r for r in read_probe(probe, "/gmss/summary") if r["data"] and r["data"][0]["state"] == "final"]
            summaries = [r for r in read_probe(probe, "/gmss/summary") if r["data"]]
            rec = finals[0] if finals else (summaries[-1] if summaries else None)
        while rec is None and time.monotonic() < deadline:
            rec = end()
            time.sleep(0.05)
        code = p.wait(60)
        row = rec["data"][0] if rec else {}
        run.stop("bounds")  # writes its trace
        run.stop("player")
        bag = read_force_bag(bag_path)
        first = [float(b.times[0]) for b in bag.blocks()]
        pub, done = _traces(trace_dir, first)
        lat = np.array([done[first[k]] - t for k, t in pub.items() if first[k] in done])
        t_first = min(pub.values()) if pub else float("nan")
        return {
            "config": cfg.name, "rate": rate, "outage": outage, "state": row.get("state", "none"),
            "reason": row.get("reason", ""), "force": int(row.get("force_samples", 0) or 0),
            "resp": int(row.get("response_samples", 0) or 0), "player_exit": code,
            "wall": (rec["t"] - t_first) if rec else float("nan"), "latency": lat,
            "after_up": (rec["t"] - t_up) if (rec and t_up) else float("nan"),
            "rss_growth_mb": (peak - rss0) / 1024.0, "n": bag.times.size,
            "payload_mb": 8 * bag.times.size * (bag.modal_force.shape[1] + 1 + (
                bag.physical_force.shape[1] + 1 if bag.physical_force is not None else 0)) / 1e6,
            "player_warn": [ln for ln in run.log("player").splitlines() if "WARN" in ln][-1:],
        }
    finally:
        run.close()
        lab.close()
        shutil.rmtree(trace_dir, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per configuration and rate (report medians)")
    ap.add_argument("--outages", type=float, nargs="*", default=[], help="link outages at rate 1 on 2 hosts, s")
    ap.add_argument("--skip-throughput", action="store_true")
    ap.add_argument("--event-s", type=float, default=0.0,
                    help="outages in a record of this many s (the example repeated; default: the 4-s example)")
    args = ap.parse_args(argv)
    ok, why = available()
    if not ok:
        print(f"bench_multihost: {why}")
        return 2
    logs = ROOT / "log" / "bench_multihost"
    results = []
    if not args.skip_throughput:
        for cfg in CONFIGS:
            for rate in (0.0, 1.0):
                for i in range(args.repeat):
                    r = one_run(cfg, rate, logs / f"{cfg.name.replace(' ', '_')}_{rate:g}_{i}")
                    results.append(r)
                    print(f"  {cfg.name:18s} rate {rate:g}: {r['state']}, wall {r['wall']:.2f} s", flush=True)
        print(f"\n{'configuration':18s} {'rate0 wall s':>12s} {'x real':>7s} {'MB/s':>6s} {'lat p50 ms':>10s} "
              f"{'p99 ms':>7s} {'max ms':>7s}  states")
        for cfg in CONFIGS:
            r0 = [r for r in results if r["config"] == cfg.name and r["rate"] == 0.0]
            r1 = [r for r in results if r["config"] == cfg.name and r["rate"] == 1.0]
            wall = float(np.median([r["wall"] for r in r0]))
            lat = [r["latency"] * 1e3 for r in r1 if r["latency"].size]
            p50 = float(np.median([np.percentile(x, 50) for x in lat])) if lat else float("nan")
            p99 = float(np.median([np.percentile(x, 99) for x in lat])) if lat else float("nan")
            mx = float(np.median([x.max() for x in lat])) if lat else float("nan")
            states = ",".join(r["state"] for r in r0 + r1)
            print(f"{cfg.name:18s} {wall:12.2f} {4.0 / wall:7.1f} {r0[0]['payload_mb'] / wall:6.1f} {p50:10.1f} "
                  f"{p99:7.1f} {mx:7.1f}  {states}")
    if args.outages:
        bag_path = long_bag(args.event_s, logs / "long_bag") if args.event_s else BAG
        print(f"\noutages from t = 1.5 s of {bag_path} at rate 1")
        print(f"\n{'outage s':>8s} {'state':>10s} {'force':>6s} {'resp':>6s} {'after up s':>10s} {'player RSS +MB':>14s}"
              "  player exit / reason")
        for d in args.outages:
            r = one_run(CONFIGS[1], 1.0, logs / f"outage_{d:g}", outage=d, bag_path=bag_path)
            after = f"{r['after_up']:10.2f}" if r["after_up"] > 0 else f"{'-':>10s}"
            print(f"{d:8g} {r['state']:>10s} {r['force']:7d} {r['resp']:7d} {after} "
                  f"{r['rss_growth_mb']:14.1f}  {r['player_exit']} {r['reason'][:150]} {r['player_warn']}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
