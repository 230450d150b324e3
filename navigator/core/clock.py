"""Clocks: the simulated one lets tests run navigation many times faster than real time."""

from __future__ import annotations

import time


class SimClock:
    """Time that moves only when the simulation steps it."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> float:
        if dt < 0:
            raise ValueError("time does not run backwards")
        self._t += dt
        return self._t


class WallClock:
    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0
