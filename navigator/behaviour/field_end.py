"""Where the field ends and which way it first turns: the operator's job against O_F.

With a row count the field ends after that many rows, and O_F checks: its field edge before
the count, or none at the count, is a question for the operator at that headland (continue, or
end the field), never a silent choice. Without a count O_F decides as before, except where rows
were seen beyond a bare strip on the edge's side in that row (a tramline on real images, where
the network marks the rows beyond it only faintly): that edge is a question too, not the end.
A first turn given overrides O_F's, and their disagreement is a notice.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from navigator.behaviour.votes import RowsBeside, TurnVote, last_row_evidence, not_the_edge, opposite
from navigator.core.events import Event, JobNotice
from navigator.core.messages import Choice


@dataclass(frozen=True)
class HeadlandQuestion:
    """What the run asks its operator at a row's end (a takeover request with two answers)."""

    cause: str  # in words, e.g. "O_F sees a field edge after 7 of 20 rows"
    kind: str  # "edge_early", "no_edge" (the count and O_F disagree) or "strip" (an edge beside rows beyond a strip)
    side: str
    across: int = 1  # spacings to the next row, should the field go on


@dataclass(frozen=True)
class RowEndCall:
    """The row's end decided: the last row or not, how far across the next row lies, what to tell."""

    finish: bool
    rows_across: int
    events: list[Event] = field(default_factory=list)
    question: HeadlandQuestion | None = None


def crossing(side: str, across: int) -> Event:
    return Event(f"no row beside this one on the {side}, a row {across} spacings across: an unsown row (tramline) to cross")


class FieldEnds:
    """The job's rules at each row's end (its config is the ``FieldNavigationConfig``): who
    decides the first turn and the last row, and what the operator is asked."""

    def __init__(self, config) -> None:
        self.config = config
        self.rows: int | None = config.rows
        self.first_index = config.start_row - 1  # 0-based row the run starts at
        self.first_side: str | None = None if config.initial_turn == "auto" else config.initial_turn
        self.first_turn_by: str | None = "job" if self.first_side else None
        self.last_row_by: str | None = None

    def side_for_row(self, row_index: int) -> str | None:
        if self.first_side is None:
            return None
        return self.first_side if row_index % 2 == 0 else opposite(self.first_side)

    def first_turn(self, row_index: int, vote: TurnVote) -> tuple[list[Event], str | None]:
        """At the first row's end: O_F's first turn where none was given (or why it cannot be
        had), and the notice where the given one is not O_F's. Returns (events, failure)."""
        seen, v = vote.first_turn(), vote.votes
        if self.first_side is None:
            if seen is None:
                return [], (
                    f"turn direction unknown: O_F saw no field edge in the first row (left {v.get('left', 0)}, "
                    f"right {v.get('right', 0)}, none {v.get('none', 0)} frames); give the direction"
                )
            self.first_side, self.first_turn_by = seen, "o_f"
            return [Event(f"initial turn {seen} (O_F, {v[seen]}/{vote.frames} frames)")], None
        if row_index == 0 and seen is not None and seen != self.first_side:
            told, n = self.first_side, f"{v[seen]}/{vote.frames}"
            edge = f"the field edge on the {opposite(seen)} on {n} frames of row 1"
            return [JobNotice(f"the first turn is {told}, as the job says; O_F would turn {seen} ({edge})")], None
        return [], None

    def call(self, row_index: int, side: str, vote: TurnVote, beside: RowsBeside) -> RowEndCall:
        """This row's end: the last row (by the count, or by O_F), or a question for the operator."""
        c, idx = self.config, row_index
        edge = idx > 0 and vote.edge_on(side)
        vetoed = not_the_edge(side, vote, beside, c.gappy_row_share) if edge else None
        o_f_end = edge and vetoed is None
        events: list[Event] = []
        question = None
        if self.rows is not None:
            finish = idx >= self.rows - 1
            if not finish and o_f_end:
                question = HeadlandQuestion(f"O_F sees a field edge after {idx + 1} of {self.rows} rows", "edge_early", side)
            elif finish and not o_f_end and idx > 0:  # O_F checks no first row as the last: its edge is behind the turn
                question = HeadlandQuestion(f"O_F sees no field edge after {idx + 1} of {self.rows} rows", "no_edge", side)
        else:
            finish = o_f_end
            if finish:
                events.extend(last_row_evidence(idx, side, vote, beside, c.beyond_last_share))
                strip = beside.strip_beyond(side)
                if strip is not None and strip[0] >= c.strip_min_frames:
                    n, k = strip
                    question = HeadlandQuestion(
                        f"O_F sees a field edge on the {side} after row {idx + 1}, but rows were seen beyond a bare strip "
                        f"there ({k} spacings across) on {n}/{vote.frames} frames of this row: a tramline?",
                        "strip",
                        side,
                        max(2, k),
                    )
        rows_across = 1 if finish else beside.rows_to_next(side)
        if not finish and edge and vetoed is not None and self.rows is None:
            events.append(vetoed)
        elif rows_across > 1:
            events.append(crossing(side, rows_across))
        if question is None and finish:
            self.last_row_by = "count" if self.rows is not None else "o_f"
        return RowEndCall(finish, rows_across, events, question)

    def answer(self, q: HeadlandQuestion, choice: Choice, row_index: int, beside: RowsBeside) -> RowEndCall:
        """The operator's answer to ``q``: the field ends here, or goes on to the next row."""
        who = "the operator's choice"
        if choice is Choice.END:
            self.last_row_by = "operator"
            return RowEndCall(True, 1, [Event(f"the field ends after row {row_index + 1}: {who} ({q.cause})")])
        if q.kind == "no_edge":
            self.rows = row_index + 2  # the field has more rows than the job said: asked again at the next row's end
        across = q.across if q.kind == "strip" else beside.rows_to_next(q.side)
        events = [Event(f"the field goes on after row {row_index + 1}: {who} ({q.cause})")]
        if across > 1:
            events.append(crossing(q.side, across))
        return RowEndCall(False, across, events)
