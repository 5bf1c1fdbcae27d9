"""Deadlines of the node and stress tests, scaled from one setting (issue 15 item 3).

Node and stress tests wait on conditions (a diagnostics value, a state file, a graph
endpoint); each wait has a deadline only so that a hung test fails instead of hanging.
A deadline is written in a test as the time the condition takes on an *idle* machine,
with a margin, and multiplied here by one factor:

    HPCFOUL_TEST_TIME_SCALE   default 4; >= 1

The default covers a loaded 2-core CI machine (issue 15 item 4: two CPU-bound processes
beside the suite leave each test process about half a core) with margin; a slower or
emulated machine sets it higher. A larger factor only makes a *failing* test take
longer to report: no test passes or fails because of it. Nothing here may be used to
assert that something was fast (speed claims are benchmarks in bench/).

No rclpy import: safe for any test module.
"""

from __future__ import annotations

import math
import os

__all__ = ['DEFAULT_TIME_SCALE', 'TIME_SCALE_ENV', 'deadline', 'time_scale']

TIME_SCALE_ENV = 'HPCFOUL_TEST_TIME_SCALE'
DEFAULT_TIME_SCALE = 4.0


def time_scale() -> float:
    """The factor every test deadline is multiplied by [-].

    Raises
    ------
    ValueError
        If ``HPCFOUL_TEST_TIME_SCALE`` is not a finite number >= 1.
    """
    text = os.environ.get(TIME_SCALE_ENV, '')
    if not text.strip():
        return DEFAULT_TIME_SCALE
    try:
        scale = float(text)
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale >= 1.0):
        raise ValueError(f'{TIME_SCALE_ENV}={text!r}: must be a finite number >= 1 '
                         f'(default {DEFAULT_TIME_SCALE:g})')
    return scale


def deadline(idle_s: float) -> float:
    """A wait's deadline [s]: ``idle_s`` (enough on an idle machine) times the scale."""
    return float(idle_s) * time_scale()
