"""Domain-id leases and the one domain rule (gmss_ros._domains), and how ``gmss demo`` and ``gmss stand`` use it."""
import os
import stat
import subprocess
import sys

import pytest

from gmss_ros import _domains
from gmss_ros._domains import DomainLease, lock_dir, resolve_domain, validate_domain_id
from gmss_ros.demo import DemoError, DemoUsageError, demo_domain
from ros_helpers import REPO


@pytest.fixture
def private(tmp_path, monkeypatch):
    rt = tmp_path / "run"
    rt.mkdir(mode=0o700)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(rt))
    monkeypatch.setattr(_domains, "_LEGACY_DIR", tmp_path / "no_legacy")
    return rt


def test_lock_dir_is_private_and_unsafe_dirs_are_refused(private):
    d = lock_dir()
    assert d == private / "gmss_ros" / "domains"
    assert stat.S_IMODE(os.stat(d).st_mode) == 0o700
    os.chmod(d, 0o777)
    with pytest.raises(OSError, match="not a private directory"):
        lock_dir()


def test_leases_are_exclusive_and_released(private):
    a = DomainLease(10, 11, legacy=False)
    b = DomainLease(10, 11, legacy=False)
    assert {a.domain_id, b.domain_id} == {10, 11}
    assert (lock_dir() / f"{a.domain_id}.lock").read_text().strip() == str(os.getpid())
    with pytest.raises(RuntimeError, match="no free ROS domain id in 10..11"):
        DomainLease(10, 11, legacy=False)
    a.release()
    assert not (lock_dir() / f"{a.domain_id}.lock").exists()
    c = DomainLease(10, 11, legacy=False)
    assert c.domain_id == a.domain_id
    b.release(), c.release()


def test_stale_lock_of_a_dead_process_is_reclaimed(private):
    code = ("import os; from gmss_ros._domains import DomainLease as L; l = L(20, 20, legacy=False); "
            "print(l.domain_id, flush=True); os._exit(0)")  # exits without releasing: the file stays
    env = dict(os.environ, PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "20", r.stderr
    path = lock_dir() / "20.lock"
    assert path.exists()
    lease = DomainLease(20, 20, legacy=False)
    assert lease.domain_id == 20 and path.read_text().strip() == str(os.getpid())
    lease.release()


def test_symlinked_lock_is_never_followed(private, tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    (lock_dir() / "30.lock").symlink_to(victim)
    lease = DomainLease(30, 31, legacy=False)
    assert lease.domain_id == 31  # 30 is not a lock we can take
    assert victim.read_text() == "precious\n"
    lease.release()


def test_legacy_locks_are_honoured(private, tmp_path, monkeypatch):
    import fcntl

    legacy = tmp_path / "legacy"
    legacy.mkdir()
    monkeypatch.setattr(_domains, "_LEGACY_DIR", legacy)
    with open(legacy / "40.lock", "w") as fh:  # an older checkout holds 40
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        lease = DomainLease(40, 41)
        assert lease.domain_id == 41 and not (lock_dir() / "40.lock").exists()
        lease.release()


def test_demo_respects_an_exported_domain_id(private):
    lease = demo_domain(None, {"ROS_DOMAIN_ID": "53"})
    assert lease.domain_id == 53 and "exported" in lease.source
    assert not any(lock_dir().iterdir())  # nothing leased
    lease.release()
    assert demo_domain(7, {"ROS_DOMAIN_ID": "53"}).domain_id == 7  # --domain-id wins
    lease = demo_domain(None, {})
    assert 60 <= lease.domain_id <= 99 and "unset" in lease.source
    assert (lock_dir() / f"{lease.domain_id}.lock").exists()
    lease.release()
    assert not (lock_dir() / f"{lease.domain_id}.lock").exists()
    for bad in ("abc", "233", "-1"):
        with pytest.raises(DemoUsageError, match="ROS_DOMAIN_ID.*unset it to let the demo choose a free id"):
            demo_domain(None, {"ROS_DOMAIN_ID": bad})
    with pytest.raises(DemoUsageError, match="--domain-id"):
        demo_domain(300, {})
    assert issubclass(DemoUsageError, DemoError) and validate_domain_id(" 0 ") == 0


def test_one_rule_for_every_command(private):
    """--domain-id > exported ROS_DOMAIN_ID > a lease from the command's range, else ROS's default 0 (gmss stand,
    gmss live); the test fixtures lease a given id too (exclusive)."""
    from gmss_ros.stand import StandUsageError, _domain_id

    env = {"ROS_DOMAIN_ID": " 12 "}
    assert (resolve_domain(5, env).domain_id, resolve_domain(5, env).source) == (5, "--domain-id")
    assert (resolve_domain(None, env).domain_id, resolve_domain(None, env).source) == (12, "exported ROS_DOMAIN_ID")
    assert resolve_domain(None, {}).domain_id == 0 and "default 0" in resolve_domain(None, {}).source
    assert _domain_id(None, {}) == (0, "ROS_DOMAIN_ID unset: ROS's default 0") and _domain_id(3, env)[0] == 3
    with pytest.raises(StandUsageError, match="ROS_DOMAIN_ID='x'"):
        _domain_id(None, {"ROS_DOMAIN_ID": "x"})
    with resolve_domain(None, {}, lease=(70, 71)) as a, resolve_domain(None, {}, lease=(70, 71)) as b:
        assert {a.domain_id, b.domain_id} == {70, 71} and a.lease is not None
        with pytest.raises(RuntimeError, match="no free ROS domain id in 70..71"):
            resolve_domain(None, {}, lease=(70, 71), wait=0.3)
    held = resolve_domain(None, {"ROS_DOMAIN_ID": "72"}, lease=(70, 71), exclusive=True)
    assert held.domain_id == 72 and held.source == "exported ROS_DOMAIN_ID" and held.lease is not None
    with pytest.raises(RuntimeError, match="72..72"):  # exclusive: the same id is not given twice
        resolve_domain(None, {"ROS_DOMAIN_ID": "72"}, exclusive=True)
    held.release()
    assert resolve_domain(None, {"ROS_DOMAIN_ID": "72"}, exclusive=True).domain_id == 72


def test_demo_bad_exported_domain_id_exits_2(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID="300", PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, "-m", "gmss_ros.cli", "demo", "--out", str(tmp_path / "run")], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "ROS_DOMAIN_ID=300" in lines[0] and "Traceback" not in r.stderr
