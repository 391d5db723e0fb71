"""Simulated stand network on one machine: Linux network namespaces joined by a private bridge.

A laboratory for the tests and benchmarks of the nodes across hosts (``test/test_multihost.py`` imports it
as ``netns``, ``bench/bench_multihost.py`` with ``test/`` on its path); not part of the installed package.
Needs root and iproute2 (``ip``).

Topology (:class:`Lab`): ``n`` host namespaces ``<prefix><tag>-h<i>`` (interface ``eth0``, address
``10.218.<subnet>.<10+i>/24``) and one switch namespace ``<prefix><tag>-sw`` holding a bridge ``br0``
with one port ``p<i>`` per host.  The switch has no link to the machine's own network namespace, so no
packet (unicast or multicast) can leave the lab: the /24 exists only between its namespaces.

What a host gets besides its network (:meth:`Lab.command`): its own ``/dev/shm`` (a directory
``/dev/shm/<namespace>.shm`` bind-mounted in the mount namespace ``ip netns exec`` creates, shared by the
host's processes) and its own ``/etc/machine-id`` (bind-mounted), so Fast DDS sees different hosts: the
nodes of one host talk through shared memory, those of two hosts only through the link.

Faults:

* :meth:`Lab.link_down` / :meth:`Lab.link_up`: the switch port of a host goes down (a pulled cable: the host's
  ``eth0`` loses carrier, packets sent meanwhile are dropped, sockets see no error);
* ``Lab(..., multicast=False)``: the bridge floods no multicast (a network where multicast discovery does not
  work, as on many managed stand switches).

Command line (for trying the recipe by hand)::

    python test/netns.py up 2      # prints the namespaces and addresses
    ip netns exec gmss18-cli-h0 ...     # (the command lines printed by 'up')
    python test/netns.py down
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["PREFIX", "SUBNET", "Host", "Lab", "StandRun", "available", "cleanup", "probe", "read_probe"]

#: Namespace name prefix of every lab namespace (``cleanup`` removes the leftovers of a killed run).
PREFIX = "gmss18-"
#: Third octet of the lab's private /24 (10.218.<SUBNET>.0/24); it exists only inside the lab.
SUBNET = 77


def available() -> tuple[bool, str]:
    """Whether labs can be created here; else ``(False, why)``."""
    if os.geteuid() != 0:
        return False, "network namespaces need root (CI runs as root: .ci/run)"
    if shutil.which("ip") is None:
        return False, "iproute2 'ip' not found (apt-get install -y iproute2)"
    r = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True)
    if r.returncode != 0:
        return False, f"'ip netns list' failed: {r.stderr.strip()}"
    return True, ""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


def cleanup(prefix: str = PREFIX) -> list[str]:
    """Delete every namespace whose name starts with ``prefix`` (leftovers of a killed run); return them."""
    r = _ip("netns", "list", check=False)
    names = [ln.split()[0] for ln in r.stdout.splitlines() if ln.strip() and ln.split()[0].startswith(prefix)]
    for name in names:
        _kill_namespace_processes(name)
        _ip("netns", "del", name, check=False)
    for d in [*Path("/dev/shm").glob(f"{prefix}*.shm"), *Path(tempfile.gettempdir()).glob(f"{prefix}*")]:
        shutil.rmtree(d, ignore_errors=True)
    return names


def _kill_namespace_processes(ns: str) -> None:
    r = _ip("netns", "pids", ns, check=False)
    for pid in r.stdout.split():
        try:
            os.kill(int(pid), 9)
        except (ProcessLookupError, ValueError):
            pass


@dataclass(frozen=True)
class Host:
    """One simulated host: its namespace, address and switch port."""

    index: int
    netns: str
    address: str
    port: str


class Lab:
    """``n_hosts`` namespaces on one private bridge; :meth:`close` (or ``with``) removes everything.

    Parameters
    ----------
    n_hosts : int
        Number of host namespaces (>= 1).
    subnet : int
        Third octet of the private /24.
    multicast : bool
        ``False``: the bridge forwards no multicast (only unicast discovery can work).
    tag : str, optional
        Part of the namespace names (default: a fresh random tag, so labs never collide).
    """

    def __init__(self, n_hosts: int = 2, *, subnet: int = SUBNET, multicast: bool = True, tag: str | None = None) -> None:
        ok, why = available()
        if not ok:
            raise RuntimeError(why)
        if n_hosts < 1 or n_hosts > 200:
            raise ValueError(f"n_hosts must be 1..200, got {n_hosts}")
        self.tag = tag or uuid.uuid4().hex[:6]
        self.switch = f"{PREFIX}{self.tag}-sw"
        self.hosts: list[Host] = []
        self._dir = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{self.tag}-"))
        self._procs: list[subprocess.Popen] = []
        try:
            _ip("netns", "add", self.switch)
            sw = ("-n", self.switch)
            _ip(*sw, "link", "set", "lo", "up")
            _ip(*sw, "link", "add", "br0", "type", "bridge")
            _ip(*sw, "link", "set", "br0", "up")
            for i in range(n_hosts):
                h = Host(i, f"{PREFIX}{self.tag}-h{i}", f"10.218.{subnet}.{10 + i}", f"p{i}")
                _ip("netns", "add", h.netns)
                self.hosts.append(h)
                _ip(*sw, "link", "add", h.port, "type", "veth", "peer", "name", "eth0", "netns", h.netns)
                _ip(*sw, "link", "set", h.port, "master", "br0")
                _ip(*sw, "link", "set", h.port, "up")
                if not multicast:
                    subprocess.run(["ip", "netns", "exec", self.switch, "bridge", "link", "set", "dev", h.port,
                                    "mcast_flood", "off"], check=True, capture_output=True)
                hn = ("-n", h.netns)
                _ip(*hn, "link", "set", "lo", "up")
                _ip(*hn, "addr", "add", f"{h.address}/24", "dev", "eth0")
                _ip(*hn, "link", "set", "eth0", "up")
                (self._dir / f"machine-id-{i}").write_text(uuid.uuid4().hex + "\n")
                self._shm_dir(h).mkdir(mode=0o1777)
            if not multicast:
                _ip(*sw, "link", "set", "br0", "type", "bridge", "mcast_snooping", "0")
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ processes

    def command(self, host: int | Host, argv: Sequence[str]) -> list[str]:
        """The command line that runs ``argv`` on ``host`` (its namespace, own /dev/shm and machine id)."""
        h = self.hosts[host] if isinstance(host, int) else host
        mid = self._dir / f"machine-id-{h.index}"
        shm = self._shm_dir(h)
        # never run on the machine's own /dev/shm (Fast DDS would then see one host): exit 97 if a mount fails
        setup = (f"mount --bind {shlex.quote(str(shm))} /dev/shm || exit 97; "
                 f"[ ! -e /etc/machine-id ] || mount --bind {shlex.quote(str(mid))} /etc/machine-id || exit 97; "
                 "exec \"$@\"")
        return ["ip", "netns", "exec", h.netns, "sh", "-c", setup, "sh", *argv]

    def _shm_dir(self, h: Host) -> Path:
        """The host's /dev/shm: a directory of the machine's /dev/shm (tmpfs), shared by the host's processes."""
        base = Path("/dev/shm") if Path("/dev/shm").is_dir() else self._dir
        return base / f"{h.netns}.shm"

    def popen(self, host: int | Host, argv: Sequence[str], *, env: Mapping[str, str] | None = None,
              **kwargs) -> subprocess.Popen:
        """Start ``argv`` on ``host`` (tracked: :meth:`close` kills it if still running)."""
        p = subprocess.Popen(self.command(host, argv), env=None if env is None else dict(env), **kwargs)
        self._procs.append(p)
        return p

    def run(self, host: int | Host, argv: Sequence[str], **kwargs) -> subprocess.CompletedProcess:
        """Run ``argv`` on ``host`` to completion."""
        return subprocess.run(self.command(host, argv), **kwargs)

    def peers_of(self, host: int, *others: int) -> str:
        """``ROS_STATIC_PEERS`` for ``host``: the addresses of ``others`` (default: every other host)."""
        idx = others or tuple(i for i in range(len(self.hosts)) if i != host)
        return ";".join(self.hosts[i].address for i in idx)

    def sent_bytes(self, host: int) -> int:
        """Bytes ``host`` has sent into the switch so far (the switch port's receive counter)."""
        import json

        r = _ip("-j", "-s", "-n", self.switch, "link", "show", self.hosts[host].port)
        return int(json.loads(r.stdout)[0]["stats64"]["rx"]["bytes"])

    def shm_segments(self, host: int) -> list[int]:
        """Sizes (bytes) of the Fast DDS shared-memory segments (``fastrtps_<id>``) of the processes on ``host``
        (one per participant; 512 kB + overhead with Fast DDS's defaults)."""
        d = self._shm_dir(self.hosts[host])
        return sorted(f.stat().st_size for f in d.glob("fastrtps_*")
                      if not f.name.startswith("fastrtps_port") and not f.name.endswith("_el"))

    # ------------------------------------------------------------------ faults

    def link_down(self, host: int) -> None:
        """Pull the cable of ``host``: its switch port goes down."""
        _ip("-n", self.switch, "link", "set", self.hosts[host].port, "down")

    def link_up(self, host: int) -> None:
        """Plug the cable of ``host`` back in."""
        _ip("-n", self.switch, "link", "set", self.hosts[host].port, "up")

    def kill_host(self, host: int) -> None:
        """Kill -9 every process in the namespace of ``host`` (a host that loses power)."""
        _kill_namespace_processes(self.hosts[host].netns)

    # ------------------------------------------------------------------ lifetime

    def close(self) -> None:
        """Kill the lab's processes and delete its namespaces and files (idempotent)."""
        for p in self._procs:
            if p.poll() is None:
                p.kill()
        for p in self._procs:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                pass
        for h in self.hosts:
            _kill_namespace_processes(h.netns)
            _ip("netns", "del", h.netns, check=False)
            shutil.rmtree(self._shm_dir(h), ignore_errors=True)
        _ip("netns", "del", self.switch, check=False)
        self.hosts = []
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> Lab:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def wait_until(pred, timeout: float, period: float = 0.1):
    """Poll ``pred()`` every ``period`` s until it is truthy or ``timeout`` s passed; its last value."""
    import time

    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v or time.monotonic() > deadline:
            return v
        time.sleep(period)


def probe(out: str, seconds: float = 0.0) -> int:
    """Record what a ROS tool on this host sees: every ``/gmss/summary`` (rows), ``/player/status`` and
    ``/diagnostics`` status, one JSON line each ``{"t": monotonic s, "topic": ..., "data": ...}`` in ``out``.

    Runs until SIGINT/SIGTERM (or ``seconds`` > 0).  Started on a lab host by the multi-host tests and bench
    (the test process itself is outside the lab's network).
    """
    import json
    import signal
    import time

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from std_msgs.msg import String

    from gmss_ros.nodes.messages import summary_rows
    from gmss_ros.nodes.topics import latched_qos

    rclpy.init()
    node = rclpy.create_node(f"netns_probe_{os.getpid()}")
    fh = open(out, "a", buffering=1)  # noqa: SIM115 - closed at exit

    def write(topic: str, data) -> None:
        fh.write(json.dumps({"t": time.monotonic(), "topic": topic, "data": data}) + "\n")

    def diag(msg) -> None:
        write("/diagnostics", [{"name": st.name, "level": st.level[0] if isinstance(st.level, bytes) else int(st.level),
                                "message": st.message, "values": {kv.key: kv.value for kv in st.values}}
                               for st in msg.status])

    node.create_subscription(DiagnosticArray, "/gmss/summary", lambda m: write("/gmss/summary", summary_rows(m)),
                             latched_qos())
    node.create_subscription(String, "/player/status", lambda m: write("/player/status", json.loads(m.data)),
                             latched_qos())
    node.create_subscription(DiagnosticArray, "/diagnostics", diag, 100)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    write("probe", "up")
    end = time.monotonic() + seconds if seconds > 0 else float("inf")
    try:
        while not stop and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    finally:
        fh.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _main(argv: list[str]) -> int:
    if argv and argv[0] == "probe" and len(argv) >= 2:
        return probe(argv[1], float(argv[2]) if len(argv) > 2 else 0.0)
    if not argv or argv[0] not in ("up", "down"):
        print("usage: python test/netns.py up [N] | down | probe OUT.jsonl [SECONDS]", file=sys.stderr)
        return 2
    if argv[0] == "down":
        print("removed:", " ".join(cleanup()) or "nothing")
        return 0
    lab = Lab(int(argv[1]) if len(argv) > 1 else 2, tag="cli")
    for h in lab.hosts:  # the shell of a host: its own /dev/shm and machine id, as the tests run the nodes
        print(f"{h.netns}: {h.address}  shell: {shlex.join(lab.command(h, ['bash']))}")
    print("remove with: python test/netns.py down")
    return 0



# ---------------------------------------------------------------------------------------------- the stand on a lab


class StandRun:
    """The package's node processes on the hosts of a :class:`Lab`, as a user starts them on a stand.

    Every host gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, ``ROS_STATIC_PEERS`` = the other hosts'
    addresses and the same ``ROS_DOMAIN_ID`` (override per process with ``env``); ``profile`` sets
    ``FASTRTPS_DEFAULT_PROFILES_FILE`` on every host (``None``: Fast DDS's defaults).  Each process writes
    its output to ``<logs>/<name>.log``; :meth:`probe` records the result topics on a host.
    """

    def __init__(self, lab: Lab, logs: Path, *, domain_id: int = 18, profile: str | None = None,
                 bin_dir: str | Path | None = None) -> None:
        self.lab, self.logs = lab, Path(logs)
        self.logs.mkdir(parents=True, exist_ok=True)
        self.domain_id, self.profile = domain_id, profile
        self.bin = Path(bin_dir) if bin_dir else Path(sys.executable).parent
        self.procs: dict[str, subprocess.Popen] = {}
        self._files: list = []

    def env(self, host: int, **extra: str) -> dict[str, str]:
        env = dict(os.environ)
        env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        env.update(ROS_DOMAIN_ID=str(self.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                   ROS_STATIC_PEERS=self.lab.peers_of(host), PYTHONUNBUFFERED="1",
                   ROS_LOG_DIR=str(self.logs / "ros"))
        if self.profile:
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(self.profile)
        env.update(extra)
        return {k: v for k, v in env.items() if v is not None}

    def start(self, name: str, host: int, exe: str, args: Sequence[str] = (), **env: str) -> subprocess.Popen:
        """Start console script ``exe`` (``player``, ``coupling``, ``bounds``) with ``--ros-args args``."""
        script = self.bin / exe
        argv = [str(script)] if script.exists() else [sys.executable, "-m", f"gmss_ros.nodes.{exe}"]
        fh = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 - closed by close()
        self._files.append(fh)
        p = self.lab.popen(host, [*argv, "--ros-args", *args], env=self.env(host, **env), stdout=fh,
                           stderr=subprocess.STDOUT)
        self.procs[name] = p
        return p

    def probe(self, name: str, host: int, **env: str) -> Path:
        """Start a recorder of /gmss/summary, /player/status, /diagnostics on ``host``; return its file."""
        out = self.logs / f"{name}.jsonl"
        out.write_text("")
        fh = open(self.logs / f"{name}.log", "w")  # noqa: SIM115
        self._files.append(fh)
        # this file run as a script on the host (it is not part of the installed package)
        argv = [sys.executable, str(Path(__file__).resolve()), "probe", str(out)]
        self.procs[name] = self.lab.popen(host, argv, env=self.env(host, **env), stdout=fh, stderr=subprocess.STDOUT)
        return out

    def log(self, name: str) -> str:
        try:
            return (self.logs / f"{name}.log").read_text()
        except OSError:
            return ""

    def wait_log(self, name: str, text: str, timeout: float) -> bool:
        """Wait until ``text`` is in the output of process ``name`` (False on timeout or its exit without it)."""
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log(name):
                return True
            if self.procs[name].poll() is not None:
                return text in self.log(name)
            time.sleep(0.05)
        return False

    def stop(self, name: str, timeout: float = 10.0) -> int | None:
        """SIGINT ``name`` and wait for it (kill after ``timeout``); its exit code."""
        import signal

        p = self.procs.get(name)
        if p is None:
            return None
        if p.poll() is None:
            # the process is the shell 'ip netns exec' execs into the command: signal reaches the node
            p.send_signal(signal.SIGINT)
        try:
            return p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            return p.wait()

    def close(self) -> None:
        for name in reversed(list(self.procs)):
            self.stop(name, timeout=5.0)
        for fh in self._files:
            fh.close()


def read_probe(path: Path, topic: str | None = None) -> list[dict]:
    """The records of a probe file (optionally of one topic), in arrival order."""
    import json

    out = []
    try:
        text = Path(path).read_text()
    except OSError:
        return out
    for line in text.splitlines():
        try:
            rec = json.loads(line)
        except ValueError:  # a line being written
            continue
        if topic is None or rec["topic"] == topic:
            out.append(rec)
    return out


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
