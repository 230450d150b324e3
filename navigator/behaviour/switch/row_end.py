"""Where the row being left ends, along the row frame: as the camera saw it (the confirmed EOR,
refined by closer looks), never earlier than the headland line the earlier rows ended on
allows, and where the robot's front must be before it turns."""

from __future__ import annotations

from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchPlan


class RowEnd:
    def __init__(self, plan: SwitchPlan, config: RowSwitchConfig) -> None:
        self.plan, self.config = plan, config
        self.refined: float | None = None  # the median of the closer looks, while the row's end is in view

    @property
    def unchecked_margin(self) -> float:
        """How much further than the end seen B drives when no row has ended on this headland
        yet (the first row to end on each): its end cannot be checked against the headland line,
        so the error that check would allow is given to the headland, not to the last plants."""
        return self.config.headland_tolerance if self.plan.headland_end is None else 0.0

    @property
    def seen(self) -> float:
        """The row's end as the camera saw it: the confirmed EOR, or its closer looks."""
        return self.plan.eor_along if self.refined is None else self.refined

    @property
    def floor(self) -> float | None:
        """The earliest the row may end: rows end on a common headland line, so an end seen well
        short of where the earlier row on this headland ended is the camera missing the last
        plants (small, or lost among weeds), and turning there would run over them."""
        end = self.plan.headland_end
        return None if end is None else end - self.config.headland_tolerance

    @property
    def along(self) -> float:
        """Where the row ends, as the switch drives it."""
        floor = self.floor
        return self.seen if floor is None else max(self.seen, floor)

    @property
    def seen_short(self) -> bool:
        floor = self.floor
        return floor is not None and self.seen < floor

    @property
    def exit_along(self) -> float:
        """Where (along the row) C ends: the robot's front at the EOR (plus the margin of an
        unchecked end) or at the headland line where that lies further, then its length and the
        clearance."""
        c = self.config
        front = self.along + self.unchecked_margin
        if self.plan.headland_end is not None:
            front = max(front, self.plan.headland_end)
        return front - c.robot_length / 2 + c.robot_length + c.clearance

    def front_past_headland(self, along: float) -> bool:
        """Whether the robot's front (its centre at ``along``) has reached the headland line. A row
        that really ends short of it (its first seeds missing) is left there, but the turns that
        follow are made on the next row's line, and that row may reach the headland line: so the
        turns clear the line, not only this row's end."""
        end = self.plan.headland_end
        return end is None or along + self.config.robot_length / 2 >= end

    @property
    def expected_drop_along(self) -> float:
        """Where the robot centre is when the EOR leaves the bottom of the image."""
        return self.along - self.plan.bottom_view
