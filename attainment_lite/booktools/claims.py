"""Headline results that a chapter states and its test checks.

A chapter calls :func:`claim` for each number its prose quotes. The value is glued
with ``myst_nb.glue`` (so the prose shows ``{glue:}`name``` and cannot drift from the
result), and the chapter's expectation — an inequality or a range, never a copied
number — is glued beside it as ``<name>__expect``. The chapter's test reads both
from the executed notebook with :func:`read_claims` and checks them with
:func:`check_claims`.

Expectations are written as ``">= 0.8"``, ``"< 2"``, ``"== 3"`` or ``"in [0.1, 0.9]"``
(:mod:`attainment_lite.expectations`).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
import math
import numbers
import re

from ..expectations import parse_expectation

__all__ = ["Claim", "claim", "parse_expectation", "read_claims", "check_claims"]

EXPECT_SUFFIX = "__expect"

@dataclass(frozen=True)
class Claim:
    """A chapter's stated result: its value and the expectation it must meet."""

    name: str
    value: float
    expect: str

    def holds(self) -> bool:
        """Whether the value meets the expectation."""
        return parse_expectation(self.expect)(self.value)


def claim(name: str, value, expect: str, *, display: bool = False):
    """Record a headline result and its expectation in the executed notebook.

    Parameters
    ----------
    name : str
        Glue key the prose refers to (``{glue:}`name```); letters, digits, ``_``.
    value : float, int or bool
        The result. Booleans count as 0/1.
    expect : str
        What the chapter states the value must satisfy (see module docstring).
    display : bool
        Whether to show the value in the cell's output as well.

    Returns the value, so a cell can write ``rate = claim("rate", ..., ">= 0.8")``.
    """
    # deferred: myst_nb costs seconds at import, and only a chapter needs it
    from myst_nb import glue

    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or name.endswith(EXPECT_SUFFIX):
        raise ValueError(f"claim name must be an identifier not ending in {EXPECT_SUFFIX!r}; got {name!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"claim {name!r} has a non-finite value {value!r}")
    parse_expectation(expect)  # fail early on a malformed expectation
    # Plain Python numbers glue as a literal repr (numpy's would read 'np.float64(...)').
    # A whole number reads as one ("4 of 4 bins", not "4.0 of 4.0"); a format in the prose still applies.
    plain = int(value) if isinstance(value, numbers.Integral) or number.is_integer() else number
    glue(name, plain, display=display)
    glue(name + EXPECT_SUFFIX, expect, display=False)
    return value


def _glued_outputs(nb):
    """Yield (name, text/plain) for every output that myst_nb.glue produced."""
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            meta = out.get("metadata", {}).get("scrapbook", {})
            if "name" in meta:
                prefix = meta.get("mime_prefix", "")
                yield meta["name"], out.get("data", {}).get(prefix + "text/plain")


def read_claims(nb) -> list[Claim]:
    """Collect the claims recorded in an executed notebook, in order of appearance."""
    glued = dict(_glued_outputs(nb))
    claims = []
    for name, text in glued.items():
        if name.endswith(EXPECT_SUFFIX):
            continue
        expect_text = glued.get(name + EXPECT_SUFFIX)
        if expect_text is None:
            continue  # glued for the prose only, with no stated expectation
        value = ast.literal_eval(text)
        claims.append(Claim(name, float(value), ast.literal_eval(expect_text)))
    return claims


def check_claims(claims: list[Claim]) -> list[str]:
    """Return a message for each claim that does not hold (empty when all hold)."""
    return [f"{c.name} = {c.value!r} does not satisfy {c.expect!r}" for c in claims if not c.holds()]
