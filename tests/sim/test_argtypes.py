"""The number types of the command-line options."""

import argparse

import pytest

from sim.argtypes import nonnegative_float, nonnegative_int, positive_float, positive_int


@pytest.mark.parametrize(("parse", "text", "value"), [
    (positive_int, "1", 1), (nonnegative_int, "0", 0), (positive_float, "1e-3", 1e-3),
    (nonnegative_float, "0.0", 0.0),
])  # fmt: skip
def test_accepts(parse, text, value):
    assert parse(text) == value
    assert type(parse(text)) is type(value)


@pytest.mark.parametrize(("parse", "text", "message"), [
    (positive_int, "0", "expected an integer >= 1, got '0'"),
    (positive_int, "1.5", "expected an integer >= 1, got '1.5'"),
    (nonnegative_int, "-1", "expected an integer >= 0, got '-1'"),
    (positive_float, "0", "expected a number > 0, got '0'"),
    (positive_float, "inf", "expected a number > 0, got 'inf'"),
    (positive_float, "x", "expected a number > 0, got 'x'"),
    (nonnegative_float, "nan", "expected a number >= 0, got 'nan'"),
    (nonnegative_float, "-0.1", "expected a number >= 0, got '-0.1'"),
])  # fmt: skip
def test_refuses_with_what_was_expected(parse, text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        parse(text)


def test_argparse_names_the_option():
    p = argparse.ArgumentParser(exit_on_error=False)
    p.add_argument("--workers", type=positive_int)
    with pytest.raises(argparse.ArgumentError, match="--workers.*expected an integer >= 1"):
        p.parse_args(["--workers", "0"])
