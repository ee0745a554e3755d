"""Judging candidate effects on validation records (``fit ... --validate TEST.csv``) during the search.

With validation records given, a refit that passes every other gate must also lower the NRMSE of
the records the fit does not see (the parameters held at the refit's values, only each validation
record's initial state estimated, as :func:`~.holdout.validation` does for the final report): an
effect that only fits the training records' noise, or stands in for something the rig cannot have,
does not carry over.  One that lowers it, but by less than half of what it removes on the training
records, *generalises only partly*: it is kept, and its evidence and the report's notes say so.

The shares compared are relative reductions of the residual sum of squares,
``1 - NRMSE_with^2 / NRMSE_without^2`` (NRMSE total), on the training and on the validation records.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from lagrange_gen.common.errors import DataError
from lagrange_gen.identify.data import check_against

__all__ = ["ValidationSet", "load_validation", "judge", "PARTLY"]

#: an effect whose validation share is below this fraction of its training share generalises only partly
PARTLY = 0.5


@dataclass
class ValidationSet:
    """Validation records and the validation NRMSE of the fits already judged (by ``id`` of the fit)."""

    records: list
    cache: dict = field(default_factory=dict)

    def nrmse(self, setup, res) -> float:
        """NRMSE total of ``setup`` at the values of fit ``res`` on the validation records (initial states estimated)."""
        key = id(res)
        if key not in self.cache:
            from lagrange_gen.identify.holdout import _eval

            self.cache[key] = (res, float(_eval(setup, res, self.records, dict(setup.trials[0].intersample))
                                          ["nrmse_total"]))
        return self.cache[key][1]


def load_validation(paths: list[str], setup, ignore_unknown: bool = False, log=None) -> ValidationSet:
    """The validation records ``paths``, checked against the model and the training records' channels."""
    recs = [check_against(p, list(setup.sim.input_names), list(setup.sim.output_names), ignore_unknown=ignore_unknown,
                          log=log) for p in paths]
    for r in recs:
        if r.channels != recs[0].channels or set(r.channels) != set(setup.channels):
            raise DataError(f"validation record {r.path!r} measures {', '.join(r.channels)}; the training records "
                            f"measure {', '.join(setup.channels)}")
    return ValidationSet(recs)


def judge(ctx) -> tuple[bool, str]:
    """``(passed, reason)`` of the refit of ``ctx`` (a :class:`~.gates.RefitContext`) on its validation records.

    Passes when there are none.  Fills ``ctx.stats["validation"]`` with the NRMSE total without and
    with the effect, both shares and ``partly``; a partial one gets a sentence in the evidence.
    """
    vs = getattr(ctx, "validation", None)
    if vs is None or not vs.records:
        return True, ""
    without = vs.nrmse(ctx.setup, ctx.current)
    with_ = vs.nrmse(ctx.setup.with_effect(ctx.cand), ctx.refit)
    share_t = 1.0 - ctx.refit.rss / max(ctx.current.rss, 1e-300)
    share_v = 1.0 - (with_ / max(without, 1e-300)) ** 2
    partly = bool(with_ < without and share_v < PARTLY * share_t)
    ctx.stats["validation"] = {"nrmse_total_without": without, "nrmse_total_with": with_, "share_training": share_t,
                               "share_validation": share_v, "partly": partly}
    if not with_ < without:
        return False, (f"it does not lower the error on the validation records (NRMSE total {without:.4g} -> "
                       f"{with_:.4g}): it does not carry over to records the fit did not see")
    return True, ""


def partly_sentence(v: dict) -> str:
    """The evidence sentence of an effect that generalises only partly (``v``: ``ctx.stats["validation"]``)."""
    return (f"it generalises only partly: it removes {100 * v['share_validation']:.0f} % of the residual sum of "
            f"squares on the validation records (NRMSE total {v['nrmse_total_without']:.4g} -> "
            f"{v['nrmse_total_with']:.4g}) against {100 * v['share_training']:.0f} % on the training records")
