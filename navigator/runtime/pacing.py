"""Pacing the navigator's steps: by the wall clock, by a robot's frames on the wire, or as fast as
the CPU allows (lock-step with a simulated world)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any, Protocol

from navigator.core.messages import NavigatorState


class Stepped(Protocol):
    """What is paced: a navigator (its period, its robot, its step)."""

    config: Any
    robot: Any

    def step(self) -> NavigatorState: ...


async def run_paced(
    nav: Stepped,
    realtime: bool = True,
    stop: asyncio.Event | None = None,
    max_steps: int | None = None,
    before_step: Callable[[], None] | None = None,
    after_step: Callable[[NavigatorState], None] | None = None,
) -> None:
    """The asyncio loop: one step per period. With a simulated robot the world advances
    by one period per step; ``realtime`` paces steps by the wall clock, otherwise the
    loop only yields between steps (lock-step, as fast as the CPU allows). ``before_step``
    takes commands in (a channel, a keyboard) and ``after_step`` hands each state out."""
    period = nav.config.period
    next_t = time.monotonic()
    n = 0
    while not (stop is not None and stop.is_set()) and (max_steps is None or n < max_steps):
        if before_step is not None:
            before_step()
            if stop is not None and stop.is_set():
                return
        state = nav.step()
        if after_step is not None:
            after_step(state)
        n += 1
        link = nav.robot.link
        if link.simulated:
            link.advance(period)
        if realtime and link.frame_paced:
            await asyncio.to_thread(link.wait_frame, 1.5 * period)  # a robot on the wire: step on each new frame
        elif realtime:
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
            if time.monotonic() - next_t > 5 * period:
                next_t = time.monotonic()  # fell far behind: do not try to catch up in a burst
        else:
            await asyncio.sleep(0)
