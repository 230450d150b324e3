"""The end-of-row vote: an EOR is believed only when it persists over several frames at one
place on the ground, and, once the rows' length is known, when it agrees with it."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from navigator.core.events import Event


@dataclass(frozen=True)
class EorVerdict:
    end: float | None  # along-row coordinate of the confirmed end (None: not confirmed, or still doubted)
    doubted: bool = False  # an end well short of the known row length: slow down and look again
    events: list[Event] = field(default_factory=list)


class EorVote:
    """Recent frames' EOR positions along the row; the median of those that agree confirms it.

    An end short of the known row length by more than ``gap_margin`` is doubted (a gap): it
    must hold over ``doubt_travel`` of further travel before it is believed."""

    def __init__(self, window: int, confirm: int, tolerance: float, gap_margin: float, doubt_travel: float) -> None:
        self.window = window
        self.confirm = confirm
        self.tolerance = tolerance
        self.gap_margin = gap_margin
        self.doubt_travel = doubt_travel
        self.ends: deque[float | None] = deque(maxlen=window)
        self.doubt_since: float | None = None

    def reset(self) -> None:
        self.ends = deque(maxlen=self.window)
        self.doubt_since = None

    def add(self, end_along: float | None) -> None:
        """One frame's vote: where the row ends (along the row), or None (no end in view)."""
        self.ends.append(end_along)

    def confirmed(self) -> float | None:
        ends = [e for e in self.ends if e is not None]
        if len(ends) < self.confirm:
            return None
        med = float(np.median(ends))
        agree = [e for e in ends if abs(e - med) <= self.tolerance]
        return float(np.median(agree)) if len(agree) >= self.confirm else None

    def verdict(self, along: float, row_length: float | None) -> EorVerdict:
        end = self.confirmed()
        events: list[Event] = []
        if end is not None and row_length is not None and end < row_length * (1 - self.gap_margin):
            if self.doubt_since is None:
                self.doubt_since = along
                events.append(Event(f"EOR {end - along:.1f} m ahead doubted: rows are {row_length:.1f} m (a gap?)"))
            if along - self.doubt_since < self.doubt_travel:
                end = None
            return EorVerdict(end, True, events)
        if end is None and self.doubt_since is not None:
            self.doubt_since = None
            events.append(Event("the doubted EOR was a gap: row goes on"))
        return EorVerdict(end, False, events)
