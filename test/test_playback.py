"""The player's ROS-free schedule (:class:`gmss_ros.nodes.playback.Playback`): due times, pause/step/resume, loops."""
from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from gmss_ros.nodes.playback import Playback


def _blocks(n_blocks: int = 5, size: int = 4, dt: float = 0.01, t0: float = 2.0):
    t = t0 + dt * np.arange(n_blocks * size)
    return [SimpleNamespace(times=t[k * size:(k + 1) * size], n_samples=size) for k in range(n_blocks)]


def test_rate_zero_plays_every_block_once_in_order_then_done():
    blocks = _blocks()
    play = Playback(blocks, rate=0.0, loop=False, start_paused=False)
    play.start()
    got = []
    while (item := play.next_block()) is not None:
        assert item.due is None and not item.stepping and not item.wrapped
        play.published(item.index, time.monotonic(), item.due)
        got.append(item.index)
    assert got == [0, 1, 2, 3, 4]
    st = play.status("done")
    assert st["state"] == "done" and st["samples_published"] == 20 and st["fraction"] == 1.0
    assert st["bag_time"] == pytest.approx(2.0 + 0.19)


def test_due_times_follow_the_bag_clock_divided_by_rate():
    blocks = _blocks(dt=0.005)  # block k starts at 2 + 0.02 k s of bag time
    play = Playback(blocks, rate=2.0, loop=False, start_paused=False)
    t0 = time.monotonic()
    play.start(now=t0)
    for k in range(5):
        item = play.next_block()
        assert item.index == k
        assert item.due == pytest.approx(t0 + 0.02 * k / 2.0, abs=1e-12)
        assert time.monotonic() >= item.due  # never early
        play.published(k, time.monotonic(), item.due)
    assert play.next_block() is None
    assert 0.0 <= play.max_lateness < 0.5


def test_pause_step_resume():
    blocks = _blocks()
    play = Playback(blocks, rate=0.0, loop=False, start_paused=True)
    play.start()
    assert play.pause() == (True, "already paused")
    results = []

    def worker():
        while (item := play.next_block()) is not None:
            results.append(item)
            play.published(item.index, time.monotonic(), item.due)

    th = threading.Thread(target=worker, daemon=True)
    th.start()
    ok, msg = play.step(timeout=5.0)
    assert ok and msg.startswith("published block 0")
    assert [r.index for r in results] == [0] and results[0].stepping
    assert play.take_resync() is True and play.take_resync() is False
    time.sleep(0.05)
    assert len(results) == 1  # paused: nothing more
    ok, _ = play.resume()
    assert ok
    th.join(5.0)
    assert [r.index for r in results] == [0, 1, 2, 3, 4]
    assert play.state == "done"
    assert play.resume() == (False, "playback is done")
    assert play.step()[0] is False


def test_loop_wraps_and_announces_each_pass():
    blocks = _blocks(n_blocks=2)
    play = Playback(blocks, rate=0.0, loop=True, start_paused=False)
    play.start()
    seen = []
    for _ in range(5):
        item = play.next_block()
        seen.append((item.index, item.wrapped))
        play.published(item.index, time.monotonic(), item.due)
    play.stop()
    assert play.next_block() is None
    assert seen == [(0, False), (1, False), (0, True), (1, False), (0, True)]
    assert play.loop_count == 2 and play.samples_published == 5 * 4


def test_rate_change_keeps_the_bag_position():
    blocks = _blocks(n_blocks=3, size=10, dt=0.1)  # blocks at bag t = 2, 3, 4 s
    play = Playback(blocks, rate=1.0, loop=False, start_paused=False)
    t0 = time.monotonic()
    play.start(now=t0 - 0.5)  # 0.5 s of bag time has elapsed
    item = play.next_block()
    assert item.index == 0
    play.published(0, time.monotonic(), item.due)
    play.set_rate(1000.0)  # the remaining 0.5 s to block 1 now take 0.5 ms
    t1 = time.monotonic()
    item = play.next_block()
    assert item.index == 1 and time.monotonic() - t1 < 0.4


def test_empty_window_is_refused():
    with pytest.raises(ValueError, match="empty playback window"):
        Playback([], rate=1.0, loop=False, start_paused=False)


@pytest.mark.parametrize("start_paused,after", [(False, "playing"), (True, "paused")])
def test_status_is_waiting_until_the_schedule_starts_unless_paused(start_paused, after):
    """Before :meth:`Playback.start` (the player waits for subscribers and ``delay``), no block can come:
    the status says ``waiting`` (the bounds node must not count that time as a stall), or ``paused``."""
    play = Playback(_blocks(), rate=1.0, loop=False, start_paused=start_paused)
    assert play.status("waiting")["state"] == ("paused" if start_paused else "waiting")
    play.start()
    assert play.status("start")["state"] == after
