"""Value checks shared by the typed settings of the planners and the station
(:mod:`ncgrasp.station.scenario`, :mod:`ncgrasp.station.perception.config`, the
planners' and retrieval's parameter dataclasses): one message format, the
caller's error class. Each names the field it checks, e.g. ``"SupportParams.max_overlap"``.
"""
from __future__ import annotations

import math

__all__ = ["check_positive", "check_nonneg", "check_in_range", "check_count"]


def check_positive(name: str, value: float, error: type[Exception] = ValueError, finite: bool = False) -> None:
    """Raise ``error`` naming ``name`` unless ``value > 0`` (NaN fails; with ``finite``, inf too)."""
    if not (value > 0 and (not finite or math.isfinite(value))):
        raise error(f"{name} must be {'a finite number ' if finite else ''}> 0, got {value}")


def check_nonneg(name: str, value: float, error: type[Exception] = ValueError, finite: bool = False) -> None:
    """Raise ``error`` naming ``name`` unless ``value >= 0`` (NaN fails; with ``finite``, inf too)."""
    if not (value >= 0 and (not finite or math.isfinite(value))):
        raise error(f"{name} must be {'a finite number ' if finite else ''}>= 0, got {value}")


def check_in_range(name: str, value: float, low: float, high: float, error: type[Exception] = ValueError) -> None:
    """Raise ``error`` naming ``name`` unless ``low <= value <= high`` (NaN fails)."""
    if not low <= value <= high:
        raise error(f"{name} must lie in [{low:g}, {high:g}], got {value}")


def check_count(name: str, value, low: int = 0, error: type[Exception] = ValueError) -> None:
    """Raise ``error`` naming ``name`` unless ``value`` is an integer ``>= low``."""
    if int(value) != value or value < low:
        raise error(f"{name} must be an integer >= {low}, got {value}")
