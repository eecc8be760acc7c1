"""What a sweep's runner is: the default runner, and a stable description of any runner.

A resumable store must not mix trials from different worlds, so it records what its
runner *is* and refuses to resume under another. :func:`runner_identity` describes
a runner from what it computes -- a module-level function by its dotted name, a
``functools.partial`` with its bound arguments, a dataclass instance (a
:class:`~attainment_lite.sim.effects.Twin`, a world or trial configuration) by its class
and compared fields -- recursively, with floats written exactly. A runner that cannot be
described that way (a lambda, a local function, an object whose repr holds a memory
address) has no identity: a store refuses it rather than accept it blind.
"""

from __future__ import annotations

import dataclasses
import functools
import numbers
from typing import Callable

import numpy as np

from ..sim.trial import run_trial

__all__ = ["default_runner", "runner_identity"]


def default_runner() -> Callable:
    """The nominal simulator, :func:`attainment_lite.sim.trial.run_trial`."""
    return functools.partial(run_trial)


def _function_identity(func) -> str | None:
    qualname = getattr(func, "__qualname__", None)
    module = getattr(func, "__module__", None)
    if not qualname or not module or "<" in qualname:  # <lambda>, <locals>
        return None
    return f"{module}.{qualname}"


def _value_identity(value) -> str | None:
    """An exact, address-free text for a bound argument or field; None if there is none."""
    if value is None or isinstance(value, (bool, str)):
        return repr(value)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    if isinstance(value, numbers.Real):
        return float(value).hex()  # exact: 0.1 and 0.1 + 1 ulp differ
    if isinstance(value, (tuple, list)):
        parts = [_value_identity(v) for v in value]
        return None if None in parts else f"[{', '.join(parts)}]"
    if isinstance(value, dict):
        items = [(_value_identity(k), _value_identity(v)) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))]
        if any(k is None or v is None for k, v in items):
            return None
        return "{" + ", ".join(f"{k}: {v}" for k, v in items) + "}"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        # Fields declared compare=False (instrumentation: a log path, a delay) do not make two
        # instances differ, so they do not make two runners differ either.
        fields = [(f.name, _value_identity(getattr(value, f.name))) for f in dataclasses.fields(value) if f.compare]
        name = _function_identity(type(value))
        if name is None or any(v is None for _, v in fields):
            return None
        return f"{name}(" + ", ".join(f"{k}={v}" for k, v in fields) + ")"
    if callable(value):
        return _function_identity(value)
    return None


def runner_identity(runner: Callable) -> str | None:
    """A stable text saying what ``runner`` computes, or None when it cannot be described.

    Two runners with the same identity run the same trials: the same function with
    the same bound arguments, or instances of the same dataclass with equal fields.
    """
    if isinstance(runner, functools.partial):
        func = _value_identity(runner.func)
        args = [_value_identity(a) for a in runner.args]
        kwargs = [(k, _value_identity(v)) for k, v in sorted(runner.keywords.items())]
        if func is None or None in args or any(v is None for _, v in kwargs):
            return None
        bound = args + [f"{k}={v}" for k, v in kwargs]
        return f"partial({func}" + "".join(f", {b}" for b in bound) + ")"
    return _value_identity(runner)
