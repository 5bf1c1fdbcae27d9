"""Project error type and the entry validators every core layer uses."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = [
    'HpcFoulError',
    'check_choice',
    'check_finite_array',
    'check_range',
]


class HpcFoulError(ValueError):
    """Invalid input to the model: the message names the field, value and valid range."""


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    return repr(value) if isinstance(value, str) else str(value)


def check_range(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a float if it is finite and inside the range, else raise.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        Number to check (bool is rejected).
    low, high : float
        Range bounds.
    low_inclusive, high_inclusive : bool
        Whether the bounds themselves are valid.
    """
    lo_br = '[' if low_inclusive else '('
    hi_br = ']' if high_inclusive else ')'
    rng = f'{lo_br}{low:g}, {high:g}{hi_br}'
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise HpcFoulError(f'{name}: expected a number in {rng}, got {_fmt(value)}')
    x = float(value)
    if not math.isfinite(x):
        raise HpcFoulError(f'{name}: {_fmt(value)} is not finite; valid range {rng}')
    below = x < low if low_inclusive else x <= low
    above = x > high if high_inclusive else x >= high
    if below or above:
        raise HpcFoulError(f'{name}: {x:g} is outside the valid range {rng}')
    return x


def check_finite_array(
    name: str, values: Any, low: float = -math.inf, high: float = math.inf
) -> np.ndarray:
    """Return ``values`` as a float array if every entry is finite and in ``[low, high]``."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise HpcFoulError(f'{name}: expected numbers, got {values!r}') from err
    bad = ~np.isfinite(arr) | (arr < low) | (arr > high)
    if np.any(bad):
        idx = np.flatnonzero(bad.ravel())[0]
        raise HpcFoulError(
            f'{name}: entry {idx} = {arr.ravel()[idx]!r} is outside the valid range '
            f'[{low:g}, {high:g}] (finite)'
        )
    return arr


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming the valid ones."""
    options = list(choices)
    if not isinstance(value, str) or value not in options:
        raise HpcFoulError(f'{name}: {_fmt(value)} is not one of {", ".join(options)}')
    return value
