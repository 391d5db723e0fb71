"""Coupling node in-process: outputs equal the offline library integrator; bad input is reported and skipped.

Truth: :func:`gmss_ros.dynamics.couple` + ``integrator(dt)`` fed the same samples
offline (one call for the whole record), independent of the node's block handling.
"""
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter

from gmss_ros.dynamics import couple
from gmss_ros.io.blocks import encode_block
from gmss_ros.io.models import load_model_set
from gmss_ros.nodes._common import block_publisher_qos
from gmss_ros.nodes.coupling import CouplingNode, StreamChecker
from ros_helpers import REPO
from std_msgs.msg import Float64MultiArray

MODAL = "/lv/modal_force"
CONFIG = REPO / "config" / "galileo.yaml"




@pytest.fixture(scope="module")
def galileo():
    """Galileo models and 0.12 s of its modal forces (600 samples at 5 kHz)."""
    ms = load_model_set(CONFIG)
    times, force, _ = ms.event
    lv, sc = ms.launch_vehicle, ms.spacecraft
    n = 600
    i0 = 2500  # inside the liftoff transient (non-trivial response)
    t = times[i0 : i0 + n] - times[i0]
    F = force[i0 : i0 + n] @ lv.phi_force  # F_l = Phi_lJ F_J (Eq. 15), phi_force is (n_J, L)
    return {"sc": sc, "lv": lv, "t": t, "F": F, "dt": float(times[1] - times[0]), "system": couple(lv, sc)}


def _offline(g, F):
    res = g["system"].integrator(g["dt"]).step(F)
    return res.sc_acceleration(0), res.interface_force(0), res.member_loads(0)


def _node(env):
    overrides = [
        Parameter("spacecraft", value=str(REPO / "config" / "galileo_sc.yaml")),
        Parameter("launch_vehicle", value=str(REPO / "config" / "galileo_lv.yaml")),
        Parameter("diagnostics_period", value=0.2),
    ]
    return env.add(CouplingNode(context=env.context, parameter_overrides=overrides))


def _setup(env):
    node = _node(env)
    pub = env.probe.create_publisher(Float64MultiArray, MODAL, block_publisher_qos())
    cols = {t: env.collector(t) for t in ("/sc/acceleration", "/sc/interface_force", "/sc/member_load")}
    diag = env.collector("/diagnostics", DiagnosticArray, 50)
    assert env.wait_for_match(pub, 1)
    for c in cols.values():
        assert env.wait_for_match(c.subscription, 1)
    return node, pub, cols, diag


def test_outputs_equal_offline_integrator(ros_env, galileo):
    g = galileo
    node, pub, cols, diag = _setup(ros_env)
    labels = list(g["lv"].mode_labels)
    sizes = [1, 99, 100, 37, 263, 100]  # uneven blocks, incl. a 1-sample first block (dt from the next)
    node.checker.dt = g["dt"]  # as if from /lv/event_info (a 1-sample first block cannot give dt)
    edges = np.cumsum([0, *sizes])
    for a, b in zip(edges[:-1], edges[1:]):
        pub.publish(encode_block(g["t"][a:b], g["F"][a:b], labels))
    assert all(c.wait_for(len(sizes), 20) for c in cols.values()), [len(c) for c in cols.values()]
    acc, fi, ml = _offline(g, g["F"])
    for (topic, col), ref, names in zip(
        cols.items(), (acc, fi, ml), (g["sc"].labels, g["sc"].interface_labels, g["sc"].member_labels)
    ):
        t, v, ch = col.stacked()
        assert ch == list(names), topic
        np.testing.assert_array_equal(t, g["t"])  # input sample times, one output sample per input sample
        assert [m.layout.dim[0].size for m in col.messages] == sizes  # same block boundaries
        scale = np.abs(ref).max()
        assert scale > 0
        np.testing.assert_allclose(v, ref, rtol=0, atol=1e-9 * scale, err_msg=topic)
    assert node.samples_out == len(g["t"]) and node.checker.blocks_bad == 0

    def values():
        st = diag.last().status[0] if len(diag) else None
        return st, ({kv.key: kv.value for kv in st.values} if st else {})

    assert ros_env.spin_until(lambda: values()[1].get("samples_out") == str(len(g["t"])), 3)
    st, vals = values()
    assert st.level[0] == 0 and st.name == "coupling: /lv/modal_force"
    assert vals["samples_in"] == vals["samples_out"] and vals["blocks_skipped"] == "0"


def test_bad_blocks_reported_skipped_and_node_keeps_running(ros_env, galileo):
    g = galileo
    node, pub, cols, diag = _setup(ros_env)
    labels = list(g["lv"].mode_labels)
    t, F = g["t"], g["F"]
    nan = F[100:200].copy()
    nan[17, 5] = np.nan
    sent = [
        ("ok", encode_block(t[0:100], F[0:100], labels)),
        ("wrong channel count", encode_block(t[100:200], F[100:200, :-1], labels[:-1])),
        ("nan", encode_block(t[100:200], nan, labels)),
        ("gap", encode_block(t[200:300], F[200:300], labels)),  # samples 100..199 never arrived
        ("continue", encode_block(t[300:400], F[300:400], labels)),
        ("restart", encode_block(t[0:100], F[0:100], labels)),  # loop: time goes back
    ]
    for _, msg in sent:
        pub.publish(msg)
    acc = cols["/sc/acceleration"]
    assert acc.wait_for(4, 20), len(acc)

    def events():
        return [(s.level[0], s.message) for m in diag.messages for s in m.status]

    def enough():
        ev = events()
        return sum(lv == 2 for lv, _ in ev) >= 2 and sum(lv == 1 for lv, _ in ev) >= 2

    assert ros_env.spin_until(enough, 5)
    ev = events()
    errors = [m for lv, m in ev if lv == 2 and "rejected" in m]
    warns = [m for lv, m in ev if lv == 1 and "reset" in m]
    assert any("62 channels but the model expects 63" in m for m in errors), errors
    assert any("NaN" in m and "channel 'R6'" in m for m in errors), errors
    assert any("gap" in m and "100 sample(s) missing" in m for m in warns), warns
    assert any("went back" in m for m in warns), warns
    ros_env.spin_for(0.3)
    assert len(acc) == 4  # nothing published for the two bad blocks
    for col in cols.values():
        assert len(col) == 4  # all three outputs consistent
    blocks = acc.blocks()
    # before the gap: the exact response
    ref0 = _offline(g, F[0:100])[0]
    scale = np.abs(_offline(g, F[0:400])[0]).max()
    np.testing.assert_allclose(blocks[0][1], ref0, rtol=0, atol=1e-9 * scale)
    # after the gap: restarted from the initial conditions at t[200]
    ref_gap = _offline(g, F[200:400])[0]
    np.testing.assert_array_equal(np.concatenate([blocks[1][0], blocks[2][0]]), t[200:400])
    np.testing.assert_allclose(np.concatenate([blocks[1][1], blocks[2][1]]), ref_gap, rtol=0, atol=1e-9 * scale)
    # after the loop: from rest again
    np.testing.assert_allclose(blocks[3][1], ref0, rtol=0, atol=1e-9 * scale)
    c = node.checker
    assert (c.blocks_bad, c.gaps, c.restarts, node.resets) == (2, 1, 1, 2)


def test_stream_checker_spacing_and_one_sample_blocks():
    chk = StreamChecker("/x", ["a", "b"], None)
    v = chk.check(encode_block([0.5], [[1.0, 2.0]], ["a", "b"]))
    assert v.kind == "bad" and "parameter 'dt'" in v.message  # dt unknown from 1 sample
    v = chk.check(encode_block([0.0, 0.1, 0.2], np.zeros((3, 2)), ["a", "b"]))
    assert v.kind == "first" and chk.dt == pytest.approx(0.1)
    v = chk.check(encode_block([0.3, 0.45], np.zeros((2, 2)), ["a", "b"]))
    assert v.kind == "bad" and "spacing" in v.message
    v = chk.check(encode_block([0.3], [[0.0, 0.0]], ["a", "b"]))
    assert v.kind == "continue"
    v = chk.check(encode_block([0.4], [[0.0, 0.0]], ["b", "a"]))
    assert v.kind == "bad" and "named 'b'" in v.message
    v = chk.check(encode_block([0.3], [[0.0, 0.0]], ["a", "b"]))
    assert v.kind == "restart"  # repeated timestamp


def test_stream_checker_fast_path_on_serialized_blocks_keeps_every_check():
    """Raw CDR blocks after an accepted one take the label-bytes fast path; every rejection still reports.

    Each verdict is compared with a fresh checker that sees the same stream as rclpy messages
    (the full decode path), so the fast path must give the same kinds, values and messages.
    """
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from gmss_ros.io.blocks import cdr_label_bytes, decode_block_cdr, encode_block_cdr, split_block_cdr

    names = ["a", "b", "c"]
    rng = np.random.default_rng(5)
    good = [encode_block_cdr(0.1 * np.arange(k * 4, k * 4 + 4), rng.normal(size=(4, 3)), names) for k in range(3)]
    label = cdr_label_bytes(good[0])
    assert label is not None and label.endswith(b"\x00") and all(n.encode() in label for n in names)
    t, v, _ = decode_block_cdr(good[1])
    ft, fv = split_block_cdr(good[1], label, 4)
    np.testing.assert_array_equal(ft, t)
    np.testing.assert_array_equal(fv, v)
    assert fv.flags.c_contiguous and fv.flags.writeable and ft.flags.writeable  # owned copies, not buffer views
    nan = rng.normal(size=(4, 3))
    nan[2, 1] = np.nan
    stream = [
        good[0],
        good[1],
        encode_block_cdr(0.1 * np.arange(8, 12), nan, names),  # NaN: precise message from the full path
        encode_block_cdr(0.1 * np.arange(8, 12), np.zeros((4, 3)), ["a", "b", "x"]),  # renamed channel
        encode_block_cdr(0.1 * np.arange(8, 12), np.zeros((4, 2)), ["a", "b"]),  # channel count
        good[1][:-9],  # truncated
        good[2],
        encode_block_cdr(0.1 * np.arange(20, 24), np.zeros((4, 3)), names),  # gap
        good[0],  # restart
    ]
    assert split_block_cdr(stream[2], label, 4) is None and split_block_cdr(stream[3], label, 4) is None
    assert split_block_cdr(stream[5], label, 4) is None and split_block_cdr(good[2], label, 3) is None
    fast, full = StreamChecker("/x", names, None), StreamChecker("/x", names, None)

    kinds = []
    for raw in stream:
        a = fast.check(raw)
        try:
            msg = deserialize_message(bytes(raw), Float64MultiArray)
        except Exception:  # noqa: BLE001 - truncated CDR: rclpy refuses it, the raw checker rejects it
            assert a.kind == "bad" and "invalid block layout" in a.message
            kinds.append(a.kind)
            continue
        b = full.check(msg)
        assert (a.kind, a.message) == (b.kind, b.message)
        if a.accepted:
            np.testing.assert_array_equal(a.values, b.values)
            np.testing.assert_array_equal(a.times, b.times)
        kinds.append(a.kind)
    assert kinds == ["first", "continue", "bad", "bad", "bad", "bad", "continue", "gap", "restart"]
    assert "NaN/Inf" in fast.check(stream[2]).message
