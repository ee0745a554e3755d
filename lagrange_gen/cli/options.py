"""Option values shared by the commands of the command line.

:func:`parse_params` reads ``--params name=value,name=value`` for ``simulate``, ``modes``,
``critical-speed`` and ``sweep``; its numbers go through the package's one finite-number check
(:func:`lagrange_gen.common.numbers.parse_finite`).
"""
from __future__ import annotations

from lagrange_gen.common.errors import DataError
from lagrange_gen.common.numbers import parse_finite

__all__ = ["parse_params"]


def parse_params(text: str, option: str = "--params") -> dict[str, float]:
    """``name=value,name=value`` to ``{name: value}`` (finite floats, each name once).

    Parameters
    ----------
    text : str
        The option's text; empty items (``"a=1,,b=2"``, a trailing comma) are skipped.
    option : str
        The option, for the messages.

    Raises
    ------
    DataError
        Naming the item that is not ``name=value``, has no name, repeats a name, or whose value is
        not a finite number.
    """
    out: dict[str, float] = {}
    for item in (s.strip() for s in str(text or "").split(",")):
        if not item:
            continue
        if "=" not in item:
            raise DataError(f"{option}: {item!r} is not name=value")
        k, v = (x.strip() for x in item.split("=", 1))
        if not k:
            raise DataError(f"{option}: {item!r} has no parameter name before '='")
        if k in out:
            raise DataError(f"{option}: {k!r} is given more than once")
        out[k] = parse_finite(v, option, DataError, what=f"value of {k}")
    return out
