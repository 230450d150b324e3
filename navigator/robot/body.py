"""A robot's footprint: what the headland manoeuvre clears and what every view draws."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotBody:
    length: float = 0.526  # m, Hexman Mark-1 (the paper's robot)
    width: float = 0.507  # m


HEXMAN = RobotBody()
