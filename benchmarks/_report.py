"""The benchmarks' one way to hand back a result: printed as JSON, and written to ``--out`` when given."""
from __future__ import annotations

import json
from pathlib import Path


def write(result: dict, out: Path | None, indent: int = 2) -> str:
    """Write ``result`` as JSON (``indent``) to ``out`` if given; return the text."""
    text = json.dumps(result, indent=indent)
    if out:
        Path(out).write_text(text + "\n")
    return text


def emit(result: dict, out: Path | None, indent: int = 2) -> None:
    """Print ``result`` as JSON and write it to ``out`` if given (:func:`write`)."""
    print(write(result, out, indent))
