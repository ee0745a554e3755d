"""Growth exponents of a cost against a size, shared by the scale benchmarks."""
from __future__ import annotations

import numpy as np


def growth_exponent(xs, ys) -> float | None:
    """The least-squares slope ``p`` of ``log y = p log x + c`` over the points with both values positive.

    None when fewer than two such points remain (a stage that timed out or was not measured).
    """
    pts = [(np.log(a), np.log(b)) for a, b in zip(xs, ys) if a and b and a > 0 and b > 0]
    if len(pts) < 2:
        return None
    a, b = np.array(pts).T
    return float(np.polyfit(a, b, 1)[0])
