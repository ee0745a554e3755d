"""Shared by runtime/test_intersample_inputs.py and identify/test_validation_multirate.py: a mass-spring-damper driven by a force
input, and records generated from it with the exact discretisation of a held input."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import lagrange_gen as lg

TRUE = {"M": 2.0, "k": 800.0, "c": 3.0}

MODEL = '''"""Mass on a spring and damper, driven by a force u; position and velocity measured."""
from lagrange_gen import Model
model = Model("c1_msd")
t = model.t
M = model.parameter("M", 1.5, unit="kg", free=True)
k = model.parameter("k", 900.0, unit="N/m", free=True)
c = model.parameter("c", 4.0, unit="N*s/m", free=True)
x = model.coordinate("x")
u = model.input("u"{kw})
model.kinetic_energy = M*x.diff(t)**2/2
model.element("spring", deflection=x, stiffness=k, damping=c)
model.load("drive", along=x, force=u)
model.output("pos", x)
model.output("vel", x.diff(t))
'''


def model_file(d: Path, intersample: str | None = None, delayable: bool = False) -> Path:
    """The model file in ``d``, its input declared with ``intersample`` (None: the default).

    ``delayable``: the force is a command that may act late (``model.input_delays``), so ``fit``
    may fit its delay; a measured force (the default) has none of its own."""
    p = Path(d) / f"msd_{intersample or 'default'}{'_delayable' if delayable else ''}.py"
    p.write_text(MODEL.format(kw=f", intersample={intersample!r}" if intersample else "")
                 + ('model.input_delays = {"u": 0.0}  # a commanded force: it may act late\n' if delayable else ""))
    return p


def system(d: Path):
    """The compiled model (session build cache)."""
    from lagrange_gen.definition.loader import load_model

    return lg.build(lg.derive(load_model(str(model_file(d)))))


def record(sys_, path: Path, dt: float, T: float, seed: int, mode: str = "zoh", noise: float = 0.01,
           every_vel: int = 0) -> Path:
    """A record of ``T`` s at ``dt``: a random force held per sample, the response by the exact
    discretisation with ``mode`` inputs, ``noise`` x std Gaussian noise on each output.
    ``every_vel`` > 0 adds ``vel`` sampled at every ``every_vel``-th time only (empty cells between)."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(T / dt)) * dt
    U = 10.0 * rng.normal(size=t.size)
    r = lg.simulate(sys_, t, {"u": U}, params=TRUE, method="exact", intersample=mode)
    cols = {"t": t, "u": U}
    for ch in ("pos",) + (("vel",) if every_vel else ()):
        y = np.asarray(r.outputs[ch])
        cols[ch] = y + noise * np.std(y) * rng.normal(size=y.size)
    lines = [",".join(cols)]
    for i in range(t.size):
        cells = [repr(float(cols["t"][i])), repr(float(cols["u"][i])), repr(float(cols["pos"][i]))]
        if every_vel:
            cells.append(repr(float(cols["vel"][i])) if i % every_vel == 0 else "")
        lines.append(",".join(cells))
    Path(path).write_text("\n".join(lines) + "\n")
    return Path(path)
