"""Table-1-style comparison (the paper's Table 1): kept importable, the code is in :mod:`.monitor`.

:func:`table1`, :func:`select_dofs`, :class:`Table1`, :class:`Row`, :func:`build_table`
and :func:`parse_label` live in :mod:`gmss_ros.dynamics.monitor` with the streaming
monitor and the offline driver they share.
"""
from .monitor import Row, Table1, build_table, parse_label, select_dofs, table1

__all__ = ["Row", "Table1", "build_table", "parse_label", "select_dofs", "table1"]
