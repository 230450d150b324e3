"""Gaps in a row: with no row in view the robot drives on along the row line, slowly, as long
as the gap may still be one; rows beside it that go on show it is still inside the field."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GapVerdict:
    started: bool  # this step began the gap
    since: float  # along-row coordinate from which the gap counts
    driven: float  # m driven along the row since the row was last in view
    within_reach: bool  # the gap may still be a gap: drive on


class GapWatch:
    """Where the row was last in view, and where a row beside it was last seen in the gap."""

    def __init__(self, gap_travel: float) -> None:
        self.gap_travel = gap_travel
        self.since: float | None = None
        self.neighbour_along: float | None = None
        self.neighbour_seen = False

    def reset(self) -> None:
        self.since = self.neighbour_along = None

    @property
    def open(self) -> bool:
        return self.since is not None

    def new_frame(self) -> None:
        self.neighbour_seen = False

    def saw_neighbour(self) -> None:
        """A row parallel to this one, beside it, is in view: still inside the field."""
        self.neighbour_seen = True

    def update(self, along: float, row_length: float | None) -> GapVerdict:
        """No row in view at ``along``: how far the gap reaches. The rows beside this one going
        on make it a gap in this row, however long, not the field's end."""
        started = self.since is None
        if started:
            self.since = along
        assert self.since is not None
        if self.neighbour_seen:
            self.neighbour_along = along
        since = self.since if self.neighbour_along is None else max(self.since, self.neighbour_along)
        reach = self.gap_travel if row_length is None else max(self.gap_travel, row_length + 1.0 - since)
        return GapVerdict(started, self.since, along - self.since, along - since <= reach)

    def close(self, along: float) -> float | None:
        """The row is in view again: the length of the gap just driven through (None: no gap)."""
        driven = None if self.since is None else along - self.since
        self.reset()
        return driven
