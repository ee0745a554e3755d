"""Compile the shared Cython modules ahead of first use: ``python -m lagrange_gen warm``.

The Cython module of a built model (integrators DOPRI5/RODAS4/ROS34PW2/RK4, exact
discretisation, splines, Python API) has the same text for every model of one *feature set*:
with or without inputs, with or without the analytic Jacobian.  Its sizes are read at run time
(``lg_sizes`` of the model's ``lg_meta.c``), so its Cython translation and its compiled object
are kept once in the translation cache (:func:`lagrange_gen.builder.build.translation_cache_dir`) and
shared by every model of that feature set; a model's build then compiles only its plain-C
expression bodies and links.  A model whose right-hand side has at most
:data:`~lagrange_gen.builder.toolchain.INLINE_RHS_LINES` lines (``$LAGRANGE_GEN_INLINE_RHS_LINES``) compiles
its own copy of the module with the right-hand side inlined (faster explicit runs); it still
shares the translation.

The first build of each feature set on a machine pays Cython's translation and the compile of
the module (several CPU seconds).  :func:`warm` pays them ahead, for all four feature sets, from
four one-mass oscillators (with and without an input, with and without the Jacobian): it runs
the same translation and compile as :func:`lagrange_gen.builder.build` and keeps the results under the
same keys.  It compiles nothing that a later build would not compile itself, so it never changes
a result; it only moves the cost.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from lagrange_gen.common.errors import BuildError

__all__ = ["FEATURE_SETS", "warm", "add_arguments", "main"]

#: The feature sets of the shared Cython module: (model has inputs, analytic Jacobian emitted).
FEATURE_SETS = ((False, True), (True, True), (False, False), (True, False))


def _oscillator(with_input: bool):
    """The smallest model of a feature set: one mass on a spring (over a base input)."""
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.definition.model import Model

    m = Model("lg_warm_" + ("input" if with_input else "free"))
    t = m.t
    mass, k, c = m.parameters(m=1.0, k=1.0, c=0.1)
    z = m.coordinates("z")
    base = m.input("w") if with_input else 0
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("spring", deflection=z - base, stiffness=k, damping=c)
    return derive(m)


def _checked(feature_sets) -> list[tuple[bool, bool]]:
    """``feature_sets`` as a list of ``(inputs, jacobian)`` pairs of bools, each once, in their order."""
    try:
        sets = list(feature_sets)
    except TypeError:
        raise BuildError(f"warm: the feature sets must be a sequence of (inputs, jacobian) pairs, not "
                         f"{feature_sets!r}") from None
    for fs in sets:
        if not (isinstance(fs, (tuple, list)) and len(fs) == 2 and all(isinstance(v, bool) for v in fs)):
            raise BuildError(f"warm: a feature set is an (inputs, jacobian) pair of bools, not {fs!r}")
    return list(dict.fromkeys((bool(a), bool(b)) for a, b in sets))


def warm(feature_sets=FEATURE_SETS, *, verbose: bool = False) -> list[dict]:
    """Translate and compile the shared Cython module of each feature set into the translation cache.

    Parameters
    ----------
    feature_sets : sequence of (bool, bool)
        ``(inputs, jacobian)`` pairs of bools (default: all four of :data:`FEATURE_SETS`); one listed
        twice is warmed once.
    verbose : bool
        Print one line per feature set.

    Returns
    -------
    list of dict
        Per feature set: ``inputs``, ``jacobian``, ``cached`` (the object was already there),
        ``cython_s`` (translation wall seconds, 0 if cached) and ``cc_cpu_s`` (compiler CPU seconds).

    Raises
    ------
    BuildError
        If a feature set is not a pair of bools, if there is no writable translation cache, no C
        compiler, or Cython or the compiler fails.
    """
    from lagrange_gen.builder.build import fingerprint
    from lagrange_gen.codegen import generate
    from lagrange_gen.codegen.emit import WRAPPER_HEADER, WRAPPER_NAME
    from lagrange_gen.builder.toolchain import _Jobs, _keep_object, build_jobs, compiler_version, translation_cache_dir, wrapper_object

    feature_sets = _checked(feature_sets)
    if translation_cache_dir() is None:
        raise BuildError("there is no writable translation cache: set LAGRANGE_GEN_CACHE_DIR to a writable folder")
    if compiler_version() is None:
        raise BuildError("warming the shared modules needs a C compiler (gcc or clang) on PATH, or CC set to one")
    tmp_root = Path(tempfile.mkdtemp(prefix="lg_warm_"))
    jobs = _Jobs(build_jobs(), tmp_root)
    rows, pending = [], []
    try:
        eoms = {w: _oscillator(w) for w in {w for w, _ in feature_sets}}
        for with_input, jac in feature_sets:
            gen = generate(eoms[with_input], jacobian=jac, fingerprint=fingerprint())
            tmp = tmp_root / f"{'input' if with_input else 'free'}_{'jac' if jac else 'nojac'}"
            tmp.mkdir()
            stats: dict = {"cython": 0.0}
            obj, okey = wrapper_object(gen.source, gen.c_sources[WRAPPER_HEADER], len(gen.spec.header),
                                       len(gen.spec.cheader), tmp, jobs, stats, job=f"{tmp.name}_{WRAPPER_NAME}.c")
            rows.append({"inputs": with_input, "jacobian": jac, "cached": okey is None, "cython_s": stats["cython"],
                         "cc_cpu_s": 0.0})
            pending.append((obj, okey, f"{tmp.name}_{WRAPPER_NAME}.c", rows[-1]))
        jobs.wait()
        if jobs.failed:
            raise BuildError("compiling the shared module failed:\n" + "\n".join(jobs.failed))
        for obj, okey, job, row in pending:
            _keep_object(obj, okey, jobs)
            row["cc_cpu_s"] = jobs.cpu.get(job, 0.0)
    finally:
        jobs.kill()
        shutil.rmtree(tmp_root, ignore_errors=True)
    if verbose:
        for r in rows:
            what = f"inputs={'yes' if r['inputs'] else 'no'}, jacobian={'yes' if r['jacobian'] else 'no'}"
            print(f"  {what}: " + ("already compiled" if r["cached"] else
                                    f"Cython {r['cython_s']:.2f} s, compiler {r['cc_cpu_s']:.2f} CPU s"))
    return rows


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``python -m lagrange_gen warm`` (none: it warms every feature set)."""
    p.epilog = ("Compiles the shared Cython module of each feature set (inputs or none, Jacobian or none) into "
                "the translation cache ($LAGRANGE_GEN_CACHE_DIR, else ~/.cache/lagrange_gen), so that a first "
                "build compiles only the model's own expression bodies.")


def main(args) -> int:
    """Run :func:`warm` and print what it did."""
    t0 = time.perf_counter()
    from lagrange_gen.builder.toolchain import translation_cache_dir

    print(f"warming the shared Cython modules in {translation_cache_dir()}")
    warm(verbose=True)
    print(f"  done in {time.perf_counter() - t0:.2f} s")
    return 0
