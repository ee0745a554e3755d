"""Export an EOM as an FMI 2.0 FMU (model exchange and co-simulation in one archive).

The archive holds ``modelDescription.xml`` (:mod:`.description`), ``sources/`` (the plain C of the
expression bodies as the Cython module compiles them, ``lg_setup.c``, ``lg_rhs.c``, ``lg_post.c``
and ``lg_data.c`` with linear coupling blocks, their header ``lg_body.h``, the FMI wrapper
``fmu_wrapper.c`` from ``templates/fmu_wrapper.c.j2`` (with ``templates/fmu_friction.c.j2``, the stick/slip
switching of DryFriction contacts, where the model has them) and the integrator core
``lg_integrator_core.h`` from ``templates/integrator_core.c.j2``, the explicit integrators of the
Python module) and the binary of this platform (``binaries/linux64/<model>.so``).  The FMI headers are FMPy's (``fmpy/c-code/fmi2*.h``), used at
compile time and not shipped: an importer has its own.  An archive is kept in the build folder's
``fmu/`` under the content hash of the equations (:func:`~lagrange_gen.codegen.content_key`, the
key of the Cython modules) and of this package, so a second export of unchanged equations only
copies it.
"""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from lagrange_gen._version import __version__
from lagrange_gen.common.errors import BuildError
from lagrange_gen.fmu.description import interface, model_description

__all__ = ["export_fmu", "fmi_headers", "constraint_checks", "friction_contacts", "platform_folder", "FMU_EXTRA"]

#: The extra that installs what the export compiles against: ``pip install 'lagrange_gen[fmu]'``.
FMU_EXTRA = "fmu"


def fmi_headers() -> Path:
    """The folder of FMPy's FMI 2.0 headers (``fmi2Functions.h`` ...).

    Raises
    ------
    BuildError
        FMPy is not installed (the message names the ``fmu`` extra).
    """
    import importlib.util

    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.origin:
        raise BuildError("exporting an FMU needs the FMI 2.0 headers of FMPy, which is not installed: "
                         f"pip install 'lagrange_gen[{FMU_EXTRA}]' (or pip install fmpy)")
    d = Path(spec.origin).parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise BuildError(f"the installed FMPy has no FMI 2.0 headers in {d}; reinstall it: pip install --force-reinstall fmpy")
    return d


def platform_folder() -> str:
    """The FMI 2.0 name of this platform's binary folder (``linux64``, ``win64``, ``darwin64`` ...)."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(platform.system())
    if system is None:
        raise BuildError(f"FMI 2.0 has no binary folder for the platform {platform.system()!r}")
    return system + bits


def constraint_checks(eom) -> list[dict]:
    """The C of the FMU's check of the implicit constraints at its initial state (empty without them).

    One entry per residual, as :func:`lagrange_gen.runtime.constrained_run.check_initial` takes them:
    ``phi`` and ``phi'`` of a holonomic constraint ``phi(q, t) = 0``, ``psi`` of a velocity constraint
    ``psi(q, q', t) = 0``; each with ``name``, ``level``, ``value`` (the residual as C) and ``scale`` (the
    size of the constraint expression, the sum of the magnitudes of its terms, as C), its ``index`` and
    ``along`` (1: also checked along the run, for drift: ``phi`` and ``psi``, as lg.simulate's residuals).
    """
    import sympy as sp

    from lagrange_gen.codegen import plain_c

    rows = getattr(eom, "constraints", None)
    if rows is None or not rows.m:
        return []
    items = []
    for k, (name, kind) in enumerate(zip(rows.names, rows.kinds)):
        scale = sp.Add(*[sp.Abs(a) for a in sp.Add.make_args(rows.residual[k])])
        items.append((name, "phi" if kind == "holonomic" else "psi", rows.residual[k], scale))
        if kind == "holonomic":
            items.append((name, "phi'", rows.rate[k], scale))
    text = plain_c(eom, [e for it in items for e in it[2:]])
    return [dict(name=n, level=lvl, value=text[2 * i], scale=text[2 * i + 1], index=i, along=int(lvl != "phi'"))
            for i, (n, lvl, _, _) in enumerate(items)]


def friction_contacts(eom) -> list[dict]:
    """The DryFriction contacts of ``eom`` as the FMU's C reads them (``templates/fmu_friction.c.j2``): per
    contact its ``name``, the parameter positions of its stick flag (``ist``) and of its rate relation's mode
    (``idir``, the slip direction), and the event functions of its rate ``v`` (``kv``) and of its stick
    relation ``F_s - |lambda|`` (``ks``), and the position of its element's force in the outputs and element
    forces of ``lg_rhs_post`` (``iy``)."""
    contacts = getattr(eom, "contacts", ()) or ()
    if not contacts:
        return []
    pidx = {p: j for j, p in enumerate(eom.params)}
    elements = list(eom.elements)
    return [dict(name=c.name, ist=pidx[c.stick], idir=pidx[eom.events[c.rate_relation].mode], kv=c.rate_relation,
                 ks=c.stick_relation, iy=len(eom.outputs) + elements.index(c.name)) for c in contacts]


def _c_string(text: str) -> str:
    """``text`` as one C string literal (:func:`lagrange_gen.codegen.emit.c_string_lines` on one line)."""
    from lagrange_gen.codegen.emit import c_string_lines

    return c_string_lines(text, width=len(text.encode("utf-8")) * 4 + 1)[0]


def _package_digest() -> str:
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    from lagrange_gen.codegen.key import TEMPLATE_DIR

    for f in sorted(here.glob("*.py")) + sorted(Path(TEMPLATE_DIR).glob("fmu_*.j2")) + [Path(TEMPLATE_DIR) / "integrator_core.c.j2"]:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _compile(src: Path, units: list[str], so: Path, include: Path, sizes: dict[str, int]) -> None:
    """Compile ``units`` of ``src`` into the shared library ``so`` (gcc/clang; ``$CC`` if set)."""
    from lagrange_gen.builder.toolchain import EXTRA_COMPILE_ARGS, O0_BODY_LINES, O1_BODY_LINES, HOT_PARTS

    cc = (os.environ.get("CC") or "cc").split()
    if shutil.which(cc[0]) is None:
        raise BuildError(f"no C compiler {cc[0]!r} on PATH: install gcc (or set CC) to export an FMU")
    objs = []
    for u in units:
        lines = sizes[u]
        part = u[3:-2] if u.startswith("lg_") else ""
        level = [] if part in HOT_PARTS or not part else ["-O0"] if lines > O0_BODY_LINES else ["-O1"] if lines > O1_BODY_LINES else []
        obj = src / (u[:-2] + ".o")
        cmd = cc + ["-c", "-fPIC", "-fvisibility=default", *EXTRA_COMPILE_ARGS, *level, f"-I{include}", f"-I{src}",
                    str(src / u), "-o", str(obj)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode:
            raise BuildError(f"compiling {u} of the FMU failed; compiler output:\n{r.stderr.strip()[-4000:]}")
        objs.append(str(obj))
    r = subprocess.run(cc + ["-shared", "-o", str(so), *objs, "-lm"], capture_output=True, text=True)
    if r.returncode:
        raise BuildError(f"linking the FMU's binary failed; linker output:\n{r.stderr.strip()[-4000:]}")


def _write_archive(eom, dest: Path, key: str) -> None:
    """Generate, compile and zip the FMU of ``eom`` into ``dest`` (a new file)."""
    from lagrange_gen.codegen import generate, render
    from lagrange_gen.codegen.emit import BODY_HEADER

    include = fmi_headers()
    gen = generate(eom, jacobian=False, key=key)
    spec = gen.spec
    fi = interface(eom, tuple(spec.layout.state_names), tuple(float(d) for d in spec.names.defaults), nev=spec.nev)
    guid = "{" + f"{key[:8]}-{key[8:12]}-{key[12:16]}-{key[16:20]}-{key[20:32]}" + "}"
    banner = f"generated by lagrange_gen {__version__} for the FMU of model {eom.name}; content hash {key}"
    common = dict(banner=banner, version=__version__, name=eom.name)
    sources = {BODY_HEADER: gen.c_sources[BODY_HEADER]}
    units = [u for u in ("lg_setup.c", "lg_rhs.c", "lg_post.c", "lg_data.c") if u in gen.c_sources]
    for u in units:
        sources[u] = gen.c_sources[u]
    sources["lg_integrator_core.h"] = render(spec, "integrator_core.c.j2")  # the Python module's integrators
    sources["fmu_wrapper.c"] = render(
        spec, "fmu_wrapper.c.j2", header=BODY_HEADER, guid=guid, nv=len(fi.variables), nxa=max(spec.nx, 1),
        nwa=max(spec.nw, 1), nya=spec.ny1, npa=max(spec.np, 1), nev=spec.nev,
        variables=[dict(kind=v.kind, index=v.index) for v in fi.variables],
        defaults=[repr(float(d)) for d in spec.names.defaults] or ["0.0"], checks=constraint_checks(eom),
        contacts=friction_contacts(eom), event_names=[_c_string(r.name) for r in eom.events],
        mass_singular=("the augmented matrix [M -G^T; G 0] is singular (a singular configuration of the implicit "
                       "constraints, or a singular mass matrix)" if spec.cons else "the mass matrix is singular"),
        **common)
    units.append("fmu_wrapper.c")
    xml = model_description(fi, guid, __version__, time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), tuple(units))
    with tempfile.TemporaryDirectory(prefix="lagrange_gen_fmu_") as tmp:
        src = Path(tmp)
        for name, text in sources.items():
            (src / name).write_text(text)
        so = src / f"{fi.identifier}.so"
        _compile(src, units, so, include, {u: sources[u].count("\n") for u in units})
        with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            for name, text in sources.items():
                z.writestr(f"sources/{name}", text)
            z.write(so, f"binaries/{platform_folder()}/{fi.identifier}.so")


def export_fmu(eom, path, *, build_dir=None, force: bool = False, protected: dict | None = None) -> Path:
    """Write the FMI 2.0 FMU (model exchange and co-simulation) of ``eom`` to ``path``.

    The FMU's states are ``x = [q, q'_f]`` with ``x' = [q', q''_f]`` of
    ``M(q) q'' = f(q, q', u, u', u'', t)`` and ``A(q) q'_h = b`` (half DOF, first-order states); with
    implicit constraints ``[M -G^T; G 0] [q''; lambda] = [f; gamma]``, ``G q'' = gamma`` the constraints
    differentiated to the acceleration level with lg.simulate's Baumgarte terms (the multipliers as
    outputs where the model declares them).

    Parameters
    ----------
    eom : EOM
        The equations (:func:`lagrange_gen.derivation.derive`): implicit constraints solved with the
        equations (:func:`constraint_checks` at the start), DryFriction contacts as discrete states switched
        at located events (:func:`friction_contacts`), switching relations as FMI event indicators.
    path : str or path-like
        The ``.fmu`` file to write (atomically; never a folder, nor a file in ``protected``, nor a
        link to one).
    build_dir : path, optional
        The build folder whose ``fmu/`` keeps the archive by content hash (default: that of
        :func:`lagrange_gen.builder.build`).
    force : bool
        Regenerate and recompile even if the archive is cached.
    protected : dict, optional
        ``{what: path}`` of files that must survive; default: the model file ``eom`` was loaded
        from and the modules it imported (:func:`lagrange_gen.common.safe_write.model_files`).

    Returns
    -------
    Path
        ``path``, absolute.

    Raises
    ------
    ModelError
        A name FMI importers cannot take (two variables under one name, a name that is not an identifier).
    OutputPathError
        ``path`` is a folder, has another extension than ``.fmu``, or is a protected file.
    BuildError
        FMPy (its FMI headers) or a C compiler is missing, or the compilation failed.
    """
    from lagrange_gen.builder.build import build_dir as _build_dir, fingerprint
    from lagrange_gen.codegen import content_key
    from lagrange_gen.derivation.eom import EOM
    from lagrange_gen.common.safe_write import check_target, model_files, write_atomic

    if not isinstance(eom, EOM):
        raise BuildError(f"export_fmu() takes the EOM from lagrange_gen.derivation.derive, got {type(eom).__name__}")
    option = "path" if protected is None else "--out"
    if protected is None:  # the model file the EOM was loaded from, and the modules it imported
        protected = model_files(eom)
    out = check_target(path, option=option, protected=protected, suffixes={".fmu": "fmu"}, what="the FMU")
    # names first (cheap, before generation): the state names are the layout's
    from lagrange_gen.codegen import StateLayout

    lay = StateLayout.from_eom(eom)
    interface(eom, tuple(lay.state_names), tuple(float(eom.defaults[p]) for p in eom.params))
    fmi_headers()
    key = content_key(eom, cse=True, jacobian=False, fingerprint=f"{fingerprint()}\nfmu={_package_digest()}")
    cache = Path(_build_dir(build_dir)) / "fmu"
    cached = cache / f"{eom.name}_{key[:12]}.fmu"
    if force or not cached.is_file():
        try:
            cache.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BuildError(f"cannot create the FMU cache folder {cache} ({exc.strerror or exc})") from None
        write_atomic(cached, lambda tmp: _write_archive(eom, tmp, key))
    return write_atomic(out, lambda tmp: shutil.copyfile(cached, tmp))
