"""Property-based tests of the offline entry points.

Generated inputs -- force events as CSV or ``.npy`` (column order, header rows or ``--columns``, the time
column's position, extreme and non-finite values, jitter, lengths, physical or modal forces), OP4 DOF maps and
campaign files -- go through ``gmss make-bag`` -> ``gmss table1`` (or ``import-op4`` / ``campaign``), called in
this process (:func:`gmss_ros.cli.main`).  The invariant, for every input:

* either a **correct result**: exit 0 and exactly the rows of the same event given in canonical form (a header
  row in the launch vehicle's order, every value printed with ``repr``), with nothing on stderr but the
  tool's own warning about a short record;
* or **one line on stderr and exit 2**;
* never a traceback, a numpy warning (a ``RuntimeWarning`` is an error here), or a row computed from a value the
  force-bag rule refuses.

Which of the two is due is known from how the input was generated (an unknown column name, a jittered sample,
a 1e200 spike must be refused; a reordered header must not), never from the code under test: the expected
outcome is decided by the generator, the expected rows by the canonical run.

Seeded and bounded: ``derandomize=True`` (the same examples on every run), no example database (nothing is
written into the repository), no deadline (a shared machine's timings are noisy).  Run time on the 2-core
development VM: see the numbers in docs/design.md ("Offline inputs").
"""
from __future__ import annotations

import atexit
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis.configuration import set_hypothesis_home_dir

# Hypothesis keeps a cache (constants of the code under test) in ./.hypothesis, even without an example database:
# in a temporary directory instead (set before any @given runs: it is used while the tests are collected)
_HOME = tempfile.mkdtemp(prefix="gmss-hypothesis-")
atexit.register(shutil.rmtree, _HOME, True)
set_hypothesis_home_dir(_HOME)

from hypothesis import HealthCheck, assume, event, example, given, note, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from gmss_ros.io.bag import read_force_bag  # noqa: E402
from gmss_ros.io.models import load_event, load_launch_vehicle, load_model_set  # noqa: E402
from offline_helpers import CONFIG, run_gmss, write_unchecked_bag  # noqa: E402

LV_YAML = CONFIG / "galileo_lv.yaml"
SC_YAML = CONFIG / "galileo_sc.yaml"
LIMIT = 1e100  # the force-bag rule's VALUE_LIMIT (N), written out
SHORT = "warning: force history:"  # the tool's own note about a record shorter than the lowest LV period


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None, print_blob=False,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


_EVENT = load_event(CONFIG / "galileo_event.yaml")
_LV = load_launch_vehicle(LV_YAML)
FORCING = list(_LV.force_labels)
MODES = list(_LV.mode_labels)


def _modal_by_hand(f: np.ndarray) -> np.ndarray:
    """F_l = sum_J Phi_Jl F_J (Eq. 15), one forcing DOF at a time (not the matrix product of make-bag)."""
    out = np.zeros((f.shape[0], _LV.n_modes))
    with np.errstate(all="ignore"):
        for j in range(f.shape[1]):
            out += f[:, [j]] * _LV.phi_force[j][None, :]
    return out


# ============================================================== invariant checks


def _refused(code: int, out: str, err: str, prog: str) -> str:
    lines = err.splitlines()
    assert code == 2, (code, out, err)
    assert len(lines) == 1 and lines[0].startswith(f"gmss {prog}: error: "), err
    assert "Traceback" not in err and "RuntimeWarning" not in err and "encountered" not in err, err
    return lines[0]


def _accepted(code: int, out: str, err: str, prog: str) -> None:
    assert code == 0, (code, err)
    extra = [ln for ln in err.splitlines() if not ln.startswith(f"gmss {prog}: {SHORT}")]
    assert extra == [], err


def _table1(bag: Path, *extra) -> list:
    code, out, err = run_gmss("table1", "--bag", bag, "--json", "-q", "--dofs", "all", *extra)
    _accepted(code, out, err, "table1")
    rows = json.loads(out)
    for r in rows:  # never a row from a number that overflowed
        assert all(np.isfinite(r[k]) for k in ("transient_g", "bound_g", "eq31_g", "eq32_g")), r
    return rows


# ============================================================== events


def _fmt(x: float) -> str:
    return repr(float(x))


def build_event(kind="forces", n=300, start=2600, rate=5000.0, t0=0.0, scale=1.0, spike=None, time_mode="column",
                jitter=("none", None), layout="header", fmt="csv", order=None, t_pos=0, bad=None, time_name="time"):
    """A force event and how it is written, from its parameters; ``valid`` is the oracle (module docstring).

    ``spike`` = (value, sample, channel); ``jitter`` = ("none"|"small"|"large", offsets in dt or (sample, offset));
    ``order`` = the channel columns' order (indices into the LV's labels); ``bad`` = how the names are broken
    (``header_bad`` / ``columns_bad`` layouts): "unknown:<name>", "drop", "extra", "duplicate", "no_time".
    """
    f = _EVENT[1][start:start + n] * scale
    values = f if kind == "forces" else _modal_by_hand(f)
    names = FORCING if kind == "forces" else MODES
    if spike is not None:
        values = values.copy()
        values[spike[1] % n, spike[2] % values.shape[1]] = spike[0]
    times = t0 + np.arange(n) / rate
    if jitter[0] == "small":  # every sample within 2e-4 dt of its grid point: each step within 8e-4 dt of dt
        times = times + np.asarray(jitter[1]) / rate
    elif jitter[0] == "large":  # one interior sample 1 % of dt off: two steps 1 % off (the rule allows 0.1 %)
        times = times.copy()
        times[jitter[1][0]] += jitter[1][1] / rate
    order = list(range(len(names))) if order is None else list(order)
    cols, data = [names[k] for k in order], values[:, order]
    if layout == "model_order":
        cols, data = list(names), values
    if bad is not None:
        if bad.startswith("unknown:"):
            cols = [*cols[:-1], bad.split(":", 1)[1]]
        elif bad == "drop":
            cols, data = cols[:-1], data[:, :-1]
        elif bad == "extra":
            cols, data = [*cols, "n999_d1"], np.column_stack([data, data[:, 0]])
        elif bad == "duplicate":
            cols = [*cols[:-1], cols[0]]
        elif bad == "no_time":
            time_name = "x"
    if time_mode == "column":
        t_pos = min(t_pos, len(cols))
        header = [*cols[:t_pos], time_name, *cols[t_pos:]]
        table = np.column_stack([data[:, :t_pos], times, data[:, t_pos:]])
    else:
        header, table = list(cols), data
    # the oracle: refused iff a name, the time base or a value breaks the rules
    modal_true = _modal_by_hand(values) if kind == "forces" else values
    with np.errstate(invalid="ignore"):
        peak = float(np.max(np.abs(modal_true)))
        phys_peak = float(np.max(np.abs(values)))
    borderline = LIMIT / 1.01 <= peak <= LIMIT * 1.01 or LIMIT / 1.01 <= phys_peak <= LIMIT * 1.01
    bad_value = not (np.isfinite(values).all() and phys_peak <= LIMIT and np.isfinite(modal_true).all()
                     and peak <= LIMIT)
    valid = layout in ("header", "columns", "model_order") and jitter[0] != "large" and not bad_value
    return dict(kind=kind, n=n, rate=rate, t0=t0, times=times, values=values, names=names, header=header,
                table=table, layout=layout, fmt=fmt, time_mode=time_mode, jitter=jitter[0], bad_names=bad,
                bad_value=bad_value, valid=valid, borderline=borderline)


@st.composite
def events(draw):
    """Parameters of :func:`build_event` drawn at random: every layout, value and time-base case."""
    kind = draw(st.sampled_from(["forces", "forces", "modal"]))
    n = draw(st.sampled_from([2, 3, 40, 300]))
    n_ch = 3 if kind == "forces" else len(MODES)
    p = dict(kind=kind, n=n, start=draw(st.sampled_from([0, 1500, 2600, 19000])),
             rate=draw(st.sampled_from([1000.0, 5000.0, 2048.0])), t0=draw(st.sampled_from([0.0, -0.25, 1000.0])),
             scale=draw(st.sampled_from([1.0, 1.0, 1e-3, 1e90, 1e101, 1e200])))
    value = draw(st.sampled_from([None, None, None, np.nan, np.inf, -np.inf, 1e308, -1e150, 1e99, 0.0]))
    if value is not None:
        p["spike"] = (value, draw(st.integers(0, n - 1)), draw(st.integers(0, n_ch - 1)))
    p["time_mode"] = time_mode = draw(st.sampled_from(["column", "column", "rate"]))
    jitter = "none" if (time_mode == "rate" or n < 3) else draw(st.sampled_from(["none", "small", "large"]))
    if jitter == "small":
        p["jitter"] = ("small", draw(st.lists(st.floats(-2e-4, 2e-4), min_size=n, max_size=n)))
    elif jitter == "large":
        p["jitter"] = ("large", (draw(st.integers(1, n - 2)), draw(st.sampled_from([-0.01, 0.01]))))
    p["layout"] = layout = draw(st.sampled_from(["header", "header", "header_bad", "columns", "columns_bad",
                                                 "model_order", "bare"]))
    p["fmt"] = "csv" if layout.startswith("header") else draw(st.sampled_from(["csv", "npy"]))
    p["order"] = draw(st.permutations(range(n_ch))) if n_ch <= 3 else draw(st.sampled_from(
        [list(range(n_ch)), list(range(n_ch))[::-1], [5, 0, *range(1, 5), *range(6, n_ch)]]))
    if time_mode == "column" and layout != "model_order":
        p["t_pos"] = draw(st.integers(0, n_ch))
    if layout in ("header_bad", "columns_bad"):
        p["bad"] = draw(st.sampled_from(["unknown:a", "unknown:n201_d1", "unknown:R1x", "drop", "extra", "duplicate"]
                                        + (["no_time"] if time_mode == "column" else [])))
    p["time_name"] = draw(st.sampled_from(["time", "t", "Time [s]"]))
    ev = build_event(**p)
    assume(not ev["borderline"])  # no case that round-off decides
    return ev


#: Cases every run includes whatever the generator draws (hypothesis ``@example``): the issue's own inputs.
EXPLICIT_EVENTS = [
    build_event(order=[2, 0, 1]),  # the issue: time,n200_d3,n200_d1,n200_d2 on the Galileo LV
    build_event(layout="header_bad", bad="unknown:a"),  # time,a,b,c passed
    build_event(layout="bare"),  # a headerless CSV without --columns
    build_event(layout="columns", fmt="npy", order=[1, 2, 0], t_pos=3),
    build_event(layout="model_order", fmt="npy", kind="modal", time_mode="rate", n=40),
    build_event(kind="modal", order=list(range(len(MODES)))[::-1], t_pos=20, time_name="Time [s]"),
    build_event(spike=(1e200, 150, 0)),  # a single 1e200 spike
    build_event(scale=1e200 / 3e7, n=40, start=19000),  # 1e200-size forces throughout
    build_event(spike=(np.nan, 3, 1), fmt="npy", layout="model_order"),
    build_event(jitter=("large", (150, 0.01))),
    build_event(jitter=("small", list(np.linspace(-2e-4, 2e-4, 300))), t0=1000.0, rate=2048.0),
    build_event(start=0, n=3, scale=1e101),  # zeros before the thrust build-up: valid whatever the scale
]


def _write_event(d: Path, ev: dict) -> tuple[Path, list]:
    """The input file and the make-bag options of a generated event."""
    opts = []
    if ev["fmt"] == "npy":
        path = d / "event.npy"
        np.save(path, ev["table"])
    else:
        path = d / "event.csv"
        lines = [",".join(ev["header"])] if ev["layout"].startswith("header") else []
        lines += [",".join(_fmt(x) for x in row) for row in ev["table"]]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if ev["layout"].startswith("columns"):
        opts += ["--columns", ",".join(ev["header"])]
    elif ev["layout"] == "model_order":
        opts += ["--columns", "model-order"]
    if ev["time_mode"] == "rate":
        opts += ["--sample-rate", _fmt(ev["rate"]), "--t0", _fmt(ev["t0"])]
    return path, opts


def _canonical(d: Path, ev: dict) -> Path:
    """The same event in canonical form: header row in the LV's order, every value as repr, the same time base."""
    path = d / "canonical.csv"
    parsed = ev["table"]  # what make-bag reads back: repr and .npy are exact
    if ev["time_mode"] == "column":
        t_col = ev["header"].index(next(h for h in ev["header"] if h in ("time", "t", "Time [s]")))
        times = parsed[:, t_col]
        ch = [h for h in ev["header"] if h not in ("time", "t", "Time [s]")]
        chan_cols = [k for k, h in enumerate(ev["header"]) if h not in ("time", "t", "Time [s]")]
    else:
        times = None
        ch = list(ev["header"])
        chan_cols = list(range(len(ch)))
    order = [chan_cols[ch.index(name)] for name in ev["names"]]
    body = parsed[:, order]
    header = (["time"] if times is not None else []) + list(ev["names"])
    table = body if times is None else np.column_stack([times, body])
    path.write_text(",".join(header) + "\n" + "".join(",".join(_fmt(x) for x in row) + "\n" for row in table),
                    encoding="utf-8")
    return path


def _make_bag(out: Path, src: Path, kind: str, opts: list) -> tuple[int, str, str]:
    model = ["--forces", src, "--phi-force", LV_YAML] if kind == "forces" else ["--modal", src, "--lv", LV_YAML]
    return run_gmss("make-bag", out, *model, *opts)


def _with_examples(cases):
    def deco(f):
        for ev in cases:
            f = example(ev=ev)(f)
        return f
    return deco


@_settings(40)
@_with_examples(EXPLICIT_EVENTS)
@given(ev=events())
def test_generated_events_give_the_canonical_table1_or_one_line(ev):
    note({k: v for k, v in ev.items() if k not in ("times", "values", "table", "names")})
    event("accepted" if ev["valid"] else "refused: " + ("names" if ev["layout"] not in ("header", "columns",
          "model_order") else "jitter" if ev["jitter"] == "large" else "value"))
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        src, opts = _write_event(d, ev)
        code, out, err = _make_bag(d / "bag", src, ev["kind"], opts)
        if not ev["valid"]:
            line = _refused(code, out, err, "make-bag")
            assert not (d / "bag").exists(), line
            if ev["bad_value"] and ev["layout"] in ("header", "columns", "model_order") and ev["jitter"] != "large":
                assert ("exceeds 1e+100" in line or "not finite" in line or "NaN/Inf" in line), line
                # the same values in a bag another tool wrote: table1 refuses them too, never a row
                phys = dict(physical_force=ev["values"], physical_channels=FORCING) if ev["kind"] == "forces" else {}
                modal = _modal_by_hand(ev["values"]) if ev["kind"] == "forces" else ev["values"]
                bad = write_unchecked_bag(d / "unchecked", ev["times"], modal, MODES, **phys)
                line = _refused(*run_gmss("table1", "--bag", bad, "-q"), "table1")
                assert "/lv/modal_force" in line, line
            return
        _accepted(code, out, err, "make-bag")
        code, out, err = _make_bag(d / "canon", _canonical(d, ev), ev["kind"], [] if ev["time_mode"] == "column" else
                                   ["--sample-rate", _fmt(ev["rate"]), "--t0", _fmt(ev["t0"])])
        _accepted(code, out, err, "make-bag")
        a, b = read_force_bag(d / "bag"), read_force_bag(d / "canon")
        np.testing.assert_array_equal(a.times, b.times)
        np.testing.assert_array_equal(a.modal_force, b.modal_force)
        assert a.channels == MODES and (a.physical_channels == FORCING if ev["kind"] == "forces" else
                                        a.physical_force is None)
        assert _table1(d / "bag") == _table1(d / "canon")


# ============================================================== DOF maps (import-op4)


@pytest.fixture(scope="module")
def lv_op4(tmp_path_factory):
    """The shipped LV as an OP4 file (pyyeti's writer) and a short force bag made with the shipped LV."""
    from pyyeti.nastran import op4

    d = tmp_path_factory.mktemp("op4")
    lv = load_model_set(CONFIG / "galileo.yaml").launch_vehicle
    op4.write(str(d / "lv.op4"), ["MAA", "KAA", "PHII", "PHIJ"],
              [lv.modal_mass, np.diag(lv.omega ** 2), lv.phi_interface, lv.phi_force])
    t, f, ch = _EVENT
    src = d / "f.csv"
    src.write_text(",".join(["time", *ch]) + "\n" + "".join(
        ",".join(_fmt(x) for x in (t[k], *f[k])) + "\n" for k in range(2000, 2600)), encoding="utf-8")
    canon = {"kind": "launch_vehicle", "format": "op4", "format_version": 1, "name": "lv_op4",
             "units": {"length": "m", "mass": "kg", "force": "N", "time": "s", "angle": "rad"},
             "op4": "lv.op4", "modes": MODES, "interface": list(lv.interface_labels), "forcing": FORCING,
             "damping": {"rigid": 0.0, "elastic": 0.01}}
    return d, src, canon


def _map_text(doc: dict, style: str, order: list) -> str:
    keys = [k for k in order if k in doc]
    if style == "flow":
        return yaml.safe_dump({k: doc[k] for k in keys}, default_flow_style=True, sort_keys=False, width=10 ** 6)
    return "# a DOF map\n" + yaml.safe_dump({k: doc[k] for k in keys}, sort_keys=False, default_flow_style=False)


MAP_MUTATIONS = ["duplicate_top", "duplicate_nested", "quoted_version", "float_version", "bad_unit", "bad_label",
                 "few_modes", "zeta", "unknown_matrix"]
MAP_KEYS = ["kind", "format", "format_version", "name", "units", "op4", "modes", "interface", "forcing", "damping",
            "matrices"]


@st.composite
def dof_maps(draw):
    """A DOF map: the canonical one written another way (valid) or with one mutation (refused)."""
    mutation = draw(st.sampled_from(["none", "none", "none", *MAP_MUTATIONS]))
    style = draw(st.sampled_from(["block", "flow"]))
    order = draw(st.permutations(MAP_KEYS))
    return mutation, style, list(order)


def _every(mutations, keys):
    """``@example`` decorators: every mutation at least once, in both styles (the generated ones add orders)."""
    def deco(f):
        for k, m in enumerate(mutations):
            f = example(case=(m, ("block", "flow")[k % 2], list(keys)[::-1] if k % 3 else list(keys)))(f)
        return f
    return deco


@_settings(12)
@_every(MAP_MUTATIONS, MAP_KEYS)
@given(case=dof_maps())
def test_generated_dof_maps_import_to_the_canonical_model_or_one_line(lv_op4, case):
    d0, src, canon = lv_op4
    mutation, style, order = case
    note(case)
    event(mutation)
    doc = json.loads(json.dumps(canon))
    text = None
    if mutation == "quoted_version":
        doc["format_version"] = "1"
    elif mutation == "float_version":
        doc["format_version"] = 1.5
    elif mutation == "bad_unit":
        doc["units"]["length"] = "mm"
    elif mutation == "bad_label":
        doc["interface"][0] = "n6_x1"
    elif mutation == "few_modes":
        doc["modes"] = doc["modes"][:-1]
    elif mutation == "zeta":
        doc["damping"]["elastic"] = 1.5
    elif mutation == "unknown_matrix":
        doc["matrices"] = {"phi_force": "PHIX"}
    text = _map_text(doc, style, order)
    if mutation == "duplicate_top":
        text = text.rstrip("\n") + ("\nname: other\n" if style == "block" else "") if style == "block" else \
            text.rstrip().rstrip("}") + ", name: other}\n"
    elif mutation == "duplicate_nested":
        text = text.replace("elastic: 0.01", "elastic: 0.01, elastic: 0.02") if style == "flow" else \
            text.replace("  elastic: 0.01\n", "  elastic: 0.01\n  elastic: 0.02\n")
        assert "elastic: 0.02" in text
    with tempfile.TemporaryDirectory(dir=d0) as tmp:
        d = Path(tmp)
        m = d / "map.yaml"
        m.write_text(text, encoding="utf-8")
        (d / "lv.op4").symlink_to(d0 / "lv.op4")
        code, out, err = run_gmss("import-op4", m, "-o", d / "lv.yaml")
        if mutation != "none":
            line = _refused(code, out, err, "import-op4")
            assert str(m) in line or "lv.op4" in line, line  # the map (or the OP4 file) is named, not the output
            if mutation.startswith("duplicate"):
                assert "duplicate key" in line and " lines " in line or "twice on line" in line, line
            assert not (d / "lv.yaml").exists()
            return
        _accepted(code, out, err, "import-op4")
        code, out, err = run_gmss("make-bag", d / "bag", "--forces", src, "--phi-force", d / "lv.yaml")
        _accepted(code, out, err, "make-bag")
        rows = _table1(d / "bag", "--sc", SC_YAML, "--lv", d / "lv.yaml")
        if not (d0 / "canon_rows.json").exists():
            code, out, err = run_gmss("make-bag", d0 / "canon_bag", "--forces", src, "--phi-force", LV_YAML)
            _accepted(code, out, err, "make-bag")
            (d0 / "canon_rows.json").write_text(json.dumps(_table1(d0 / "canon_bag")))
        ref = json.loads((d0 / "canon_rows.json").read_text())
        # the OP4 round trip is bit for bit (test_op4), so the imported LV gives the shipped LV's rows
        assert [r["label"] for r in rows] == [r["label"] for r in ref]
        for r, s in zip(rows, ref):
            for k in ("transient_g", "bound_g", "eq31_g", "eq32_g"):
                assert r[k] == pytest.approx(s[k], rel=1e-9, abs=1e-12), (r["label"], k)


# ============================================================== campaign files


@pytest.fixture(scope="module")
def camp_bag(tmp_path_factory):
    """A short force bag (1 s at 1 kHz of the shipped event's thrust build-up) and its table1 rows."""
    d = tmp_path_factory.mktemp("camp")
    t, f, ch = _EVENT
    k = np.arange(2000, 7000, 5)  # every 5th sample: 1 kHz
    src = d / "f.csv"
    src.write_text(",".join(["time", *ch]) + "\n" + "".join(
        ",".join(_fmt(x) for x in (t[i], *f[i])) + "\n" for i in k), encoding="utf-8")
    bag = d / "liftoff"
    code, out, err = run_gmss("make-bag", bag, "--forces", src, "--phi-force", LV_YAML)
    _accepted(code, out, err, "make-bag")
    return d, bag, _table1(bag, "--tunings", "0")


CAMPAIGN_MUTATIONS = ["duplicate_payload", "duplicate_top", "quoted_version", "unknown_key", "missing_bag"]
CAMPAIGN_KEYS = ["kind", "format_version", "name", "launch_vehicle", "payloads", "events", "gmss", "outputs"]


@st.composite
def campaign_files(draw):
    mutation = draw(st.sampled_from(["none", "none", "none", *CAMPAIGN_MUTATIONS]))
    style = draw(st.sampled_from(["block", "flow"]))
    order = draw(st.permutations(CAMPAIGN_KEYS))
    return mutation, style, list(order)


@_settings(6)
@_every(CAMPAIGN_MUTATIONS, CAMPAIGN_KEYS)
@given(case=campaign_files())
def test_generated_campaign_files_run_the_table1_case_or_one_line(camp_bag, case):
    """Valid campaign files run one case (``--scheduler none``) whose rows are table1's; invalid ones: one line."""
    d0, bag, ref = camp_bag
    mutation, style, order = case
    note(case)
    event(mutation)
    doc = {"kind": "campaign", "format_version": 1, "name": "prop", "launch_vehicle": str(LV_YAML),
           "payloads": {"nominal": str(SC_YAML)}, "events": [{"bag": str(bag), "name": "ev"}],
           "gmss": {"tunings": [0.0], "dofs": "all"}, "outputs": ["acceleration"]}
    if mutation == "quoted_version":
        doc["format_version"] = "1"
    elif mutation == "unknown_key":
        doc["gmss"]["tunning"] = [0.0]
    elif mutation == "missing_bag":
        doc["events"][0]["bag"] = str(d0 / "nope")
    text = _map_text(doc, style, order)
    if mutation == "duplicate_payload":
        text = text.replace(f"nominal: {SC_YAML}", f"nominal: {SC_YAML}, nominal: {SC_YAML}") if style == "flow" \
            else text.replace(f"  nominal: {SC_YAML}\n", f"  nominal: {SC_YAML}\n  nominal: {SC_YAML}\n")
        assert text.count(f"nominal: {SC_YAML}") == 2
    elif mutation == "duplicate_top":
        text = text.rstrip("\n") + "\nname: again\n" if style == "block" else text.rstrip().rstrip("}") + \
            ", name: again}\n"
    with tempfile.TemporaryDirectory(dir=d0) as tmp:
        d = Path(tmp)
        camp = d / "campaign.yaml"
        camp.write_text(text, encoding="utf-8")
        code, out, err = run_gmss("campaign", camp, "-o", d / "out", "--scheduler", "none")
        if mutation != "none":
            line = _refused(code, out, err, "campaign")
            assert str(camp) in line, line
            return
        assert code == 0 and "Traceback" not in err and "RuntimeWarning" not in err, (code, err)
        result = json.loads(next((d / "out" / "cases").glob("*.json")).read_text())
        assert result["status"] == "ok", result["error"]
        rows = [r for r in result["rows"] if r["quantity"] == "acceleration"]
        assert [r["label"] for r in rows] == [r["label"] for r in ref]
        for r, s in zip(rows, ref):  # the case is table1's code path: the same numbers
            assert (r["transient"], r["bound"], r["bound_a"], r["bound_b"]) == \
                (s["transient_g"], s["bound_g"], s["eq31_g"], s["eq32_g"]), r["label"]
