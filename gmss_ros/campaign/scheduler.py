"""Running a campaign's cases: serially, on a local Dask cluster, or on an existing one.

``scheduler`` selects where the cases run:

* ``"local"`` (default): a :class:`distributed.LocalCluster` on this machine, one worker
  *process* per core with one thread each (the numerics are numba/BLAS; the workers get
  ``OPENBLAS_NUM_THREADS=1`` etc. from distributed's nanny), scheduler and workers bound
  to 127.0.0.1 (the scheduler's HTTP endpoint too, on a free port; without bokeh it serves
  no dashboard pages), ``allowed-failures = 1`` (a case whose worker dies is
  retried once on another worker, a second death fails that case only) and
  ``worker-saturation = 1.0`` (a worker holds only the case it is running, so a dying
  worker takes no queued case with it);
* ``"tcp://host:port"``: the scheduler of an existing ``distributed`` cluster (its own
  configuration governs retries);
* ``"none"``: serially in this process (no Dask at all).

Per case one task, :func:`gmss_ros.campaign.case.run_case`, whose only argument is the
:class:`~gmss_ros.campaign.spec.CaseSpec` (paths and options): the scheduler sees one
small task per case with no dependencies, the workers read the models and the bag
themselves, and each result (tens of kB: rows and the SRS) comes back to this process,
which writes it (:class:`~gmss_ros.campaign.store.ResultStore`) as soon as it arrives.  A worker
that shares this filesystem writes it already when it finishes, and a task run again after its
worker died returns a result found there instead of computing it again: a dying worker loses only
the case it was running, not a finished result it had not handed over yet.
Cases already finished with the same inputs are not submitted.
"""
from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

from .case import run_case
from .spec import CaseSpec
from .progress import CaseProgress
from .store import ResultStore

__all__ = ["CampaignRun", "run_cases", "local_cluster"]

#: Dask configuration of the local cluster (see the module docstring).
LOCAL_CONFIG = {
    "distributed.scheduler.allowed-failures": 1,
    "distributed.scheduler.worker-saturation": 1.0,
    # one BLAS/OpenMP thread per worker as distributed's default, but without its MALLOC_TRIM_THRESHOLD_=64 kB:
    # trimming the heap after every case's large arrays made each case fault its pages in again
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
    # the statistical profiler samples every worker thread's stack every 10 ms: not needed here
    "distributed.worker.profile.enabled": False,
    # workers ignore Ctrl-C (SIGINT reaches the whole process group): this process stops them, see _worker.py
    "distributed.worker.preload": ["gmss_ros.campaign._worker"],
}


@dataclass
class CampaignRun:
    """What a run did.

    Attributes
    ----------
    results : list of dict
        Every case's result in campaign order (reused, computed, failed).
    reused, computed, failed : list of str
        Case ids.
    elapsed_s : float
        Wall time of the run (cluster start-up included).
    scheduler : str
        Where it ran (``serial``, ``local cluster (N workers)``, the address).
    n_workers : int
    """

    results: list
    reused: list
    computed: list
    failed: list
    elapsed_s: float
    scheduler: str
    n_workers: int
    notes: list = field(default_factory=list)


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """SIGINT ignored while the cluster's worker processes are spawned: they inherit it from birth (a worker
    process started later ignores it from :mod:`gmss_ros.campaign._worker` on).  A Ctrl-C during these
    few tenths of a second is lost; after them it interrupts this process as usual."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def local_cluster(n_workers: int | None = None) -> Iterator[Any]:
    """A loopback-only :class:`distributed.LocalCluster` and its client (one process per worker)."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    n = int(n_workers or os.cpu_count() or 1)
    with dask.config.set(LOCAL_CONFIG):
        with _workers_ignore_sigint():
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address="127.0.0.1:0", worker_dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


def _failed(spec: CaseSpec, error: str) -> dict:
    return {"case_id": spec.case_id, "spec": spec.to_dict(), "fingerprint": spec.fingerprint(), "status": "failed",
            "error": error, "rows": [], "srs": None, "meta": {}, "notes": [], "elapsed_s": None, "worker": None}


def _run_serial(todo: Sequence[CaseSpec], store: ResultStore, bar: CaseProgress,
                on_result: Callable[[dict], None]) -> None:
    for spec in todo:
        bar.set_running(1)
        res = run_case(spec, str(store.attempts_dir))
        on_result(res)
        bar.finished(res["status"] == "ok")
    bar.set_running(0)


def _run_dask(client: Any, todo: Sequence[CaseSpec], store: ResultStore, bar: CaseProgress,
              on_result: Callable[[dict], None], poll: float = 0.5) -> None:
    from distributed import wait
    from distributed.scheduler import KilledWorker

    tag = uuid.uuid4().hex[:8]
    futs = {}
    for spec in todo:
        f = client.submit(run_case, spec, str(store.attempts_dir), str(store.root), key=f"gmss-case-{spec.case_id}-{tag}",
                          pure=False, retries=0)
        futs[f] = spec
    pending = set(futs)
    while pending:
        try:
            res_wait = wait(pending, timeout=poll, return_when="FIRST_COMPLETED")
            done, pending = set(res_wait.done), set(res_wait.not_done)
        except TimeoutError:
            done = set()
        for f in done:
            spec = futs[f]
            try:
                res = f.result()
            except KilledWorker:
                res = _failed(spec, "KilledWorker: the worker running this case died twice (retried once); "
                              "see the worker logs")
            except Exception as exc:  # noqa: BLE001 - e.g. a worker without gmss_ros
                res = _failed(spec, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
            on_result(res)
            bar.finished(res["status"] == "ok")
            f.release()
        try:
            keys = {f.key for f in pending}
            running = sum(1 for ks in client.processing().values() for k in ks if k in keys)
        except Exception:  # noqa: BLE001 - the count is cosmetic
            running = bar.running
        bar.set_running(running)


def run_cases(cases: Sequence[CaseSpec], out_dir: str | os.PathLike, *, scheduler: str = "local",
              client: Any = None, n_workers: int | None = None, quiet: bool = False, rerun: bool = False,
              on_result: Callable[[dict], None] | None = None) -> CampaignRun:
    """Run the cases not finished yet and write each result as it arrives.

    Parameters
    ----------
    cases : sequence of CaseSpec
    out_dir : path
        The :class:`ResultStore` directory.
    scheduler : {"local", "none"} or str
        See the module docstring; ignored when ``client`` is given.
    client : distributed.Client, optional
        Use this client (e.g. an in-process ``LocalCluster`` in tests).
    n_workers : int, optional
        Workers of the local cluster (default: one per core).
    quiet : bool
        No progress bar.
    rerun : bool
        Run every case even if it finished before.
    on_result : callable, optional
        Called with each new result after it was written.

    Returns
    -------
    CampaignRun
    """
    t0 = time.perf_counter()
    store = ResultStore(out_dir)
    store.prepare()
    reused: dict = {}
    if not rerun:
        for spec in cases:
            r = store.finished(spec)
            if r is not None:
                reused[spec.case_id] = r
    todo = [s for s in cases if s.case_id not in reused]
    store.clear_attempts(s.case_id for s in todo)
    new: dict = {}

    def _store(res: dict) -> None:
        store.write(res)
        new[res["case_id"]] = res
        if on_result is not None:
            on_result(res)

    bar = CaseProgress(len(todo), len(reused), quiet=quiet)
    n = 1
    try:
        if not todo:
            where = "nothing to run"
        elif client is not None:
            n = len(client.scheduler_info().get("workers", {}))
            where = f"given client ({n} workers)"
            _run_dask(client, todo, store, bar, _store)
        elif scheduler == "none":
            where = "serial (this process)"
            _run_serial(todo, store, bar, _store)
        elif scheduler == "local":
            with local_cluster(n_workers) as cl:
                n = len(cl.scheduler_info().get("workers", {}))
                where = f"local cluster ({n} worker processes, 127.0.0.1)"
                _run_dask(cl, todo, store, bar, _store)
        else:
            from distributed import Client

            with Client(scheduler, timeout="20s") as cl:
                n = len(cl.scheduler_info().get("workers", {}))
                where = f"{scheduler} ({n} workers)"
                _run_dask(cl, todo, store, bar, _store)
    finally:
        bar.close()
    results = [reused.get(s.case_id) or new.get(s.case_id) for s in cases]
    results = [r for r in results if r is not None]
    return CampaignRun(results=results, reused=list(reused), computed=[k for k, v in new.items() if v["status"] == "ok"],
                       failed=[k for k, v in new.items() if v["status"] != "ok"], elapsed_s=time.perf_counter() - t0,
                       scheduler=where, n_workers=n)
