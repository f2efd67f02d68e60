"""Argument checks shared by the frozen config dataclasses: errors that name the value."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["check_number"]


def check_number(name: str, value: object, *, positive: bool = False) -> None:
    """Require a finite real number >= 0 (``positive``: > 0).

    Raises:
        TypeError: ``value`` is not a number (booleans are not numbers here).
        ValueError: ``value`` is NaN, infinite or out of range; the message names it.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if value < 0 or (positive and value == 0):
        raise ValueError(f"{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
