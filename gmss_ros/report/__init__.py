"""Offline GMSS analysis of a force record and its HTML report (``gmss table1``, ``gmss report``).

:func:`run_analysis` (:mod:`.analysis`) streams a force record block by block through
the coupled spacecraft/launch-vehicle transient (Eq. 12, data recovery Eq. 30) and the
streaming GMSS monitor (Eqs. 14-31/32), exactly as the ROS nodes do, and returns the
Table-1 comparison with the spacecraft acceleration histories.  :func:`write_report`
(:mod:`.page`) turns that into a self-contained ``index.html`` with the PNG figures of
:mod:`.plots` (force histories, accelerations against their GMSS bounds, shock response
spectra on the ``/gmss/envelope`` grid with bound and spec overlays, the Table-1 chart
with the paper's values beside the shipped example only), the load tables and histories
(interface forces, member loads, N / N m), the coupled-mode table and a model summary; :func:`read_run` / :func:`compare_run` (:mod:`.runs`) set a
``gmss demo`` run beside it.

Units: SI inside (N, m/s², s, Hz); tables and figures show accelerations in g
(:data:`gmss_ros.dynamics.G0`), the SRS in m/s² (as ``/gmss/envelope``), loads in N / N m
(figures scaled to kN or MN as their size suits).
"""
from .analysis import (
    DEFAULT_BLOCK,
    PAPER_LABELS,
    PAPER_TABLE1,
    Analysis,
    SpecCurve,
    envelope_defaults,
    read_spec,
    resolve_dofs,
    run_analysis,
    srs_envelopes,
    spec_exceedance,
    srs_frequencies,
)
from .page import REPORT_STEPS, write_report
from .plots import plot_accelerations, plot_forces, plot_loads, plot_srs, plot_table1
from .runs import RunRecord, compare_run, read_run

__all__ = [
    "PAPER_TABLE1",
    "PAPER_LABELS",
    "Analysis",
    "run_analysis",
    "RunRecord",
    "compare_run",
    "read_run",
    "resolve_dofs",
    "srs_frequencies",
    "srs_envelopes",
    "write_report",
    "SpecCurve",
    "read_spec",
    "spec_exceedance",
    "envelope_defaults",
    "plot_loads",
]
