"""Campaign scheduling: loopback-only local cluster, a killed worker, a failing case, reruns."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from campaign_helpers import small_campaign
from gmss_ros.campaign import load_campaign
from gmss_ros.campaign.scheduler import local_cluster, run_cases
from gmss_ros.campaign.store import ResultStore

_SCRIPT = Path(sys.executable).with_name("gmss")
GMSS = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "gmss_ros.cli"]


@pytest.fixture(scope="module")
def camp(tmp_path_factory):
    return load_campaign(small_campaign(tmp_path_factory.mktemp("campaign"), n_events=3))


def test_local_cluster_binds_loopback_without_dashboard():
    with local_cluster(2) as client:
        info = client.scheduler_info()
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert len(info["workers"]) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in info["workers"])
        pids = set(client.run(os.getpid).values())
        assert len(pids) == 2 and os.getpid() not in pids  # worker processes, not threads
        # every listening socket of the scheduler (this process), the nannies and the workers is on loopback
        import psutil

        procs = [psutil.Process(os.getpid()), *(psutil.Process(p) for p in pids)]
        procs += [q.parent() for q in procs[1:]]
        listening = [c.laddr for q in procs for c in q.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 5  # scheduler + its HTTP endpoint, two nannies, two workers
        assert {a.ip for a in listening} == {"127.0.0.1"}, listening
        env = client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS"))
        assert set(env.values()) == {"1"}


def _case_mtimes(store: ResultStore) -> dict:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in store.cases_dir.glob("*.json")}


def test_killed_worker_loses_only_its_case(camp, tmp_path):
    """SIGKILL the worker running a case once another case has finished: that case runs once more, on a
    fresh worker; nothing finished is recomputed; the campaign finishes with every case OK."""
    store = ResultStore(tmp_path / "out")
    killed: dict = {}
    before: dict = {}

    def killer(worker_pids: set) -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not killed:
            done = {p.stem for p in store.cases_dir.glob("*.json")} if store.cases_dir.is_dir() else set()
            if done:
                for m in sorted(store.attempts_dir.iterdir()) if store.attempts_dir.is_dir() else []:
                    case, pid, _ = m.name.rsplit(".", 2)
                    if case not in done and int(pid) in worker_pids:
                        before.update(_case_mtimes(store))
                        os.kill(int(pid), signal.SIGKILL)
                        killed.update(case=case, pid=int(pid))
                        return
            time.sleep(0.05)

    with local_cluster(2) as client:  # the cluster `gmss campaign` starts by default
        assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures) == 1
        pids = set(client.run(os.getpid).values())
        th = threading.Thread(target=killer, args=(pids,), daemon=True)
        th.start()
        run = run_cases(camp.cases, store.root, client=client, quiet=True)
        th.join(5)
    assert killed, "no worker was killed (the campaign finished too fast to test)"
    assert not run.failed, [r["error"] for r in run.results if r["status"] != "ok"]
    assert sorted(run.computed) == sorted(s.case_id for s in camp.cases)
    counts = {s.case_id: store.attempts(s.case_id) for s in camp.cases}
    assert counts[killed["case"]] == 2, counts  # retried once
    assert all(n == 1 for c, n in counts.items() if c != killed["case"]), counts  # nothing else ran twice
    after = _case_mtimes(store)
    for name, stamp in before.items():
        assert after[name] == stamp  # finished results untouched
    res = {r["case_id"]: r for r in run.results}
    assert res[killed["case"]]["worker"].split(":")[1] != str(killed["pid"])


def test_failing_case_is_reported_and_the_others_go_on(camp, tmp_path):
    """A corrupt bag fails its cases with the bag's error; the CLI exits 1, writes the rest and the report."""
    root = tmp_path / "c"
    shutil.copytree(camp.path.parent, root, ignore=shutil.ignore_patterns("results"))
    mcap = next((root / "bags" / "liftoff_02").glob("*.mcap"))
    raw = bytearray(mcap.read_bytes())
    mid = len(raw) // 2
    raw[mid:mid + 64] = bytes(64)  # inside a chunk: its CRC no longer matches
    mcap.write_bytes(bytes(raw))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore::DeprecationWarning")
    proc = subprocess.run([*GMSS, "campaign", str(root / "campaign.yaml"), "--scheduler", "none", "-q"],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 1, proc.stderr
    errs = [ln for ln in proc.stderr.splitlines() if ": error: case " in ln]
    assert len(errs) == 2 and all("liftoff_02__" in ln and "liftoff_02" in ln.split("failed: ")[1] for ln in errs)
    out = root / "results"
    st = {p.stem: json.loads(p.read_text())["status"] for p in (out / "cases").glob("*.json")}
    assert st == {"liftoff_01__nominal": "ok", "liftoff_01__k+10": "ok", "liftoff_02__nominal": "failed",
                  "liftoff_02__k+10": "failed", "liftoff_03__nominal": "ok", "liftoff_03__k+10": "ok"}
    env_rows = json.loads((out / "envelope.json").read_text())
    assert env_rows["complete"] is False
    assert {e["status"] for e in env_rows["envelope"]} <= {"INCOMPLETE", "WARN", "ERROR", "NO BOUND"}
    assert "OK" not in {e["status"] for e in env_rows["envelope"]}
    html = (out / "report.html").read_text()
    assert "2 of 6 cases FAILED" in html and "liftoff_02__k+10" in html
    # a rerun computes only the failed cases (they fail again), the finished ones are reused
    run = run_cases(load_campaign(root / "campaign.yaml").cases, out, scheduler="none", quiet=True)
    assert sorted(run.reused) == ["liftoff_01__k+10", "liftoff_01__nominal", "liftoff_03__k+10",
                                  "liftoff_03__nominal"]
    assert sorted(run.failed) == ["liftoff_02__k+10", "liftoff_02__nominal"] and not run.computed


def test_rerun_skips_finished_cases_and_reruns_changed_inputs(camp, tmp_path):
    cases = camp.cases[:2]
    out = tmp_path / "out"
    first = run_cases(cases, out, scheduler="none", quiet=True)
    stamps = _case_mtimes(ResultStore(out))
    second = run_cases(cases, out, scheduler="none", quiet=True)
    assert sorted(second.reused) == sorted(s.case_id for s in cases) and not second.computed
    assert _case_mtimes(ResultStore(out)) == stamps
    assert [r["rows"] for r in second.results] == [r["rows"] for r in first.results]
    # another GMSS option changes the fingerprint: both cases run again
    import dataclasses

    changed = [dataclasses.replace(s, options=tuple(sorted({**dict(s.options), "method": "eq23"}.items())))
               for s in cases]
    third = run_cases(changed, out, scheduler="none", quiet=True)
    assert sorted(third.computed) == sorted(s.case_id for s in cases) and not third.reused


def test_existing_scheduler_by_address(camp, tmp_path):
    """``--scheduler tcp://...``: the cases run on an existing cluster's workers; same envelope as serially."""
    import yaml
    from distributed import LocalCluster

    data = yaml.safe_load(camp.path.read_text())
    data["events"] = [{"bag": str(camp.path.parent / "bags" / "liftoff_01")}]
    data["payloads"] = {k: (v if k == "nominal" else str(camp.path.parent / v)) for k, v in data["payloads"].items()}
    cfile = tmp_path / "one_event.yaml"
    cfile.write_text(yaml.safe_dump(data, sort_keys=False))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore::DeprecationWarning")
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        addr = cluster.scheduler_address
        assert addr.startswith("tcp://127.0.0.1:")
        proc = subprocess.run([*GMSS, "campaign", str(cfile), "-o", str(tmp_path / "remote"), "--scheduler", addr, "-q"],
                              capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert f"{addr} (1 workers)" in proc.stdout
    workers = {json.loads(p.read_text())["worker"] for p in (tmp_path / "remote" / "cases").glob("*.json")}
    assert workers == {f"{os.uname().nodename}:{os.getpid()}"}  # ran in this process's worker threads
    serial = run_cases(load_campaign(cfile).cases, tmp_path / "serial", scheduler="none", quiet=True)
    from gmss_ros.campaign import envelope

    remote = json.loads((tmp_path / "remote" / "envelope.json").read_text())["envelope"]
    for e, r in zip(envelope(serial.results), remote):
        assert (e.quantity, e.label, e.transient_case, e.bound_case) == (r["quantity"], r["label"],
                                                                          r["transient_case"], r["bound_case"])
        assert r["transient"] == pytest.approx(e.transient, rel=1e-12)


def test_a_task_run_again_returns_the_result_its_dead_worker_wrote(camp, tmp_path):
    """Dask runs a task again when its worker died after finishing it but before the result reached the
    client (found in CI: a second case ran twice in the kill test).  A worker sharing the filesystem has
    written the case file at once; the second run returns that file's result without computing (no second
    attempt), and the client's write leaves the file untouched.  A changed input is computed again."""
    from gmss_ros.campaign.case import run_case

    store = ResultStore(tmp_path / "out")
    store.prepare()
    spec = camp.cases[0]
    first = run_case(spec, str(store.attempts_dir), str(store.root))
    as_stored = json.loads(json.dumps(first))  # (tuples read back as lists)
    assert first["status"] == "ok" and store.finished(spec) == as_stored  # written by the "worker"
    stamp = store.path(spec.case_id).stat().st_mtime_ns
    again = run_case(spec, str(store.attempts_dir), str(store.root))
    assert again == as_stored and store.attempts(spec.case_id) == 1  # not computed again
    store.write(again)  # the client, as the result arrives
    assert store.path(spec.case_id).stat().st_mtime_ns == stamp
    # no such directory where the worker runs (no shared filesystem): nothing written, computed as before
    other = run_case(spec, None, str(tmp_path / "elsewhere"))
    assert other["status"] == "ok" and not (tmp_path / "elsewhere").exists()
    assert [r["transient"] for r in other["rows"]] == [r["transient"] for r in first["rows"]]
    # a stored result of other inputs (another fingerprint) is not reused: computed again
    stale = dict(first, fingerprint="0" * len(first["fingerprint"]))
    store.path(spec.case_id).write_text(json.dumps(stale))
    assert run_case(spec, str(store.attempts_dir), str(store.root)) != stale
    assert store.attempts(spec.case_id) == 2 and store.finished(spec) is not None


def test_ctrl_c_on_a_local_cluster_is_one_line_keeps_finished_cases_and_exits_130(camp, tmp_path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) while a local-cluster
    campaign runs printed ~66 lines of the Dask workers' KeyboardInterrupt tracebacks.  Now: one line saying what
    is kept, exit 130, every finished case file intact and reused by the next run."""
    out = tmp_path / "out"
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore::DeprecationWarning")
    proc = subprocess.Popen([*GMSS, "campaign", str(camp.path), "-o", str(out), "--workers", "2", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True,  # its own process group: the SIGINT below reaches only it
                            # as from a terminal: a suite started in the background (`make test &`) hands its
                            # children SIGINT ignored, and Python then installs no KeyboardInterrupt handler
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not list((out / "cases").glob("*.json")):
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        running = len(list((out / "cases").glob("*.json")))
        assert 0 < running < len(camp.cases), "the campaign must still be running when interrupted"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the campaign process and its worker processes
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert lines[0].startswith("Campaign: ") and len(lines) == 2, stderr  # the start line, then one line
    kept = sorted(p.stem for p in (out / "cases").glob("*.json"))
    assert lines[1].startswith(f"gmss campaign: interrupted: {len(kept)} of {len(camp.cases)} cases finished "
                               f"and kept in {out / 'cases'}"), lines[1]
    assert stdout == "" and not (out / "envelope.json").exists()
    # every kept file is a complete result of the current inputs: the next run reuses it and computes the rest
    store = ResultStore(out)
    assert all(store.finished(s) is not None for s in camp.cases if s.case_id in kept)
    run = run_cases(camp.cases, out, scheduler="none", quiet=True)
    assert sorted(run.reused) == kept and sorted(run.computed) == sorted(set(s.case_id for s in camp.cases) - set(kept))
