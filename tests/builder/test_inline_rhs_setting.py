"""``$LAGRANGE_GEN_INLINE_RHS_LINES`` (``lagrange_gen.builder.toolchain.inline_rhs_lines``): the setting keys the
compiled module, so a value that is not a non-negative integer is a clear BuildError naming the
variable, never silently replaced by the default nor a bare ValueError."""
from __future__ import annotations

import pytest

from lagrange_gen.common.errors import BuildError
from lagrange_gen.builder.toolchain import INLINE_RHS_ENV, INLINE_RHS_LINES, inline_rhs_lines


@pytest.mark.parametrize("value, expected", [(None, INLINE_RHS_LINES), ("", INLINE_RHS_LINES), ("0", 0),
                                             (" 250 ", 250)])
def test_valid_values(monkeypatch, value, expected):
    if value is None:
        monkeypatch.delenv(INLINE_RHS_ENV, raising=False)
    else:
        monkeypatch.setenv(INLINE_RHS_ENV, value)
    assert inline_rhs_lines() == expected


@pytest.mark.parametrize("value", ["abc", "-1", "1e3", "12.5", "\u00b2"])
def test_invalid_values_are_a_build_error(monkeypatch, value):
    monkeypatch.setenv(INLINE_RHS_ENV, value)
    with pytest.raises(BuildError, match=INLINE_RHS_ENV):
        inline_rhs_lines()
