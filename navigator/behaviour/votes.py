"""Votes over a row's frames: O_F's turning direction (the first row's turn, the last row), and
the rows seen beside the rows followed (the row spacing; a row beyond the last one)."""

from __future__ import annotations

import numpy as np

from navigator.core.events import Event, OperatorWarning
from navigator.perception.spacing import masses_across, neighbour_masses, spacing_from_histogram


def opposite(side: str) -> str:
    return {"left": "right", "right": "left"}[side]


class TurnVote:
    """O_F's decision on each frame of one row with the row in view.

    The first row starts at a field edge (the paper's assumption): the side O_F names on enough
    frames, with the other side named on at most a quarter as many, is the first turn. Shadows
    and weeds make O_F fall short of the threshold on many edge frames, so "none" frames do not
    vote against it; in the middle of the field O_F names a side on almost no frame. A row is
    the last when enough of its frames see the field edge on the side of the next turn."""

    def __init__(self, min_frames: int, first_share: float, last_share: float) -> None:
        self.min_frames = min_frames
        self.first_share = first_share
        self.last_share = last_share
        self.votes = {"left": 0, "right": 0, "none": 0}
        self.frames = 0

    def add(self, turn: str) -> None:
        self.frames += 1
        self.votes[turn] = self.votes.get(turn, 0) + 1

    def first_turn(self) -> str | None:
        v, n = self.votes, max(1, self.frames)
        for side in ("left", "right"):
            if v.get(side, 0) >= max(self.min_frames, self.first_share * n) and v.get(opposite(side), 0) <= v.get(side, 0) / 4:
                return side
        return None

    def edge_frames(self, side: str) -> int:
        """Frames that saw the field edge on ``side`` (O_F said: turn the other way)."""
        return self.votes.get(opposite(side), 0)

    def edge_on(self, side: str) -> bool:
        return self.edge_frames(side) >= max(self.min_frames, self.last_share * max(1, self.frames))


class RowsBeside:
    """The lateral histograms of the rows seen beside the rows followed: summed over the field,
    they give the row spacing; summed over one row, they show a row beyond it, and where the
    next row lies: one spacing across, or beyond a bare strip (a tramline's unsown rows)."""

    def __init__(self, empty_share: float = 0.25, present_share: float = 0.3, faint_share: float = 0.1) -> None:
        self.field: np.ndarray | None = None
        self.row: np.ndarray | None = None
        self.empty_share = empty_share  # a line with less than this share of the central row's pixels holds no row
        self.present_share = present_share  # one with at least this share holds a row
        self.faint_share = faint_share  # in one frame, a row beyond a bare strip with this share is seen (faintly)
        self.strip_frames = {"left": 0, "right": 0}  # this row's frames that saw rows beyond a bare strip, by side
        self.strip_across: dict[str, list[int]] = {"left": [], "right": []}  # and how many spacings across

    def new_row(self) -> None:
        self.row = None
        self.strip_frames = {"left": 0, "right": 0}
        self.strip_across = {"left": [], "right": []}

    def add(self, hist: np.ndarray) -> None:
        self.field = hist if self.field is None else self.field + hist
        self.row = hist if self.row is None else self.row + hist
        spacing = self.spacing
        if spacing is None:
            return
        for side in ("left", "right"):
            k = self._strip_in_frame(hist, spacing, side)
            if k is not None:
                self.strip_frames[side] += 1
                self.strip_across[side].append(k)

    def _strip_in_frame(self, hist: np.ndarray, spacing: float, side: str) -> int | None:
        """Spacings across to a row seen (however faintly) beyond a bare line beside the row in one
        frame, or None. On real images the network marks the rows beyond a tramline only faintly:
        their sum over the row may stay under ``present_share`` while single frames show them."""
        central, across = masses_across(hist, spacing, side)
        if central <= 0 or len(across) < 2 or across[0] >= self.empty_share * central:
            return None
        for k, mass in enumerate(across[1:], start=2):
            if mass >= self.faint_share * central:
                return k
        return None

    def strip_beyond(self, side: str) -> tuple[int, int] | None:
        """(frames, spacings across) of the rows seen beyond a bare strip on ``side`` in this
        row, or None where no frame saw any."""
        n = self.strip_frames[side]
        if n == 0:
            return None
        return n, int(np.median(self.strip_across[side]))

    @property
    def spacing(self) -> float | None:
        """The row spacing seen beside the rows followed so far (m), or None."""
        return None if self.field is None else spacing_from_histogram(self.field)

    def next_row_across(self, side: str) -> int | None:
        """How many spacings across on ``side`` the nearest row seen beside this row lies (1, or
        2 or 3 beyond a bare strip), or None: none seen there (or the spacing is unknown)."""
        spacing = self.spacing
        if self.row is None or spacing is None:
            return None
        central, across = masses_across(self.row, spacing, side)
        if central <= 0:
            return None
        for k, mass in enumerate(across, start=1):
            if mass >= self.present_share * central:
                return k
            if mass >= self.empty_share * central:
                return None  # a row half seen, then nothing certain beyond: not a bare strip
        return None

    def rows_to_next(self, side: str) -> int:
        """Spacings to the next row on ``side`` for a switch: more than one only where this row
        saw an empty line beside it and a row beyond it (an unsown row), else one."""
        return self.next_row_across(side) or 1

    def share_beside(self, side: str) -> float | None:
        """This row's neighbour mass one spacing across on ``side`` as a share of the other
        side's (None: spacing unknown or nothing on the other side)."""
        m = self.masses(side)
        if m is None or m[1] <= 0:
            return None
        return m[0] / m[1]

    def masses(self, side: str) -> tuple[float, float] | None:
        """This row's neighbour mass on ``side`` and on the other side (None: spacing unknown)."""
        spacing = self.spacing
        if self.row is None or spacing is None:
            return None
        left, right = neighbour_masses(self.row, spacing)
        return (left, right) if side == "left" else (right, left)


def not_the_edge(side: str, vote: TurnVote, beside: RowsBeside, gappy_share: float) -> Event | None:
    """Why O_F's field edge on ``side`` is not believed, or None. Rows beyond a bare strip (a
    tramline's unsown row), or a row one spacing across seen over part of this row (a field's
    outermost row with most of its plants missing looks like the edge to O_F): the field goes
    on. Rather a pass along a verge's boundary, where a network marks one as a row, than a row
    of crop left undone."""
    n, edge = max(1, vote.frames), vote.edge_frames(side)
    said = f"O_F saw the field edge on the {side} on {edge}/{n} frames"
    k = beside.next_row_across(side)
    if k is not None and k >= 2:
        return Event(f"{said}, but a row {k} spacings across beyond a bare strip: not the last row")
    share = beside.share_beside(side)
    if share is not None and share >= gappy_share:
        spacing = beside.spacing
        return Event(
            f"{said}, but a row {spacing:.2f} m to the {side} was in view over part of this row ({share:.0%} as much as the row "
            f"on the {opposite(side)}): a row with gaps, not the field's edge: switching to it"
        )
    return None


def last_row_evidence(row_index: int, side: str, vote: TurnVote, beside: RowsBeside, warn_share: float) -> list[Event]:
    """Why O_F made this row the last, for the operator, and a warning when a row was seen
    beside it on the edge side over part of it (below the share that keeps the field going)."""
    n, edge = max(1, vote.frames), vote.edge_frames(side)
    out: list[Event] = [Event(f"row {row_index + 1} is the last: O_F saw the field edge on the {side} on {edge}/{n} frames")]
    masses = beside.masses(side)
    if masses is not None and masses[1] > 0 and masses[0] >= warn_share * masses[1]:
        spacing = beside.spacing
        out.append(
            OperatorWarning.of(
                f"a row {spacing:.2f} m to the {side} was in view over part of this row ({masses[0] / masses[1]:.0%} as much as "
                f"the row on the {opposite(side)}): if it is a row with gaps, give the number of rows to cover it (--rows)"
            )
        )
    return out
