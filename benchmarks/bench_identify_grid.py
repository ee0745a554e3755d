"""Detection benchmark of ``fit`` (issue 22 item 3): records generated from the project's own models with
undeclared effects written as physics, fitted with the declared models, scored against the truth.

Four model families (``grid_families.py``: quarter car, half car on track, lateral wheelset on a
bogie frame, two-mass drive with a motor torque input); every kind of the fitter's library is
placed at its kind of site (element, coordinate load, output channel, input) by a truth builder
of its own (``grid_truth.py``: the effect written with the Model API, not with the fitter's
kind code); a kind of the library with no truth builder is reported "not covered", and a truth
builder whose kind is not in the library (``bouc_wen``, ``jenkins`` before they exist) is run and
reported "not in the library".  Records are sized so that each effect's contribution (the RMS
change of the outputs when it is switched off, over the noise standard deviation, in its most
affected channel) hits a target from just below 1 to 10 (``grid_records.py``).

Usage::

    python benchmarks/bench_identify_grid.py --list                 # the grid, one line per record
    python benchmarks/bench_identify_grid.py --out DIR [--shard i/n] [--quick | --slice | --ids a,b]
    python benchmarks/bench_identify_grid.py --out DIR --summary [--json FILE]

One JSON result per record in ``DIR`` (``<id>.json``; existing results are skipped, so a run can
be stopped and resumed, and shards can run in parallel on separate processes).  ``--summary``
aggregates whatever results ``DIR`` holds, prints the per-kind tables, the null records, the gate
accounting and the targets with pass/fail (``grid_summary.py``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from grid_families import FAMILIES  # noqa: E402
from grid_truth import BUILDERS  # noqa: E402

#: record conditions (length [s], sampling [Hz]): 10-120 s, 100-2000 Hz, 8,000-20,000 samples
CONDITIONS = [(10.0, 2000.0), (10.0, 1000.0), (12.0, 800.0), (20.0, 500.0), (30.0, 300.0), (40.0, 400.0),
              (60.0, 200.0), (120.0, 100.0), (80.0, 125.0), (16.0, 600.0)]
#: noise standard deviation as a fraction of each channel's standard deviation
NOISES = [0.01, 0.02, 0.03, 0.05, 0.10]
#: target contributions (noise standard deviations in the most affected channel)
TARGETS = [0.8, 1.5, 2.5, 4.0, 6.0, 10.0]
#: single-effect records per kind, and the shifts that pair kind a with kind a + shift
SINGLES = 10
PAIR_SHIFTS = (1, 4, 6, 9, 11)
NULLS = 52


def _inputs(fam) -> list[str]:
    return [n for n in fam.inputs(__import__("numpy").random.default_rng(0), 0.0, 1.0)]


def _stiff_elements(fam) -> set:
    import lagrange_gen as lg
    m = lg.load_model(fam.model_path)
    return {n for n, e in m.elements.items() if e.stiffness is not None}


_STIFF: dict = {}


def eligible(kind: str) -> list[tuple[str, str]]:
    """``(family, site)`` pairs where the truth builder of ``kind`` can be placed."""
    b = BUILDERS[kind]
    out = []
    for fam in FAMILIES.values():
        if b.where == "element":
            if b.needs_stiffness and fam.name not in _STIFF:
                _STIFF[fam.name] = _stiff_elements(fam)
            sites = [e for e in fam.elements if not b.needs_stiffness or e in _STIFF[fam.name]]
        elif b.where == "coordinate":
            sites = fam.static_visible if kind == "constant_force" else fam.coordinates
        elif b.where == "output":
            sites = fam.channels
        else:
            sites = _inputs(fam)[:1] if fam.name != "half_car" else ["w1", "w3"]
        out += [(fam.name, s) for s in sites]
    # round robin over the families, then over a family's sites, so that a kind's records spread over both
    by_fam: dict = {}
    for f, s in out:
        by_fam.setdefault(f, []).append((f, s))
    fams = list(by_fam.values())
    n = len(fams) * max(len(v) for v in fams)
    return [fams[i % len(fams)][(i // len(fams)) % len(fams[i % len(fams)])] for i in range(n)]


def _effect(kind: str, site: str, target: float, i: int, fam: str) -> dict:
    st: dict = {}
    if kind == "harmonic_force":
        st["on_grid"] = bool(i % 2 == 0)
        if site in FAMILIES[fam].point and i % 3 != 2:
            st["point"] = True
    if kind == "bouc_wen":
        st["variant"] = "softening" if i % 2 == 0 else "stiffening"
    return {"kind": kind, "site": site, "target": target, "settings": st}


def _spec(rid: str, fam: str, k: int, effects: list, seed: int) -> dict:
    conds = FAMILIES[fam].conditions or CONDITIONS
    T, fs = conds[k % len(conds)]
    return {"id": rid, "family": fam, "T": T, "fs": fs, "noise": NOISES[(k // 2 + seed) % len(NOISES)],
            "seed": seed, "effects": effects}


def issue_records() -> list[dict]:
    """The records of issue 22's report: the half car, 40 s at 400 Hz, 3 % noise, an unbalance of 1200 N
    at 50.0 Hz acting 3 m behind the body centre; and the same with a secondary-suspension friction."""
    harm = {"kind": "harmonic_force", "site": "z_c", "values": {"A": 1200.0, "f": 50.0, "phase": 0.3},
            "settings": {"point": True, "frequency": 50.0}}
    fric = {"kind": "coulomb_friction", "site": "sec1", "target": 4.0, "settings": {}}
    base = {"family": "half_car", "T": 40.0, "fs": 400.0, "noise": 0.03}
    return [dict(base, id="issue22_harmonic", seed=2201, effects=[harm]),
            dict(base, id="issue22_harmonic_friction", seed=2202, effects=[harm, fric])]


def grid() -> list[dict]:
    """Every record of the benchmark, in a fixed order (deterministic seeds)."""
    kinds = list(BUILDERS)
    recs = issue_records()
    seed = 1
    for a, kind in enumerate(kinds):
        places = eligible(kind)
        for i in range(SINGLES):
            fam, site = places[i % len(places)]
            target = TARGETS[(i + a) % len(TARGETS)]
            recs.append(_spec(f"{kind}_{i:02d}", fam, 3 * i + a, [_effect(kind, site, target, i, fam)], seed))
            seed += 1
    for j, shift in enumerate(PAIR_SHIFTS):
        for a, ka in enumerate(kinds):
            kb = kinds[(a + shift) % len(kinds)]
            pa, pb = eligible(ka), eligible(kb)
            fams = [f for f in FAMILIES if any(x[0] == f for x in pa) and any(x[0] == f for x in pb)]
            if not fams:
                continue
            choice = None
            for r in range(len(fams)):
                fam = fams[(a + j + r) % len(fams)]
                sa = [s for f, s in pa if f == fam]
                sb = [s for f, s in pb if f == fam]
                for x in sa[(j % len(sa)):] + sa[:(j % len(sa))]:
                    y = next((s for s in sb if s != x), None)
                    if y is not None:
                        choice = (fam, x, y)
                        break
                if choice:
                    break
            if choice is None:
                continue
            fam, x, y = choice
            ta = TARGETS[(a + 2 * j + 2) % len(TARGETS)]
            tb = TARGETS[(a + 3 * j + 4) % len(TARGETS)]
            recs.append(_spec(f"pair_{ka}_{kb}", fam, 7 * j + a,
                              [_effect(ka, x, ta, j, fam), _effect(kb, y, tb, j + 1, fam)], seed))
            seed += 1
    fams = list(FAMILIES)
    for i in range(NULLS):
        recs.append(_spec(f"null_{i:02d}", fams[i % len(fams)], i, [], seed))
        seed += 1
    return recs


#: a slice of the grid that runs in the test suite (tests/identify/test_detection_benchmark_slice.py): issue 22's
#: harmonic record (the half car, 40 s at 400 Hz) and a quarter-car null record (10 s at 2 kHz)
SLICE = ("issue22_harmonic", "null_00")
#: --quick: the issue's records and every 20th record of the grid
QUICK_EVERY = 17


def _round_robin_key(spec: dict) -> tuple:
    """``kind_07`` -> ``(7, "kind")``: the records taken in turn from every kind, so that a run stopped part
    way has covered every kind about equally (the grid's own order is kind after kind); the records without a
    number (the issue's records and the two-effect pairs) come first."""
    head, _, num = spec["id"].rpartition("_")
    return (int(num), head) if num.isdigit() else (-1, spec["id"])


def select(specs: list[dict], args) -> list[dict]:
    """The records of this run (``--ids``, ``--slice``, ``--quick``, then ``--shard i/n``)."""
    if args.ids:
        want = [x.strip() for x in args.ids.split(",") if x.strip()]
        unknown = [w for w in want if w not in {s["id"] for s in specs}]
        if unknown:
            raise SystemExit(f"error: --ids names unknown record(s) {', '.join(unknown)} (see --list)")
        specs = [s for s in specs if s["id"] in want]
    elif args.slice:
        specs = [s for s in specs if s["id"] in SLICE]
    elif args.quick:
        specs = [s for i, s in enumerate(specs) if s["id"].startswith("issue22") or i % QUICK_EVERY == 0]
    if getattr(args, "round_robin", False):
        specs = sorted(specs, key=_round_robin_key)
    if args.shard:
        try:
            i, n = (int(x) for x in args.shard.split("/"))
            if not 1 <= i <= n:
                raise ValueError
        except ValueError:
            raise SystemExit(f"error: --shard must be i/n with 1 <= i <= n (got {args.shard!r})") from None
        specs = specs[i - 1::n]
    return specs


class GateLog:
    """Every gate verdict of one ``identify`` run: wraps ``search.evaluate`` (the gates of each refit)."""

    def __init__(self) -> None:
        self.entries: list = []

    def __enter__(self):
        from lagrange_gen.identify import search
        self._search = search
        self._orig = getattr(search, "evaluate", None)
        if self._orig is not None:
            def wrapped(ctx, *a, **k):
                out = self._orig(ctx, *a, **k)
                self.entries.append({"kind": ctx.cand.kind, "site": ctx.cand.site,
                                     "gates": [[g.gate, bool(g.passed), g.reason] for g in out]})
                return out
            search.evaluate = wrapped
        return self

    def __exit__(self, *exc):
        if self._orig is not None:
            self._search.evaluate = self._orig
        return False


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the compiler of a first build)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def run_record(spec: dict, out_dir: Path, keep: bool = False) -> dict:
    """Generate record ``spec``, fit it with the declared model, write ``<id>.json``; returns the result."""
    from grid_records import make_record
    from lagrange_gen.identify import identify, report_dict

    fam = FAMILIES[spec["family"]]
    res = {"id": spec["id"], "spec": spec, "model": str(fam.model_path.relative_to(HERE.parent))}
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / f"{spec['id']}.csv"
        t0, c0 = time.perf_counter(), _cpu()
        try:
            truth = make_record(spec, csv)
        except Exception as exc:  # noqa: BLE001 - a record that cannot be made is reported, not hidden
            res["error"] = f"record generation failed: {type(exc).__name__}: {exc}"
            res["traceback"] = traceback.format_exc(limit=4)
            return _write(res, out_dir)
        res.update(truth=truth, generate_s=time.perf_counter() - t0, generate_cpu_s=_cpu() - c0)
        log: list = []
        t1, c1 = time.perf_counter(), _cpu()
        try:
            with GateLog() as gl:
                o = identify(str(fam.model_path), [str(csv)], log=log.append)
            rep = report_dict(o)
        except Exception as exc:  # noqa: BLE001
            res["error"] = f"fit failed: {type(exc).__name__}: {exc}"
            res["traceback"] = traceback.format_exc(limit=6)
            res["log"] = log[-40:]
            return _write(res, out_dir)
        res["fit_s"], res["fit_cpu_s"] = time.perf_counter() - t1, _cpu() - c1
        if keep:
            (out_dir / f"{spec['id']}.csv").write_bytes(csv.read_bytes())
    ranking = [{"kind": s.cand.kind, "site": s.cand.site, "score": float(s.score), "p": float(s.p_value),
                "refitted": bool(s.refit)} for s in o.ranking]
    res.update(report={k: rep[k] for k in ("effects", "before", "after", "warnings", "intersample") if k in rep},
               candidates=rep.get("candidates", []), ranking=ranking, gate_log=gl.entries,
               timings=o.timings, log=log[-60:])
    for e in res["report"]["effects"]:
        e.pop("evidence", None)
    return _write(res, out_dir)


def _write(res: dict, out_dir: Path) -> dict:
    path = out_dir / f"{res['id']}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(res, indent=1, default=float))
    os.replace(tmp, path)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_identify_grid_out", help="folder of the per-record JSON results")
    ap.add_argument("--list", action="store_true", help="print the grid (one line per record) and exit")
    ap.add_argument("--shard", default=None, help="i/n: run every n-th record starting at the i-th")
    ap.add_argument("--quick", action="store_true", help=f"the issue's records and every {QUICK_EVERY}th record")
    ap.add_argument("--slice", action="store_true", help="the test suite's slice: " + ", ".join(SLICE))
    ap.add_argument("--ids", default=None, help="comma-separated record ids")
    ap.add_argument("--round-robin", action="store_true",
                    help="take the records in turn from every kind (a partial run covers every kind)")
    ap.add_argument("--summary", action="store_true", help="aggregate the results in --out and print the tables")
    ap.add_argument("--json", default=None, help="with --summary: also write the summary as JSON here")
    ap.add_argument("--keep-csv", action="store_true", help="keep each record's CSV beside its result")
    args = ap.parse_args(argv)
    specs = grid()
    if args.list:
        for s in select(specs, args):
            effs = "; ".join(f"{e['kind']}@{e['site']} c={e.get('target', 'fixed')}" for e in s["effects"]) or "none"
            print(f"{s['id']:42s} {s['family']:12s} T={s['T']:5.0f} s fs={s['fs']:6.0f} Hz "
                  f"noise={100 * s['noise']:4.1f} %  {effs}")
        print(f"{len(select(specs, args))} records")
        return 0
    out = Path(args.out)
    if args.summary:
        from grid_summary import summarise, print_summary
        if not out.is_dir() or not any(out.glob("*.json")):
            raise SystemExit(f"error: --out {str(out)!r} holds no record results (*.json): run the grid into it first")
        summ = summarise(out, specs)
        print_summary(summ)
        if args.json:
            Path(args.json).write_text(json.dumps(summ, indent=1, default=float))
        return 0
    out.mkdir(parents=True, exist_ok=True)
    todo = [s for s in select(specs, args) if not (out / f"{s['id']}.json").exists()]
    print(f"{len(todo)} record(s) to run into {out}", file=sys.stderr)
    for s in todo:
        t0 = time.perf_counter()
        r = run_record(s, out, keep=args.keep_csv)
        found = [(e["kind"], e["site"]) for e in r.get("report", {}).get("effects", [])]
        print(f"{s['id']}: {r.get('error') or found} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
