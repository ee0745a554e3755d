"""Aggregate the per-record results of ``bench_identify_grid.py``: per-kind tables, null records, gate
accounting and the issue's targets with pass/fail (markdown on stdout, a dictionary for JSON).

Definitions (per record, from its ``report.json`` content and the truth the benchmark wrote):

- an effect is **found at its site** when ``effects`` holds its kind at exactly its site;
  **found** (any site) when it holds its kind anywhere;
- a **false addition** is an entry of ``effects`` (an ``intersample`` switch included) that is not
  a truth effect of the record at its site;
- **parameter error**: the largest relative error over the kind's identifiable parameters
  (``grid_truth.BUILDERS[kind].expect``; a gain on its deviation from 1);
- **NRMSE ratio**: ``after.nrmse_total`` over the noise floor of the record (the RMS over channels
  of RMS(noise)/std(measured channel), from the noise actually drawn);
- **gate accounting**: every refit judged by the gates (``search.evaluate``, recorded by the
  benchmark) that failed one is counted at its first failing gate, *wrongly* when the candidate is a
  truth effect's kind at its site and the record's ``effects`` never get it, *later* when they get it
  in a later round (a round-1 rejection of the smaller effect of a pair, added once the larger one is
  in), *rightly* otherwise; candidates the linearised screen did not refit are counted under ``screen``.
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

from grid_truth import BUILDERS, param_errors

__all__ = ["summarise", "print_summary", "TARGETS"]

#: the issue's targets
TARGETS = {"detect_contribution": 2.0, "detect_rate": 0.95, "null_max_additions": 1, "param_tol": 0.05,
           "nrmse_ratio": 1.1}


def _library() -> list[str]:
    from lagrange_gen.identify.effects import KINDS
    return list(KINDS)


def _load(out: Path, ids: set | None) -> list[dict]:
    res = []
    for p in sorted(out.glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(r, dict) and "id" in r and (ids is None or r["id"] in ids):
            res.append(r)
    return res


def _med(x: list) -> float | None:
    return float(statistics.median(x)) if x else None


def classify(r: dict) -> dict:
    """Per-record verdicts: each truth effect found / at its site / parameter errors; false additions."""
    truth = r["truth"]["effects"]
    found = r["report"]["effects"]
    tset = {(t["kind"], t["site"]) for t in truth}
    eff = []
    for t in truth:
        at = [f for f in found if f["kind"] == t["kind"] and f["site"] == t["site"]]
        anywhere = [f for f in found if f["kind"] == t["kind"]]
        errs = param_errors(t["kind"], at[0]["params"], t["expect"]) if at else {}
        worst = max((v for k, v in errs.items() if v is not None and k != "frequency_hz"), default=None)
        eff.append({"kind": t["kind"], "site": t["site"], "contribution": t["contribution"], "at_site": bool(at),
                    "found": bool(anywhere), "errors": errs, "worst_error": worst,
                    "missing_keys": [k for k, v in errs.items() if v is None],
                    "found_sites": [f["site"] for f in anywhere]})
    false = [(f["kind"], f["site"]) for f in found if (f["kind"], f["site"]) not in tset]
    floor = r["truth"]["noise_floor_total"]
    after = r["report"]["after"]["nrmse_total"]
    return {"effects": eff, "false": false, "ratio": after / floor if floor else None,
            "before": r["report"]["before"]["nrmse_total"], "after": after, "floor": floor}


def _gates(r: dict, acc: dict) -> None:
    truth = {(t["kind"], t["site"]) for t in r["truth"]["effects"]}
    added = {(f["kind"], f["site"]) for f in r.get("report", {}).get("effects", [])}
    for e in r.get("gate_log", []):
        is_truth = (e["kind"], e["site"]) in truth
        failed = next((g for g in e["gates"] if not g[1]), None)
        if failed is None:  # a refit that passed every gate (then chosen or not by the BIC)
            row = acc.setdefault("passed every gate", {"truth": 0, "other": 0})
            row["truth" if is_truth else "other"] += 1
            continue
        row = acc.setdefault(failed[0], {"right": 0, "wrong": 0, "later": 0, "wrong_cases": []})
        if is_truth and (e["kind"], e["site"]) in added:  # rejected in one round, added in a later one
            row["later"] += 1
        elif is_truth:
            row["wrong"] += 1
            row["wrong_cases"].append(f"{r['id']}: {e['kind']} at {e['site']}: {failed[2][:160]}")
        else:
            row["right"] += 1
    refitted = {(e["kind"], e["site"]) for e in r.get("gate_log", [])}
    row = acc.setdefault("screen (not refitted)", {"right": 0, "wrong": 0, "later": 0, "wrong_cases": []})
    for c in r.get("ranking", []):
        key = (c["kind"], c["site"])
        if key in refitted:
            continue
        if key in truth:
            row["wrong"] += 1
            row["wrong_cases"].append(f"{r['id']}: {c['kind']} at {c['site']}: score {c['score']:.3g}, p {c['p']:.2g}")
        else:
            row["right"] += 1


def summarise(out: Path, specs: list[dict] | None = None) -> dict:
    """The summary of the results in ``out`` (records of ``specs`` only, when given)."""
    ids = {s["id"] for s in specs} if specs else None
    res = _load(Path(out), ids)
    ok = [r for r in res if "error" not in r]
    errors = [{"id": r["id"], "error": r["error"]} for r in res if "error" in r]
    lib = _library()
    kinds = list(dict.fromkeys(lib + list(BUILDERS)))
    per: dict = {k: {"records": 0, "n2": 0, "at_site2": 0, "found2": 0, "at_site": 0, "errors": [], "within": 0,
                     "false": 0, "ratios": [], "fit_s": [], "misses": [], "param_missing": set()} for k in kinds}
    nulls, gates = [], {}
    ratios_all, fit_all = [], []
    for r in ok:
        c = classify(r)
        _gates(r, gates)
        ratios_all.append(c["ratio"])
        fit_all.append(r["fit_s"])
        if not c["effects"]:
            nulls.append({"id": r["id"], "family": r["spec"]["family"], "additions": c["false"], "ratio": c["ratio"]})
        for e in c["effects"]:
            p = per[e["kind"]]
            p["records"] += 1
            p["false"] += len(c["false"])
            p["ratios"].append(c["ratio"])
            p["fit_s"].append(r["fit_s"])
            p["at_site"] += e["at_site"]
            if e["contribution"] > TARGETS["detect_contribution"]:
                p["n2"] += 1
                p["at_site2"] += e["at_site"]
                p["found2"] += e["found"]
                if not e["at_site"]:
                    p["misses"].append(f"{r['id']} (c = {e['contribution']:.1f}; added: "
                                       f"{[tuple(x) for x in c['false']] or 'nothing'})")
                if e["at_site"] and e["worst_error"] is not None:
                    p["errors"].append(e["worst_error"])
                    p["within"] += e["worst_error"] <= TARGETS["param_tol"]
            p["param_missing"] |= set(e["missing_keys"])
    rows = []
    for k in kinds:
        p = per[k]
        status = ("covered" if k in lib and k in BUILDERS else
                  "not in the library (truth records run)" if k in BUILDERS else "not covered (no truth builder)")
        rate = p["at_site2"] / p["n2"] if p["n2"] else None
        rows.append({"kind": k, "status": status, "records": p["records"], "n_contribution_gt2": p["n2"],
                     "detect_rate": rate, "found_any_site_rate": p["found2"] / p["n2"] if p["n2"] else None,
                     "right_site_of_found": p["at_site2"] / p["found2"] if p["found2"] else None,
                     "param_err_median": _med(p["errors"]), "param_err_max": max(p["errors"]) if p["errors"] else None,
                     "param_within_tol": p["within"], "param_compared": len(p["errors"]),
                     "param_keys_missing": sorted(p["param_missing"]),
                     "false_additions": p["false"], "nrmse_ratio_median": _med([x for x in p["ratios"] if x]),
                     "nrmse_ratio_max": max([x for x in p["ratios"] if x], default=None),
                     "fit_s_median": _med(p["fit_s"]), "misses": p["misses"][:8]})
    covered = [x for x in rows if x["status"] == "covered" and x["n_contribution_gt2"]]
    null_add = [n for n in nulls if n["additions"]]
    all_err = [e for k in kinds for e in per[k]["errors"]]
    within = sum(per[k]["within"] for k in kinds)
    targets = {
        "detection >= 95 % at contribution > 2 (every covered kind)": {
            "pass": bool(covered) and all(x["detect_rate"] >= TARGETS["detect_rate"] for x in covered),
            "measured": {x["kind"]: x["detect_rate"] for x in covered}},
        "at most 1 null record with an addition": {"pass": bool(nulls) and len(null_add) <= TARGETS["null_max_additions"],
                                                    "measured": f"{len(null_add)} of {len(nulls)}"},
        "parameters within 5 % (found at site, contribution > 2)": {
            "pass": bool(all_err) and within == len(all_err), "measured": f"{within} of {len(all_err)}"},
        "NRMSE after within 1.1 x the noise floor (every record)": {
            "pass": bool(ratios_all) and all(x is not None and x <= TARGETS["nrmse_ratio"] for x in ratios_all),
            "measured": f"{sum(1 for x in ratios_all if x is not None and x <= TARGETS['nrmse_ratio'])} of "
                        f"{len(ratios_all)} (median ratio {_med([x for x in ratios_all if x]) or 0:.3f})"},
    }
    # the whole grid's cost, projected from the measured CPU time per sample of each family (a record's
    # cost is about linear in its samples: every fit is a few dozen simulations of the whole record)
    cost: dict = {}
    for r in ok:
        cpu = r.get("fit_cpu_s", 0.0) + r.get("generate_cpu_s", 0.0)
        cost.setdefault(r["spec"]["family"], []).append((cpu, cpu / max(r["truth"]["samples"], 1)))
    proj = {}
    for s in specs or []:
        f = s["family"]
        if cost.get(f):
            proj[f] = proj.get(f, 0.0) + _med([x[1] for x in cost[f]]) * s["T"] * s["fs"]
    projection = {"per_family_cpu_s_median": {f: _med([x[0] for x in v]) for f, v in cost.items()},
                  "per_family_cpu_ms_per_sample": {f: 1e3 * _med([x[1] for x in v]) for f, v in cost.items()},
                  "grid_records": len(specs or []), "grid_cpu_s": float(sum(proj.values())),
                  "grid_hours_on_2_cores": float(sum(proj.values())) / 7200.0,
                  "families_unmeasured": sorted({s["family"] for s in specs or []} - set(cost))}
    return {"records": len(res), "ok": len(ok), "errors": errors, "kinds": rows, "nulls": nulls, "gates": gates,
            "projection": projection,
            "targets": targets, "fit_s_median": _med(fit_all), "fit_s_total": float(sum(fit_all)),
            "fit_cpu_s_total": float(sum(r.get("fit_cpu_s", 0.0) for r in ok)),
            "generate_cpu_s_total": float(sum(r.get("generate_cpu_s", 0.0) for r in ok))}


def _f(x, pct=False, nd=2):
    if x is None:
        return "-"
    return f"{100 * x:.0f} %" if pct else f"{x:.{nd}f}"


def print_summary(s: dict) -> None:
    """The summary as markdown tables."""
    print(f"{s['ok']} of {s['records']} records fitted ({len(s['errors'])} failed); fit wall time: median "
          f"{_f(s['fit_s_median'], nd=1)} s per record, {s['fit_s_total']:.0f} s in all; CPU {s['fit_cpu_s_total']:.0f} s "
          f"fitting + {s['generate_cpu_s_total']:.0f} s generating = "
          f"{(s['fit_cpu_s_total'] + s['generate_cpu_s_total']) / 7200:.2f} h on 2 cores, measured\n")
    pj = s.get("projection", {})
    if pj.get("per_family_cpu_s_median"):
        per = ", ".join(f"{f} {v:.0f} s ({pj['per_family_cpu_ms_per_sample'][f]:.1f} ms per sample)"
                        for f, v in pj["per_family_cpu_s_median"].items())
        print(f"CPU time per record (median, generation + fit): {per}; the whole grid ({pj['grid_records']} records) "
              f"projected at {pj['grid_cpu_s']:.0f} CPU s = {pj['grid_hours_on_2_cores']:.2f} h on 2 cores at the "
              f"medians (the measured sum above counts the slow tail)"
              + (f" (families not measured yet: {', '.join(pj['families_unmeasured'])})"
                 if pj["families_unmeasured"] else "") + "\n")
    print("| kind | status | records | contribution > 2 | found at site | found (any site) | right site of found | "
          "param error median / max | within 5 % | false additions | NRMSE / floor median / max | fit s (median) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for x in s["kinds"]:
        print(f"| `{x['kind']}` | {x['status']} | {x['records']} | {x['n_contribution_gt2']} | "
              f"{_f(x['detect_rate'], True)} | {_f(x['found_any_site_rate'], True)} | "
              f"{_f(x['right_site_of_found'], True)} | {_f(x['param_err_median'], True)} / "
              f"{_f(x['param_err_max'], True)} | {x['param_within_tol']} of {x['param_compared']} | "
              f"{x['false_additions']} | {_f(x['nrmse_ratio_median'])} / {_f(x['nrmse_ratio_max'])} | "
              f"{_f(x['fit_s_median'], nd=1)} |")
    print(f"\nNull records: {len(s['nulls'])}, with an addition: "
          f"{sum(1 for n in s['nulls'] if n['additions'])}")
    for n in s["nulls"]:
        if n["additions"]:
            print(f"- {n['id']} ({n['family']}): {n['additions']}")
    print("\n| gate | rejected rightly (not the truth) | rejected wrongly (the truth kind at its site, never added) "
          "| rejected in a round, the truth added in a later one |")
    print("| --- | --- | --- | --- |")
    for g, row in s["gates"].items():
        if g == "passed every gate":
            continue
        print(f"| {g} | {row['right']} | {row['wrong']} | {row.get('later', 0)} |")
    if "passed every gate" in s["gates"]:
        row = s["gates"]["passed every gate"]
        print(f"| (passed every gate) | {row.get('other', 0)} others | {row.get('truth', 0)} truth |")
    print("\nTargets:")
    for name, t in s["targets"].items():
        print(f"- {'PASS' if t['pass'] else 'FAIL'}: {name}: {t['measured']}")
    misses = [(x["kind"], m) for x in s["kinds"] for m in x["misses"]]
    if misses:
        print("\nMissed (contribution > 2, not found at its site), up to 8 per kind:")
        for k, m in misses:
            print(f"- `{k}`: {m}")
    for g, row in s["gates"].items():
        for w in row.get("wrong_cases", [])[:6]:
            print(f"- gate {g} rejected the truth: {w}")
    for e in s["errors"]:
        print(f"- error: {e['id']}: {e['error'][:200]}")
