"""How counts and numbers read in messages and reports: "1 trial", "2 trials", "0.0" (never "-0.0")."""

from __future__ import annotations

__all__ = ["count", "fixed"]


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` with its noun in the right number: ``count(1, "trial")`` is ``"1 trial"``, 2 gives ``"2 trials"``."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"


def fixed(x: float, digits: int = 1, *, sign: bool = False) -> str:
    """``x`` with ``digits`` decimals; a value that rounds to zero prints as 0, not -0 (``sign``: a leading +)."""
    rounded = round(float(x), digits) + 0.0  # -0.0 + 0.0 is 0.0
    return f"{rounded:+.{digits}f}" if sign else f"{rounded:.{digits}f}"
