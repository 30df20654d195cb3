"""The phase times of a pick (simulated s), shared by its execution and its outcome."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PickPhases:
    """Simulated times (s) of the pick's phases: planning done (= settled), closing
    starts, closing ends, lifted (the base turn starts), arrival over the tray,
    hand opens, end of the timeline."""

    plan: float
    close: float
    closed: float
    turn: float
    arrive: float
    open: float
    end: float
