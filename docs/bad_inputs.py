"""Regenerate ``docs/bad_inputs.md``: every bad or odd input tried, and what the user gets.

Each case runs in a fresh process in a scratch folder, as a user would run it (a command line, or a
few lines of Python), and the table records the exit status and the first line of what was printed
on stderr (or the exception, for the Python cases).  Run::

    python docs/bad_inputs.py            # writes docs/bad_inputs.md (a few minutes: some cases build)

The cases are grouped by the item of the hardening issue they come from; the tests that guard each
behaviour are named in the last column.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Sections of docs/bad_inputs.md from this marker on are written by hand and kept when regenerating.
KEEP_MARKER = "\n## Implicit constraints (issue 25"

QUARTER = '''"""Quarter car (README)."""
from lagrange_gen import Model
model = Model("qc")
t = model.t
ms, mu = model.parameters(ms=250.0, mu=40.0)
ks = model.parameter("ks", 16.0, unit="kN/m", free=True)
cs = model.parameter("cs", 1.0, unit="kN*s/m", free=True)
kt = model.parameter("kt", 160.0, unit="kN/m")
zs, zu = model.coordinates("z_s z_u")
w = model.inputs("w")
model.kinetic_energy = (ms * zs.diff(t)**2 + mu * zu.diff(t)**2) / 2
model.element("susp", deflection=zs - zu, stiffness=ks, damping=cs)
model.element("tyre", deflection=zu - w, stiffness=kt)
model.output("acc_body", zs.diff(t, 2))
'''

GOOD_CSV = "t,w,acc_body\n" + "".join(f"{i * 0.01:.2f},{0.001 * (i % 7):.4f},{0.01 * ((i * 3) % 5):.3f}\n" for i in range(400))


def _model(body: str) -> str:
    return "from lagrange_gen import Model\nimport sympy as sp\n" + textwrap.dedent(body)


@dataclass
class Case:
    item: str
    what: str
    cmd: list[str] | None = None        # CLI arguments after `python -m lagrange_gen`
    py: str | None = None               # or Python code
    files: dict[str, str | bytes] = field(default_factory=dict)
    env: dict[str, str] = field(default_factory=dict)
    tests: str = ""


CASES: list[Case] = [
    # ---------------------------------------------------------------- data lost
    Case("1", "`fit --out .` in a folder holding the user's files",
         ["fit", "qc.py", "d.csv", "--out", "."], files={"qc.py": QUARTER, "d.csv": GOOD_CSV, "notes.txt": "mine"},
         tests="cli/test_file_safety_and_option_values.py"),
    Case("1", "`fit --out` naming an existing file", ["fit", "qc.py", "d.csv", "--out", "notes.txt"],
         files={"qc.py": QUARTER, "d.csv": GOOD_CSV, "notes.txt": "mine"}, tests="cli/test_file_safety_and_option_values.py"),
    Case("2", "`simulate --inputs in.csv --out in.csv`", ["simulate", "qc.py", "--inputs", "in.csv", "--out", "in.csv"],
         files={"qc.py": QUARTER, "in.csv": "t,w\n0,0\n0.01,0\n0.02,0\n"}, tests="cli/test_file_safety_and_option_values.py"),
    # ---------------------------------------------------------------- crashes
    Case("3", "a truncated cached module, then `build` again",
         py="import glob, os, pathlib, subprocess, sys\n"
            "run = lambda: subprocess.run([sys.executable, '-m', 'lagrange_gen', 'qc.py'], capture_output=True, text=True)\n"
            "run()\nso = [pathlib.Path(p) for p in glob.glob(os.environ['LAGRANGE_GEN_BUILD_DIR'] + '/qc_*.so')]\n"
            "for p in so: p.write_bytes(p.read_bytes()[:1000])\n"
            "r = run()\nprint('second build: exit', r.returncode, '|', r.stdout.strip().splitlines()[0])",
         files={"qc.py": QUARTER}, tests="builder/test_cache_under_bad_conditions.py"),
    # ---------------------------------------------------------------- silent wrong results
    Case("5", "an output `y.diff(t, 2)` of a half-DOF coordinate", py=(
        "import lagrange_gen as lg, numpy as np\nm = lg.load_model('hd.py'); e = lg.derive(m)\n"
        "print('derived; output expression:', e.outputs['acc_y'])"),
        files={"hd.py": _model('''
            model = Model("hd")
            t = model.t
            m_, k, c, k2 = model.parameters(m=250.0, k=16e3, c=1e3, k2=40e3)
            z, y = model.coordinates("z y")
            w = model.inputs("w")
            model.kinetic_energy = m_ * z.diff(t)**2 / 2
            model.element("spring", deflection=z - y, stiffness=k2)
            model.element("damper", deflection=y - w, damping=c)
            model.element("main", deflection=z - w, stiffness=k)
            model.output("acc_y", y.diff(t, 2))
        ''')}, tests="definition/test_model_checks.py"),
    Case("6", "a potential energy with a rate term", py=(
        "from lagrange_gen import Model\nm = Model('v'); t = m.t; z = m.coordinates('z')\n"
        "m.kinetic_energy = z.diff(t)**2/2\nm.potential_energy = z**2/2 + z*z.diff(t)"), tests="definition/test_model_checks.py"),
    Case("6", "a dissipation function without a rate", py=(
        "from lagrange_gen import Model\nm = Model('v'); t = m.t; z = m.coordinates('z')\n"
        "m.kinetic_energy = z.diff(t)**2/2\nm.dissipation = 3*z**2"), tests="definition/test_model_checks.py"),
    Case("7", "bounds given in SI on a parameter with a unit", py=(
        "from lagrange_gen import Model\nm = Model('b')\nm.parameter('ks', 20.0, unit='kN/m', bounds=(1e4, 3e4))"),
        tests="definition/test_model_checks.py"),
    Case("7", "inverted bounds", py="from lagrange_gen import Model\nModel('b').parameter('ks', 2.0, bounds=(3.0, 1.0))",
         tests="definition/test_model_checks.py"),
    Case("8", "an element with no stiffness, damping or force", py=(
        "from lagrange_gen import Model\nm = Model('e'); z = m.coordinates('z')\nm.element('nothing', deflection=z)"),
        tests="definition/test_model_checks.py"),
    Case("10", "an output named like a generated column (`z_s_dot`)", py=(
        "from lagrange_gen import Model\nm = Model('o'); t = m.t; zs = m.coordinates('z_s')\n"
        "m.output('z_s_dot', zs.diff(t))"), tests="definition/test_model_checks.py"),
    Case("11", "a misspelled output column (`acc_Body`) in the fit data", ["fit", "qc.py", "d.csv", "--out", "r"],
         files={"qc.py": QUARTER, "d.csv": GOOD_CSV.replace("acc_body", "acc_Body", 1)}, tests="cli/test_file_safety_and_option_values.py"),
    # ---------------------------------------------------------------- CSV (one reader for fit and simulate)
    *[Case("12", f"{what} (`fit`)", ["fit", "qc.py", "d.csv", "--out", "r"], files={"qc.py": QUARTER, "d.csv": data},
           tests="common/test_csv_reader.py, fuzz/test_random_models_and_records.py")
      for what, data in (
          ("a `;`-separated CSV with a decimal comma", GOOD_CSV.replace(",", ";").replace(".", ",")),
          ("a header-only CSV", "t,w,acc_body\n"),
          ("a ragged row", GOOD_CSV.replace("0.05,", "0.05,1,", 1)),
          ("a NaN cell", GOOD_CSV.replace("\n0.10,0.0030,", "\n0.10,nan,", 1)),
          ("a text cell", GOOD_CSV.replace("\n0.10,0.0030", "\n0.10,abc", 1)),
          ("a missing input column", "t,acc_body\n" + "".join(f"{i*0.01:.2f},0\n" for i in range(100))),
          ("t not increasing", GOOD_CSV.replace("\n0.10,", "\n0.08,", 1)),
          ("an empty file", ""),
      )],
    Case("12", "a UTF-8 BOM (Excel) and `;` separators (`simulate --inputs`)",
         ["simulate", "qc.py", "--inputs", "in.csv", "--dt", "0.01"],
         files={"qc.py": QUARTER, "in.csv": "\ufefft;w\n0;0\n0.01;0.001\n0.02;0\n0.03;0\n"}, tests="common/test_csv_reader.py"),
    Case("12", "binary garbage as `--inputs`", ["simulate", "qc.py", "--inputs", "in.csv"],
         files={"qc.py": QUARTER, "in.csv": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"}, tests="fuzz/test_random_models_and_records.py"),
    # ---------------------------------------------------------------- unclear errors
    Case("13", "a negative mass", py=(
        "import lagrange_gen as lg\nm = lg.Model('n'); t = m.t; ms, = m.parameters(ms=-250.0); z = m.coordinates('z_s')\n"
        "m.kinetic_energy = ms*z.diff(t)**2/2\nm.element('k', deflection=z, stiffness=1e4)\nlg.derive(m)"),
        tests="definition/test_model_checks.py"),
    Case("14", "a model name too long for a file name", py="from lagrange_gen import Model\nModel('x' * 300)",
         tests="definition/test_model_checks.py"),
    Case("15", "an element deflection containing a rate", py=(
        "from lagrange_gen import Model\nm = Model('r'); t = m.t; z = m.coordinates('z')\n"
        "m.element('bad', deflection=z + z.diff(t), stiffness=1.0)"), tests="definition/test_model_checks.py"),
    Case("16", "a read-only build folder", ["qc.py"], files={"qc.py": QUARTER},
         env={"LAGRANGE_GEN_BUILD_DIR": "/sys/kernel/lg_build"}, tests="builder/test_cache_under_bad_conditions.py"),
    Case("17", "no C compiler on PATH, new model", ["nocc.py"],
         files={"nocc.py": QUARTER.replace('Model("qc")', 'Model("nocc")')}, env={"PATH": "/nonexistent"},
         tests="builder/test_cache_under_bad_conditions.py"),
    Case("18", "`rtol=10`", py=(
        "import lagrange_gen as lg, numpy as np\ns = lg.build(lg.derive(lg.load_model('qc.py')))\n"
        "t = np.linspace(0, 1, 101)\nlg.simulate(s, t, inputs={'w': 0*t}, rtol=10)"), files={"qc.py": QUARTER},
         tests="runtime/test_run_time_checks.py"),
    Case("18", "`rtol=1e-300`", py=(
        "import lagrange_gen as lg, numpy as np\ns = lg.build(lg.derive(lg.load_model('qc.py')))\n"
        "t = np.linspace(0, 1, 101)\nlg.simulate(s, t, inputs={'w': 0*t}, rtol=1e-300)"), files={"qc.py": QUARTER},
         tests="runtime/test_run_time_checks.py"),
    Case("18", "epoch times (t ~ 1.7e9 s), dopri5 and rosenbrock", py=(
        "import lagrange_gen as lg, numpy as np\ns = lg.build(lg.derive(lg.load_model('qc.py')))\n"
        "t = 1.7e9 + np.linspace(0, 1, 101); w = 0.01*np.sin(20*(t - t[0]))\n"
        "zs = [float(abs(lg.simulate(s, t, inputs={'w': w}, method=m).q[0]).max()) for m in ('dopri5', 'rosenbrock')]\n"
        "print('dopri5 and rosenbrock run; max |z_s| =', ['%.6g' % z for z in zs])"), files={"qc.py": QUARTER},
         tests="runtime/test_run_time_checks.py"),
    Case("19", "`--dt` longer than the record", ["simulate", "qc.py", "--inputs", "in.csv", "--dt", "5"],
         files={"qc.py": QUARTER, "in.csv": "t,w\n0,0\n0.01,0\n0.02,0\n"}, tests="cli/test_file_safety_and_option_values.py"),
    Case("19", "`--free ks,ks`", ["fit", "qc.py", "d.csv", "--free", "ks,ks", "--out", "r"],
         files={"qc.py": QUARTER, "d.csv": GOOD_CSV}, tests="cli/test_file_safety_and_option_values.py"),
    Case("19", "`--max-effects -1`", ["fit", "qc.py", "d.csv", "--max-effects", "-1", "--out", "r"],
         files={"qc.py": QUARTER, "d.csv": GOOD_CSV}, tests="cli/test_file_safety_and_option_values.py"),
    Case("19", "a negative `max_step`", py=(
        "import lagrange_gen as lg, numpy as np\ns = lg.build(lg.derive(lg.load_model('qc.py')))\n"
        "t = np.linspace(0, 1, 101)\nlg.simulate(s, t, inputs={'w': 0*t}, max_step=-1e-3)"), files={"qc.py": QUARTER},
         tests="runtime/test_run_time_checks.py"),
    Case("20", "a unicode model name", py="from lagrange_gen import Model\nModel('wagen_ä')", tests="definition/test_model_checks.py"),
    Case("21", "a bad value to a track generator", py=(
        "from lagrange_gen import track\ntrack.random_profile('paper', (0.0, -1.0))"), tests="cli/test_file_safety_and_option_values.py"),
    # ---------------------------------------------------------------- against sympy.physics.mechanics
    Case("22", "`constrain(q1, sqrt(L**2 - q2**2))` driven past q2 = L", py=(
        "import lagrange_gen as lg, numpy as np\nm = lg.Model('sq'); t = m.t\n"
        "L, g, mm = m.parameters(L=1.0, g=9.81, m=1.0)\nq1, q2 = m.coordinates('q1 q2')\n"
        "m.kinetic_energy = mm*(q1.diff(t)**2 + q2.diff(t)**2)/2\nm.potential_energy = -mm*g*q1\n"
        "m.constrain(q1, (L**2 - q2**2)**0.5)\ns = lg.build(lg.derive(m))\n"
        "tt = np.linspace(0, 3, 301)\nlg.simulate(s, tt, y0=([0.0], [6.0]))"), tests="runtime/test_run_time_checks.py"),
    Case("23", "a spherical pendulum (mass matrix singular at q = 0 only)", py=(
        "import lagrange_gen as lg, sympy as sp\nm = lg.Model('sph'); t = m.t\nth, ph = m.coordinates('th ph')\n"
        "m.kinetic_energy = (th.diff(t)**2 + sp.sin(th)**2*ph.diff(t)**2)/2\n"
        "m.potential_energy = -9.81*sp.cos(th)\ne = lg.derive(m)\nprint('derived:', e)"), tests="definition/test_model_checks.py"),
    Case("24", "a cart pendulum lying horizontal (q = 0 not an equilibrium), reading `eom.K`", py=(
        "import lagrange_gen as lg, sympy as sp\nm = lg.Model('cp'); t = m.t\nx, th = m.coordinates('x th')\n"
        "mc, mp, l, g = m.parameters(mc=1.0, mp=0.5, l=1.0, g=9.81)\n"
        "m.kinetic_energy = (mc+mp)*x.diff(t)**2/2 + mp*l*x.diff(t)*th.diff(t)*sp.cos(th) + mp*l**2*th.diff(t)**2/2\n"
        "m.potential_energy = mp*g*l*sp.sin(th)\ne = lg.derive(m)\nprint('K =', e.K.tolist())"),
        tests="definition/test_model_checks.py"),
    # ---------------------------------------------------------------- named in the brief
    Case("brief", "a model file using an undefined symbol", ["bad.py"],
         files={"bad.py": QUARTER.replace("kt = model", "kt = undefined_thing * model")}, tests="definition/test_bad_model_input.py"),
    Case("brief", "a singular mass matrix (a coordinate with no inertia, no damping)", ["sing.py"],
         files={"sing.py": _model('''
            model = Model("sing")
            t = model.t
            z, y = model.coordinates("z y")
            model.kinetic_energy = z.diff(t)**2 / 2
            model.element("k", deflection=z - y, stiffness=1.0)
            model.element("k2", deflection=y**3, stiffness=1.0)
        ''')}, tests="definition/test_bad_model_input.py"),
    Case("brief", "a failing compiler (`CC=false`)", ["cc.py"],
         files={"cc.py": QUARTER.replace('Model("qc")', 'Model("ccfail")')}, env={"CC": "false"},
         tests="builder/test_build_cache.py"),
]


def _run(case: Case, work: Path) -> tuple[str, str]:
    for name, content in case.files.items():
        p = work / name
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content)
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="default", **case.env)
    env.setdefault("LAGRANGE_GEN_BUILD_DIR", str(work.parent / "build"))
    if case.env.get("PATH") == "/nonexistent":
        env["LAGRANGE_GEN_BUILD_DIR"] = str(work / "fresh_build")
    if case.cmd is not None:
        args = [sys.executable, "-m", "lagrange_gen", *case.cmd]
    else:
        args = [sys.executable, "-c", case.py]
    r = subprocess.run(args, cwd=work, capture_output=True, text=True, env=env, timeout=600)
    err = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("  ")]
    if case.py is not None and r.returncode != 0 and err:
        first = err[-1]                                  # the exception line
    elif err:
        first = next((ln for ln in err if "error" in ln.lower()), None) or next(
            (ln for ln in err if "Warning" in ln), err[0])
    else:
        first = (r.stdout.strip().splitlines() or [""])[-1]
    if "Traceback" in r.stderr and case.cmd is not None:
        first = "TRACEBACK: " + first
    first = first.replace("|", "\\|")
    if len(first) > 400:
        first = first[:397] + "..."
    if case.item == "1" and case.cmd and case.cmd[-1] == ".":
        first += f" (files left: {', '.join(sorted(p.name for p in work.iterdir()))})"
    return str(r.returncode), first


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for i, case in enumerate(CASES):
            work = Path(d) / f"case{i:02d}"
            work.mkdir()
            rc, msg = _run(case, work)
            rows.append((case, rc, msg))
            print(f"{case.item:>5} rc={rc} {case.what}: {msg[:120]}", file=sys.stderr)
    out = ["# Bad and odd inputs, and what the user gets", "",
           "Generated by `python docs/bad_inputs.py` (each case in a fresh process and folder, as a user would run it).",
           "`item` is the number in the hardening issue; `exit` is the process's exit status (0: it ran; 1: a clear",
           "error; Python cases raise, and the exception line is shown). The tests named in the last column guard",
           "each behaviour.", "",
           "| item | input | exit | what the user gets | tests |", "| --- | --- | --- | --- | --- |"]
    for case, rc, msg in rows:
        how = f"`lagrange_gen {' '.join(case.cmd)}`" if case.cmd is not None else "Python"
        out.append(f"| {case.item} | {case.what} ({how}) | {rc} | {msg} | {case.tests} |")
    out += ["", "## Not run by the script (they need a signal, a second folder or a long fit)", "",
            "| item | input | what the user gets | tests |", "| --- | --- | --- | --- |",
            "| 4 | Ctrl-C or SIGKILL during a build | the build's `.build_*` folder is removed on Ctrl-C; a killed build's "
            "folder is reaped by the next build once its process is gone and it is older than 5 min | "
            "builder/test_cache_under_bad_conditions.py |",
            "| 9 | two model files in different folders, each importing its own `vehicle_params` | each gets its own "
            "values | definition/test_model_checks.py |",
            "| 11 | noise-free data from the exact model | nothing added (an effect must change some channel by 0.1 % of "
            "its standard deviation) | identify/test_fit_refuses_unjudgeable_records.py |",
            "| 11 | a free parameter that does not affect the outputs | standard error `inf` (null in JSON), listed as "
            "unidentifiable, with a warning | identify/test_fit_refuses_unjudgeable_records.py |",
            "| 11 | a 12-row record; a parameter ending at its bound | warnings in report.json, report.md and on "
            "stderr | identify/test_fit_refuses_unjudgeable_records.py |",
            "| 11 | t in milliseconds | a warning that the record is shorter than the slowest time constant, or sampled "
            "slower than the fastest mode | identify/test_fit_refuses_unjudgeable_records.py |",
            "| 11 | extra columns | named in a warning and in report.json `ignored_columns` | cli/test_file_safety_and_option_values.py |",
            "| 17 | no C compiler, module already cached | a cache hit | builder/test_cache_under_bad_conditions.py |",
            "| 22 | a four-bar linkage through its dead centre (atan2/acos) | SimulationError naming the constraint, "
            "the time and the state | runtime/test_run_time_checks.py |",
            "| fuzz | random small models; random corruptions of a CSV | compiled = reference; a clear error or the "
            "right data, never a traceback | fuzz/test_random_models_and_records.py |", ""]
    target = ROOT / "docs" / "bad_inputs.md"
    kept = ""
    if target.exists():  # the hand-written sections of other issues (each starts with this marker)
        old = target.read_text()
        k = old.find(KEEP_MARKER)
        kept = old[k:] if k >= 0 else ""
    target.write_text("\n".join(out) + (kept if kept else ""))
    bad = [c.what for c, rc, m in rows if m.startswith("TRACEBACK")]
    if bad:
        print(f"tracebacks: {bad}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
