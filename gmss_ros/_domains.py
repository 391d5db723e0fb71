"""The ROS domain id of a command (:func:`resolve_domain`, the one rule), and exclusive leases of ids on one machine.

:func:`resolve_domain`: a command's ``--domain-id``, else an exported ``ROS_DOMAIN_ID``, else a free id leased from
the command's range (``gmss demo``, the test fixtures) or ROS's default 0 (``gmss stand``, ``gmss live``: their
``--help`` says so).  The test fixtures lease even a given id (``exclusive``): two test runs never share one.

A lease is a lock file ``<lock dir>/<id>.lock`` in a per-user directory
(``$XDG_RUNTIME_DIR/gmss_ros/domains``, else ``<tmp>/gmss_ros-<uid>/domains``; created
with mode 0700, refused if it is a symlink, someone else's or open to others).  The file
is created exclusively (``O_CREAT | O_EXCL | O_NOFOLLOW`` on a private temporary name,
then ``link`` to the final name, which fails if the name exists), holds the owner's pid
and is ``flock``-ed while leased.  A lock file left by a dead process (its ``flock`` is
gone) is reclaimed; a symlink is never followed.

Transition: checkouts that predate this module lock ``<tmp>/gmss_ros_domains/<id>.lock``
with ``flock``; :class:`DomainLease` also takes that lock (opened without following
symlinks or truncating) when the legacy directory is a real directory of this user, so
both kinds of runs on one machine still never share a domain id.
"""
from __future__ import annotations

import fcntl
import os
import stat
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["lock_dir", "DomainLease", "Domain", "resolve_domain", "validate_domain_id", "parse_domain_range",
           "TEST_DOMAINS", "TEST_DOMAINS_ENV", "domain_range_for_tests"]

_LEGACY_DIR = Path(tempfile.gettempdir()) / "gmss_ros_domains"

#: The ids the test fixtures (:mod:`gmss_ros.testing`) lease from by default (inclusive).
TEST_DOMAINS = (120, 229)
#: Environment variable that sets the test fixtures' ids: ``LO-HI`` or one id (the pytest option ``--ros-domains``
#: sets it for the session).
TEST_DOMAINS_ENV = "GMSS_TEST_DOMAINS"


def validate_domain_id(text: str, what: str = "ROS_DOMAIN_ID") -> int:
    """Parse a domain id (0..232); ``ValueError`` naming ``what`` otherwise."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{what}={text!r}: not an integer (valid ids: 0..232)") from None
    if not 0 <= value <= 232:
        raise ValueError(f"{what}={value}: outside 0..232")
    return value


def parse_domain_range(text: str, what: str) -> tuple[int, int]:
    """``"LO-HI"`` (inclusive) or one id ``"N"`` -> ``(lo, hi)``; ``ValueError`` naming ``what`` otherwise."""
    lo_text, sep, hi_text = str(text).strip().partition("-")
    try:
        lo = validate_domain_id(lo_text, what)
        hi = validate_domain_id(hi_text, what) if sep else lo
    except ValueError:
        raise ValueError(f"{what}={text!r}: expected a ROS domain id range LO-HI or one id, within 0..232") from None
    if lo > hi:
        raise ValueError(f"{what}={text!r}: the range is empty ({lo} > {hi})")
    return lo, hi


def domain_range_for_tests(environ: dict | None = None) -> tuple[tuple[int, int], str]:
    """The ids the test fixtures lease from, and why: :data:`TEST_DOMAINS_ENV` (``LO-HI`` or one id), else an
    exported ``ROS_DOMAIN_ID`` (that id alone: the tests run where the user's tools look), else
    :data:`TEST_DOMAINS`.  ``ValueError`` naming the variable for a bad value."""
    env = os.environ if environ is None else environ
    text = str(env.get(TEST_DOMAINS_ENV, "")).strip()
    if text:
        return parse_domain_range(text, TEST_DOMAINS_ENV), f"{TEST_DOMAINS_ENV}={text}"
    text = str(env.get("ROS_DOMAIN_ID", "")).strip()
    if text:
        did = validate_domain_id(text, "ROS_DOMAIN_ID")
        return (did, did), f"exported ROS_DOMAIN_ID={did}"
    return TEST_DOMAINS, f"default {TEST_DOMAINS[0]}-{TEST_DOMAINS[1]}"


def lock_dir() -> Path:
    """The per-user lock directory (created 0700; ``OSError`` if it is unsafe)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    base = Path(runtime) / "gmss_ros" if runtime and os.path.isdir(runtime) else \
        Path(tempfile.gettempdir()) / f"gmss_ros-{os.getuid()}"
    path = base / "domains"
    for d in (base, path):
        try:
            os.mkdir(d, 0o700)
        except FileExistsError:
            pass
        st = os.lstat(d)
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
            raise OSError(f"{d}: not a private directory of this user (mode {stat.filemode(st.st_mode)}, "
                          f"uid {st.st_uid}); remove it")
    return path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class DomainLease:
    """Exclusive lease of one ROS domain id from an inclusive range, held until :meth:`release`.

    Parameters
    ----------
    lo, hi : int
        Inclusive id range (0 <= lo <= hi <= 232).
    start : int
        Offset of the first id tried (spreads concurrent callers).
    directory : pathlib.Path, optional
        Lock directory (default :func:`lock_dir`).
    legacy : bool
        Also hold the pre-``_domains`` lock of the same id (see the module docstring).

    Raises
    ------
    RuntimeError
        Every id of the range is leased.
    """

    def __init__(self, lo: int, hi: int, *, start: int = 0, directory: Path | None = None,
                 legacy: bool = True) -> None:
        if not 0 <= lo <= hi <= 232:
            raise ValueError(f"domain range {lo}..{hi} must satisfy 0 <= lo <= hi <= 232")
        self.directory = lock_dir() if directory is None else Path(directory)
        self._fd: int | None = None
        self._legacy_fd: int | None = None
        self.path: Path | None = None
        span = hi - lo + 1
        for i in range(span):
            did = lo + (start + i) % span
            if self._try(did, legacy):
                self.domain_id = did
                return
        raise RuntimeError(f"no free ROS domain id in {lo}..{hi}")

    # -- one id
    def _try(self, did: int, legacy: bool) -> bool:
        path = self.directory / f"{did}.lock"
        fd = self._create(path)
        if fd is None:
            fd = self._reclaim(path)
        if fd is None:
            return False
        if legacy:
            lfd = self._legacy(did)
            if lfd is False:
                os.unlink(path)
                os.close(fd)
                return False
            self._legacy_fd = None if lfd is True else lfd
        self._fd, self.path = fd, path
        return True

    @staticmethod
    def _create(path: Path) -> int | None:
        """Exclusively create ``path`` holding our pid, flock-ed; ``None`` if it exists."""
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.write(fd, f"{os.getpid()}\n".encode())
            try:
                os.link(tmp, path)  # atomic: fails if the lock exists (never follows a symlink there)
            except FileExistsError:
                os.close(fd)
                return None
            return fd
        except BaseException:
            os.close(fd)
            raise
        finally:
            os.unlink(tmp)

    @staticmethod
    def _reclaim(path: Path) -> int | None:
        """Take over ``path`` if its owner is gone (no flock, dead pid); ``None`` if it is in use."""
        try:
            fd = os.open(path, os.O_RDWR | os.O_NOFOLLOW)
        except (FileNotFoundError, OSError):
            return None  # released meanwhile (next caller creates it) or a symlink: not ours
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None  # held
        try:
            st, cur = os.fstat(fd), os.stat(path, follow_symlinks=False)
            text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        except OSError:
            os.close(fd)
            return None
        pid = int(text) if text.isdigit() else 0
        # the flock is free: its owner is gone.  Refuse if the name now points to another file (released and
        # re-created meanwhile) or the recorded owner still runs (a lock taken by other means)
        if (st.st_ino, st.st_dev) != (cur.st_ino, cur.st_dev) or not stat.S_ISREG(st.st_mode) or \
                (pid and pid != os.getpid() and _pid_alive(pid)):
            os.close(fd)
            return None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd

    @staticmethod
    def _legacy(did: int) -> int | bool:
        """flock the legacy lock of ``did``: fd, ``True`` (no legacy directory) or ``False`` (held)."""
        try:
            st = os.lstat(_LEGACY_DIR)
        except FileNotFoundError:
            return True
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
            return True
        try:
            fd = os.open(_LEGACY_DIR / f"{did}.lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError:
            return True
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return False
        return fd

    def release(self) -> None:
        """Give the id back (remove the lock file, then drop the flock)."""
        if self._fd is not None:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
            os.close(self._fd)
            self._fd = None
        if self._legacy_fd is not None:
            os.close(self._legacy_fd)
            self._legacy_fd = None


@dataclass
class Domain:
    """A command's ROS domain id, where it came from (``source``, for its log line) and the lease holding it."""

    domain_id: int
    source: str
    lease: DomainLease | None = None

    def release(self) -> None:
        """Give a leased id back (nothing for an id that was given)."""
        if self.lease is not None:
            self.lease.release()
            self.lease = None

    def __enter__(self) -> Domain:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def resolve_domain(fixed: int | str | None = None, environ: Mapping[str, str] | None = None, *,
                   lease: tuple[int, int] | None = None, exclusive: bool = False, wait: float = 0.0,
                   start: int = 0) -> Domain:
    """The ROS domain id of a command: ``fixed`` (its ``--domain-id``), else an exported ``ROS_DOMAIN_ID``, else a free
    id leased from the inclusive range ``lease``, or ROS's default 0 without a range.

    Parameters
    ----------
    fixed : int or str, optional
        The command's ``--domain-id``.
    environ : mapping, optional
        Where ``ROS_DOMAIN_ID`` is read (default ``os.environ``).
    lease : (int, int), optional
        The range a free id is leased from (:class:`DomainLease`) when neither is given.
    exclusive : bool
        Lease a given or exported id too (the test fixtures: two runs never share an id).
    wait : float
        s to wait while every id wanted is leased by others.
    start : int
        Offset of the first id tried in the range (spreads concurrent callers).

    Raises
    ------
    ValueError
        ``fixed`` or ``ROS_DOMAIN_ID`` is not an id 0..232 (the message names which).
    RuntimeError
        No id free within ``wait`` s (``no free ROS domain id in LO..HI``).
    OSError
        The lock directory is unsafe (:func:`lock_dir`).
    """
    env = os.environ if environ is None else environ
    given = None
    if fixed is not None:
        given = validate_domain_id(fixed, "--domain-id"), "--domain-id"
    else:
        text = str(env.get("ROS_DOMAIN_ID", "")).strip()
        if text:
            given = validate_domain_id(text), "exported ROS_DOMAIN_ID"
    if given is not None and not exclusive:
        return Domain(*given)
    if given is None and lease is None:
        return Domain(0, "ROS_DOMAIN_ID unset: ROS's default 0")
    lo, hi = (given[0], given[0]) if given is not None else lease
    deadline = time.monotonic() + wait
    while True:
        try:
            held = DomainLease(lo, hi, start=start)
            break
        except RuntimeError:
            if time.monotonic() >= deadline:
                raise
            time.sleep(0.2)
    source = given[1] if given is not None else f"ROS_DOMAIN_ID unset: free id chosen in {lo}..{hi}"
    return Domain(held.domain_id, source, held)
