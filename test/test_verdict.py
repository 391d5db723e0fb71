"""The one verdict rule: the bounds node, ``gmss table1`` / ``report`` and the campaign agree.

:func:`gmss_ros.dynamics.monitor.output_level` is the level of one output (ERROR: not finite or above the
design limit; WARN: transient above the bound; else OK); the node's ``row_verdict`` and the CLI's verdict line
both call it.  The verdict line of ``gmss table1`` covers every output of the model (every ``n<node>_d1..3``
acceleration, interface force and member load, as the node's summary does by default), whatever ``--dofs`` /
``--quantity`` print.  Truth: the rows of an analysis of every output (``--dofs all``, every quantity), and
numbers chosen by hand for the rule.  The node itself is compared in ``test_bounds_node.py``.
"""
from __future__ import annotations

import io
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from campaign_helpers import unbounded_event_bag
from gmss_ros.dynamics.monitor import LEVELS, output_level, summary_levels, worst_level
from ros_helpers import REPO

SC, LV = REPO / "config" / "galileo_sc.yaml", REPO / "config" / "galileo_lv.yaml"
INF, NAN = math.inf, math.nan


@pytest.mark.parametrize("tr, bd, limit, want", [
    (1.0, 2.0, 0.0, ("ok", "bounded")),
    (2.0, 2.0, 0.0, ("ok", "bounded")),  # equal is bounded (WARN only when the transient exceeds the bound)
    (2.1, 2.0, 0.0, ("warn", "exceeds_bound")),
    (2.1, 2.0, 3.0, ("warn", "exceeds_bound")),
    (2.1, 2.0, 2.05, ("error", "design_limit")),  # above the limit: ERROR even though also above the bound
    (1.0, 2.0, 0.5, ("error", "design_limit")),  # above the limit and bounded: still ERROR
    (1.0, 2.0, 1.0, ("ok", "bounded")),  # at the limit: not above it
    (NAN, 2.0, 0.0, ("error", "non_finite")),
    (1.0, INF, 0.0, ("error", "non_finite")),
    (INF, INF, 5.0, ("error", "non_finite")),
    (1e300, 1e301, 0.0, ("ok", "bounded")),
])
def test_output_level_rule(tr, bd, limit, want):
    assert output_level(tr, bd, limit) == want


def test_worst_level():
    assert LEVELS == ("ok", "warn", "error")
    assert worst_level([]) == "ok" and worst_level(["ok", "ok"]) == "ok"
    assert worst_level(["ok", "warn", "ok"]) == "warn" and worst_level(["warn", "error", "ok"]) == "error"


def test_the_bounds_node_rows_use_the_shared_rule():
    """``row_verdict`` (the node's ``/gmss/summary`` rows) of a valid stream gives ``output_level``'s level for any
    values (seeded, with ties, limits and non-finite ones); a stream that is not the event's never says OK."""
    from gmss_ros.nodes.bounds_state import row_verdict

    rng = np.random.default_rng(24)
    vals = np.concatenate([rng.uniform(0, 3, 300), [0.0, 1.0, 2.0, INF, NAN]])
    for _ in range(2000):
        tr, bd = rng.choice(vals, 2)
        limit = float(rng.choice([0.0, 1.0, 2.0, rng.uniform(0, 3)]))
        want = output_level(tr, bd, limit)[0]
        for state in ("running", "final"):
            assert row_verdict(tr, bd, bd / tr if tr else INF, state, "", limit)[0] == want, (tr, bd, limit)
        got = row_verdict(tr, bd, 1.0, "incomplete", "why", limit)[0]
        assert got == ("error" if not (math.isfinite(tr) and math.isfinite(bd)) else "warn")


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return unbounded_event_bag(tmp_path_factory.mktemp("verdict") / "event13")


@pytest.fixture(scope="module")
def everything(bag):
    """Rows of every output of the event: accelerations at every n<node>_d1..3 DOF and every load."""
    from gmss_ros import inputs
    from gmss_ros.report import run_analysis

    inp = inputs.load_inputs(sc=SC, lv=LV, bag=bag)
    a = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, dofs="all", quantities="all")
    rows = {}
    for q, t in a.tables.items():
        tk, bk = ("transient_g", "bound_g") if q == "acceleration" else ("transient", "bound")
        rows.update({(q, r["label"]): (float(r[tk]), float(r[bk])) for r in t.rows})
    return a, rows


def test_summary_levels_cover_every_output_whatever_the_table_shows(bag, everything):
    from gmss_ros import inputs
    from gmss_ros.report import run_analysis

    _, rows = everything
    assert len(rows) == 18 + 9 + 7
    inp = inputs.load_inputs(sc=SC, lv=LV, bag=bag)
    paper = run_analysis(inp.sc, inp.lv, inp.times, inp.modal_force, dofs="paper", quantities="all")
    assert len(paper.table.rows) == 9
    for limit in (0.0, 2.2):
        got = summary_levels(paper.spacecraft, paper.tables, limit)
        assert [(x.quantity, x.label) for x in got] == list(rows)
        for x in got:
            tr, bd = rows[(x.quantity, x.label)]
            assert x.transient == pytest.approx(tr, rel=1e-12) and x.bound == pytest.approx(bd, rel=1e-12)
            lim = limit if x.quantity == "acceleration" else 0.0  # the design limit is in g: accelerations only
            want = "error" if lim and tr > lim else "warn" if tr > bd else "ok"
            assert x.level == want, (x, limit)


def _table1(*args) -> tuple[int, str]:
    from gmss_ros import cli

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(["table1", "-q", *map(str, args)])
    return rc, buf.getvalue()


def test_table1_verdict_covers_every_output_not_only_the_dofs_shown(bag, everything):
    """On the paper's DOFs table1 used to say "bound >= transient at all 9 DOFs" while n8_d1 (an
    interface DOF, not printed) was above its bound and the node reported WARN there."""
    _, rows = everything
    paper = [(q, lab) for (q, lab) in rows if q == "acceleration" and int(lab[1]) in (1, 2, 3)]
    assert len(paper) == 9 and all(rows[k][0] <= rows[k][1] for k in paper)  # premise: every paper DOF bounded
    bad = [k for k, (tr, bd) in rows.items() if tr > bd]
    assert bad == [("acceleration", "n8_d1")], bad  # premise: one output elsewhere is not
    rc, out = _table1("--bag", bag, "--sc", SC, "--lv", LV)
    assert rc == 0
    verdict = out.strip().splitlines()[-1]
    assert verdict.startswith("WARN: bound < transient at 1 of 34 outputs: acceleration n8_d1 "
                              "(not in the table above: --dofs all shows it); the 9 DOFs shown: ratio "), verdict
    # a quantity whose rows are all bounded still carries the model's verdict
    rc, out = _table1("--bag", bag, "--sc", SC, "--lv", LV, "--quantity", "member_load")
    assert rc == 0 and out.strip().splitlines()[-1].startswith(
        "WARN: bound < transient at 1 of 34 outputs: acceleration n8_d1 (not in the table above: --dofs all")
    # with a design limit between the transients: ERROR where above it (accelerations, g), WARN where only above
    # the bound, as the node's design_limit_g
    above = sorted(lab for (q, lab), (tr, _) in rows.items() if q == "acceleration" and tr > 2.2)
    assert above == ["n7_d1"] and rows[("acceleration", "n8_d1")][0] < 2.2  # premise
    rc, out = _table1("--bag", bag, "--sc", SC, "--lv", LV, "--dofs", "all", "--design-limit-g", "2.2")
    assert rc == 0
    lines = out.strip().splitlines()
    assert "design limit 2.2 g" in lines[2]  # the GMSS options line
    assert lines[-1].startswith("ERROR: transient above the design limit 2.2 g at 1 of 34 outputs: acceleration "
                                "n7_d1; bound < transient at 1 of 34 outputs: acceleration n8_d1; the 18 DOFs "
                                "shown: ratio "), lines[-1]


def test_table1_verdict_ok_names_every_output_counted():
    rc, out = _table1("--sc", SC, "--lv", LV, "--bag", REPO / "bags" / "galileo_liftoff")
    assert rc == 0
    assert out.strip().splitlines()[-2].startswith(
        "OK: bound >= transient at all 34 outputs (18 accelerations, 9 interface forces, 7 member loads); "
        "the 9 DOFs shown: ratio ")


def test_report_summary_line_covers_every_output(bag, tmp_path):
    """``gmss report`` prints the same verdict (it shared table1's summary) and shows it on the page."""
    from gmss_ros import cli

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(["report", str(bag), "--sc", str(SC), "--lv", str(LV), "-o", str(tmp_path / "r"), "-q"])
    assert rc == 0
    line = buf.getvalue().strip().splitlines()[0]
    assert "(WARN: bound < transient at 1 of 34 outputs: acceleration n8_d1; " in line, line
    page = (tmp_path / "r" / "index.html").read_text(encoding="utf-8")
    assert ("<p class='bad'>Every output (the bounds node's rule): WARN: bound &lt; transient at 1 of 34 outputs: "
            "acceleration n8_d1.</p>") in page
