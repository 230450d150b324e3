"""Supervision of the row switches: plans each one from what the rows taught, gathers from each
frame what the switch's state needs (``SwitchNeeds``) and feeds it to the state machine, and
learns from each switch for the next. The arbiter hands it the frame and takes the command;
it never names a switch state."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from navigator.behaviour.row_line import RowOffset, offset_from_line
from navigator.behaviour.switch.machine import RowSwitcher
from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchInput, SwitchOutput, SwitchPlan
from navigator.behaviour.views import GroundView, RowView, reentry_in_odometry, tsm_or_tracked
from navigator.control.row_following import RowFollower
from navigator.core.events import Event, ReentryDoubt
from navigator.core.geometry import Line2D, RowPose
from navigator.core.messages import RowSwitchState
from navigator.robot.protocols import wrap_angle


@dataclass(frozen=True)
class SwitchResult:
    """One step of a switch; ``ended`` holds the switcher once it is done or failed."""

    output: SwitchOutput
    entered_g: bool
    ended: RowSwitcher | None = None


@dataclass(frozen=True)
class SwitchStep:
    """A switch's step with what it saw: the row it trusted, R's pixel, the similarity and the
    distance to the row's end (for the status), and the events of the gathering."""

    result: SwitchResult
    view: RowView | None
    reentry_px: tuple[float, float] | None
    similarity: float | None
    eor_distance: float | None
    events: list[Event]


class Senses:
    """What the switch supervisor looks with: the ground under the camera, the row follower
    (its tracked line and steering) and the similarity to the reference image."""

    def __init__(self, ground: GroundView, follower: RowFollower, similarity, exit_speed: float, bend_line=None, remembered=None) -> None:
        self.ground, self.follower, self.similarity, self.exit_speed = ground, follower, similarity, exit_speed
        self.bend_line = bend_line  # (pose, det, view) -> the line to steer on in a bending row, or None (``RowFollowing``)
        self.remembered = remembered  # (pose, v) -> the drive along a bending row's remembered stretch, or None


class SwitchSupervisor:
    """The current row switch (if any) and what earlier ones measured: the crossing scale of
    the wheels on the headland (true metres over odometry metres, from where the next row was
    seen in G), and each switch's d_r."""

    def __init__(self, config: RowSwitchConfig, reentry_gate: float, heading_gate_deg: float, senses: Senses | None = None) -> None:
        self.config = config
        self.senses = senses
        self.reentry_gate = reentry_gate
        self.heading_gate = math.radians(heading_gate_deg)
        self.switcher: RowSwitcher | None = None
        self.switches: list[RowSwitcher] = []
        self.cross_scales: list[float] = []
        self._eor_along: list[float] = []  # this switch's looks at the row's end from inside it
        self._shortfall: list[float] = []  # where the next row was seen from the headland, across
        self._ends: list[tuple[float, float, float]] = []  # where earlier rows ended: x, y and row heading (odometry frame)
        self._gate_reported = False

    @property
    def active(self) -> bool:
        return self.switcher is not None

    def fallback_dr(self, spacing: float | None) -> float | None:
        """d_r from earlier switches, for when no re-entry point is found; a switch that took the
        row beyond a gap (before the spacing was known) must not teach the rest."""
        prior = [s.d_r for s in self.switches if s.d_r is not None and s.state is RowSwitchState.DONE]
        if spacing is not None:
            prior = [d for d in prior if abs(d - spacing) <= self.config.dr_spacing_tolerance * spacing]
        return float(np.median(prior)) if prior else None

    def cross_scale(self) -> float:
        return float(np.clip(np.median(self.cross_scales), 0.8, 1.3)) if self.cross_scales else 1.0

    def headland_end(self, plan: SwitchPlan) -> float | None:
        """Where the nearest earlier row that ended on this row's headland (the last one driven the
        same way) ended, projected on this row: its along-row coordinate (None: none yet)."""
        for x, y, heading in reversed(self._ends):
            if math.cos(wrap_angle(heading - plan.row_heading)) > 0.9:
                return plan.row_line.along((x, y))
        return None

    def begin(self, plan: SwitchPlan) -> RowSwitcher:
        self.switcher = RowSwitcher(replace(plan, headland_end=self.headland_end(plan)), self.config)
        self._eor_along = []
        self._gate_reported = False
        return self.switcher

    def reentry_offset(self, pose, seen: RowPose | None) -> RowOffset | None:
        """In G, how far the row in view lies from the next row's line (None: not in G)."""
        sw = self.switcher
        if sw is None or sw.state is not RowSwitchState.G_REENTER or sw.target_line is None:
            return None
        return offset_from_line(pose, sw.target_line, seen)

    def passes_reentry_gate(self, off: RowOffset | None) -> tuple[bool, Event | None]:
        """Only the next row may pull the robot in during G: not a neighbour seen across a gap in
        it, nor a line slanted across the rows (TSM joining a neighbour to the row's first
        plants). Whether the row in view passes, and an event the first time one does not."""
        sw = self.switcher
        if off is None or off.across is None or sw is None or sw.d_r is None:
            return True, None
        if not (abs(off.across) > self.reentry_gate * sw.d_r or abs(off.turned) > self.heading_gate):
            return True, None
        if self._gate_reported:
            return False, None
        self._gate_reported = True
        deg = math.degrees(off.turned)
        return False, ReentryDoubt(
            f"re-entry: the row in view is {off.across:+.2f} m, {deg:+.0f} deg off the next row: driving on towards it"
        )

    def look_at_end(self, eor_along: float) -> None:
        """A look at the row's end from inside it (A, B): the nearer, the more precise."""
        assert self.switcher is not None
        self._eor_along.append(eor_along)
        if len(self._eor_along) >= 3:
            self.switcher.refine_eor(float(np.median(self._eor_along[-5:])))

    def wants_shortfall(self) -> bool:
        sw = self.switcher
        return sw is not None and sw.state is RowSwitchState.G_REENTER and len(self._shortfall) < 5

    def look_at_next_row(self, seen: RowPose) -> None:
        """Where the next row is, seen from the headland: how far short of it (or past it) E ended."""
        assert self.switcher is not None
        self._shortfall.append(self.switcher.sign * seen.lateral_offset)

    def step_frame(self, dt: float, pose, frame, det, view: RowView | None, row_start: tuple[float, float] | None) -> SwitchStep:
        """One step of the switch on this frame: what its state needs gathered (the row in view,
        gated in re-entry; the follower's steering; R; the similarity; looks at the row's end and
        at the next row), then the machine's step."""
        sw, sn = self.switcher, self.senses
        assert sw is not None and sn is not None
        needs, events = sw.needs, []
        if view is None:
            view = tsm_or_tracked(sn.follower, det)
        if view is not None and needs.next_row:
            passes, note = self.passes_reentry_gate(self.reentry_offset(pose, sn.ground.row_pose(view)))
            if note is not None:
                events.append(note)
            view = view if passes else None
        steer = remembered = None
        # on the row being left (A, B) a bending row is steered on its tangent as inside it, and out of view on its remembered stretch
        on_row = sw.state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW)
        if needs.steer and det is not None and dt > 0:
            bent = sn.bend_line(pose, det, view, in_row=False) if on_row and view is not None and sn.bend_line is not None else None
            fo = sn.follower.update(view.line if view else None, dt, sn.exit_speed, bent)
            steer = fo.cmd.angular if fo.status == "tracking" else None
        if steer is None and on_row and dt > 0 and sn.remembered is not None:
            held = sn.remembered(pose, sn.exit_speed)
            remembered = held.angular if held is not None else None
        reentry = px = None
        if needs.reentry:
            reentry, px = reentry_in_odometry(sn.ground, pose, frame, det, view, sw.plan.side)
        sim = None
        if needs.similarity and frame is not None:
            sim = float(sn.similarity.score(frame.rgb).score)
        eor_distance = None
        if needs.row_end and view is not None:
            eor_distance = sn.ground.eor_distance(view)
            if eor_distance is not None and row_start is not None:
                self.look_at_end(Line2D(sw.plan.row_heading, row_start).along(pose) + eor_distance)
        if view is not None and self.wants_shortfall():
            seen = sn.ground.row_pose(view)
            if seen is not None:
                self.look_at_next_row(seen)
        result = self.step(SwitchInput(dt, pose, view is not None, steer, reentry, sim, remembered))
        return SwitchStep(result, view, px, sim, eor_distance, events)

    def step(self, inp: SwitchInput) -> SwitchResult:
        sw = self.switcher
        assert sw is not None
        before = sw.state
        out = sw.step(inp)
        entered_g = sw.state is RowSwitchState.G_REENTER and before is not RowSwitchState.G_REENTER
        if sw.active:
            return SwitchResult(out, entered_g)
        self.switches.append(sw)
        self.switcher = None
        if sw.state is RowSwitchState.DONE:
            self._learn_crossing(sw)
            self._ends.append((*sw.row_line.at(sw.eor_along), sw.plan.row_heading))
        return SwitchResult(out, entered_g, sw)

    def _learn_crossing(self, sw: RowSwitcher) -> None:
        if self._shortfall and sw.d_r is not None and not sw.plan.finish:
            target = sw.d_r * sw.plan.cross_scale
            achieved = target - float(np.median(self._shortfall))
            if achieved > 0.1:
                self.cross_scales.append(target / achieved)  # odometry metres per true metre crossed
        self._shortfall = []
