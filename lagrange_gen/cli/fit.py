"""``python -m lagrange_gen fit MODEL.py DATA.csv [DATA2.csv ...] [--out DIR] [--free NAME,...]``.

Exit status: 0 when the fit ran (effect found or not); 1 with a one-line message on bad input (as
every other command); 2 for a command line that argparse cannot parse.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lagrange_gen.common.choices import FIT_BACKENDS, INTERSAMPLE_MODES, cli_choices, cli_help
from lagrange_gen.common.errors import DataError, LagrangeGenError

__all__ = ["add_arguments", "main", "parse_free"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``fit`` arguments to ``parser``."""
    parser.add_argument("model", help="model file (Python, binds `model`)")
    parser.add_argument("data", nargs="+", help="measured CSV record(s): t, every input, measured outputs")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="report folder (default: fit-<model name>/); it must be new, empty or an earlier "
                             "report (see --force)")
    parser.add_argument("--force", "--replace", dest="replace", action="store_true",
                        help="replace an earlier report in the --out folder (only the files it lists are deleted)")
    parser.add_argument("--free", metavar="NAME,...", default=None,
                        help="parameters to estimate (default: those declared free=True)")
    parser.add_argument("--max-effects", type=int, default=3, help="most effects added (default 3; 0 = fit only)")
    parser.add_argument("--backend", choices=cli_choices(FIT_BACKENDS), default="auto",
                        help=cli_help("simulator for the fit", FIT_BACKENDS))
    parser.add_argument("--ignore-columns", action="store_true",
                        help="leave out data columns that look like misspelled output names instead of refusing")
    parser.add_argument("--intersample", choices=cli_choices(INTERSAMPLE_MODES), default=None,
                        help=cli_help("how every input is reconstructed between its samples (default: the model "
                                      "file's model.inputs(..., intersample=...), else spline); the other two are "
                                      "scored as candidates", INTERSAMPLE_MODES))
    parser.add_argument("--validate", metavar="TEST.csv", nargs="+", default=None,
                        help="record(s) the fit does not see: NRMSE before and after on them (report.json 'validation')")
    parser.add_argument("--quiet", action="store_true", help="no progress messages")


def parse_free(text: str | None) -> list[str] | None:
    """The ``--free`` list: None when not given; refused when empty or with a name twice."""
    if text is None:
        return None
    free = [s.strip() for s in text.split(",") if s.strip()]
    if not free:
        raise DataError(f"--free {text!r} names no parameter: give the parameters to estimate, comma separated, "
                        f"or leave --free out to estimate those declared free=True")
    twice = sorted({n for n in free if free.count(n) > 1})
    if twice:
        raise DataError(f"--free names {', '.join(twice)} more than once: name each parameter once")
    return free


def _default_out(model) -> str:
    return f"fit-{model.name}"


def main(args: argparse.Namespace) -> int:
    """Run the fit; 0 when it ran (effect found or not), 1 with a message on bad input."""
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.common.outdir import check_report_dir
    from lagrange_gen.identify.report import fit_inputs, write_report
    from lagrange_gen.identify.search import identify

    log = (lambda m: None) if getattr(args, "quiet", False) else (lambda m: print(f"fit: {m}", file=sys.stderr))
    replace = bool(getattr(args, "replace", False))
    try:
        free = parse_free(args.free)
        max_effects = getattr(args, "max_effects", 3)
        if max_effects < 0:
            raise DataError(f"--max-effects must be 0 or more, got {max_effects}")
        protected = fit_inputs(args.model, list(args.data), getattr(args, "validate", None) or ())
        model = load_model(args.model)  # loaded once: it names the default folder and is the fit's model
        for f in getattr(model, "local_sources", ()) or ():  # the modules it imported as it ran
            protected.setdefault(f"the module {Path(f).name!r} that the model file imports", f)
        out = args.out or _default_out(model)
        check_report_dir(out, replace=replace, protected=protected)  # refuse a bad --out before the fit runs
        o = identify(args.model, list(args.data), free=free, backend=getattr(args, "backend", "auto"), model=model,
                     max_effects=max_effects, log=log, ignore_unknown=bool(getattr(args, "ignore_columns", False)),
                     intersample=getattr(args, "intersample", None), validate=getattr(args, "validate", None))
        path = write_report(o, out, replace=replace, protected=protected)
    except LagrangeGenError as exc:
        print(f"lagrange_gen fit: error: {exc}", file=sys.stderr)
        return 1
    hold = o.hold or {}
    after = o.after if (o.steps or hold.get("accepted")) else o.before
    found = [f"intersample {m} at {n}" for n, m in hold["modes"].items()] if hold.get("accepted") else []
    found = ", ".join(found + [f"{s.scored.cand.kind} at {s.scored.cand.site}" for s in o.steps]) or "nothing found"
    print(f"{o.model_name}: NRMSE {o.before.nrmse_total:.4f} -> {after.nrmse_total:.4f}; effects: {found}; report in {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(prog="lagrange_gen fit")
    add_arguments(p)
    sys.exit(main(p.parse_args()))
