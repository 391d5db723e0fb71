"""A small campaign for the campaign tests: short scattered Galileo events on two payloads."""
from __future__ import annotations

from pathlib import Path

#: Short events keep a case around a second: 1 s at 2 kHz (the LV's top mode, 193 Hz, has 10 points per cycle).
SAMPLE_RATE = 2000.0
DURATION = 1.0


def small_campaign(root: Path, n_events: int = 2, seed: int = 5) -> Path:
    """Write the example campaign with ``n_events`` short events into ``root``; returns campaign.yaml."""
    from gmss_ros.campaign.example import write_example_campaign

    return write_example_campaign(root, n_events=n_events, seed=seed, stiffness=(0.10,), sample_rate=SAMPLE_RATE,
                                  duration=DURATION)
