"""A small campaign for the campaign tests: short scattered Galileo events on two payloads."""
from __future__ import annotations

from pathlib import Path

#: Short events keep a case around a second: 1 s at 2 kHz (the LV's top mode, 193 Hz, has 10 points per cycle).
SAMPLE_RATE = 2000.0
DURATION = 1.0


def small_campaign(root: Path, n_events: int = 2, seed: int = 5) -> Path:
    """Write the example campaign with ``n_events`` short events into ``root``; returns campaign.yaml."""
    from tools.examples.campaign import write_example_campaign

    return write_example_campaign(root, n_events=n_events, seed=seed, stiffness=(0.10,), sample_rate=SAMPLE_RATE,
                                  duration=DURATION)


def unbounded_event_bag(path: Path) -> Path:
    """A force bag whose own GMSS bound is below its transient at one output outside the paper's DOFs.

    Event 13 of the example campaign's generator (``make campaign``: seed 17, 4 s at 5 kHz): on the shipped
    Galileo models the n8_d1 acceleration (an interface DOF) has ratio 0.976, every paper DOF (nodes 1-3) and
    every interface force and member load is bounded.  The tests check this premise themselves.
    """
    import numpy as np

    from tools.examples.campaign import forcing, scatter
    from gmss_ros.io.bag import write_force_bag
    from gmss_ros.io.models import load_launch_vehicle, resolve_model_path

    lv = load_launch_vehicle(resolve_model_path("galileo_lv.yaml"))
    t, f = forcing(scatter(np.random.default_rng([17, 13])))
    return write_force_bag(path, t, lv.modal_force_from(f), modal_channels=list(lv.mode_labels), physical_force=f,
                           physical_channels=list(lv.force_labels))
