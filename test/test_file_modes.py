"""Files the package writes get the mode of any other file of the user (0666 / 0777 less the umask), never 0600.

bags and recordings were written with mode 0600 (the CRC pass replaced each ``.mcap`` by
a ``mkstemp`` file), so a stand's other users could not read them.  Checked with the umasks 022 (group and
others read) and 077 (private), against ``stat`` of every file and directory written.
"""
from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from gmss_ros.io.atomic import replace_atomically
from gmss_ros.io.bag import read_force_bag, write_force_bag

UMASKS = [pytest.param(0o022, id="umask022"), pytest.param(0o077, id="umask077")]


@contextlib.contextmanager
def umask(mask: int):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


def _modes(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root.parent)): stat.S_IMODE(os.stat(p).st_mode) for p in [root, *root.rglob("*")]}


def _expected(root: Path, mask: int) -> dict[str, int]:
    return {str(p.relative_to(root.parent)): (0o777 if p.is_dir() else 0o666) & ~mask
            for p in [root, *root.rglob("*")]}


@pytest.mark.parametrize("mask", UMASKS)
def test_a_force_bag_is_written_with_the_umask(tmp_path, mask):
    t = np.arange(300) * 1e-3
    with umask(mask):
        bag = Path(write_force_bag(tmp_path / "bag", t, np.zeros((300, 2)), modal_channels=["a", "b"],
                                   block_size=100))
    modes = _modes(bag)
    assert any(name.endswith(".mcap") for name in modes) and any(name.endswith("metadata.yaml") for name in modes)
    assert modes == _expected(bag, mask)
    assert read_force_bag(bag).times.shape == (300,)  # (and still a valid bag: CRCs in place)


@pytest.mark.parametrize("mask", UMASKS)
def test_replace_atomically_keeps_a_files_mode_and_gives_a_new_one_the_umask(tmp_path, mask):
    with umask(mask):
        new = replace_atomically(tmp_path / "new.json", b"{}")
        old = tmp_path / "old.json"
        old.write_bytes(b"1")
        os.chmod(old, 0o640)
        replace_atomically(old, b"2")
    assert stat.S_IMODE(os.stat(new).st_mode) == 0o666 & ~mask
    assert stat.S_IMODE(os.stat(old).st_mode) == 0o640 and old.read_bytes() == b"2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.json", "old.json"]  # no temporary left


@pytest.mark.parametrize("mask", UMASKS)
def test_the_demo_recording_is_written_with_the_umask(ros_env, tmp_path, mask):
    from gmss_ros.demo import _Recorder

    node = ros_env.node("recorder_modes")
    with umask(mask):
        rec = _Recorder(node, tmp_path / "record")
        ros_env.spin_for(0.1)
        rec.close()
    modes = _modes(tmp_path / "record")
    assert any(name.endswith(".mcap") for name in modes), modes
    assert modes == _expected(tmp_path / "record", mask)
