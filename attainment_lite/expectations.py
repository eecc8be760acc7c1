"""Stated expectations: ``">= 0.8"``, ``"< 2"``, ``"== 3"``, ``"in [0.1, 0.9]"``.

A check of the paper's claims states, before it is computed, what its value must
satisfy, as a short string a reader can read in a table. The phenomena checks
(:mod:`attainment_lite.sim.phenomena`) and the book's claims
(:mod:`attainment_lite.booktools.claims`) share this one grammar.
"""

from __future__ import annotations

import operator
import re

__all__ = ["parse_expectation"]

_OPS = {
    ">=": operator.ge,
    "<=": operator.le,
    ">": operator.gt,
    "<": operator.lt,
    "==": operator.eq,
}
_NUMBER = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
_RANGE = re.compile(rf"^in\s*\[\s*{_NUMBER}\s*,\s*{_NUMBER}\s*\]$")
_INEQ = re.compile(rf"^(>=|<=|==|>|<)\s*{_NUMBER}$")


def parse_expectation(expect: str):
    """Turn ``">= 0.8"`` or ``"in [a, b]"`` into a predicate on a number."""
    if not isinstance(expect, str):
        raise TypeError(f"expect must be a string such as '>= 0.8', got {expect!r}")
    text = expect.strip()
    m = _RANGE.match(text)
    if m:
        lo, hi = float(m.group(1)), float(m.group(2))
        if not lo <= hi:
            raise ValueError(f"expect range {expect!r} has lower bound above upper bound")
        return lambda v: lo <= v <= hi
    m = _INEQ.match(text)
    if m:
        op, bound = _OPS[m.group(1)], float(m.group(2))
        return lambda v: op(v, bound)
    raise ValueError(
        f"expect must look like '>= 0.8', '< 2', '== 3' or 'in [0.1, 0.9]'; got {expect!r}"
    )
