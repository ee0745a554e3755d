"""Writing the fit report: ``report.md``, ``report.json``, PNG figures, ``model_augmented.py``.

Everything is written into a temporary folder beside the target and moved into
place at the end, so a failure leaves no half-written output folder.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from lagrange_gen.identify.gates import rules_text
from lagrange_gen.identify.search import Outcome
from lagrange_gen.identify.stick import dry_friction_comment, stand_ins

__all__ = ["write_report", "report_dict"]


def _clean(x):
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def report_dict(o: Outcome) -> dict:
    """The ``report.json`` content: the keys of the design document, and ``warnings`` (sentences).

    A standard error that is infinite (an unidentifiable parameter) is ``null`` in JSON.
    """
    effects = []
    for st in o.steps:
        c = st.scored.cand
        effects.append({"kind": c.kind, "site": c.site, "params": c.report_params(st.values),
                        "evidence": st.scored.evidence})
    hold = getattr(o, "hold", None) or {}
    cands = [{"kind": s.cand.kind, "site": s.cand.site, "score": s.score} for s in o.ranking]
    if hold:
        if hold["accepted"]:
            for n, mode in hold["modes"].items():
                effects.insert(0, {"kind": "intersample", "site": n, "params": {"mode": mode},
                                   "evidence": hold["evidence"]})
        for a in hold.get("alternatives", [hold]):  # every other reconstruction scored (zoh, foh, spline)
            for n, mode in a["modes"].items():
                entry = {"kind": "intersample", "site": n, "mode": mode, "score": a["score"]}
                cands.insert(0, entry) if a["accepted"] else cands.append(entry)
    after = _final(o)
    extra = {"validation": o.validation} if getattr(o, "validation", None) else {}
    if getattr(o, "notes", None):
        extra["notes"] = list(o.notes)
    si = _stand_ins(o)
    if si:  # a smoothed friction standing in for one that sticks (issue 26 item 6): the measures, the sentence
        extra["stand_ins"] = si
    return _clean({
        "model": o.model_name,
        "samples": o.samples,
        "channels": o.channels,
        "before": _fit_dict(o.before),
        "effects": effects,
        "after": _fit_dict(after),
        "candidates": cands,
        "intersample": dict(getattr(o, "intersample", {}) or {}),
        "warnings": list(getattr(o, "warnings", [])),
    } | extra | _ignored_columns(o))


def _stand_ins(o: Outcome) -> list[dict]:
    """:func:`~lagrange_gen.identify.stick.stand_ins` of the outcome, computed once."""
    if not hasattr(o, "_stand_ins"):
        o._stand_ins = stand_ins(o)
    return o._stand_ins


def _ignored_columns(o: Outcome) -> dict:
    """``{"ignored_columns": {file: [column, ...]}}`` when a record had columns the fit did not use, else ``{}``."""
    ignored = {r.path: list(r.ignored) for r in o.before_setup.records if r.ignored}
    return {"ignored_columns": ignored} if ignored else {}


def _fit_dict(res) -> dict:
    """``params``, ``nrmse``, ``nrmse_total`` of a fit, with its standard errors (``std_errors``, null when
    infinite) and the parameters the outputs do not determine (``unidentifiable``)."""
    return {"params": res.values, "nrmse": res.nrmse, "nrmse_total": res.nrmse_total,
            "std_errors": dict(res.se), "unidentifiable": list(getattr(res, "unidentifiable", []))}


def augmented_name(name: str) -> str:
    """Name of the augmented model: ``<name>_augmented`` (a valid identifier, as model names are)."""
    return f"{name}_augmented"


def augmented_source(o: Outcome) -> str:
    """The declared model file's source with the fitted values and the added effects appended."""
    src = Path(o.model_path).read_text(encoding="utf-8")
    lines = ["", "", "# ---- added by `python -m lagrange_gen fit` ----------------------------------------"]
    after = _final(o)
    lines.append(f"model.name = {augmented_name(o.model_name)!r}  # the declared model is {o.model_name!r}")
    lines.append("# fitted values of the declared free parameters (SI)")
    for n in o.free:
        lines.append(f"model.parameter_info[{n!r}].value = {float(after.values[n])!r}  # declared default "
                     f"{float(o.before_setup.model.parameter_info[n].value)!r}")
    if o.steps:
        from lagrange_gen.identify.effects import PREAMBLE
        lines.append("# effects found in the residual, with their fitted values as defaults")
        lines += PREAMBLE
        for st in o.steps:
            lines.append(f"# {st.scored.cand.kind} at {st.scored.cand.site}")
        lines += o.lines
        lines += dry_friction_comment(o, _stand_ins(o))
    else:
        lines.append("# no effect was found in the residual: the declared model is kept")
    if _taken(o):
        lines.append("# the inputs as they were applied (intersample effect found by fit)")
        lines += [f"model.intersample[{n!r}] = {m!r}" for n, m in o.hold["modes"].items()]
    return src.rstrip("\n") + "\n" + "\n".join(lines) + "\n"


def _figures(o: Outcome, d: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rec = o.before_setup.records[0]
    names = []
    after = _final(o)
    sb, sa = o.before.sims[0], after.sims[0]
    ib = [o.before_setup.sim.output_names.index(c) for c in o.channels]
    ia = [o.after_setup.sim.output_names.index(c) for c in o.channels]
    nch = len(o.channels)
    N = rec.t.size
    n0 = max(0, N // 2 - 500)
    sl = slice(n0, min(N, n0 + 1000))
    fig, axes = plt.subplots(nch, 1, figsize=(9, 2.2 * nch + 0.6), squeeze=False)
    for k, c in enumerate(o.channels):
        ax = axes[k, 0]
        ax.plot(rec.t[sl], rec.measured[c][sl], "k", lw=1.2, label="measured")
        ax.plot(rec.t[sl], sb["outputs"][ib[k]][sl], "C1", lw=0.9, label=f"before (NRMSE {o.before.nrmse[c]:.3f})")
        ax.plot(rec.t[sl], sa["outputs"][ia[k]][sl], "C0--", lw=0.9, label=f"after (NRMSE {after.nrmse[c]:.3f})")
        ax.set_ylabel(c)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{o.model_name}: measured vs simulated (record 1, a window of 1000 samples)")
    fig.tight_layout()
    fig.savefig(d / "measured_vs_simulated.png", dpi=110)
    plt.close(fig)
    names.append("measured_vs_simulated.png")
    fig, axes = plt.subplots(nch, 1, figsize=(9, 2.2 * nch + 0.6), squeeze=False)
    for k, c in enumerate(o.channels):
        ax = axes[k, 0]
        f, P = o.analysis_before["spectrum"][c]
        ax.semilogy(f, P, "C1", lw=0.9, label="residual before")
        f, P = o.analysis_after["spectrum"][c]
        ax.semilogy(f, P, "C0", lw=0.9, label="residual after")
        ax.set_ylabel(f"PSD {c}")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("frequency [Hz]")
    fig.suptitle("Residual spectrum (Welch) before and after")
    fig.tight_layout()
    fig.savefig(d / "residual_spectrum.png", dpi=110)
    plt.close(fig)
    names.append("residual_spectrum.png")
    return names


def _se(res, name: str) -> str:
    """A standard error for the tables; an unidentifiable parameter is said to be one."""
    if name in getattr(res, "unidentifiable", ()):
        return "unidentifiable"
    v = res.se.get(name, float("nan"))
    return f"{v:.3g}"


def _taken(o: Outcome) -> bool:
    """Whether the other reconstruction of the inputs was taken (an ``intersample`` effect)."""
    return bool((getattr(o, "hold", None) or {}).get("accepted"))


def _final(o: Outcome):
    """The final fit: ``after`` when something was added (an effect or another input reconstruction)."""
    return o.after if (o.steps or _taken(o)) else o.before


def _hold_lines(o: Outcome) -> list[str]:
    """Report section: how the inputs are joined between their samples, and the other choice's score."""
    h = getattr(o, "hold", None)
    if not h:
        return []
    L = ["## Inputs between their samples", "",
         "Declared: " + ", ".join(f"`{n}` {m}" for n, m in h["declared"].items()) + ". Scored as candidates:", ""]
    L += [f"- {a['evidence']}" for a in h.get("alternatives", [h])] + [""]
    if h["accepted"]:
        L += ["The search below runs on the inputs as " + ", ".join(f"`{n}` {m}" for n, m in h["modes"].items())
              + " (listed in `effects` as `intersample`).", ""]
    return L


def _validation_lines(o: Outcome) -> list[str]:
    v = getattr(o, "validation", None)
    if not v:
        return []
    L = ["## Validation on records the fit did not see", "",
         f"Files: {', '.join(f'`{p}`' for p in v['files'])}; parameters held at the training fit, the initial "
         "state of each validation record estimated.", "",
         "| | NRMSE total before | NRMSE total after |", "| --- | --- | --- |",
         f"| validation | {v['before']['nrmse_total']:.4f} | {v['after']['nrmse_total']:.4f} |", ""]
    for e in v["effects"]:
        L.append(f"- `{e['kind']}` at `{e['site']}`: validation NRMSE total {e['nrmse_total_without']:.4f} -> "
                 f"{e['nrmse_total_with']:.4f}: " + ("it generalises." if e["generalises"] else
                                                      "**it did not lower the validation error.**"))
    return L + [""]


def _markdown(o: Outcome, figs: list[str]) -> str:
    after = _final(o)
    L = [f"# Fit report: `{o.model_name}`", ""]
    L.append(f"Model file `{o.model_path}`; {len(o.data_paths)} record(s) ({', '.join(f'`{p}`' for p in o.data_paths)}), "
             f"{o.samples} samples; measured channels: {', '.join(o.channels)}; simulator back end: "
             f"{o.before_setup.sim.backend}. Run time {o.timings.get('total_s', 0):.1f} s "
             f"(declared fit {o.timings.get('fit_declared_s', 0):.1f} s, candidate search {o.timings.get('search_s', 0):.1f} s).")
    L += ["", "All simulations use one compiled module: the declared model with every candidate effect at every "
          "site switched off (zero amplitude); candidates are switched on through their parameters.", ""]
    L += ["Initial state: estimated for every record together with the parameters (started from the static "
          "equilibrium under the first input samples), so no start-up window is left out of the error (0 s excluded).", ""]
    L += [f"Note: {n}." for n in getattr(o, "notes", []) or []] + ([""] if getattr(o, "notes", None) else [])
    warns = list(getattr(o, "warnings", []))
    if warns:
        L += ["## Warnings", ""] + [f"- {w}" for w in warns] + [""]
    L += ["## 1. The declared model, fitted", "",
          f"Output-error least squares of {', '.join(o.free) or 'no parameter'} (log-parameterised, positive); "
          f"NRMSE total **{o.before.nrmse_total:.4f}**.", "",
          "| parameter | declared | fitted | std. error |", "| --- | --- | --- | --- |"]
    info = o.before_setup.model.parameter_info
    for n in o.free:
        L.append(f"| {n} | {info[n].value:.6g} | {o.before.values[n]:.6g} | {_se(o.before, n)} |")
    L += [""] + _hold_lines(o)
    L += ["## 2. What the residual shows", "",
          "| channel | NRMSE | whiteness (lags outside 95 % band) | max cross-corr. with inputs |",
          "| --- | --- | --- | --- |"]
    for c in o.channels:
        xc = o.analysis_before["xcorr"][c]
        xs = ", ".join(f"{k} {v:.3f}" for k, v in xc.items()) or "-"
        L.append(f"| {c} | {o.before.nrmse[c]:.4f} | {100 * o.analysis_before['whiteness'][c]:.0f} % | {xs} |")
    L.append(f"\n(95 % band of a correlation: +-{o.analysis_before['xcorr_bound']:.3f}.)")
    if o.peak:
        L.append(f"\nStrongest spectral line of the residual: {o.peak['frequency']:.3f} Hz, {o.peak['ratio']:.0f}x the "
                 f"periodogram's median; largest coherence with an input there {o.peak['coherence']:.2f}"
                 f"{' (explained by the inputs: ' + (o.peak.get('explained_by') or 'coherence') + '; no harmonic candidate)' if o.peak.get('explained') else ''}.")
    L += ["", "### Candidate effects (linearised score: share of the residual explained with parameter corrections)", "",
          "| rank | kind | site | score | corrected p | physical |", "| --- | --- | --- | --- | --- | --- |"]
    for i, s in enumerate(o.ranking[:25], 1):
        L.append(f"| {i} | {s.cand.kind} | {s.cand.site} | {s.score:.4f} | {s.p_value:.2g} | {'yes' if s.physical else 'no'} |")
    if len(o.ranking) > 25:
        L.append(f"\n({len(o.ranking) - 25} more candidates in report.json.)")
    refits = [s for s in o.ranking if s.refit]
    if refits:
        L += ["", "### Refits in full (nonlinear simulation)", "",
              "| kind | site | NRMSE total | BIC | F | corrected p | whitened samples | gates |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for s in refits:
            r = s.refit
            failed = [g for g in r.get("gates", []) if not g[1]]
            verdict = f"failed {failed[0][0]}: {failed[0][2]}" if failed else "all passed"
            L.append(f"| {s.cand.kind} | {s.cand.site} | {r['nrmse_total']:.4f} | {r['bic']:.1f} | {r['F']:.3g} | "
                     f"{r['p']:.2g} | {r.get('n_white', r['n_eff']):.0f} | {verdict} |")
        L.append("\n" + rules_text() + " A fit that stopped on its evaluation budget is continued to convergence "
                 "before the next round.")
    L += ["", "## 3. Effects added", ""]
    if not o.steps and _taken(o):
        L.append("Besides the reconstruction of the inputs above (an `intersample` effect):")
    if not o.steps:
        L.append("**Nothing found.** No candidate explains the residual better than chance (F test on the residual "
                 "whitened by its noise model, corrected over the sites of the candidate's kind, alpha = 0.001) and passes the acceptance rules in full; the "
                 "declared model is kept and `after` equals `before`.")
        L.append("")
        L.append(rules_text())
    for i, st in enumerate(o.steps, 1):
        c = st.scored.cand
        ps = ", ".join(f"{k} = {v:.6g}" for k, v in c.report_params(st.values).items())
        L += [f"### {i}. `{c.kind}` at `{c.site}`", "", f"Evidence: {st.scored.evidence}.", "",
              f"Fitted: {ps}. BIC {st.bic_before:.1f} -> {st.bic_after:.1f}."]
        if st.alternatives:
            L.append("Other refits: " + "; ".join(f"{k} at {s} (BIC {b:.1f})" for k, s, b in st.alternatives) + ".")
        L += [f"\n**Stand-in.** {e['sentence']}" for e in _stand_ins(o)
              if e["looks_like_stick"] and (e["kind"], e["site"]) == (c.kind, c.site)]
        L.append("")
    L += ["## 4. Parameters and errors before and after", "",
          "| parameter | before | after | shift | std. error after |", "| --- | --- | --- | --- | --- |"]
    for n, v in after.values.items():
        b = o.before.values.get(n)
        shift = f"{100 * (v - b) / b:+.2f} %" if b else "new"
        L.append(f"| {n} | {'' if b is None else f'{b:.6g}'} | {v:.6g} | {shift} | {_se(after, n)} |")
    L += ["", "| channel | NRMSE before | NRMSE after |", "| --- | --- | --- |"]
    for c in o.channels:
        L.append(f"| {c} | {o.before.nrmse[c]:.4f} | {after.nrmse[c]:.4f} |")
    L.append(f"| **total** | **{o.before.nrmse_total:.4f}** | **{after.nrmse_total:.4f}** |")
    L += [""] + _validation_lines(o)
    L += ["## 5. Figures", ""]
    for f in figs:
        L.append(f"![{f}]({f})")
        L.append("")
    L.append("`model_augmented.py` is the declared model file with the fitted values and the effects appended.")
    return "\n".join(L) + "\n"


def fit_inputs(model_path: str | None, records, validation=()) -> dict:
    """``{what: path}`` of the files a fit reads: the model file, the modules it imports, the records."""
    from lagrange_gen.common.safe_write import model_files

    out: dict = dict(model_files(model_path))
    for i, r in enumerate(records or ()):
        out[f"the fit's record {i + 1}"] = r
    for i, r in enumerate(validation or ()):
        out[f"the fit's validation record {i + 1}"] = r
    return out


def write_report(o: Outcome, out_dir: str | os.PathLike, replace: bool = False,
                 protected: dict | None = None) -> Path:
    """Write the report folder safely (see :mod:`lagrange_gen.common.outdir`).

    Parameters
    ----------
    o : Outcome
        What :func:`~lagrange_gen.identify.identify` returned.
    out_dir : str or path-like
        The report folder: new, empty, or an earlier report (replaced only with ``replace=True``).
        A folder holding anything else, or an existing file, is refused.
    replace : bool
        Replace an earlier report there (only the files its marker lists are deleted).
    protected : dict, optional
        ``{what: path}`` of files no report file may be or replace (default: the model file of
        ``o``, the modules it imports, and its records).

    Returns
    -------
    Path
        The report folder.

    Raises
    ------
    lagrange_gen.common.outdir.OutputPathError
        ``out_dir`` may not receive the report; nothing was changed.
    """
    from lagrange_gen._version import __version__
    from lagrange_gen.common.outdir import write_report_dir

    if protected is None:
        protected = fit_inputs(o.model_path or None, [str(x) for x in o.data_paths])

    def write(tmp: Path) -> None:
        (tmp / "report.json").write_text(json.dumps(report_dict(o), indent=2), encoding="utf-8")
        (tmp / "model_augmented.py").write_text(augmented_source(o), encoding="utf-8")
        figs = _figures(o, tmp)
        (tmp / "report.md").write_text(_markdown(o, figs), encoding="utf-8")

    return write_report_dir(out_dir, write, model=o.model_name, replace=replace, version=__version__,
                            protected=protected)
