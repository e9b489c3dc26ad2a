"""Number types for ``argparse`` options of the command-line tools (`sim.cli`, `sim.bench`).

Each is a callable ``text -> value`` that raises `argparse.ArgumentTypeError` with a message
saying what was expected and what came, which ``argparse`` prints beside the option's name.

Examples
--------
>>> positive_int("3"), nonnegative_int("0"), positive_float("2.5"), nonnegative_float("0")
(3, 0, 2.5, 0.0)
>>> positive_float("-1")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: expected a number > 0, got '-1'
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["nonnegative_float", "nonnegative_int", "positive_float", "positive_int"]


def _number(convert: type, low: int, *, strict: bool) -> Callable[[str], int | float]:
    """A parser of finite ``convert`` (int or float) values above ``low`` (or at it)."""
    what = f"{'an integer' if convert is int else 'a number'} {'>' if strict else '>='} {low}"

    def parse(text: str):
        try:
            v = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not (math.isfinite(v) and (v > low if strict else v >= low)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    parse.__name__ = what
    return parse


#: An integer >= 1 (a count).
positive_int = _number(int, 1, strict=False)
#: An integer >= 0 (a seed).
nonnegative_int = _number(int, 0, strict=False)
#: A finite number > 0.
positive_float = _number(float, 0, strict=True)
#: A finite number >= 0.
nonnegative_float = _number(float, 0, strict=False)
