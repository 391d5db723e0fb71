#!/usr/bin/env python3
"""Benchmark of the ROS 2 pipeline: player -> coupling -> bounds as separate processes.

Two runs on the example bag (``bags/galileo_liftoff``, 4 s at 5 kHz, 201 blocks):

* ``rate 0`` (as fast as the nodes go): wall time from resuming the player to the
  bounds node's final summary, against the event duration (target >= 50x faster
  than real time; 20x before the speed work), plus the time the coupling node needed for the whole stream
  (last ``/sc/acceleration`` block); nothing lost: samples published = samples on
  ``/sc/acceleration`` = samples in the final summary.
* ``rate 1`` (real time): delay from a block's publication by the player (DDS source
  timestamp) to the end of the bounds node's update for that block (both monitor
  updates), from the bounds node's trace points (``GMSS_TRACE``, ``fed F|R <t0>``, monotonic
  time converted to the wall clock of the source timestamps): p50 / p99 / max; and
  the coupling stage alone (publication -> ``/sc/acceleration`` received by the bench); the final delay (the
  final summary received by the bench after the last ``/lv/modal_force`` block's publication), the bounds node's
  CPU seconds per event second and its largest lag (``lag_max_s`` of ``bounds: inputs``, ``lagging`` reported).

``--table1`` compares the final summary with :func:`gmss_ros.dynamics.table1` on the same samples (max relative
difference over the rows' transient, bound, Eq. 31 and Eq. 32); ``--bounds-param threads:=1`` passes parameters to
the bounds node.  Before each run the load average and the cores free now (``bench_kernel.parallel_probe``) are
printed: the machine is shared, so each rate-1 figure is printed with them and medians over ``--repeat`` runs.

Usage::

    .venv/bin/python bench/bench_nodes.py [--bag DIR] [--duration S] [--rates 0 1]
    .venv/bin/python bench/bench_nodes.py --params out/cla/cla.yaml --bag out/cla/bag --rates 1 --no-probe \
        --repeat 3 --table1          # the CLA-size case (tools/make_cla_case.py)

Runs in its own ROS domain (leased like ``gmss demo``), localhost discovery only.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # as in the nodes (machine probe)
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: Rate-0 target of the paper's example through the three nodes (>= 50x real time, median of 20 runs).
TARGET_X = 50.0
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", str(ROOT / "log" / "ros"))

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402

from gmss_ros.demo import demo_domain, resume  # noqa: E402
from gmss_ros.io.bag import read_force_bag  # noqa: E402
from gmss_ros.io.blocks import cdr_first_time, cdr_sample_count  # noqa: E402
from gmss_ros.nodes.bounds import summary_rows  # noqa: E402
from gmss_ros.nodes.topics import block_qos, latched_qos  # noqa: E402
from gmss_ros.process import NodeProcess  # noqa: E402

PARAMS = ROOT / "config" / "galileo.yaml"


def _cpu_s(pid: int, tid: int | None = None) -> float:
    """User + system CPU seconds of a process (or of one of its threads) so far (Linux /proc)."""
    path = f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat"
    with open(path) as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds so far of every thread of a process, keyed by ``name.tid``."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as fh:
                name = fh.read().strip()
            out[f"{name}.{tid}"] = _cpu_s(pid, int(tid))
        except OSError:
            continue
    return out


def machine_probe(bag: Path) -> float:
    """ms for a fixed piece of the pipeline's numerics in this process (best of 3): how fast the machine is now.

    The bounds node's force side (``GMSSMonitor.update_force``) over the first 4 s of the bag
    in 1600-sample batches, single-threaded BLAS as in the nodes.  On the 2-core VM this was
    measured from ~32 ms (quiet host) to ~47 ms (busy host) within one hour; the pipeline's
    speed follows it.
    """
    from gmss_ros.dynamics.monitor import GMSSMonitor
    from gmss_ros.io.models import load_model_set

    ms = load_model_set(PARAMS)
    fb = read_force_bag(bag)
    F = fb.modal_force[: int(4.0 * fb.sample_rate) + 1]
    mon = GMSSMonitor(ms.spacecraft, ms.launch_vehicle, 1.0 / fb.sample_rate)
    mon.warm_up()
    best = float("inf")
    for _ in range(3):
        mon.reset()
        t = time.perf_counter()
        for i in range(0, F.shape[0], 1600):
            mon.update_force(F[i:i + 1600])
        best = min(best, time.perf_counter() - t)
    return best * 1e3


def run(rate: float, bag: Path, duration: float, logs: Path, block_size: int = 0, timeout: float = 600.0,
        perf: Path | None = None, bounds_params: tuple[str, ...] = ()) -> dict:
    """One pipeline run; returns the measured figures."""
    lease = demo_domain(None)
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id), PYTHONUNBUFFERED="1")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id)
    node = Node("bench_nodes", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    acc_n, acc_last = [0], [None]
    summary, diag = [None], {}
    final_at = [None]  # wall clock (ns) when the final summary arrived

    src, coup_lat = {}, []
    force_src = {}  # first sample time of a /lv/modal_force block -> its DDS source timestamp (ns, wall clock)

    # raw (serialized) blocks: the bench reads two header fields, not 400 kB per block (it shares the 2 cores)
    def on_force(msg, info):
        key = cdr_first_time(msg)
        src[key] = force_src[key] = info["source_timestamp"]

    def on_acc(msg):
        now = time.time_ns()
        acc_n[0] += cdr_sample_count(msg)
        acc_last[0] = time.monotonic()
        ts = src.pop(cdr_first_time(msg), None)
        if ts:
            coup_lat.append((now - ts) * 1e-9)

    # the summary and /diagnostics arrays carry one status per output (372 at CLA size, ~30 ms to decode in Python):
    # raw, decoded only when they can matter (the bench shares the 2 cores with the nodes it measures)
    quiet = [False]  # within the measured window

    def on_diag(raw):
        if quiet[0] and len(raw) > 65536:  # the bounds node's periodic array with every summary row: not needed
            return
        for st in deserialize_message(raw, DiagnosticArray).status:
            diag[st.name] = {kv.key: kv.value for kv in st.values}

    observe = rate > 0.0
    if observe:  # at rate 0 the bench only watches the summary: no extra subscriber loads the 2 cores
        node.create_subscription(Float64MultiArray, "/lv/modal_force", on_force, block_qos(), raw=True)
        node.create_subscription(Float64MultiArray, "/sc/acceleration", on_acc, block_qos(), raw=True)

    def on_summary(raw):
        if quiet[0] and not any(f"{s}\0".encode() in raw for s in ("final", "incomplete", "partial")):
            return  # a running summary (the end states are CDR strings with their NUL)
        m = deserialize_message(raw, DiagnosticArray)
        summary[0] = m
        if final_at[0] is None and m.status and summary_rows(m)[0]["state"] in ("final", "incomplete", "partial"):
            final_at[0] = time.time_ns()
            quiet[0] = False

    node.create_subscription(DiagnosticArray, "/gmss/summary", on_summary, latched_qos(), raw=True)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100, raw=True)
    status = [None]
    node.create_subscription(String, "/player/status", lambda m: status.__setitem__(0, json.loads(m.data)),
                             latched_qos())
    children = []
    trace_dir = Path(tempfile.mkdtemp(prefix="bench_trace_")) if observe else None

    def spin_until(pred, t):
        end = time.monotonic() + t
        while not pred():
            if time.monotonic() > end:
                return False
            ex.spin_once(timeout_sec=0.02)
        return True

    try:
        p = ["--params-file", str(PARAMS)]
        t_spawn = time.monotonic()
        tag = f"rate{rate:g}"
        children.append(NodeProcess(f"coupling_{tag}", "coupling", p, env, log_path=logs / f"coupling_{tag}.log"))
        bounds_args = [*p, "-p", "final_timeout:=60.0", *(a for kv in bounds_params for a in ("-p", kv))]
        bounds_env = dict(env, GMSS_TRACE=str(trace_dir)) if observe else env  # latency from its trace points
        children.append(NodeProcess(f"bounds_{tag}", "bounds", bounds_args, bounds_env, log_path=logs / f"bounds_{tag}.log"))
        player_args = ["-p", f"bag:={bag}", "-p", f"rate:={rate}", "-p", f"duration:={duration}",
                       "-p", "start_paused:=true", "-p", f"block_size:={block_size}",
                       "-p", "wait_for_subscribers:=['/lv/modal_force:2']"]
        children.append(NodeProcess(f"player_{tag}", "player", player_args, env, log_path=logs / f"player_{tag}.log"))

        def matched():
            c, b = diag.get("coupling: /lv/modal_force", {}), diag.get("bounds: inputs", {})
            return c.get("input_publishers") == "1" and all(
                b.get(f"{k}_publishers") == "1" for k in ("force", "response", "status"))

        if not spin_until(matched, 90):
            raise RuntimeError("nodes did not match: see " + str(logs))
        print(f"  rate {rate:g}: the three nodes started and matched {time.monotonic() - t_spawn:.1f} s after spawning",
              flush=True)
        # the resume client exists well before the timed call: DDS discovery between it and the player's
        # service is over both ways, so the request is not held up (a fresh client's request took ~90 ms in
        # some runs, which is discovery, not pipeline time)
        from std_srvs.srv import Trigger

        client = node.create_client(Trigger, "/player/resume")
        if not spin_until(client.service_is_ready, 30):
            raise RuntimeError("service /player/resume not available")
        spin_until(lambda: False, 1.0)
        cpu0 = {ch.name: _cpu_s(ch.proc.pid) for ch in children}
        cpu0.update({ch.name + ".main": _cpu_s(ch.proc.pid, ch.proc.pid) for ch in children})
        cpu0["bench"] = time.process_time()
        th0 = {ch.name: _thread_cpu(ch.proc.pid) for ch in children}
        rec = None
        if perf is not None:  # developer aid: sample the three nodes (all threads) over the measured window only
            import subprocess
            pids = ",".join(str(ch.proc.pid) for ch in children)
            cmd = (["perf", "stat", "--per-thread", "-e", "task-clock,page-faults,context-switches", "-x", ",", "-o", str(perf), "-p", pids]
                   if perf.suffix == ".stat" else ["perf", "record", "-q", "-F", os.environ.get("PERF_FREQ", "10000"),
                         *os.environ.get("PERF_ARGS", "").split(), "-p", pids, "-o", str(perf)])
            if perf.suffix == ".spy":  # py-spy on PATH: one collapsed-stack file per node
                rec = [subprocess.Popen([os.environ.get("PY_SPY", "py-spy"), "record", "-r", "2000", "--native",
                                         "--threads", "--idle", "-f", "raw", "-o", f"{perf}.{ch.name}", "-p",
                                         str(ch.proc.pid)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                       for ch in children]
            else:
                rec = [subprocess.Popen(cmd)]
            time.sleep(0.5)
        called: list[float] = []
        quiet[0] = True
        resume(node, ex, spin_until, called, client=client)
        t0 = called[0]  # the resume request, not its answer: the answer can come late (DDS discovery race)
        t_answer = time.monotonic()

        def final():
            m = summary[0]
            return m is not None and m.status and summary_rows(m)[0]["state"] in ("final", "incomplete", "partial")

        if not spin_until(final, timeout):
            raise RuntimeError(f"no final summary within {timeout} s: see {logs}")
        wall = time.monotonic() - t0
        if rec is not None:
            import signal
            for r in rec:
                r.send_signal(signal.SIGINT)
            for r in rec:
                r.wait()
        cpu = {ch.name.split("_")[0]: _cpu_s(ch.proc.pid) - cpu0[ch.name] for ch in children}
        main = {ch.name.split("_")[0]: _cpu_s(ch.proc.pid, ch.proc.pid) - cpu0[ch.name + ".main"] for ch in children}
        cpu["bench"] = time.process_time() - cpu0["bench"]
        mem = {}
        for ch in children:
            try:
                with open(f"/proc/{ch.proc.pid}/status") as fh:
                    kv = dict(line.split(":", 1) for line in fh if ":" in line)
                mem[ch.name.split("_")[0]] = (int(kv["VmRSS"].split()[0]) // 1024, int(kv["VmHWM"].split()[0]) // 1024)
            except (OSError, KeyError, ValueError):
                pass
        threads = {}
        for ch in children:
            th1 = _thread_cpu(ch.proc.pid)
            threads[ch.name.split("_")[0]] = {k: v - th0[ch.name].get(k, 0.0) for k, v in th1.items()
                                              if v - th0[ch.name].get(k, 0.0) > 0.0}
        rows = summary_rows(summary[0])
        spin_until(lambda: False, 0.6)  # a periodic bounds: inputs status after the final summary (lag_max_s)
        inputs = dict(diag.get("bounds: inputs", {}))
        if not observe:  # samples the coupling node published, from its periodic /diagnostics status
            spin_until(lambda: diag.get("coupling: /lv/modal_force", {}).get("samples_out") == rows[0]["force_samples"],
                       3.0)
            acc_n[0] = int(diag.get("coupling: /lv/modal_force", {}).get("samples_out", -1))
        spin_until(lambda: False, 0.3)
        lat = []
        if observe:  # the bounds node writes its trace points at exit
            bounds = next(ch for ch in children if ch.name.startswith("bounds"))
            bounds.stop()
            lat = _trace_latency(trace_dir, force_src)
            shutil.rmtree(trace_dir, ignore_errors=True)
        return {
            "rate": rate,
            "wall_s": wall,
            "final_delay_s": ((final_at[0] - max(force_src.values())) * 1e-9 if observe and force_src and final_at[0]
                              else float("nan")),
            "lag_max_s": float(inputs.get("lag_max_s", "nan")),
            "threads_used": inputs.get("threads", "?"),
            "summary": summary[0],
            "lag_note": next((n for n in rows[0].get("notes", "").split("; ") if n.startswith("lagging")), ""),
            "resume_s": t_answer - t0,
            "coupling_s": (acc_last[0] - t0) if acc_last[0] else float("nan"),
            "published": (status[0] or {}).get("samples_published"),
            "acc_out": acc_n[0],
            "force_in": int(rows[0]["force_samples"]),
            "resp_in": int(rows[0]["response_samples"]),
            "state": rows[0]["state"],
            "latency": np.asarray(lat),
            "coupling_latency": np.asarray(coup_lat),
            "cpu": cpu,
            "cpu_main": main,
            "threads": threads,
            "mem": mem,
        }
    finally:
        for ch in reversed(children):
            ch.stop()
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        ctx.try_shutdown()
        lease.release()


def _trace_latency(trace_dir: Path, force_src: dict) -> list[float]:
    """Per block fed on both inputs: wall time (s) from the force block's source timestamp to the later of its two
    ``fed F|R <t0>`` trace points of the bounds node (monotonic, converted with this process's clock offset)."""
    offset = time.time() - time.monotonic()  # CLOCK_REALTIME - CLOCK_MONOTONIC, the same in every process
    done: dict[str, dict[float, float]] = {"F": {}, "R": {}}
    for f in trace_dir.glob("bounds.*.trace"):
        for line in f.read_text().splitlines():
            t, _, _, what = line.split(" ", 3)
            if what.startswith("fed "):
                _, side, key = what.split()
                done[side][float(key)] = float(t)
    out = []
    for key, t_force in done["F"].items():
        t_resp = done["R"].get(key)
        ts = force_src.get(key)
        if t_resp is not None and ts:
            out.append(max(t_force, t_resp) + offset - ts * 1e-9)
    return out


def _load() -> str:
    """Load average and the cores free now (a 2-thread spin probe, <= 2): how busy the shared machine is."""
    from bench_kernel import parallel_probe

    return f"load {os.getloadavg()[0]:.2f}, cores free {parallel_probe(30_000_000):.2f}"


def table1_difference(summary_msg, params: Path, bag: Path, duration: float) -> float:
    """Max relative difference of the final summary's Table-1 rows from :func:`table1` on the same samples."""
    from gmss_ros.dynamics import table1
    from gmss_ros.io.models import load_model_set

    ms = load_model_set(params)
    fb = read_force_bag(bag)
    i0, i1 = fb.select(0.0, duration)
    tbl = table1(ms.spacecraft, ms.launch_vehicle, fb.modal_force[i0:i1], 1.0 / fb.sample_rate, threads=2)
    ref = {r["label"]: r for r in tbl.rows}
    worst = 0.0
    for row in summary_rows(summary_msg):
        r = ref[row["label"]]
        for k in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
            a, b = float(row[k]), float(r[k])
            worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    return worst


def main(argv: list[str] | None = None) -> int:
    global PARAMS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", type=Path, default=ROOT / "bags" / "galileo_liftoff")
    ap.add_argument("--params", type=Path, default=PARAMS,
                    help="model set (ROS 2 parameters file) of the bag; e.g. out/cla/cla.yaml from tools/make_cla_case.py")
    ap.add_argument("--duration", type=float, default=0.0, help="play only this many s of the bag (0 = all)")
    ap.add_argument("--rates", type=float, nargs="+", default=[0.0, 1.0])
    ap.add_argument("--block-size", type=int, default=0, help="re-block the bag (player block_size; 0 = as recorded)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each rate this many times and print the distribution (noisy shared machines)")
    ap.add_argument("--threads", action="store_true", help="print the CPU seconds of every node thread")
    ap.add_argument("--no-probe", action="store_true",
                    help="skip the machine probe (4 s of the bag through the bounds force side; long at CLA size)")
    ap.add_argument("--table1", action="store_true",
                    help="compare each final summary with table1 on the same samples (max relative difference)")
    ap.add_argument("--bounds-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="a parameter of the bounds node (repeatable), e.g. threads:=1")
    ap.add_argument("--perf", type=Path, default=None,
                    help="record `perf` samples of the three nodes over the measured window into this file")
    args = ap.parse_args(argv)
    PARAMS = args.params
    fb = read_force_bag(args.bag)
    i0, i1 = fb.select(0.0, args.duration)
    n = i1 - i0
    event_s = n / fb.sample_rate
    logs = ROOT / "log" / "bench_nodes"
    logs.mkdir(parents=True, exist_ok=True)
    blocks = f"{args.block_size}-sample blocks" if args.block_size else "blocks as recorded"
    print(f"bag {args.bag}: {n} samples, {event_s:.3f} s of event at {fb.sample_rate:g} Hz, {blocks}; logs in {logs}")
    hdr = (f"{'rate':>5s} {'wall s':>8s} {'x real':>7s} {'coupl. s':>9s} {'published':>9s} {'/sc/acc':>8s} "
           f"{'bnd F':>6s} {'bnd A':>6s} {'state':>10s} {'lat p50':>8s} {'lat p99':>8s} {'lat max':>8s}")
    results = []
    for rate in args.rates:
        for _ in range(max(1, args.repeat)):
            probe = float("nan") if args.no_probe else machine_probe(args.bag)
            load = _load()
            results.append(run(rate, args.bag, args.duration, logs, args.block_size, perf=args.perf,
                               bounds_params=tuple(args.bounds_param)))
            results[-1]["probe_ms"] = probe
            results[-1]["load"] = load + f" -> {os.getloadavg()[0]:.2f}"
            if args.table1:
                results[-1]["table1_rel"] = table1_difference(results[-1]["summary"], args.params, args.bag,
                                                              args.duration)
    print(hdr)
    ok = True
    for r in results:
        lat = r["latency"] * 1e3
        p50, p99, mx = (np.percentile(lat, 50), np.percentile(lat, 99), lat.max()) if lat.size else (np.nan,) * 3
        print(f"{r['rate']:5g} {r['wall_s']:8.2f} {event_s / r['wall_s']:7.2f} {r['coupling_s']:9.2f} "
              f"{r['published']!s:>9s} {r['acc_out']:8d} {r['force_in']:6d} {r['resp_in']:6d} {r['state']:>10s} "
              f"{p50:7.1f}ms {p99:7.1f}ms {mx:7.1f}ms")
        ok &= r["published"] == r["acc_out"] == r["force_in"] == r["resp_in"] == n and r["state"] == "final"
    print("coupling-stage delay (player publication -> /sc/acceleration received here):")
    for r in results:
        c = r["coupling_latency"] * 1e3
        if c.size:
            print(f"  rate {r['rate']:g}: p50 {np.percentile(c, 50):.1f} ms, p99 {np.percentile(c, 99):.1f} ms, "
                  f"max {c.max():.1f} ms over {c.size} blocks")
    print("CPU seconds per process between resume and final summary:")
    for r in results:
        print(f"  rate {r['rate']:g}: " + ", ".join(
            f"{k} {v:.2f}" + (f" (main thread {r['cpu_main'][k]:.2f})" if k in r["cpu_main"] else "")
            for k, v in r["cpu"].items()))
    if args.threads:
        print("CPU seconds per thread (threads that ran):")
        for r in results:
            for proc, th in r["threads"].items():
                print(f"  rate {r['rate']:g} {proc}: " + ", ".join(f"{k} {v:.3f}" for k, v in sorted(th.items())))
    print("nothing lost (count in = count out, final summary complete)" if ok else "LOSS OR INCOMPLETE SUMMARY")
    for r in results:
        if r["rate"] == 0.0:
            x = event_s / r["wall_s"]
            print(f"rate 0: {x:.2f}x real time end to end (target >= {TARGET_X:g}x: {'met' if x >= TARGET_X else 'NOT met'}); "
                  + (f"coupling alone {event_s / r['coupling_s']:.2f}x" if r["coupling_s"] == r["coupling_s"] else
                     "(no observer on the block topics at rate 0)"))
    for r in results[-1:]:
        print("memory at the final summary, MB (RSS / peak RSS): "
              + ", ".join(f"{k} {a} / {b}" for k, (a, b) in r["mem"].items()))
    print("resume request -> answer (s): " + " ".join(f"{r['resume_s']:.3f}" for r in results))
    print("machine probe before each run (ms, bounds force side offline; lower = faster machine): "
          + " ".join(f"{r['probe_ms']:.0f}" for r in results))
    print("per run: load before (-> after), bounds threads, final delay after the last block's publication, "
          "bounds CPU-s per event-s, largest lag, max |final - table1| (relative)")
    for r in results:
        t1 = r.get("table1_rel")
        print(f"  rate {r['rate']:g}: {r['load']}; threads {r['threads_used']}; final delay "
              f"{r['final_delay_s'] * 1e3:.0f} ms; bounds {r['cpu']['bounds'] / event_s:.2f} CPU-s/s; lag max "
              f"{r['lag_max_s'] * 1e3:.0f} ms" + (f"; table1 {t1:.2e}" if t1 is not None else "")
              + ("; notes: " + r["lag_note"] if r["lag_note"] else ""))
    one = [r for r in results if r["rate"] > 0.0 and r["latency"].size]
    if len(one) > 1:
        med = {k: float(np.median(v)) for k, v in (
            ("p50", [np.percentile(r["latency"], 50) for r in one]), ("p99", [np.percentile(r["latency"], 99) for r in one]),
            ("final", [r["final_delay_s"] for r in one]), ("cpu", [r["cpu"]["bounds"] / event_s for r in one]))}
        print(f"rate > 0 over {len(one)} runs, medians: latency p50 {med['p50'] * 1e3:.0f} ms, p99 {med['p99'] * 1e3:.0f} "
              f"ms, final delay {med['final'] * 1e3:.0f} ms, bounds {med['cpu']:.2f} CPU-s per event-s")
    zero = [event_s / r["wall_s"] for r in results if r["rate"] == 0.0]
    if len(zero) > 1:
        q = np.percentile(zero, [0, 25, 50, 75, 100])
        print(f"rate 0 over {len(zero)} runs: median {q[2]:.1f}x (quartiles {q[1]:.1f}-{q[3]:.1f}x, "
              f"min {q[0]:.1f}x, max {q[4]:.1f}x); {sum(x >= TARGET_X for x in zero)} of {len(zero)} runs >= {TARGET_X:g}x")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
