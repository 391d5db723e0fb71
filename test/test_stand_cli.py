"""``gmss stand`` as a user meets it: run in a terminal-like subprocess, Ctrl-C, a node that dies, bad input.

The command runs in its own session and gets Ctrl-C the way a terminal sends it: SIGINT to its whole
process group (the node processes run in their own sessions, so each gets exactly one SIGINT from
the stand).  What it prints is read back; the test's own subscription on the same domain checks what
the nodes published.  Children are checked gone through ``/proc`` after every run.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from gmss_ros import exit_codes
from gmss_ros.cli import main as gmss_main
from gmss_ros.io.bag import read_force_bag, write_force_bag
from gmss_ros.io.models import load_model_set
from gmss_ros.nodes.bounds import summary_rows
from gmss_ros.nodes.topics import latched_qos
from gmss_ros.stand import describe_exit, route_parameters, StandUsageError
from ros_helpers import REPO

PARAMS = REPO / "config" / "galileo.yaml"
BAG = REPO / "bags" / "galileo_liftoff"
_GMSS = Path(sys.executable).parent / "gmss"
GMSS = [str(_GMSS)] if _GMSS.exists() else [sys.executable, "-m", "gmss_ros.cli"]

pytestmark = pytest.mark.filterwarnings("ignore:force history:RuntimeWarning")


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


class StandRun:
    """``gmss stand ...`` started as from a terminal: own session (foreground process group), output in files."""

    def __init__(self, tmp_path: Path, args: list[str], env: dict) -> None:
        self.out_path, self.err_path = tmp_path / "stand.out", tmp_path / "stand.err"
        with open(self.out_path, "w") as out, open(self.err_path, "w") as err:
            self.p = subprocess.Popen([*GMSS, "stand", *args], env=env, stdout=out, stderr=err, cwd=str(REPO),
                                      start_new_session=True)

    def stdout(self) -> str:
        return self.out_path.read_text(errors="replace")

    def stderr(self) -> str:
        return self.err_path.read_text(errors="replace")

    def wait_out(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.stdout():
                return True
            if self.p.poll() is not None:
                return text in self.stdout()
            time.sleep(0.05)
        return False

    def pids(self) -> dict[str, int]:
        return {m[0]: int(m[1]) for m in re.findall(r"\[stand\] started (\w+) \(pid (\d+)\)", self.stdout())}

    def ctrl_c(self) -> None:
        os.killpg(self.p.pid, signal.SIGINT)  # what the terminal does: SIGINT to the foreground process group

    def wait(self, timeout: float) -> int:
        try:
            return self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            raise AssertionError(f"gmss stand did not exit within {timeout} s:\n{self.stdout()[-3000:]}") from None

    def cleanup(self) -> None:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(30)
            except subprocess.TimeoutExpired:
                self.p.kill()
        for pid in self.pids().values():  # never leave a node behind, even when an assertion failed
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)

    def report(self) -> str:
        return f"--- stdout:\n{self.stdout()[-4000:]}\n--- stderr:\n{self.stderr()[-2000:]}"


@pytest.fixture
def run_stand(ros_env, tmp_path):
    runs: list[StandRun] = []

    def start(*args: str) -> StandRun:
        r = StandRun(tmp_path, ["--domain-id", str(ros_env.domain_id), *args], ros_env.subprocess_env())
        runs.append(r)
        return r

    yield start
    for r in runs:
        r.cleanup()


def _gone(pids, timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(_alive(p) for p in pids):
            return True
        time.sleep(0.1)
    return False


# ---------------------------------------------------------------------------------------------- full runs


def test_stand_with_a_bag_then_ctrl_c_stops_every_node_once_and_cleanly(ros_env, run_stand):
    summary = ros_env.collector("/gmss/summary", DiagnosticArray, latched_qos())
    stand = run_stand("--params-file", str(PARAMS), "--bag", str(BAG), "--rate", "0")
    assert stand.wait_out("[stand] summary final", 180), stand.report()
    # another tool on the domain sees the same summary the stand reported
    assert ros_env.spin_until(lambda: any(summary_rows(m)[0]["state"] == "final" for m in summary.messages), 20)
    rows = next(summary_rows(m) for m in summary.messages if summary_rows(m)[0]["state"] == "final")
    assert all(r["level"] == 0 for r in rows) and rows[0]["force_samples"] == "20001", rows[0]
    assert f"[stand] summary final: {len(rows)} rows, 20001 samples, worst level OK" in stand.stdout()
    assert stand.wait_out("[stand] player finished the bag (exit code 0)", 30), stand.report()
    pids = stand.pids()
    assert set(pids) == {"coupling", "bounds", "player"}, stand.report()
    assert all(_alive(pids[n]) for n in ("coupling", "bounds")), stand.report()

    stand.ctrl_c()
    assert stand.wait(60) == 0, stand.report()
    out = stand.stdout()
    lines = out.splitlines()
    # order of events, each node's output prefixed with its name
    i_ready = lines.index(next(ln for ln in lines if ln.startswith("[stand] ready: coupling and bounds are up")))
    i_player = lines.index(next(ln for ln in lines if ln.startswith("[stand] started player")))
    assert i_ready < i_player
    assert any(ln.startswith("[coupling] ") and "coupled galileo_sc" in ln for ln in lines)
    assert any(ln.startswith("[bounds] ") and "final summary: 20001 force" in ln for ln in lines)
    assert any(ln.startswith("[player] ") and "done: 201 blocks, 20001 samples published" in ln for ln in lines)
    assert "[stand] SIGINT received: stopping bounds, coupling" in out
    for node in ("coupling", "bounds"):
        # exactly one SIGINT reached each node (a second one would have killed it), and it stopped cleanly
        assert sum(ln.startswith(f"[{node}] ") and "SIGINT received, shutting down" in ln for ln in lines) == 1, out
        assert f"[stand] {node} stopped (exit code 0)" in out
    assert "Traceback" not in out + stand.stderr()
    assert _gone(pids.values()), stand.report()


def _short_bag(tmp_path: Path, channels=None) -> Path:
    """The first 2000 samples (0.4 s) of the shipped event (``channels``: other names for the LV modes)."""
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    return Path(write_force_bag(tmp_path / "short", bag.times[:2000], bag.modal_force[:2000],
                                modal_channels=list(channels or ms.launch_vehicle.mode_labels), block_size=100))


def test_once_with_a_partial_replay_exits_not_final_and_routes_player_parameters(ros_env, run_stand, tmp_path):
    short = _short_bag(tmp_path)
    stand = run_stand("--params-file", str(PARAMS), "--bag", str(short), "--rate", "0", "--once",
                      "-p", "start_offset:=0.1", "-p", "bounds.publish_rate:=5.0")
    assert stand.wait(180) == exit_codes.NOT_FINAL == 5, stand.report()
    out = stand.stdout()
    assert re.search(r"\[stand\] started player .*-p start_offset:=0\.1", out), out  # routed to the player only
    assert re.search(r"\[stand\] started bounds .*-p publish_rate:=5\.0", out), out
    assert not re.search(r"\[stand\] started (coupling|bounds) .*start_offset", out), out
    assert "[stand] summary partial:" in out and "start_offset=0.1 s" in out, stand.report()
    assert "[stand] coupling stopped (exit code 0)" in out and "[stand] bounds stopped (exit code 0)" in out
    assert _gone(stand.pids().values()), stand.report()


@pytest.mark.parametrize("case,params,code,worst", [
    ("ok", [], 0, "OK"),
    ("warn", ["-p", "bounds.bound_rule:=min"], 3, "WARN"),  # n3_d1: transient 1.61 g > min(Eq. 31, Eq. 32) 1.38 g
    ("error", ["-p", "design_limit_g:=1.0"], 4, "ERROR"),  # transients of 1.6 g above the design limit
])
def test_once_exit_code_tells_final_ok_from_final_warn_and_final_error(run_stand, tmp_path, case, params, code, worst):
    """``--once`` exited 0 for every ``final`` summary, ERROR rows included."""
    stand = run_stand("--params-file", str(PARAMS), "--bag", str(_short_bag(tmp_path)), "--rate", "0", "--once",
                      *params)
    assert stand.wait(180) == code, stand.report()
    out = stand.stdout()
    assert f"[stand] summary final: 18 rows, 2000 samples, worst level {worst}" in out, stand.report()
    assert f"[stand] exit code {code}: {exit_codes.CODES[code]}" in out, stand.report()
    assert _gone(stand.pids().values()), stand.report()


def test_once_ends_incomplete_within_stall_timeout_when_every_block_is_rejected(run_stand, tmp_path):
    """A bag the nodes reject block by block (its modal channels are not the LV's modes).
    ``stand --once`` never ended (the bounds node only reported ``no_data`` and asked whether it was started
    after the player).  Now the summary is ``incomplete`` with the count and the reason, published within
    ``stall_timeout`` (3 s here) of the end of the bag -- not ``final_timeout`` (60 s here) -- and the exit code
    says not final."""
    bag = _short_bag(tmp_path, channels=[f"mode_{k + 1}" for k in range(63)])
    stand = run_stand("--params-file", str(PARAMS), "--bag", str(bag), "--rate", "0", "--once",
                      "-p", "bounds.stall_timeout:=3.0", "-p", "bounds.final_timeout:=60.0")
    assert stand.wait_out("[player] ", 120) and stand.wait_out("done: 20 blocks", 120), stand.report()
    t_done = time.monotonic()
    assert stand.wait(120) == exit_codes.NOT_FINAL, stand.report()
    assert time.monotonic() - t_done < 30.0, stand.report()  # stall_timeout + stopping, far below final_timeout
    out = stand.stdout()
    line = next((ln for ln in out.splitlines() if ln.startswith("[stand] summary incomplete")), "")
    assert "worst level ERROR" in line and ("/lv/modal_force: 20 of 20 blocks rejected: channel 1 is named "
                                            "'mode_1', the model expects 'R1'") in line, stand.report()
    assert "started after the player" not in out + stand.stderr(), stand.report()
    assert _gone(stand.pids().values()), stand.report()


def test_a_node_that_dies_is_reported_with_its_exit_and_last_lines(run_stand):
    stand = run_stand("--params-file", str(PARAMS))
    assert stand.wait_out("[stand] ready", 120), stand.report()
    pids = stand.pids()
    os.kill(pids["bounds"], signal.SIGKILL)
    assert stand.wait(60) == 1, stand.report()
    err = stand.stderr()
    assert "gmss stand: error: bounds died (killed by SIGKILL)" in err, stand.report()
    head, _, tail = err.partition("its last log lines:")
    assert "GMSS bounds of galileo_sc" in tail, err  # the node's own last words
    assert "[stand] coupling stopped (exit code 0)" in stand.stdout(), stand.report()
    assert _gone(pids.values()), stand.report()


def test_a_node_that_does_not_stop_gets_sigterm_then_sigkill(run_stand):
    stand = run_stand("--params-file", str(PARAMS), "--stop-timeout", "1")
    assert stand.wait_out("[stand] ready", 120), stand.report()
    pids = stand.pids()
    os.kill(pids["coupling"], signal.SIGSTOP)  # a hung node: SIGINT and SIGTERM stay pending
    try:
        stand.ctrl_c()
        assert stand.wait(60) == 1, stand.report()
    finally:
        if _alive(pids["coupling"]):
            os.kill(pids["coupling"], signal.SIGKILL)
    out = stand.stdout()
    assert "[stand] coupling still running: sending SIGTERM" in out, out
    assert "[stand] coupling still running: sending SIGKILL" in out, out
    assert "[stand] coupling stopped (killed by SIGKILL)" in out and "[stand] bounds stopped (exit code 0)" in out
    assert _gone(pids.values()), stand.report()


def test_ctrl_c_while_the_nodes_start_stops_them_cleanly(run_stand):
    stand = run_stand("--params-file", str(PARAMS))
    assert stand.wait_out("[stand] started bounds", 60), stand.report()
    stand.ctrl_c()  # before the nodes are up and matched
    assert stand.wait(60) == 0, stand.report()
    out = stand.stdout()
    assert "[stand] ready" not in out and "[stand] SIGINT received: stopping bounds, coupling" in out, out
    assert "[stand] coupling stopped (exit code 0)" in out and "[stand] bounds stopped (exit code 0)" in out, out
    assert "Traceback" not in out + stand.stderr()
    assert _gone(stand.pids().values()), stand.report()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")
def test_the_nodes_stop_when_the_stand_itself_is_killed(run_stand):
    stand = run_stand("--params-file", str(PARAMS))
    assert stand.wait_out("[stand] ready", 120), stand.report()
    pids = stand.pids()
    stand.p.kill()  # kill -9 gmss stand: no chance to stop anything itself
    stand.p.wait()
    assert _gone(pids.values(), 30), pids  # each node got SIGTERM from the kernel and stopped


def test_a_params_file_naming_a_missing_model_is_the_first_and_only_line(run_stand, tmp_path):
    """The model was named only on the second line (the node's, under "coupling rejected its
    input"); now the stand loads the models the nodes will load before starting anything."""
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    spacecraft: missing_sc.yaml\n"
                      f"    launch_vehicle: {REPO / 'config' / 'galileo_lv.yaml'}\n")
    stand = run_stand("--params-file", str(params))
    assert stand.wait(60) == 2, stand.report()
    err = stand.stderr()
    assert err.splitlines() == [f"gmss stand: error: --params-file {params}: parameter 'spacecraft': model file "
                                f"'missing_sc.yaml' not found (tried {tmp_path / 'missing_sc.yaml'})"], err
    assert stand.pids() == {} and "[stand] started" not in stand.stdout(), stand.report()


def test_a_model_named_in_one_node_section_or_by_p_is_checked_for_that_node(tmp_path, capsys):
    params = tmp_path / "params.yaml"
    params.write_text(f"/**:\n  ros__parameters:\n    spacecraft: {REPO / 'config' / 'galileo_sc.yaml'}\n"
                      f"    launch_vehicle: {REPO / 'config' / 'galileo_lv.yaml'}\n"
                      "bounds:\n  ros__parameters:\n    launch_vehicle: no_lv.yaml\n")
    assert gmss_main(["stand", "--params-file", str(params)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"gmss stand: error: --params-file {params}: bounds: parameter 'launch_vehicle': model file 'no_lv.yaml' "
        f"not found (tried {tmp_path / 'no_lv.yaml'})"]
    assert gmss_main(["stand", "--params-file", str(PARAMS), "-p", "coupling.spacecraft:=gone.yaml"]) == 2
    assert "coupling: parameter 'spacecraft': model file 'gone.yaml' not found" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- bad input


def _corrupt_bag(tmp_path: Path) -> Path:
    ms = load_model_set(PARAMS)
    bag = read_force_bag(BAG)
    path = write_force_bag(tmp_path / "flipped", bag.times[:500], bag.modal_force[:500],
                           modal_channels=list(ms.launch_vehicle.mode_labels), block_size=100)
    mcap = next(Path(path).glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[len(data) // 3] ^= 0x10  # one flipped bit inside a chunk
    mcap.write_bytes(bytes(data))
    return Path(path)


@pytest.mark.parametrize("case", ["missing_params", "bad_yaml", "unknown_param", "wrong_node_param", "missing_bag",
                                  "flipped_bit", "domain", "once_without_bag", "negative_rate",
                                  "player_param_without_bag"])
def test_bad_input_is_one_line_and_exit_2_before_anything_starts(case, tmp_path, capsys):
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("/**:\n  ros__parameters: [\n")
    args, want = {
        "missing_params": (["--params-file", str(tmp_path / "nope.yaml")], "nope.yaml: file not found"),
        "bad_yaml": (["--params-file", str(bad_yaml)], "bad.yaml: not valid YAML at line"),
        "unknown_param": (["--params-file", str(PARAMS), "-p", "raet:=2"],
                          "-p raet:=2: no node of gmss_ros declares 'raet' (did you mean rate?)"),
        "wrong_node_param": (["--params-file", str(PARAMS), "-p", "coupling.rate:=2"],
                             "-p coupling.rate:=2: coupling declares no parameter 'rate'"),
        "missing_bag": (["--params-file", str(PARAMS), "--bag", str(tmp_path / "nobag")], "nobag: not found"),
        "flipped_bit": (["--params-file", str(PARAMS), "--bag", "FLIPPED"], "flipped"),
        "domain": (["--params-file", str(PARAMS), "--domain-id", "300"], "--domain-id=300: outside 0..232"),
        "once_without_bag": (["--params-file", str(PARAMS), "--once"], "--once needs --bag"),
        "negative_rate": (["--params-file", str(PARAMS), "--bag", str(BAG), "--rate", "-1"], "--rate -1: must be >= 0"),
        "player_param_without_bag": (["--params-file", str(PARAMS), "-p", "start_offset:=1"],
                                     "-p start_offset:=1: a player parameter, but no --bag"),
    }[case]
    if case == "flipped_bit":
        args[-1] = str(_corrupt_bag(tmp_path))
    code = gmss_main(["stand", *args])
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gmss stand: error: ") and want in lines[0], err
    assert "[stand] started" not in out  # nothing was started


def test_missing_params_file_from_the_command_line(tmp_path):
    r = subprocess.run([*GMSS, "stand", "--params-file", "nope.yaml"], capture_output=True, text=True, timeout=60,
                       cwd=tmp_path)
    assert r.returncode == 2 and r.stderr == "gmss stand: error: --params-file nope.yaml: file not found\n", r
    assert r.stdout == ""


def test_corrupt_bag_line_names_the_file(tmp_path, capsys):
    path = _corrupt_bag(tmp_path)
    assert gmss_main(["stand", "--params-file", str(PARAMS), "--bag", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and ("CRC" in err or "crc" in err), err


# ---------------------------------------------------------------------------------------------- helpers


def test_parameters_go_to_the_nodes_that_declare_them():
    r = route_parameters(["rate:=0.5", "spacecraft:=my_sc.yaml", "use_sim_time:=true", "bounds.publish_rate:=5.0",
                          "design_limit_g:=3.0"])
    assert r["player"] == ["rate:=0.5", "use_sim_time:=true"]
    assert r["coupling"] == ["spacecraft:=my_sc.yaml", "use_sim_time:=true"]
    assert r["bounds"] == ["spacecraft:=my_sc.yaml", "use_sim_time:=true", "publish_rate:=5.0", "design_limit_g:=3.0"]
    for bad in ("rate", "rate=1", ":=1", "bounds.nope:=1"):
        with pytest.raises(StandUsageError):
            route_parameters([bad])


def test_describe_exit():
    assert describe_exit(0) == "exit code 0" and describe_exit(2) == "exit code 2"
    assert describe_exit(-9) == "killed by SIGKILL" and describe_exit(None) == "still running"
