"""DMU trailer car on S1002/UIC60 contact tables against its conicity law (issue 29, item 4); JSON out.

For ``examples/dmu_trailer.py`` (conicity lam = 0.15, the default) and
``examples/dmu_trailer_profiles.py`` (the tables, Polach at the normal load): build and the linear
critical speed (``lg.critical_speed`` on V about the static equilibrium, compiled evaluator, as
``examples/dmu_trailer_run.py`` does).  Run: ``python benchmarks/bench_wheel_rail_dmu.py [--out FILE]``.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import lagrange_gen as lg
from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator

HERE = Path(__file__).resolve().parent
MODELS = {"conicity": HERE.parent / "examples" / "dmu_trailer.py",
          "profiles": HERE.parent / "examples" / "dmu_trailer_profiles.py"}


def one(path: Path) -> dict:
    t0 = time.perf_counter()
    eom = lg.derive(lg.load_model(str(path)))
    system = lg.build(eom)
    out = {"build_s": round(time.perf_counter() - t0, 1)}
    info: dict = {}
    t0 = time.perf_counter()
    cs = lg.critical_speed(eom, "V", (36.0 / 3.6, 540.0 / 3.6), n_grid=15, evaluator=CompiledEvaluator(system),
                           info=info)
    out["linear_s"] = round(time.perf_counter() - t0, 1)
    if cs is None:
        out.update(linear_critical_kmh=None, reason=info.get("reason"))
    else:
        top = sorted(cs.mode.energy.items(), key=lambda kv: -kv[1])[:3]
        out.update(linear_critical_kmh=round(cs.speed * 3.6, 1), frequency_hz=round(cs.frequency, 3),
                   main=[(k, round(float(v), 3)) for k, v in top])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    res = {k: one(p) for k, p in MODELS.items()}
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
