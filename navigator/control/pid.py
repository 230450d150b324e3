"""A PID controller with output saturation and integrator anti-windup."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PidGains:
    kp: float = 1.0
    ki: float = 0.0
    kd: float = 0.0
    limit: float = math.inf  # |output| saturates here
    integral_limit: float = math.inf  # |ki * integral| is kept below this


class Pid:
    """u = kp*e + ki*integral(e) + kd*de/dt, clamped to +-limit. The integrator stops
    growing while the output saturates in the error's direction (anti-windup), and the
    derivative is skipped on the first sample and after a reset (no kick)."""

    def __init__(self, gains: PidGains) -> None:
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self._last_error: float | None = None
        self.output = 0.0

    def update(self, error: float, dt: float) -> float:
        if not math.isfinite(error):
            raise ValueError("PID error must be finite")
        if dt <= 0:
            raise ValueError("dt must be positive")
        g = self.gains
        derivative = 0.0 if self._last_error is None else (error - self._last_error) / dt
        self._last_error = error
        candidate = self.integral + error * dt
        if g.ki > 0 and math.isfinite(g.integral_limit):
            bound = g.integral_limit / g.ki
            candidate = max(-bound, min(bound, candidate))
        unsat = g.kp * error + g.ki * candidate + g.kd * derivative
        saturated = abs(unsat) > g.limit
        if not (saturated and math.copysign(1.0, unsat) == math.copysign(1.0, error)):
            self.integral = candidate
        u = g.kp * error + g.ki * self.integral + g.kd * derivative
        self.output = max(-g.limit, min(g.limit, u))
        return self.output
