"""Small numeric helpers that stay native code when compiled (docs/performance.md)."""

from __future__ import annotations


def finite(x: float) -> bool:
    """``math.isfinite(x)`` for a float: ``x - x`` is 0 for every finite ``x`` and NaN for
    an infinity or a NaN. mypyc compiles this to a few instructions, where a call of
    ``math.isfinite`` stays a Python-level call (looked up on the module every time)."""
    return x - x == 0.0
