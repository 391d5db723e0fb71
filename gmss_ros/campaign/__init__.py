"""Load campaigns: many events and payload variants, each case the ``gmss table1`` analysis, enveloped.

Modules (one concept each): :mod:`.schema` (the campaign file), :mod:`.spec` (what a case
is, by reference), :mod:`.case` (one case, the task), :mod:`.scheduler` (serial / local Dask
cluster / existing cluster), :mod:`.store` (per-case result files, reruns), :mod:`.progress`
(the bar), :mod:`.envelope` (max over cases, governing cases, conservatism), :mod:`.summary`
(CSV/JSON tables), :mod:`.report` (HTML).
The example campaign's generator is ``tools/examples/campaign.py`` (``make campaign``).
The command ``gmss campaign`` is :mod:`gmss_ros.cli.campaign`.
"""
from __future__ import annotations

from .case import run_case
from .envelope import EnvelopeRow, envelope, srs_envelope
from .schema import Campaign, CampaignError, load_campaign
from .spec import CaseSpec

__all__ = ["Campaign", "CampaignError", "CaseSpec", "EnvelopeRow", "envelope", "load_campaign", "run_case",
           "srs_envelope", "run_campaign"]


def run_campaign(path, out_dir, **kw):
    """Load ``path`` and run its cases into ``out_dir`` (see :func:`gmss_ros.campaign.scheduler.run_cases`)."""
    from .scheduler import run_cases

    camp = load_campaign(path)
    return camp, run_cases(camp.cases, out_dir, **kw)
