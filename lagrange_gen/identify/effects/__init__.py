"""The library of candidate physical effects: one module per kind, registered automatically.

:mod:`.base` defines :class:`EffectKind` (a kind's definition and the hooks that the scorer,
the refit, the plausibility gate and the report call) and the registry :data:`KINDS`;
:mod:`.superset` the one compiled model holding every kind at every site.  Every other module
of this package defines one kind and registers it with :func:`register`; this ``__init__``
imports them all.  **To add a kind, add one module here** (subclass :class:`EffectKind`, decorate
it with ``@register``) and its test; nothing else changes.
"""
from __future__ import annotations

from lagrange_gen.identify.effects.base import ACTS, KINDS, PREAMBLE, At, Candidate, EffectKind, ParamSpec, SiteStats, attach, register, source_lines, unique_label
from lagrange_gen.identify.effects.superset import Superset

__all__ = ["ParamSpec", "EffectKind", "Candidate", "SiteStats", "KINDS", "Superset", "register", "source_lines",
           "unique_label", "PREAMBLE", "ACTS", "At", "attach"]

KINDS.discover(__name__, __path__, skip=("base", "superset"))
