"""The bounds node's computation without ROS (``gmss_ros.nodes.bounds_pipeline.BoundsPipeline``).

The pipeline is fed as the bounds node feeds it: serialized blocks of the player's modal forces and of the
coupling node's responses (the library's streaming integrator run block by block, as the coupling node runs it),
the player's ``/player/status`` and ``/lv/event_info`` JSON, timer ticks; a fake clock.  Truth: the final
summary, ``/gmss/bounds`` and the envelope against :func:`gmss_ros.dynamics.table1` and the batch
:func:`gmss_ros.dynamics.srs.srs` on the same record (their own batch transient, LV-alone analysis and SRS), and
the states against what docs/nodes.md promises.
"""
import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from gmss_ros.dynamics import table1
from gmss_ros.dynamics.srs import srs
from gmss_ros.io.blocks import encode_block_cdr
from gmss_ros.nodes.bounds_pipeline import (
    BoundsConfig,
    auto_threads,
    BoundsPipeline,
    Diagnostics,
    Event,
    Log,
    Running,
    SRSConfig,
    Summary,
)
from gmss_ros.nodes.params import BOUNDS, NodeConfigError
from galileo_nodes import galileo_slice

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")
NUMERIC = ("transient_g", "bound_g", "ratio", "eq31_g", "eq32_g")
N_BLOCK = 100


@pytest.fixture(scope="module")
def galileo():
    """Galileo models and 1000 samples (0.2 s) of its liftoff modal forces, with the coupled system."""
    return galileo_slice()


def config(**overrides):
    """The bounds node's configuration: its parameter table's defaults with ``overrides``."""
    prm = {p.name: (p.default() if callable(p.default) else p.default) for p in BOUNDS.parameters}
    return BoundsConfig.from_parameters({**prm, **overrides})


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class Feed:
    """A pipeline and what the player and the coupling node would send it (responses from rest at ``start``)."""

    def __init__(self, g, clock=None, publishers=None, **overrides):
        self.g = g
        self.clock = clock or Clock()
        self.publishers = {} if publishers is None else publishers
        self.pipe = BoundsPipeline(g.sc, g.lv, config(**overrides), clock=self.clock,
                                   publisher_count=lambda topic: self.publishers.get(topic, 0))
        self.stamp = 0
        self.out = []
        self.integ = None

    def _received(self):
        self.stamp += 1
        return self.stamp

    def event_info(self, n=1000, event_id="e1", first=0.0, **extra):
        info = {"event_id": event_id, "sample_rate_hz": 1.0 / self.g.dt, "first_sample_time_s": first,
                "play_samples": n, **extra}
        self.out += self.pipe.event_info(json.dumps(info))

    def play(self, a, b, *, responses=True, loads=True, restart=False):
        """Blocks a..b (100 samples each) of forces, then the coupled responses (from rest at ``a`` when
        ``restart`` or at the first call)."""
        g = self.g
        if self.integ is None or restart:
            self.integ = g.system.integrator(g.dt)
        modes, labels = list(g.lv.mode_labels), list(g.sc.labels)
        for k in range(a, b, N_BLOCK):
            t, F = g.t[k:k + N_BLOCK], g.F[k:k + N_BLOCK]
            self.out += self.pipe.blocks([("force", encode_block_cdr(t, F, modes), self._received())])
            if not responses:
                continue
            res = self.integ.step(F)
            acc = encode_block_cdr(t, res.sc_acceleration(0), labels)
            self.out += self.pipe.blocks([("response", acc, self._received())])
            if loads:
                self.out += self.pipe.load("interface_force", encode_block_cdr(t, res.interface_force(0),
                                                                               list(g.sc.interface_labels)))
                self.out += self.pipe.load("member_load", encode_block_cdr(t, res.member_loads(0),
                                                                           list(g.sc.member_labels)))

    def done(self, n=1000):
        self.out += self.pipe.player_status(json.dumps({"state": "done", "event": "done", "total_samples": n,
                                                        "total_blocks": n // N_BLOCK}))

    def finals(self):
        return [o for o in self.out if isinstance(o, Summary) and o.final]

    def events(self):
        return [(o.level, o.text) for o in self.out if isinstance(o, Event)]


def _rows(summary, quantity="acceleration"):
    return [s.values for s in summary.statuses if s.values.get("quantity", "acceleration") == quantity]


def _assert_rows_equal(rows, ref_rows):
    assert [r["label"] for r in rows] == [r["label"] for r in ref_rows]
    for r, ref in zip(rows, ref_rows):
        assert (r["node"], r["dof"]) == (ref["node"], ref["dof"])
        for k in NUMERIC:
            assert r[k] == pytest.approx(ref[k], rel=1e-9, abs=0), (r["label"], k)


def test_the_final_summary_the_running_bounds_and_the_envelope_equal_the_batch_analysis(galileo):
    g = galileo
    f = Feed(g, design_limit_g=1.0, publishers={"/sc/interface_force": 1, "/sc/member_load": 1})
    f.event_info()
    f.play(0, 1000)
    assert f.finals() == [] and f.pipe.bounds_state.state == "running"
    f.done()
    (final,) = f.finals()
    assert final.state == "final" and f.pipe.bounds_state.final_state == "final"
    ref = table1(g.sc, g.lv, g.F, g.dt)
    rows = _rows(final)
    _assert_rows_equal(rows, ref.rows)
    assert all(r["state"] == "final" and r["reason"] == "" for r in rows)
    assert all(r["force_samples"] == r["response_samples"] == 1000 for r in rows)
    assert "shorter than one period" in rows[0]["notes"]  # the library's caveat on a 0.2-s record
    for st, want in zip(final.statuses, ref.rows):  # OK within the bound, WARN above it, ERROR above 1 g
        expect = "error" if want["transient_g"] > 1.0 else "warn" if want["transient_g"] > want["bound_g"] else "ok"
        assert st.level == expect and st.name == f"bounds: {want['label']}"
    for q in ("interface_force", "member_load"):
        want = table1(g.sc, g.lv, g.F, g.dt, quantity=q).rows
        got = _rows(final, q)
        assert [r["label"] for r in got] == [w["label"] for w in want] and got
        for r, w in zip(got, want):
            assert r["state"] == "final" and r["load_samples"] == 1000
            for k in ("transient", "bound", "eq33", "eq34"):
                assert r[k] == pytest.approx(w[k], rel=1e-9, abs=1e-12 * w["bound"]), (q, k)
    # what follows the summary, in order: the running results, the log line, /diagnostics, the table text
    i = f.out.index(final)
    run, log, diag, table = f.out[i + 1:i + 5]
    assert isinstance(run, Running) and isinstance(log, Log) and isinstance(diag, Diagnostics)
    assert log.text == "final summary: 1000 force / 1000 response samples of 1000 announced"
    assert diag.level == "ok" and diag.values["state"] == "final" and len(diag.statuses) == len(final.statuses)
    assert isinstance(table, Log) and "Transient" in table.text
    assert run.time == pytest.approx(g.t[-1]) and run.names[:3] == ["n1_d1.transient", "n1_d1.eq31", "n1_d1.eq32"]
    for got, want in ((run.values[0, 0::3], ref.transient_peak), (run.values[0, 1::3], ref.bounds.A_eq31.max(axis=0))):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    freq, env, labels = run.envelope
    acc = g.system.transient(g.F, g.dt).sc_acceleration(0)  # the batch transient and the batch SRS
    np.testing.assert_allclose(env, srs(acc, 1.0 / g.dt, freq, Q=10.0, intersample=False), rtol=1e-9,
                               atol=1e-12 * np.abs(env).max())
    assert labels == list(g.sc.labels) and freq[0] == pytest.approx(0.5)
    assert f.events() == [] and not f.pipe.in_flight


def test_blocks_delivered_in_batches_and_out_of_order_give_the_same_summary(galileo):
    """A node behind (rate 0) takes the queued blocks in one call; they are placed in their order of arrival."""
    g = galileo
    one = Feed(g)
    one.play(0, 1000)
    one.done()
    batched = Feed(g)
    integ = g.system.integrator(g.dt)
    items = []
    modes, labels = list(g.lv.mode_labels), list(g.sc.labels)
    for k in range(0, 1000, N_BLOCK):
        t, F = g.t[k:k + N_BLOCK], g.F[k:k + N_BLOCK]
        items += [("force", encode_block_cdr(t, F, modes), 2 * k),
                  ("response", encode_block_cdr(t, integ.step(F).sc_acceleration(0), labels), 2 * k + 1)]
    rng = np.random.default_rng(25)
    for chunk in np.array_split(np.arange(len(items)), 4):  # shuffled within each call: placed by reception time
        batched.out += batched.pipe.blocks([items[j] for j in rng.permutation(chunk)])
    batched.done()
    (a,), (b,) = one.finals(), batched.finals()
    assert a.state == b.state == "final"
    _assert_rows_equal(_rows(b), _rows(a))
    _assert_rows_equal(_rows(b), table1(g.sc, g.lv, g.F, g.dt).rows)


def test_a_loop_resets_the_monitor_and_the_second_pass_is_final(galileo):
    g = galileo
    f = Feed(g)
    f.event_info(n=400)
    f.play(0, 400, loads=False)
    f.play(0, 400, loads=False, restart=True)  # the player looped: back to the event's first sample
    assert f.pipe.bounds_state.resets == 1 and f.pipe.bounds_state.segment == 2
    assert any(lv == "warn" and "monitor reset, new segment from t=0 s" in t for lv, t in f.events())
    f.done(400)
    (final,) = f.finals()
    _assert_rows_equal(_rows(final), table1(g.sc, g.lv, g.F[:400], g.dt).rows)


def test_a_stream_starting_mid_event_is_incomplete_at_once_and_at_the_end(galileo):
    g = galileo
    f = Feed(g)
    f.event_info(n=1000)
    f.play(300, 1000, loads=False)
    assert f.pipe.bounds_state.state == "incomplete"
    assert any(lv == "error" and "first 0.06 s of the event not received on /lv/modal_force" in t
               for lv, t in f.events()), f.events()
    f.done()
    (final,) = f.finals()
    assert final.state == "incomplete"
    rows = _rows(final)
    assert all(r["state"] == "incomplete" and "does not start at the event's first sample" in r["reason"]
               for r in rows)
    assert all(s.level in ("warn", "error") for s in final.statuses)  # never OK, no exceedance claimed
    assert not any("exceeds" in s.message for s in final.statuses)


def test_a_rejected_block_is_reported_counted_and_the_end_is_incomplete_after_stall_timeout(galileo):
    g = galileo
    clock = Clock()
    f = Feed(g, clock=clock, stall_timeout=5.0, final_timeout=10.0)
    f.event_info(n=1000)
    f.play(0, 900, loads=False)
    bad = g.F[900:1000].copy()
    bad[5, 3] = 1e200
    f.out += f.pipe.blocks([("force", encode_block_cdr(g.t[900:1000], bad, list(g.lv.mode_labels)), 10**6)])
    assert f.events()[-1][0] == "error" and "(skipped)" in f.events()[-1][1]
    assert f.pipe.force.checker.blocks_bad == 1 and f.pipe.bounds_state.state == "incomplete"
    f.done()
    assert f.finals() == []
    clock.now += 5.1  # the rejected block never comes again: due stall_timeout after the last block
    f.out += f.pipe.periodic()
    (final,) = f.finals()
    assert final.state == "incomplete" and "/lv/modal_force: 1 of 10 blocks rejected" in _rows(final)[0]["reason"]


def test_nothing_received_is_no_data_after_final_timeout_with_nan_rows_at_error(galileo):
    g = galileo
    clock = Clock()
    f = Feed(g, clock=clock, final_timeout=1.0, dt=g.dt)
    f.done(1000)
    assert f.finals() == []
    clock.now += 1.5
    f.out += f.pipe.periodic()
    (final,) = f.finals()
    assert final.state == "no_data" and len(final.statuses) == len(f.pipe.summary_dofs()) == 18
    assert all(np.isnan(s.values["transient_g"]) and s.level == "error" for s in final.statuses)
    assert any("was this node started after the player?" in t for _, t in f.events())


def test_silence_before_the_end_is_stalled_and_data_again_clears_it(galileo):
    g = galileo
    clock = Clock()
    f = Feed(g, clock=clock, stall_timeout=5.0)
    f.out += f.pipe.player_status(json.dumps({"state": "playing", "event": "start"}))
    f.play(0, 300, loads=False)
    f.out += f.pipe.periodic()  # (the worker's batches counted, as the node's harvest timer does meanwhile)
    clock.now += 4.0
    f.out += f.pipe.periodic()
    assert f.pipe.bounds_state.state == "running"
    clock.now += 2.0
    f.out += f.pipe.periodic()
    assert f.pipe.bounds_state.state == "stalled"
    assert any(lv == "error" and t.startswith("stalled: no data for 6.0 s") for lv, t in f.events())
    summary = [o for o in f.out if isinstance(o, Summary)][-1]  # the running summary says it
    assert not summary.final and summary.state == "stalled"
    f.play(300, 400, loads=False)
    assert f.pipe.bounds_state.state == "running" and f.events()[-1] == ("warn", "data received again after the stall")


def test_a_new_event_starts_over_and_two_publishers_taint_the_segment(galileo):
    g = galileo
    pubs = {"/lv/modal_force": 1}
    f = Feed(g, publishers=pubs)
    f.event_info(n=1000, event_id="e1")
    f.play(0, 200, loads=False)
    pubs["/lv/modal_force"] = 2
    f.play(200, 300, loads=False)
    assert "2 publishers on /lv/modal_force" in f.pipe.bounds_state.reason()
    f.event_info(n=1000, event_id="e2")
    st = f.pipe.bounds_state
    assert st.segment_start is None and st.reason() == "" and f.pipe.monitor.n_force_samples == 0
    assert f.events()[-1][0] == "warn" and "new event e2" in f.events()[-1][1]


def test_bad_status_and_event_info_json_are_reported_not_raised(galileo):
    f = Feed(galileo)
    for text in ("{not json", "[1, 2]", "null"):
        f.out += f.pipe.player_status(text)
        f.out += f.pipe.event_info(text)
    levels = [lv for lv, _ in f.events()]
    assert levels == ["error"] * 6 and f.pipe.bounds_state.state == "running"
    assert "not JSON" in f.events()[0][1] and "not a JSON object" in f.events()[2][1]


def test_non_finite_rows_are_errors_and_invalid_streams_claim_no_exceedance(galileo):
    """Row levels: NaN/Inf is ERROR in any state (a NaN compares False: it must never read as OK); a stream
    that is not the event's is WARN without an exceedance claim, even above the design limit."""
    f = Feed(galileo, design_limit_g=2.0)
    pipe = f.pipe
    pipe.monitor = SimpleNamespace(n_force_samples=10, n_response_samples=10)
    base = {"node": 1, "dof": 1, "ratio": 1.0, "eq31_g": 1.0, "eq32_g": 1.0}
    rows = [dict(base, label="a", transient_g=2.74e290, bound_g=float("nan")),
            dict(base, label="b", transient_g=float("inf"), bound_g=3.0),
            dict(base, label="c", transient_g=5.0, bound_g=3.0),  # above bound and design limit
            dict(base, label="d", transient_g=1.0, bound_g=3.0)]
    level = {st.values["label"]: st.level for st in pipe._row_statuses(rows, "final")}
    assert level == {"a": "error", "b": "error", "c": "error", "d": "ok"}
    pipe.bounds_state.invalid = ["first 0.34 s of the event not received on /lv/modal_force"]
    out = pipe._row_statuses(rows, "incomplete")
    assert {st.values["label"]: st.level for st in out} == {"a": "error", "b": "error", "c": "warn", "d": "warn"}
    for st in out[2:]:
        assert "exceeds" not in st.message and "not a valid load (incomplete: first 0.34 s" in st.message
        assert st.values["reason"].startswith("first 0.34 s")


def test_reset_starts_a_new_run_and_close_stops_the_worker(galileo):
    g = galileo
    f = Feed(g, dt=g.dt)
    f.play(0, 1000, loads=False)
    f.done()
    (first,) = f.finals()
    f.pipe.reset()
    st = f.pipe.bounds_state
    assert st.final_state is None and st.announced is None and st.resets == 1
    assert f.pipe.monitor.n_force_samples == f.pipe.monitor.n_response_samples == 0
    assert f.pipe.force.checker.blocks_in == 0
    f.out = []
    f.play(0, 1000, loads=False, restart=True)
    f.done()
    (second,) = f.finals()
    assert second.state == first.state == "final"
    _assert_rows_equal(_rows(second), _rows(first))  # the same run again
    f.pipe.close()
    with pytest.raises(RuntimeError, match="shutdown"):  # a closed pipeline takes no more force blocks
        f.play(0, 100, loads=False, restart=True)


def test_the_configuration_from_the_parameter_table_and_its_checks(galileo):
    prm = {p.name: (p.default() if callable(p.default) else p.default) for p in BOUNDS.parameters}
    cfg = BoundsConfig.from_parameters(prm)
    assert cfg.dt is None and cfg.dofs is None and cfg.final_timeout == 10.0 and cfg.stall_timeout == 5.0
    assert cfg.srs == SRSConfig(q=10.0, f_min=0.5, f_max=500.0, points_per_octave=6, intersample=False)
    assert cfg.options.tunings == (0.0, 0.05, -0.05) and cfg.options.bound_rule == "eq31"
    assert BoundsConfig.from_parameters(dict(prm, dt=2e-4, dofs=["n1_d1"])).dt == 2e-4
    assert cfg.threads == 0 and cfg.lag_limit == 0.5 and BoundsConfig.from_parameters(dict(prm, threads=3)).threads == 3
    # auto: every core the process may run on for a CLA-size grid (3 x 300 x 506), one for the paper's (3 x 12 x 63)
    import os

    assert auto_threads(3 * 300 * 506) == len(os.sched_getaffinity(0)) and auto_threads(3 * 12 * 63) == 1
    assert auto_threads(3 * 300 * 506, cores=16) == 16
    with BoundsPipeline(galileo.sc, galileo.lv, cfg) as pipe:
        assert pipe.threads == 1
    with pytest.raises(NodeConfigError, match="'srs_f_max' .* must exceed 'srs_f_min'"):
        BoundsConfig.from_parameters(dict(prm, srs_f_max=0.1))
    with pytest.raises(NodeConfigError, match="GMSS options"):
        BoundsConfig.from_parameters(dict(prm, method="eq99"))


def test_the_pipeline_imports_without_rclpy():
    code = ("import sys, gmss_ros.nodes.bounds_pipeline; bad = [m for m in sys.modules if m.startswith('rclpy')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------------------- end of a run


def test_a_run_ended_mid_event_is_incomplete_never_final_and_a_complete_one_keeps_its_summary(galileo):
    """``end_run`` (the node's deactivate): half the event in -> ``incomplete`` at once with the reason, rows never
    OK; nothing at all -> ``no_data``; after the final summary -> nothing more; after ``reset`` a new run."""
    g = galileo
    f = Feed(g, publishers={"/sc/interface_force": 1, "/sc/member_load": 1})
    f.event_info()
    f.play(0, 500)
    f.out += f.pipe.end_run("deactivated")
    (s,) = f.finals()
    assert s.state == "incomplete" and f.pipe.bounds_state.final_state == "incomplete"
    rows = _rows(s)
    assert all(r["force_samples"] == r["response_samples"] == 500 for r in rows)
    assert all(r["reason"].startswith("the run ended before the end of the bag (deactivated)") for r in rows)
    assert all(st.level != "ok" for st in s.statuses)
    assert not [o for o in f.pipe.end_run("again") if isinstance(o, Summary)]  # once

    f2 = Feed(g)
    f2.out += f2.pipe.end_run("deactivated")
    assert [x.state for x in f2.finals()] == ["no_data"]

    f3 = Feed(g, publishers={"/sc/interface_force": 1, "/sc/member_load": 1})
    f3.event_info()
    f3.play(0, 1000)
    f3.done()
    assert [x.state for x in f3.finals()] == ["final"]
    assert not [o for o in f3.pipe.end_run("deactivated") if isinstance(o, Summary)]
    assert f3.pipe.bounds_state.final_state == "final"
    f3.pipe.reset()  # the next run (activate): the same event again ends final again
    f3.out.clear()
    f3.integ = None
    f3.event_info(event_id="e2")
    f3.play(0, 1000)
    f3.done()
    assert [x.state for x in f3.finals()] == ["final"]
    _assert_rows_equal(_rows(f3.finals()[0]), table1(g.sc, g.lv, g.F, g.dt).rows)


class _Gate:
    """A force worker that can be held back: ``update_force`` waits while the gate is closed (a machine that
    cannot keep up)."""

    def __init__(self, monitor):
        import threading

        self.opened, self.entered = threading.Event(), threading.Event()
        self.opened.set()
        self.calls = 0
        real = monitor.update_force

        def slow(values):
            self.calls += 1
            self.entered.set()
            assert self.opened.wait(30.0), "the test never released the worker"
            return real(values)

        monitor.update_force = slow

    def close(self):
        self.entered.clear()
        self.opened.clear()

    def open(self):
        self.opened.set()


def _lag_events(feed):
    return [(lv, t) for lv, t in feed.events() if t.startswith(("lagging", "caught up"))]


def _settle(feed):
    import time as _time

    for _ in range(3000):
        feed.out += feed.pipe.tick()
        if not feed.pipe.in_flight:
            return
        _time.sleep(0.01)
    raise AssertionError("the force worker did not finish")


def test_a_worker_that_falls_behind_is_reported_lagging_within_the_limit_and_the_final_is_still_table1(galileo):
    """A block pair every 0.1 s on the fake clock while the force worker is held back: the ``lagging`` reason
    comes at the first call after the oldest waiting block is older than ``lag_limit`` (0.5 s: within 1 s of
    falling behind), on /diagnostics, in the inputs' key-values and in the summary published meanwhile (the last
    running one again, its numbers unchanged: the periodic status does not wait for the worker); once released the
    node says it caught up, and the final summary is complete, equals table1, and keeps the episode in its notes."""
    import time as _time

    g = galileo
    f = Feed(g, dt=g.dt, lag_limit=0.5)
    gate = _Gate(f.pipe.monitor)
    f.event_info()
    modes, labels = list(g.lv.mode_labels), list(g.sc.labels)
    integ = g.system.integrator(g.dt)

    def pair(k):
        t, F = g.t[k:k + N_BLOCK], g.F[k:k + N_BLOCK]
        f.out += f.pipe.blocks([("force", encode_block_cdr(t, F, modes), f._received())])
        f.out += f.pipe.blocks([("response", encode_block_cdr(t, integ.step(F).sc_acceleration(0), labels),
                                 f._received())])

    pair(0)  # the worker keeps up with the first block: a running summary
    _settle(f)
    f.out += f.pipe.periodic()
    (before,) = [o for o in f.out if isinstance(o, Summary)]
    assert all(st.values["reason"] == "" for st in before.statuses)
    gate.close()
    f.clock.now += 0.1
    t_stall = f.clock.now  # the next block's arrival: the worker is stuck from here on
    reported_at = None
    for k in range(N_BLOCK, 1000, N_BLOCK):
        pair(k)
        if reported_at is None and _lag_events(f):
            reported_at = f.clock.now
            assert f.clock.now - t_stall > 0.5  # not before the limit
            assert f.pipe.bounds_state.lagging and f.pipe.inputs_values()["lagging"] is True
            assert f.pipe.bounds_state.reason().startswith("lagging: results")
            n_out = len(f.out)
            t0 = _time.monotonic()
            f.out += f.pipe.periodic()  # must not wait for the held-back worker
            assert _time.monotonic() - t0 < 5.0
            diag = [o for o in f.out[n_out:] if isinstance(o, Diagnostics)][-1]
            assert diag.values["lagging"] is True and diag.values["lag_s"] > 0.5
            assert "lagging: results" in diag.values["reason"]
            (again,) = [o for o in f.out[n_out:] if isinstance(o, Summary)]
            assert not [o for o in f.out[n_out:] if isinstance(o, Running)]  # no new running results
            assert not again.final and len(again.statuses) == len(before.statuses)
            for a, b in zip(again.statuses, before.statuses):
                assert a.values["reason"].startswith("lagging: results") and a.level == b.level
                assert {k: v for k, v in a.values.items() if k != "reason"} == \
                    {k: v for k, v in b.values.items() if k != "reason"}
        f.clock.now += 0.1
    assert gate.entered.wait(5.0) and gate.calls == 2  # the worker is in its second batch, held
    assert reported_at is not None and reported_at - t_stall <= 0.5 + 0.1 + 1e-9  # the first call past the limit
    assert _lag_events(f) == [("warn", _lag_events(f)[0][1])] and "lagging: results" in _lag_events(f)[0][1]
    f.clock.now += 0.5
    f.out += f.pipe.tick()  # no block arrives: the timer reports the lag too (no second report)
    assert len(_lag_events(f)) == 1 and f.pipe.bounds_state.lag_s > 1.0
    gate.open()
    _settle(f)  # the worker runs the stuck batch and then the rest as one (the blocks joined the waiting batch)
    assert gate.calls <= 3  # the 9 blocks after the stall in at most 2 batches (1 when the worker started late)
    f.out += f.pipe.tick()
    (caught,) = [e for e in _lag_events(f) if e[1].startswith("caught up")]
    assert caught[0] == "ok" and not f.pipe.bounds_state.lagging
    assert "lagging" not in f.pipe.bounds_state.reason()
    f.done()
    (final,) = f.finals()
    assert final.state == "final"
    rows = _rows(final)
    _assert_rows_equal(rows, table1(g.sc, g.lv, g.F, g.dt).rows)
    assert all(r["reason"] == "" and "lagging: results fell behind the received blocks 1 time(s)" in r["notes"]
               and "caught up" in r["notes"] for r in rows)


def test_blocks_that_waited_before_reaching_the_pipeline_count_in_the_lag(galileo):
    """The node hands in the DDS reception stamps and their clock: a block taken from the queue 0.8 s after it
    was received is lagging at once, although the worker is fast."""
    g = galileo
    wall = [10**18]
    f = Feed(g, dt=g.dt, lag_limit=0.5)
    f.pipe.close()
    f.pipe = BoundsPipeline(g.sc, g.lv, config(dt=g.dt, lag_limit=0.5), clock=f.clock,
                            received_clock=lambda: wall[0])
    modes = list(g.lv.mode_labels)
    f.out += f.pipe.blocks([("force", encode_block_cdr(g.t[:100], g.F[:100], modes), wall[0])])
    assert _lag_events(f) == []
    wall[0] += 800_000_000  # 0.8 s later, the next block (received 0.8 s ago) is taken
    f.out += f.pipe.blocks([("force", encode_block_cdr(g.t[100:200], g.F[100:200], modes), wall[0] - 800_000_000)])
    assert [lv for lv, _ in _lag_events(f)] == ["warn"] and f.pipe.bounds_state.lag_s == pytest.approx(0.8)
    f.pipe.close()


def test_one_and_two_threads_give_the_same_summary(galileo):
    """The ``threads`` parameter reaches the monitor, and the thread count does not change the results (each
    oscillator is computed by the same kernel whatever the split): equal within round-off, and both table1."""
    g = galileo
    finals = []
    for n in (1, 2):
        f = Feed(g, threads=n)
        f.play(0, 1000)
        assert f.pipe.threads == f.pipe.monitor.threads == n and f.pipe.inputs_values()["threads"] == n
        f.done()
        (final,) = f.finals()
        assert final.state == "final"
        finals.append(_rows(final))
        f.pipe.close()
    for a, b in zip(*finals):
        for k in NUMERIC:
            assert a[k] == pytest.approx(b[k], rel=1e-12, abs=0), (a["label"], k)
    _assert_rows_equal(finals[1], table1(g.sc, g.lv, g.F, g.dt).rows)
