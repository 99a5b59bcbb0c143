"""Argument types shared by the subcommands: numbers that must be finite (and positive).

`float("nan")` and `float("inf")` parse, and NaN passes every range check (`nan < 0` is False), so a
plain `type=float` silently accepts them. Use these as `type=` so argparse rejects them with a
one-line message naming the option:

    p.add_argument("--seconds", type=positive_float, default=6.0)
"""
from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """A float option that must be a finite number (not NaN or infinity)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A float option that must be a finite number > 0 (durations, rates, factors)."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def layer_widths(text: str) -> tuple[int, ...]:
    """Comma-separated layer widths, each an integer >= 1 (e.g. `512,512,512`)."""
    try:
        widths = tuple(int(w) for w in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated integers such as 512,512,512, got {text!r}") from None
    if not widths or any(w < 1 for w in widths):
        raise argparse.ArgumentTypeError(f"every layer width must be >= 1, got {text!r}")
    return widths
