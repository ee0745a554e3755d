"""The detection grid's sizing of a saturating effect and its accounting of per-round gate rejections.

- ``backlash_04`` of the round-robin run asked a backlash for 6 noise std of contribution; a dead
  band's contribution saturates once it is wider than every deflection (the spring is then simply
  gone), so the size solver drove the gap to 4.6 m, and the declared fit reproduced the record with
  the spring at 0.2 % of its value: no effect left to find.  The solver now stops at the kind's
  largest size (``Builder.max_size``: 1.5 RMS deflections for a backlash).
- ``pair_coulomb_friction_harmonic_force``: the material gate rejected the friction in round 1 (9 % of
  an excess the harmonic dominated) and it was added in round 2; the summary counted that as a
  wrong rejection.  It is now counted apart ("rejected in a round, added later").
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import grid_records  # noqa: E402
import grid_summary  # noqa: E402
from grid_truth import BACKLASH_MAX_GAP, BUILDERS, SiteCtx  # noqa: E402


def test_size_solver_stops_at_the_kinds_largest_size():
    calls = []

    def saturating(s):  # the contribution of a dead band: grows, then flat once wider than the strokes
        calls.append(s)
        return min(s, 3.0)

    s, c = grid_records._solve_size(6.0, saturating, False, s_max=2.0)
    assert s == 2.0 and c == 2.0
    assert max(calls) <= 2.0
    s, c = grid_records._solve_size(1.5, saturating, False, s_max=2.0)  # reachable: solved as before
    assert abs(c / 1.5 - 1.0) < 0.15


def test_backlash_gap_is_bounded_by_the_deflection():
    b = BUILDERS["backlash"]
    ctx = SiteCtx(d_rms=0.02)
    gap = b.values(b.max_size(ctx), ctx)["g"]
    assert gap == pytest.approx(BACKLASH_MAX_GAP * 0.02)
    assert all(BUILDERS[k].max_size is None for k in ("clearance", "cubic_stiffness", "coulomb_friction"))


def _record(effects):
    return {"id": "pair_x", "truth": {"effects": [{"kind": "coulomb_friction", "site": "bearing_l"},
                                                  {"kind": "harmonic_force", "site": "theta_l"}]},
            "report": {"effects": effects},
            "gate_log": [{"kind": "coulomb_friction", "site": "bearing_l",
                          "gates": [["physical", True, ""], ["material", False, "not material (9.3 %)"]]},
                         {"kind": "coulomb_friction", "site": "bearing_l", "gates": [["physical", True, ""]]}],
            "ranking": []}


def test_a_round_rejection_of_an_effect_added_later_is_not_wrong():
    acc = {}
    grid_summary._gates(_record([{"kind": "harmonic_force", "site": "theta_l"},
                                 {"kind": "coulomb_friction", "site": "bearing_l"}]), acc)
    assert acc["material"]["wrong"] == 0 and acc["material"]["later"] == 1
    acc = {}
    grid_summary._gates(_record([{"kind": "harmonic_force", "site": "theta_l"}]), acc)  # never added
    assert acc["material"]["wrong"] == 1 and acc["material"]["later"] == 0


def test_every_grid_truth_is_at_a_site_the_fit_searches():
    """The grid's ``input_delay`` truths act on inputs ``fit`` may delay (:func:`delayable_inputs`).

    The drive family's motor torque entered only as a load's force, so the fit had no delay candidate
    at ``u`` while the grid delayed it: ``pair_constant_force_input_delay`` got a Bouc-Wen stand-in
    at ``shaft`` (NRMSE 4.9 x the floor) and the constant force was lost beside it.  A commanded
    torque is what a drive's current loop applies late: the family's model declares it delayable.
    The wheelset's track alignment ``y_a`` enters only inside the creep force (no deflection or
    ``along`` holds it), so it was no candidate either (``input_delay_02``, ``input_delay_06``); a
    displacement measured apart from the wheel's passage, it is declared delayable too.
    """
    import lagrange_gen as lg
    from bench_identify_grid import grid
    from grid_families import FAMILIES
    from lagrange_gen.identify.effects.superset import delayable_inputs

    sites = {}
    for spec in grid():
        for e in spec["effects"]:
            if e["kind"] == "input_delay":
                sites.setdefault(spec["family"], set()).add(e["site"])
    assert set(sites) == set(FAMILIES)
    for fam, want in sites.items():
        assert want <= set(delayable_inputs(lg.load_model(FAMILIES[fam].model_path))), fam
