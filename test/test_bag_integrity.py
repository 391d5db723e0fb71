"""Bag integrity (CRCs on every byte), safe overwrite, header claims vs data, one-line errors for bad metadata."""
import hashlib
import json
import os
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.stream_reader import CRCValidationError
from mcap.reader import make_reader

import gmss_ros.io.bag as bagmod
from gmss_ros.io.bag import EVENT_INFO_TOPIC, MODAL_FORCE_TOPIC, BagError, read_force_bag, write_force_bag
from gmss_ros.io.blocks import BLOCK_MSGTYPE, rosbags_typestore, serialize_block
from gmss_ros.io.mcap_crc import verify_mcap

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "bags" / "galileo_liftoff"
#: SHA-256 over (topic, log time, publish time, size, data) of every message of the shipped bag as committed before
#: the CRCs were added (commit dc453c9), read with mcap's own reader: the CRC rewrite changed no message byte.
SHIPPED_MESSAGES_SHA256 = "41485c37a8273d0c5573eb60dd4d1846cd778676877921d8df2cac1b2040e173"


def _message_digest(mcap_path):
    h, n = hashlib.sha256(), 0
    with open(mcap_path, "rb") as fh:
        for _, channel, msg in make_reader(fh, validate_crcs=True).iter_messages(log_time_order=False):
            h.update(channel.topic.encode())
            for x in (msg.log_time, msg.publish_time, len(msg.data)):
                h.update(int(x).to_bytes(8, "little"))
            h.update(msg.data)
            n += 1
    return h.hexdigest(), n


def _footer(raw):
    """(summary_start, summary_offset_start, summary_crc, footer_pos) straight from the MCAP spec layout."""
    pos = len(raw) - 8 - 29
    assert raw[pos] == 0x02
    return (*struct.unpack_from("<QQI", raw, pos + 9), pos)


def test_shipped_bag_has_every_crc_and_unchanged_messages():
    mcap = SHIPPED / "galileo_liftoff.mcap"
    assert _message_digest(mcap) == (SHIPPED_MESSAGES_SHA256, 403)
    raw = mcap.read_bytes()
    with open(mcap, "rb") as fh:
        summary = make_reader(fh, validate_crcs=True).get_summary()
    chunks = summary.chunk_indexes
    assert len(chunks) > 1
    for ci in chunks:  # every chunk CRC nonzero, equal to zlib.crc32 of its records (spec: uncompressed data)
        body = ci.chunk_start_offset + 9
        _, _, size, crc = struct.unpack_from("<QQQI", raw, body)
        (clen,) = struct.unpack_from("<I", raw, body + 28)
        off = body + 32 + clen + 8
        assert crc != 0 and crc == zlib.crc32(raw[off:off + size])
    s0, _, s_crc, fpos = _footer(raw)
    assert s_crc != 0 and s_crc == zlib.crc32(raw[s0:fpos + 25])
    de = s0 - 13  # DataEnd record (opcode, length 4, crc) right before the summary
    assert raw[de] == 0x0F and struct.unpack_from("<I", raw, de + 9)[0] == zlib.crc32(raw[:de]) != 0
    bag = read_force_bag(SHIPPED)
    assert bag.integrity_notice is None and bag.sample_rate == 5000.0


@pytest.fixture(scope="module")
def shipped_copy(tmp_path_factory):
    d = tmp_path_factory.mktemp("ship") / "galileo_liftoff"
    shutil.copytree(SHIPPED, d)
    return d, read_force_bag(d)


def _offsets(raw, rng):
    """Seeded corruption offsets in each region: header, chunk data, message indexes, summary index, footer."""
    with open(SHIPPED / "galileo_liftoff.mcap", "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    s0, _, _, fpos = _footer(raw)
    first = chunks[0].chunk_start_offset
    regions = {
        "header": [(0, first)],
        "chunk": [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) for c in chunks],
        "message index": [(c.chunk_start_offset + c.chunk_length, c.chunk_start_offset + c.chunk_length
                           + c.message_index_length) for c in chunks],
        "summary": [(s0, fpos)],
        "footer": [(fpos, len(raw))],
    }
    out = []
    for name, spans in regions.items():
        count = 14 if name == "chunk" else 6
        for _ in range(count):
            a, b = spans[int(rng.integers(len(spans)))]
            out.append((name, int(rng.integers(a, b)), 1 << int(rng.integers(8))))
        a, b = spans[0]
        out.append((name, a, 0x01))  # the first byte of each region (an opcode) too
    return out


def test_every_corruption_of_the_shipped_bag_is_rejected_or_harmless(shipped_copy):
    """One flipped bit anywhere: rejected with one line naming the file, or the decoded data equal the original."""
    d, orig = shipped_copy
    mcap = d / "galileo_liftoff.mcap"
    raw = mcap.read_bytes()
    rng = np.random.default_rng(20261218)
    rejected = {}
    try:
        for region, off, bit in _offsets(raw, rng):
            bad = bytearray(raw)
            bad[off] ^= bit
            mcap.write_bytes(bytes(bad))
            try:
                got = read_force_bag(d)
            except (BagError, ValueError) as exc:
                msg = str(exc)
                assert "\n" not in msg and str(d) in msg, (region, off, msg)
                rejected[region] = rejected.get(region, 0) + 1
                if region in ("chunk", "message index", "header"):  # mcap's own CRC check agrees
                    with pytest.raises(Exception):
                        with open(mcap, "rb") as fh:
                            for _ in make_reader(fh, validate_crcs=True).iter_messages():
                                pass
                        from mcap.stream_reader import StreamReader
                        with open(mcap, "rb") as fh:
                            for _ in StreamReader(fh, validate_crcs=True).records:
                                pass
                continue
            # accepted: provably harmless
            np.testing.assert_array_equal(got.times, orig.times)
            np.testing.assert_array_equal(got.modal_force, orig.modal_force)
            np.testing.assert_array_equal(got.physical_force, orig.physical_force)
            assert got.channels == orig.channels and got.metadata == orig.metadata, (region, off)
    finally:
        mcap.write_bytes(raw)
    # with every byte under a CRC, every single-bit corruption is caught
    assert rejected == {"header": 7, "chunk": 15, "message index": 7, "summary": 7, "footer": 7}


def test_issue_flip_in_a_chunk_names_the_chunk_and_time_range(shipped_copy):
    """The issue's case: one bit in the middle of the MCAP turned -0.4298 into -7.7e307 and was played."""
    d, _ = shipped_copy
    mcap = d / "galileo_liftoff.mcap"
    raw = mcap.read_bytes()
    bad = bytearray(raw)
    bad[len(raw) // 2] ^= 0x40
    try:
        mcap.write_bytes(bytes(bad))
        with pytest.raises(BagError) as ei:
            read_force_bag(d)
        with pytest.raises(CRCValidationError):  # mcap's own reader agrees
            with open(mcap, "rb") as fh:
                for _ in make_reader(fh, validate_crcs=True).iter_messages():
                    pass
    finally:
        mcap.write_bytes(raw)
    msg = str(ei.value)
    assert "galileo_liftoff.mcap: chunk" in msg and "fails its CRC" in msg and "log time" in msg and "\n" not in msg


def test_bag_without_crcs_is_read_with_a_notice(tmp_path, monkeypatch, capsys):
    t = np.arange(300) / 1000.0
    q = np.random.default_rng(3).normal(size=(300, 2))
    monkeypatch.setattr(bagmod, "add_bag_crcs", lambda d: None)  # as another tool writes them
    out = write_force_bag(tmp_path / "plain", t, q, block_size=40)
    monkeypatch.undo()
    mcap = next(out.glob("*.mcap"))
    raw = mcap.read_bytes()
    s0, _, s_crc, _ = _footer(raw)
    assert s_crc == 0 and struct.unpack_from("<I", raw, s0 - 4)[0] == 0
    bag = read_force_bag(out)
    np.testing.assert_array_equal(bag.modal_force, q)
    assert "cannot be verified" in bag.integrity_notice and "\n" not in bag.integrity_notice
    assert not verify_mcap(mcap).verified
    ok = write_force_bag(tmp_path / "crc", t, q, block_size=40)
    assert read_force_bag(ok).integrity_notice is None and verify_mcap(next(ok.glob("*.mcap"))).verified


def test_header_rate_claim_is_checked_against_the_samples(tmp_path):
    """/lv/event_info says 1000 Hz, the samples are 5 kHz: rejected in one line; a consistent claim is kept."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = rosbags_typestore()
    t = np.arange(500) / 5000.0
    q = np.ones((500, 2))

    def bag(name, claim, units="N"):
        info = {"format": "gmss_ros.event_info/1", "sample_rate_hz": claim, "n_samples": 10,
                "topics": {MODAL_FORCE_TOPIC: {"channels": ["a", "b"], "units": units}}}
        with Writer(tmp_path / name, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            ci = w.add_connection(EVENT_INFO_TOPIC, "std_msgs/msg/String", typestore=ts)
            cm = w.add_connection(MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, typestore=ts)
            w.write(ci, 0, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=json.dumps(info)),
                                            "std_msgs/msg/String"))
            for a in range(0, 500, 100):
                w.write(cm, int(round(t[a] * 1e9)), serialize_block(t[a:a + 100], q[a:a + 100], ["a", "b"]))
        return tmp_path / name

    with pytest.raises(BagError) as ei:
        read_force_bag(bag("liar", 1000.0))
    msg = str(ei.value)
    assert "sample_rate_hz 1000 contradicts the samples (5000 Hz measured" in msg and "\n" not in msg
    good = read_force_bag(bag("honest", 5000.0))
    assert good.sample_rate == pytest.approx(5000.0, rel=1e-12) and good.metadata["n_samples"] == 500
    with pytest.raises(BagError, match=r"/lv/modal_force \(in /lv/event_info message\) unit is 'kN'"):
        read_force_bag(bag("kn", 5000.0, units="kN"))


def test_non_uniform_bag_is_rejected_on_read(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = rosbags_typestore()
    t = np.arange(200) / 1000.0
    t[150:] += 0.0005  # half a sample late from sample 150 on
    with Writer(tmp_path / "nu", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cm = w.add_connection(MODAL_FORCE_TOPIC, BLOCK_MSGTYPE, typestore=ts)
        w.write(cm, 0, serialize_block(t, np.ones((200, 1)), ["a"]))
    with pytest.raises(BagError, match=r"nu: /lv/modal_force: time step not uniform: step 150 .* the tolerance is 0.1 % of dt"):
        read_force_bag(tmp_path / "nu")


def test_bad_metadata_yaml_is_one_line_with_line_and_column(tmp_path):
    out = write_force_bag(tmp_path / "b", np.arange(10) / 100.0, np.ones((10, 1)))
    meta = out / "metadata.yaml"
    lines = meta.read_text().splitlines()
    lines[3] = lines[3] + " : : ["
    meta.write_text("\n".join(lines) + "\n")
    with pytest.raises(BagError) as ei:
        read_force_bag(out)
    msg = str(ei.value)
    assert msg.startswith(f"{meta}: not valid YAML at line ") and ", column " in msg and "\n" not in msg


# --------------------------------------------------------------------------- overwrite


def test_overwrite_refuses_anything_but_a_bag(tmp_path):
    t, q = np.arange(20) / 100.0, np.ones((20, 1))
    plain = tmp_path / "notes.txt"
    plain.write_text("my notes")
    with pytest.raises(FileExistsError, match=r"notes\.txt exists and is not a force bag.*a file"):
        write_force_bag(plain, t, q, overwrite=True)
    assert plain.read_text() == "my notes"
    user = tmp_path / "thesis"
    user.mkdir()
    (user / "chapter1.tex").write_text("x")
    with pytest.raises(FileExistsError, match=r"thesis exists and is not a force bag.*metadata\.yaml"):
        write_force_bag(user, t, q, overwrite=True)
    assert (user / "chapter1.tex").read_text() == "x"
    bag = write_force_bag(tmp_path / "bag", t, q)
    (bag / "README").write_text("keep me")
    with pytest.raises(FileExistsError, match=r"holds 1 file\(s\) its metadata\.yaml does not name \(README\)"):
        write_force_bag(bag, t, 2 * q, overwrite=True)
    assert (bag / "README").exists()
    np.testing.assert_array_equal(read_force_bag(bag).modal_force, q)
    (bag / "README").unlink()
    write_force_bag(bag, t, 2 * q, overwrite=True)
    np.testing.assert_array_equal(read_force_bag(bag).modal_force, 2 * q)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "notes.txt", "thesis"]


def test_overwrite_from_inside_the_bag_is_atomic_and_complete(tmp_path, monkeypatch, capsys):
    """The issue's `cd scratch3 && gmss make-bag ../scratch3 ... --overwrite`: exits 0, the new bag in place."""
    from gmss_ros.cli import main

    csv = tmp_path / "q.csv"
    csv.write_text("time,R1\n" + "".join(f"{k / 100:.2f},{k}.0\n" for k in range(50)))
    assert main(["make-bag", str(tmp_path / "scratch3"), "--modal", str(csv)]) == 0
    csv.write_text("time,R1\n" + "".join(f"{k / 100:.2f},{-k}.0\n" for k in range(50)))
    monkeypatch.chdir(tmp_path / "scratch3")
    code = main(["make-bag", "../scratch3", "--modal", str(csv), "--overwrite"])
    assert code == 0, capsys.readouterr().err
    monkeypatch.chdir(tmp_path)
    np.testing.assert_array_equal(read_force_bag(tmp_path / "scratch3").modal_force[:, 0], -np.arange(50.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv", "scratch3"]  # no .partial left behind


def test_make_bag_empty_output_is_one_line(tmp_path, capsys):
    from gmss_ros.cli import main

    csv = tmp_path / "q.csv"
    csv.write_text("time,R1\n0,1\n0.01,2\n")
    assert main(["make-bag", "", "--modal", str(csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bag path is empty" in err and "internal error" not in err


def test_swap_fallback_without_renameat2(tmp_path, monkeypatch):
    monkeypatch.setattr(bagmod, "_rename_exchange", lambda a, b: False)
    t, q = np.arange(20) / 100.0, np.ones((20, 1))
    bag = write_force_bag(tmp_path / "b", t, q)
    write_force_bag(bag, t, 3 * q, overwrite=True)
    np.testing.assert_array_equal(read_force_bag(bag).modal_force, 3 * q)
    assert [p.name for p in tmp_path.iterdir()] == ["b"]
