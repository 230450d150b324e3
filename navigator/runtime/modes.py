"""The navigator's modes, as RoSys's automator has them: ``start`` begins a fresh automation
(``auto``); ``pause`` and ``takeover`` freeze it in its state (takeover hands the robot to
``teleop``); ``resume``/``release`` continue it; ``stop`` and ``estop`` end it with a stated
cause (the e-stop latched until ``estop_reset``). Pure decisions: the navigator carries out
what a transition asks (begin or end the automation, stop the drive)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from navigator.core.messages import Command, EStop, EStopReset, Mode, Pause, Release, Resume, Start, Stop, Takeover, Teleop
from navigator.robot.protocols import VelocityCommand


@dataclass(frozen=True)
class Transition:
    accepted: bool
    message: str
    begin: bool = False  # begin a fresh automation
    end: bool = False  # end the automation and stop the drive now


class ModeMachine:
    def __init__(self, max_linear: float, max_angular: float) -> None:
        self.max_linear, self.max_angular = max_linear, max_angular
        self.mode = Mode.IDLE
        self.cause: str | None = None
        self.manual_by: str | None = None
        self.teleop = VelocityCommand.stop()
        self.teleop_t = -math.inf  # robot time of the last teleop command
        self.resume_pending = False  # the automation picks the row up afresh at its next step
        self.moved_by_hand = False  # ...after the operator drove the robot (a release), not a plain resume

    def apply(self, cmd: Command, running: bool, now: float) -> Transition:
        """``running``: an automation exists (started, not ended)."""
        if isinstance(cmd, EStop):
            return self._estop(cmd)
        if self.mode is Mode.ESTOP:
            if isinstance(cmd, EStopReset):
                self.mode = Mode.IDLE
                return Transition(True, f"e-stop reset by {cmd.source}")
            return Transition(False, "e-stop latched: reset it first")
        if isinstance(cmd, EStopReset):
            return Transition(False, "no e-stop to reset")
        if isinstance(cmd, (Start, Stop)):
            return self._start_stop(cmd, running)
        if isinstance(cmd, (Pause, Resume)):
            return self._pause_resume(cmd)
        if isinstance(cmd, (Takeover, Release)):
            return self._takeover_release(cmd, running)
        if isinstance(cmd, Teleop):
            return self._teleop(cmd, now)
        return Transition(False, f"unknown command {cmd!r}")

    def _end(self, mode: Mode, cause: str) -> None:
        self.mode, self.cause, self.manual_by = mode, cause, None

    def fault(self, cause: str) -> Transition:
        """The robot cannot be driven (a sensor went silent): end whatever runs, with the cause."""
        if self.mode in (Mode.IDLE, Mode.DONE, Mode.FAULT, Mode.ESTOP):
            return Transition(False, cause)
        self._end(Mode.FAULT, cause)
        return Transition(True, f"fault: {cause}", end=True)

    def pause_for(self, cause: str) -> None:
        """The automation paused itself (a sensor bad for too long): the operator resumes it."""
        self.mode, self.cause = Mode.PAUSED, cause

    def automation_done(self, cause: str) -> None:
        self.mode, self.cause = Mode.DONE, cause

    def automation_failed(self, cause: str | None) -> None:
        self.mode, self.cause = Mode.FAULT, cause

    def _estop(self, cmd: EStop) -> Transition:
        if self.mode is Mode.ESTOP:
            return Transition(True, "e-stop already latched")
        self._end(Mode.ESTOP, f"emergency stop by {cmd.source}")
        return Transition(True, f"EMERGENCY STOP by {cmd.source}: latched until reset", end=True)

    def _start_stop(self, cmd: Start | Stop, running: bool) -> Transition:
        m = self.mode
        if isinstance(cmd, Start):
            if m in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL) and running:
                return Transition(False, f"already running ({m.value}): stop it first")
            self.mode, self.cause = Mode.AUTO, None
            return Transition(True, f"started by {cmd.source}", begin=True)
        if m is Mode.IDLE:
            return Transition(False, "nothing to stop")
        self._end(Mode.IDLE, f"stopped by {cmd.source}")
        return Transition(True, f"stopped by {cmd.source}", end=True)

    def _pause_resume(self, cmd: Pause | Resume) -> Transition:
        if isinstance(cmd, Pause):
            if self.mode is not Mode.AUTO:
                return Transition(False, f"cannot pause in {self.mode.value}")
            self.mode = Mode.PAUSED
            return Transition(True, f"paused by {cmd.source}")
        if self.mode is not Mode.PAUSED:
            return Transition(False, f"cannot resume in {self.mode.value}")
        self.mode, self.resume_pending, self.cause = Mode.AUTO, True, None
        self.moved_by_hand = False
        return Transition(True, f"resumed by {cmd.source}")

    def _takeover_release(self, cmd: Takeover | Release, running: bool) -> Transition:
        if isinstance(cmd, Takeover):
            if self.mode is Mode.MANUAL:
                if self.manual_by == cmd.source:
                    return Transition(True, f"{cmd.source} already has manual control")
                return Transition(False, f"manual control is held by {self.manual_by}")
            self.mode, self.manual_by = Mode.MANUAL, cmd.source
            self.teleop, self.teleop_t = VelocityCommand.stop(), -math.inf
            return Transition(True, f"manual control: {cmd.source}")
        if self.mode is not Mode.MANUAL:
            return Transition(False, "not in manual mode")
        self.manual_by = None
        if running:
            self.mode, self.resume_pending, self.moved_by_hand, self.cause = Mode.AUTO, True, True, None
            return Transition(True, f"released by {cmd.source}: automation resumes")
        self.mode = Mode.IDLE
        return Transition(True, f"released by {cmd.source}")

    def _teleop(self, cmd: Teleop, now: float) -> Transition:
        if self.mode is not Mode.MANUAL:
            return Transition(False, "teleop ignored: not in manual mode (take over first)")
        if self.manual_by is not None and cmd.source != self.manual_by:
            return Transition(False, f"teleop ignored: manual control is held by {self.manual_by}")
        v = max(-self.max_linear, min(self.max_linear, cmd.v))
        w = max(-self.max_angular, min(self.max_angular, cmd.w))
        self.teleop, self.teleop_t = VelocityCommand(v, w), now
        return Transition(True, "teleop")

    def teleop_command(self, now: float, timeout: float) -> VelocityCommand:
        """The operator's command while it is fresh (the dead-man), else a stop."""
        return self.teleop if now - self.teleop_t <= timeout else VelocityCommand.stop()
