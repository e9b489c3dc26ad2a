"""What every exercise shares: its command line, loading a solution, checks and the verdict.

An exercise's ``main(argv)`` parses its options with `parser`, picks the function to grade
with `pick` (the stub, ``--reference`` or ``--solution FILE``), wraps it with `guarded` so
that an error in the student's code becomes a verdict instead of a traceback, computes its
figures next to the reference's, and hands the resulting `Check` list to `report`, which
prints the one-line verdict and returns the exit code (0 PASS, 1 FAIL or NOT IMPLEMENTED).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class StudentError(Exception):
    """The student's code failed or returned something unusable; the message says how."""


class NotDone(StudentError):
    """The student's code still raises NotImplementedError."""


def parser(description: str) -> argparse.ArgumentParser:
    """A parser with the options every exercise has: ``--reference`` and ``--solution FILE``."""
    p = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    who = p.add_mutually_exclusive_group()
    who.add_argument("--reference", action="store_true",
                     help="grade the built-in reference implementation instead of the stub")
    who.add_argument("--solution", type=Path, metavar="FILE",
                     help="load your function from FILE (a .py file) instead of this script")
    return p


def load_solution(path: Path, name: str):
    """The attribute ``name`` of the Python file at ``path`` (imported with importlib)."""
    path = Path(path)
    if not path.is_file():
        raise StudentError(f"--solution {path}: no such file")
    if path.suffix != ".py":
        raise StudentError(f"--solution {path}: expected a Python file (.py)")
    spec = importlib.util.spec_from_file_location(f"solution_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as e:  # its frames are importlib's: the place is in the error itself
        raise StudentError(f"importing {path} failed: SyntaxError: {e.msg} "
                           f"(at {Path(e.filename or path).name}:{e.lineno})") from e
    except Exception as e:
        raise StudentError(f"importing {path} failed: {type(e).__name__}: {e}{_where(e)}") from e
    if not hasattr(module, name):
        raise StudentError(f"{path} defines no {name!r}")
    return getattr(module, name)


def pick(args: argparse.Namespace, stub, reference, name: str):
    """The thing to grade: the reference, a solution file's ``name``, or the stub."""
    if args.reference:
        return reference
    if args.solution is not None:
        return load_solution(args.solution, name)
    return stub


def _where(e: BaseException) -> str:
    """`` (at file.py:12 in f)``: the innermost frame of ``e`` outside installed libraries."""
    frames = traceback.extract_tb(e.__traceback__)
    own = [f for f in frames if "site-packages" not in f.filename
           and not f.filename.startswith(sys.base_prefix)]  # fmt: skip
    if not (own or frames):
        return ""
    f = (own or frames)[-1]
    return f" (at {Path(f.filename).name}:{f.lineno} in {f.name})"


def guarded(fn: Callable, name: str) -> Callable:
    """``fn`` whose exceptions become `NotDone` / `StudentError` naming ``name``."""

    def call(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except NotImplementedError as e:
            raise NotDone(f"{name} raises NotImplementedError ({e})") from e
        except Exception as e:
            raise StudentError(f"{name} raised {type(e).__name__}: {e}{_where(e)}") from e

    return call


def smoke(fn: Callable, *args) -> None:
    """Call a guarded ``fn`` once on a small input, so that a stub is reported at once.

    Only `NotDone` goes through: other errors show again (with the real input) in the grading.
    """
    try:
        fn(*args)
    except NotDone:
        raise
    except StudentError:
        pass


def as_array(value, shape: tuple, name: str) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (``-1`` = any length), else `StudentError`."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise StudentError(f"{name} must be numbers, got {type(value).__name__}") from e
    if a.size == 0 and shape[0] == -1:
        a = a.reshape((0, *shape[1:]))
    if a.ndim != len(shape) or any(w not in (-1, g) for w, g in zip(shape, a.shape, strict=True)):
        want = "(" + ", ".join("L" if w == -1 else str(w) for w in shape)
        want += ",)" if len(shape) == 1 else ")"
        raise StudentError(f"{name} must have shape {want}, got {a.shape}")
    return a


@dataclass(frozen=True)
class Check:
    """One graded figure: the student's value, the reference's, and the bound it must keep.

    Parameters
    ----------
    name : str
        What is measured, e.g. ``"outlier recall"``.
    value, reference : float
        The student's and the reference's figure.
    low, high : float
        The student's value must lie in ``[low, high]`` (nan bounds: not graded).
    fmt : str
        Format of the numbers, e.g. ``"{:.2f}"`` or ``"{:.3f} m"``.
    """

    name: str
    value: float
    reference: float
    low: float = -math.inf
    high: float = math.inf
    fmt: str = "{:.2f}"

    @property
    def graded(self) -> bool:
        """Whether this check has a bound (else it is shown for information only)."""
        return not (math.isnan(self.low) or math.isnan(self.high))

    @property
    def passed(self) -> bool:
        """Within the bounds (always True for an ungraded figure)."""
        return not self.graded or bool(self.low <= self.value <= self.high)

    def text(self) -> str:
        """``"name 0.93 (reference 0.95)"``, plus the bound when the check failed."""
        f = self.fmt.format
        if math.isnan(self.reference):
            return f"{self.name} {f(self.value)}"
        out = f"{self.name} {f(self.value)} (reference {f(self.reference)}"
        if not self.passed:
            out += f", need >= {f(self.low)}" if self.value < self.low else ""
            out += f", need <= {f(self.high)}" if self.value > self.high else ""
            out += "" if self.value == self.value else ", got no value"
        return out + ")"


def at_least(name: str, value: float, reference: float, slack: float,
             fmt: str = "{:.2f}") -> Check:
    """A figure that is better high: it must reach ``reference - slack``."""
    return Check(name, float(value), float(reference), low=reference - slack, fmt=fmt)


def at_most(name: str, value: float, reference: float, limit: float,
            fmt: str = "{:.2f}") -> Check:
    """A figure that is better low: it must stay at or below ``limit``."""
    return Check(name, float(value), float(reference), high=limit, fmt=fmt)


def info(name: str, value: float, reference: float = math.nan, fmt: str = "{:.2f}") -> Check:
    """A figure shown for information, not graded (without a reference figure when nan)."""
    return Check(name, float(value), float(reference), low=math.nan, high=math.nan, fmt=fmt)


def verdict(checks: Sequence[Check]) -> tuple[bool, str]:
    """Whether all checks passed, and the verdict line (failed checks first on a FAIL)."""
    ok = all(c.passed for c in checks)
    order = sorted(checks, key=lambda c: c.passed) if not ok else list(checks)
    return ok, ("PASS: " if ok else "FAIL: ") + ", ".join(c.text() for c in order)


def report(body: Callable[[], Sequence[Check]]) -> int:
    """Run ``body`` (it grades and returns its checks), print the verdict, return the exit code.

    A student's `NotImplementedError` prints ``NOT IMPLEMENTED: ...`` and any other error in
    the student's code ``FAIL: ...``; both return 1, as a FAIL does. PASS returns 0.
    """
    try:
        checks = body()
    except NotDone as e:
        print(f"NOT IMPLEMENTED: {e}; write your code where the stub says so")
        return 1
    except StudentError as e:
        print(f"FAIL: {e}")
        return 1
    ok, line = verdict(checks)
    print(line)
    return 0 if ok else 1
