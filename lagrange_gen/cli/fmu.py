"""The ``fmu`` command: ``python -m lagrange_gen fmu MODEL.py [--out FILE.fmu] [--force]``."""
from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``fmu`` arguments to ``parser``."""
    parser.add_argument("model", help="model file (Python, binds `model`)")
    parser.add_argument("--out", metavar="FILE.fmu", default=None,
                        help="the FMU to write (default: <model name>.fmu in the current folder; never the model "
                             "file or a module it imports)")
    parser.add_argument("--force", action="store_true", help="regenerate and recompile even if the FMU is cached")
    parser.add_argument("--build-dir", metavar="DIR", default=None, help="build folder (its fmu/ caches the archive)")


def main(args: argparse.Namespace) -> int:
    """Export the FMU and print its path; 0 on success."""
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.common.safe_write import check_target, model_files
    from lagrange_gen.fmu.export import export_fmu

    protected = model_files(args.model)
    if args.out is not None:  # before the derivation: a bad --out costs nothing
        check_target(args.out, option="--out", protected=protected, suffixes={".fmu": "fmu"}, what="the FMU")
    eom = derive(load_model(args.model))
    out = args.out if args.out is not None else str(Path.cwd() / f"{eom.name}.fmu")
    path = export_fmu(eom, out, build_dir=args.build_dir, force=args.force, protected=protected)
    print(f"wrote {path} (FMI 2.0, model exchange and co-simulation; model {eom.name})")
    return 0
