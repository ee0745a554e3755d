"""Closing the loop with measured data: fit, trace the residual to a missing effect, report.

:func:`identify` runs the cycle (``python -m lagrange_gen fit``), :func:`write_report`
writes the report folder.  Modules: :mod:`.data` (CSV records), :mod:`.sim` (batched
simulation adapter), :mod:`.fit` (output-error estimation), :mod:`.effects` (the effect
library, one module per kind), :mod:`.trace` (residual analysis, candidate ranking),
:mod:`.gates` (the acceptance gates of a refit), :mod:`.diagnostics` (warnings on what a
record can tell), :mod:`.search` (the add-and-refit pipeline), :mod:`.report` (report
folder), :mod:`.cli`.
"""
from __future__ import annotations

from lagrange_gen.identify.search import Outcome, identify
from lagrange_gen.identify.report import report_dict, write_report

__all__ = ["identify", "write_report", "report_dict", "Outcome"]
