"""Typed events of a run: what happened, for code to act on by type and for people to read.

Every event carries its text for people (the dashboard's event line, the recordings' log,
the trial's report); code decides by the event's type, never by its text.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Event:
    """Something that happened, told to the operator."""

    text: str

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class OperatorWarning(Event):
    """Something the operator should act on (kept on screen until the next run): ``message``
    says what, ``text`` is it as the event log shows it (``warning: ...``)."""

    message: str = ""
    severity: str = "warning"  # navigator.core.messages.Severity

    @classmethod
    def of(cls, message: str, severity: str = "warning") -> OperatorWarning:
        return cls(f"{severity}: {message}", message, severity)


@dataclass(frozen=True)
class ReentryDoubt(Event):
    """In re-entry, the row in view is not where the next row was expected (the switch drives on towards it)."""


@dataclass(frozen=True)
class RowDone(Event):
    row_index: int  # 0-based row just covered


@dataclass(frozen=True)
class FieldComplete(Event):
    """The last row is covered: the automation ends."""


@dataclass(frozen=True)
class Failure(Event):
    """The automation cannot go on; ``text`` is the cause."""


def info(text: str) -> Event:
    return Event(text)


@dataclass(frozen=True)
class JobNotice(Event):
    """The job and what the robot sees disagree, and the job is followed (a notice for the record)."""
