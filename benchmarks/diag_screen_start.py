"""The screen's dependence on initial states the data do not determine (issue 22, session 7).

Generates grid record ID (``bench_identify_grid.py``), fits the declared model as ``identify`` does
first, prints the fitted initial states of the half car's bogie pitch (which its vertical
accelerometers at the bogie centres do not see) and the screen's best scores and the truth's score,
then the same with those pitch states set to 0::

    python benchmarks/diag_screen_start.py clearance_05
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_identify_grid import grid  # noqa: E402
from grid_families import FAMILIES  # noqa: E402
from grid_records import make_record  # noqa: E402
from lagrange_gen.identify.fit import fit  # noqa: E402
from lagrange_gen.identify.search import prepare  # noqa: E402
from lagrange_gen.identify.trace import score_candidates  # noqa: E402

PITCH = ("theta_b1", "theta_b2")


def _show(setup, res, truth: dict, tag: str) -> None:
    scored, _ = score_candidates(setup, res, set())
    print(tag, "best:", [(s.cand.kind, s.cand.site, round(float(s.score), 4)) for s in scored[:6]])
    print(tag, "truth:", [round(float(s.score), 4) for s in scored
                          if s.cand.kind == truth["kind"] and s.cand.site == truth["site"]])


def main(rid: str) -> int:
    """Run the probe on grid record ``rid``."""
    spec = next(s for s in grid() if s["id"] == rid)
    fam = FAMILIES[spec["family"]]
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / f"{rid}.csv"
        make_record(spec, csv)
        _, _, _, setup = prepare(str(fam.model_path), [str(csv)], None, "auto")
        res = fit(setup)
        sim = setup.sim
        idx = [(v, sim.coord_names.index(v)) for v in PITCH if v in sim.coord_names]
        fidx = list(sim.f_idx)
        for v, j in idx:
            print(f"{v}: x0 = {res.x0[0][j]:.4g}, rate x0 = {res.x0[0][sim.n + fidx.index(j)]:.4g}")
        print(f"declared fit: {res.nfev} evaluations, RSS {res.rss:.10g}")
        _show(setup, res, spec["effects"][0], "as fitted")
        for _, j in idx:
            res.x0[0][j] = 0.0
            res.x0[0][sim.n + fidx.index(j)] = 0.0
        _show(setup, res, spec["effects"][0], "pitch x0 = 0")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1] if len(sys.argv) > 1 else "clearance_05"))
