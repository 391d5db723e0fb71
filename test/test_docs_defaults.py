"""The prose docs never state a parameter default other than the parameter tables'.

``docs/stand.md`` said ``srs_f_min`` defaults to 2 Hz while the bounds node's table (and ``docs/nodes.md``, generated
from it) said 0.5 Hz.  Every "`name` (value" or "`a`/`b` (x/y" in the user docs is checked against the tables.
"""
from __future__ import annotations

import re

import pytest

from gmss_ros.nodes.params import NODES
from ros_helpers import REPO

DOCS = ["README.md", "docs/stand.md", "docs/outputs.md", "docs/example.md", "docs/models.md", "docs/campaign.md",
        "docs/validation.md", "docs/design.md", "docs/method.md", "DEVELOPERS.md"]
_NUMBER = r"-?\d+(?:\.\d+)?(?:e-?\d+)?"


def _defaults() -> dict[str, object]:
    out: dict[str, object] = {}
    for info in NODES.values():
        for p in info.parameters:
            if not callable(p.default):
                out[p.name] = p.default
    return out


def _claims(text: str) -> list[tuple[str, float]]:
    """(parameter, stated default) for "`a` (1.5" and "`a`/`b` (1/2" patterns."""
    out = []
    for m in re.finditer(r"((?:`\w+`/)*`\w+`) \((" + _NUMBER + r"(?:/" + _NUMBER + r")*)", text):
        names = re.findall(r"`(\w+)`", m.group(1))
        values = m.group(2).split("/")
        if len(names) == len(values):
            out += [(n, float(v)) for n, v in zip(names, values)]
    return out


@pytest.mark.parametrize("doc", DOCS)
def test_a_default_stated_in_the_docs_is_the_tables(doc):
    path = REPO / doc
    if not path.exists():
        pytest.skip(f"{doc} not in this checkout")
    defaults = _defaults()
    wrong = [(n, v, defaults[n]) for n, v in _claims(path.read_text(encoding="utf-8"))
             if n in defaults and isinstance(defaults[n], (int, float)) and not isinstance(defaults[n], bool)
             and v != float(defaults[n])]
    assert not wrong, f"{doc}: defaults that differ from gmss_ros/nodes/params.py: {wrong}"


def test_the_checker_finds_the_old_srs_f_min_claim():
    assert _claims("`srs_f_min`/`srs_f_max` (2/500 Hz), `stall_timeout` (5 s)") == [
        ("srs_f_min", 2.0), ("srs_f_max", 500.0), ("stall_timeout", 5.0)]
