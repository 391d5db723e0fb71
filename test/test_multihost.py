"""The stand across hosts: the nodes in different network namespaces joined by a private bridge.

Each host is a Linux network namespace (``test/netns.py``: own ``eth0`` on 10.218.77.0/24, own
``/dev/shm`` and machine id, so Fast DDS cannot bypass the link through shared memory; the bridge has no
link to the machine's network: nothing leaves the lab).  The nodes run as a user starts them on a stand:
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, ``ROS_STATIC_PEERS`` = the other hosts, one ``ROS_DOMAIN_ID``.
A probe process on the analysis host records ``/gmss/summary``, ``/player/status`` and ``/diagnostics``.
Truth: ``table1`` on the bag (offline, same models), as in ``test_stand.py``.

Needs root and iproute2: skipped otherwise, with the reason (``.ci/run`` runs as root).
"""
from __future__ import annotations

import os
import time
import warnings
from pathlib import Path

import pytest

from netns import Lab, StandRun, available, read_probe, wait_until
from ros_helpers import assert_no_claim, assert_rows_equal_to

OK, WHY = available()
pytestmark = [
    pytest.mark.skipif(not OK, reason=f"multi-host stand tests skipped: {WHY}"),
    pytest.mark.filterwarnings("ignore:force history:RuntimeWarning"),
]

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"
PROFILE = REPO / "gmss_ros" / "data" / "fastdds_network.xml"
END_STATES = ("final", "partial", "incomplete", "no_data", "stalled")
#: Fast DDS's default participant lease duration (s): an outage longer than this unmatches the hosts
LEASE = 20.0
#: The rest of the matrix (each variant passed when this was written): opt-in to keep ``make test`` near 3 min
ALL = bool(os.environ.get("GMSS_MULTIHOST_ALL"))


def _opt_in(what: str):
    return pytest.mark.skipif(not ALL, reason=f"{what}: opt-in (GMSS_MULTIHOST_ALL=1), to keep the suite's time")


@pytest.fixture(scope="module")
def reference():
    from gmss_ros.dynamics import table1
    from gmss_ros.io.bag import read_force_bag
    from gmss_ros.io.models import load_model_set

    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return bag, table1(ms.spacecraft, ms.launch_vehicle, bag.modal_force, 1.0 / bag.sample_rate)


@pytest.fixture
def lab2(tmp_path):
    lab = Lab(2)
    run = StandRun(lab, tmp_path / "logs")
    try:
        yield lab, run
    finally:
        run.close()
        lab.close()


def _nodes(run: StandRun, coupling_host: int = 1, bounds_host: int = 1, **bounds_params) -> Path:
    """coupling and bounds as the README starts them, and the probe on the bounds host; returns the probe file
    once both nodes said they are up."""
    extra = [a for k, v in bounds_params.items() for a in ("-p", f"{k}:={v}")]
    run.start("coupling", coupling_host, "coupling", ["--params-file", str(PARAMS)])
    run.start("bounds", bounds_host, "bounds", ["--params-file", str(PARAMS), *extra])
    probe = run.probe("probe", bounds_host)
    assert run.wait_log("coupling", "coupled ", 90), run.log("coupling")
    assert run.wait_log("bounds", "GMSS bounds of ", 90), run.log("bounds")
    # the player waits only for its own subscribers: before it plays, the bounds node must see coupling's
    # /sc/acceleration across the link (what `gmss stand` calls ready), else the response stream misses the
    # start of the event and the summary is rightly incomplete; then a margin for the writer side of the match
    # (DDS discovery is asymmetric: the reader can see the writer first)
    def responses_matched():
        return any(st["name"].endswith("inputs") and st["values"].get("response_publishers") == "1"
                   for rec in read_probe(probe, "/diagnostics") for st in rec["data"])

    assert wait_until(responses_matched, 60), run.log("bounds")[-2000:]
    time.sleep(2.0)
    return probe




def _end_rows(probe: Path, timeout: float, states=END_STATES, after: float = 0.0):
    """Rows of the first summary (recorded after monotonic ``after``) in one of ``states``."""
    def found():
        for rec in read_probe(probe, "/gmss/summary"):
            if rec["t"] >= after and rec["data"] and rec["data"][0]["state"] in states:
                return rec["data"]
        return None

    return wait_until(found, timeout)


def _under_way(probe: Path, bag_time: float, timeout: float = 60.0) -> None:
    ok = wait_until(lambda: any((r["data"].get("bag_time") or 0.0) >= bag_time for r in read_probe(probe, "/player/status")),
               timeout, 0.02)
    assert ok, read_probe(probe, "/player/status")[-3:]


def bag_bytes(bag) -> int:
    """Payload bytes of one replay of the bag (/lv/modal_force and /lv/force samples with their time column)."""
    n = bag.times.size
    width = bag.modal_force.shape[1] + 1 + (bag.physical_force.shape[1] + 1 if bag.physical_force is not None else 0)
    return 8 * n * width






def _play(run: StandRun, name: str, host: int, rate: float, *extra: str, bag: Path = BAG, **env: str):
    return run.start(name, host, "player", ["-p", f"bag:={bag}", "-p", f"rate:={rate}", *extra], **env)


def _player(run: StandRun, probe: Path, name: str, rate: float, *extra: str, bag: Path = BAG):
    """A player on host 0 that found its subscribers, with its process name.

    Seen once in ~40 starts here: a new player and the analysis host never discovered each other (neither side
    listed the other for 60 s, by unicast peers nor multicast; the next start worked).  The recipe tests are
    about the results, not that Fast DDS fault: such a start is retried once, with a warning in the test output.
    """
    for attempt in (1, 2):
        t0, pname = time.monotonic(), name if attempt == 1 else f"{name}_again"
        p = _play(run, pname, 0, rate, "-p", "wait_timeout:=30.0", *extra, bag=bag)
        wait_until(lambda: p.poll() is not None or any(
            r["t"] >= t0 and r["data"]["event"] != "waiting" for r in read_probe(probe, "/player/status")), 60, 0.02)
        if p.poll() == 3 and attempt == 1:
            warnings.warn(f"{name}: no DDS discovery between the hosts within 30 s, started again:\n{run.log(pname)}")
            continue
        return p, pname
    raise AssertionError("unreachable")


# ---------------------------------------------------------------------------------------------- across hosts


def _replay(lab: Lab, run: StandRun, probe: Path, reference, name: str, rate: float, *extra: str,
            outage: float = 0.0) -> None:
    """Play the bag once from host 0; with ``outage``, pull host 0's cable that long from t = 1.5 s of the event.
    The summary must end ``final``, OK, equal to ``table1``, with every block carried by the link."""
    bag, ref = reference
    t0, sent0 = time.monotonic(), lab.sent_bytes(0)
    player, name = _player(run, probe, name, rate, *extra)
    if outage:
        _under_way(probe, 1.5)
        lab.link_down(0)
        time.sleep(outage)
        lab.link_up(0)
    rows = _end_rows(probe, 90, ("final", "partial", "incomplete", "no_data"), after=t0)
    assert player.wait(30) == 0, run.log(name)
    # the blocks crossed the link (not the machine's shared memory): at least both force topics' payload
    assert lab.sent_bytes(0) - sent0 > bag_bytes(bag), (lab.sent_bytes(0) - sent0, bag_bytes(bag))
    assert rows is not None, run.log("bounds")[-3000:]
    assert rows[0]["state"] == "final", (name, rows[0], run.log("bounds")[-3000:])
    assert all(r["level"] == 0 for r in rows), rows
    assert_rows_equal_to(rows, ref, bag.times.size)


@pytest.mark.parametrize("profile", [
    False, pytest.param(True, marks=_opt_in("two hosts with the profile (the three-host test runs with it)"))],
    ids=["fastdds_defaults", "network_profile"])
def test_two_hosts_final_equals_table1_also_after_a_short_outage(tmp_path, reference, profile):
    """Player on host 0, coupling + bounds on host 1 (the README's two-host recipe): rate 1, rate 0, then rate 1
    with the player's cable pulled for 2 s (0.5 s with the profile) mid-event: shorter than Fast DDS's 20-s
    participant lease, so the reliable writers keep every block and repair the loss once the link is back."""
    lab = Lab(2)
    run = StandRun(lab, tmp_path / "logs", profile=str(PROFILE) if profile else None)
    try:
        probe = _nodes(run)
        # which profile the nodes run with, from their shared-memory segments (8 MB with the profile, else 512 kB)
        segs = lab.shm_segments(1)  # coupling, bounds and the probe
        assert len(segs) >= 3 and all((s >= 8 << 20) == profile for s in segs), segs
        _replay(lab, run, probe, reference, "player_rate1", 1.0)
        _replay(lab, run, probe, reference, "player_rate0", 0.0)
        _replay(lab, run, probe, reference, "player_outage", 1.0, outage=0.5 if profile else 2.0)
        assert "Traceback" not in run.log("coupling") + run.log("bounds")
    finally:
        run.close()
        lab.close()


@pytest.mark.parametrize("profile", [
    pytest.param(False, marks=_opt_in("three hosts with Fast DDS's defaults (the two-host test runs without it)")),
    True], ids=["fastdds_defaults", "network_profile"])
def test_three_hosts_final_equals_table1_also_after_a_short_outage(tmp_path, reference, profile):
    """Player, coupling and bounds each on its own host (the bounds node gets its responses across the link too):
    rate 1, rate 0, then rate 1 with the player's cable pulled for 0.5 s (2 s without the profile)."""
    lab = Lab(3)
    run = StandRun(lab, tmp_path / "logs", profile=str(PROFILE) if profile else None)
    try:
        probe = _nodes(run, coupling_host=1, bounds_host=2)
        for h in (1, 2):  # coupling and bounds (and the probe on host 2) run with the profile, or without
            segs = lab.shm_segments(h)
            assert segs and all((s >= 8 << 20) == profile for s in segs), (h, segs)
        two = "wait_for_subscribers:=['/lv/modal_force:2']"
        for rate in (1.0, 0.0):
            _replay(lab, run, probe, reference, f"player_{rate:g}", rate, "-p", two)
        _replay(lab, run, probe, reference, "player_outage", 1.0, "-p", two, outage=0.5 if profile else 2.0)
        assert lab.sent_bytes(1) > 2 * 8 * reference[0].times.size * 22  # /sc/acceleration (21 channels) twice
    finally:
        run.close()
        lab.close()


# ---------------------------------------------------------------------------------------------- the link drops out


@_opt_in("30-s outage after which the player is gone (bench_multihost.py measures it too)")
def test_outage_longer_than_the_lease_says_what_was_lost(lab2, reference):
    """30 s down at t = 1.5 s (past Fast DDS's 20-s lease and the player's 30-s final wait): the bounds node
    says ``stalled`` with the time of the last sample, then ``incomplete`` with the counts; never ``final``,
    never an exceedance."""
    bag, ref = reference
    lab, run = lab2
    probe = _nodes(run)
    player, pname = _player(run, probe, "player", 1.0)
    _under_way(probe, 1.5)
    t_down = time.monotonic()
    lab.link_down(0)
    stalled = _end_rows(probe, 20, ("stalled",), after=t_down)
    assert stalled is not None, run.log("bounds")[-3000:]
    assert "no data for" in stalled[0]["reason"] and "since t=" in stalled[0]["reason"], stalled[0]
    assert_no_claim(stalled)
    # the player does not hang: it finishes the bag and exits once DDS dropped the unreachable host (lease) or
    # after its final wait (then it says the network may be down)
    assert player.wait(LEASE + 25.0) == 0, run.log(pname)
    assert "did not acknowledge" not in run.log(pname) or "network down?" in run.log(pname), run.log(pname)
    time.sleep(max(0.0, t_down + 30.0 - time.monotonic()))
    lab.link_up(0)
    t_up = time.monotonic()
    time.sleep(3.0)
    # whatever the bounds node publishes after the link came back is not a final summary and claims nothing
    summaries = [r["data"] for r in read_probe(probe, "/gmss/summary") if r["t"] >= t_down and r["data"]]
    assert summaries, run.log("bounds")[-3000:]
    for rows in summaries:
        assert rows[0]["state"] != "final", rows[0]
        if rows[0]["state"] != "running":
            assert_no_claim(rows)
    assert summaries[-1][0]["state"] in ("stalled", "incomplete"), (summaries[-1][0], run.log("bounds")[-3000:])
    assert int(summaries[-1][0]["force_samples"]) < bag.times.size
    del t_up


def _long_bag(tmp_path: Path, seconds: float) -> Path:
    """The example record repeated to ``seconds`` of event (modal forces only; table1 is not needed here)."""
    import numpy as np

    from gmss_ros.io.bag import read_force_bag, write_force_bag
    from gmss_ros.io.models import load_model_set

    fb = read_force_bag(BAG)
    n = int(round(seconds * fb.sample_rate)) + 1
    F = np.tile(fb.modal_force, (n // fb.times.size + 1, 1))[:n]
    lv = load_model_set(PARAMS).launch_vehicle
    return write_force_bag(tmp_path / "long", np.arange(n) / fb.sample_rate, F, modal_channels=list(lv.mode_labels),
                           block_size=100)


def test_outage_past_the_lease_while_playing_is_a_gap(lab2, tmp_path):
    """22 s down at t = 1.5 s of a 30-s event at rate 1: the lease expires, the hosts forget each other; once the
    link is back they match again and the blocks published meanwhile are lost (VOLATILE): both nodes name the
    gap with its times, the summary ends ``incomplete`` (never ``final``) with the samples it has."""
    lab, run = lab2
    bag = _long_bag(tmp_path, 30.0)
    probe = _nodes(run)
    player, pname = _player(run, probe, "player", 1.0, bag=bag)
    _under_way(probe, 1.5)
    lab.link_down(0)
    time.sleep(LEASE + 2.0)
    lab.link_up(0)
    assert player.wait(60) == 0, run.log(pname)
    rows = _end_rows(probe, 30, ("final", "incomplete", "no_data"), after=time.monotonic() - 5.0)
    assert rows is not None and rows[0]["state"] == "incomplete", (rows and rows[0], run.log("bounds")[-3000:])
    assert "time gap" in rows[0]["reason"] and "missing between t=1." in rows[0]["reason"], rows[0]
    assert 0 < int(rows[0]["force_samples"]) < 150001, rows[0]
    assert_no_claim(rows)
    assert "time gap" in run.log("coupling"), run.log("coupling")[-2000:]


# ---------------------------------------------------------------------------------------------- a host restarts


def test_analysis_host_restarted_mid_event(lab2):
    """kill -9 of everything on the analysis host at t = 0.5 s of a rate-0.1 replay (40 s: node start-up on a
    busy 2-core machine takes up to ~20 s), then the nodes started again: the player plays on; the new nodes
    say at once that the start of the event is missing (the test stops once they did)."""
    lab, run = lab2
    probe = _nodes(run)
    player, pname = _player(run, probe, "player", 0.1)
    _under_way(probe, 0.5)
    lab.kill_host(1)
    for name in ("coupling", "bounds", "probe"):
        run.procs[name].wait(10)
    probe = run.probe("probe_again", 1)
    run.start("coupling_again", 1, "coupling", ["--params-file", str(PARAMS)])
    run.start("bounds_again", 1, "bounds", ["--params-file", str(PARAMS)])
    assert run.wait_log("coupling_again", "of the event not received on /lv/modal_force", 90), \
        run.log("coupling_again")[-3000:]
    assert run.wait_log("bounds_again", "[summary incomplete]", 30), run.log("bounds_again")[-3000:]
    first = [ln for ln in run.log("bounds_again").splitlines() if "[summary incomplete]" in ln][0]
    # whichever input's first block reaches the restarted bounds node first names the missing start (the restarted
    # coupling node's responses can come before the player's next forces)
    assert any(t in first for t in ("/lv/modal_force", "/sc/acceleration")) and \
        ("of the event not received" in first or "missing" in first), first
    # the player kept going meanwhile and the restarted host receives it
    _under_way(probe, 0.5 + 0.5, 30)
    assert player.poll() is None and "ERROR" not in run.log(pname), run.log(pname)
    rows = _end_rows(probe, 10, ("incomplete",))
    assert rows is not None, run.log("bounds_again")[-3000:]
    assert_no_claim(rows)
    assert run.stop(pname) == 0, run.log(pname)


# ---------------------------------------------------------------------------------------------- discovery mistakes


def test_discovery_mistakes_are_named(tmp_path):
    """The player's wait for subscribers times out with the likely cause, for three mistakes made at once
    (three labs; on host 1 of each a ROS tool subscribed to /player/status, which the players wait for):

    * a static peer address nobody answers at, on a network without multicast (both hosts name a wrong
      address: one correct side would be enough for unicast discovery);
    * the player on another ROS_DOMAIN_ID (peers and multicast fine);
    * SUBNET without ROS_STATIC_PEERS on a network without multicast.

    A fourth lab is the control: the third mistake with multicast carried, where the player plays.
    """
    labs = [Lab(2, multicast=False), Lab(2), Lab(2, multicast=False), Lab(2)]
    runs = [StandRun(lab, tmp_path / f"logs{i}") for i, lab in enumerate(labs)]
    wrong_peer = "10.218.77.99"  # no host answers there
    tool_env = [{"ROS_STATIC_PEERS": "10.218.77.98"}, {}, {"ROS_STATIC_PEERS": ""}, {"ROS_STATIC_PEERS": ""}]
    player_env = [{"ROS_STATIC_PEERS": wrong_peer}, {"ROS_DOMAIN_ID": "19"}, {"ROS_STATIC_PEERS": ""},
                  {"ROS_STATIC_PEERS": ""}]
    try:
        probes = [run.probe("tool", 1, **env) for run, env in zip(runs, tool_env)]
        for probe in probes:
            assert wait_until(lambda: read_probe(probe, "probe"), 60), "probe did not start"
        players = [_play(run, "player", 0, 1.0, "-p", "wait_timeout:=6.0", "-p",
                         "wait_for_subscribers:=['/player/status:1']", **env) for run, env in zip(runs, player_env)]
        for run, p in zip(runs[:3], players):
            assert p.wait(60) == 3, run.log("player")
        assert players[3].wait(60) == 0 and "done: 201 blocks" in runs[3].log("player"), runs[3].log("player")
        errs = [[ln for ln in run.log("player").splitlines() if "ERROR" in ln] for run in runs[:3]]
        assert all(len(e) == 1 for e in errs), errs  # one line each
        peer, domain, nomcast = (e[0] for e in errs)
        assert "ROS_STATIC_PEERS=" + wrong_peer in peer and "no participant answered" in peer, peer
        assert "ROS_DOMAIN_ID=19" in domain, domain
        assert "multicast" in nomcast and "without ROS_STATIC_PEERS" in nomcast, nomcast
        for e in (peer, domain, nomcast):
            assert "no subscriber on ['/player/status:1'] after 6 s" in e and "nothing was published" in e, e
    finally:
        for run in runs:
            run.close()
        for lab in labs:
            lab.close()


def test_lab_leaves_nothing_behind():
    """A lab's namespaces exist while it is open and are gone after close (also after an error)."""
    import subprocess

    lab = Lab(2)
    names = [h.netns for h in lab.hosts] + [lab.switch]
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert all(n in listed for n in names)
    # the lab has no route to anything outside its /24
    r = lab.run(0, ["ip", "route", "get", "1.1.1.1"], capture_output=True, text=True)
    assert r.returncode != 0, r.stdout
    lab.close()
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not any(n in listed for n in names), listed
    assert not list(Path("/dev/shm").glob(f"{lab.tag}*")) and not any(Path("/dev/shm").glob(f"*{lab.tag}*.shm"))
