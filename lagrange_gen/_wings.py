"""The wings of the package and their floors: a module may import only from its own floor or below.

Checked by ``tools/import_graph.py --wings`` and by ``tests/architecture/test_import_graph.py``.
A wing is a package named after its stage; the floors run in the order the stages hand their
objects on (definition -> derivation -> code generation -> build -> runtime -> analysis and
identification -> command line).
"""
from __future__ import annotations

#: ``(wing, module prefixes)``, lowest floor first
WINGS: list[tuple[str, tuple[str, ...]]] = [
    ("common", ("lagrange_gen._version", "lagrange_gen._wings", "lagrange_gen.common")),
    ("definition", ("lagrange_gen.definition",)),
    ("components", ("lagrange_gen.components",)),
    ("track", ("lagrange_gen.track",)),
    ("derivation", ("lagrange_gen.derivation",)),
    ("codegen", ("lagrange_gen.codegen",)),
    ("builder", ("lagrange_gen.builder",)),
    ("runtime", ("lagrange_gen.runtime",)),
    ("fmu", ("lagrange_gen.fmu",)),
    ("analysis", ("lagrange_gen.analysis",)),
    ("sweeps", ("lagrange_gen.sweeps",)),
    ("identify", ("lagrange_gen.identify",)),
    ("cli", ("lagrange_gen.cli",)),
    ("front door", ("lagrange_gen", "lagrange_gen.__main__")),
]
