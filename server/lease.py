"""Manual control as a lease: ``takeover`` issues a server-made id, and only a request that
presents it (``X-Lease``) may teleop or release. A name in ``X-Operator`` is what the events
show, never what grants control. The e-stop needs no lease."""

from __future__ import annotations

import hmac
import secrets
from dataclasses import dataclass


@dataclass(frozen=True)
class Lease:
    id: str
    holder: str  # the operator's name, for people
    issued_seq: int = 0  # the supervisor's state count when issued: a later state not in manual ends it


class ManualLease:
    def __init__(self) -> None:
        self.current: Lease | None = None

    def issue(self, holder: str, seq: int = 0) -> Lease:
        self.current = Lease(secrets.token_urlsafe(18), holder, seq)
        return self.current

    def held_by(self, lease_id: str | None) -> bool:
        c = self.current
        return c is not None and lease_id is not None and hmac.compare_digest(c.id.encode(), lease_id.encode())

    def clear(self) -> None:
        self.current = None


class TeleopDeadman:
    """The supervisor's own dead-man for manual control: teleop commands silent for the
    navigator's teleop time while in manual mode fire it once (zero velocity from outside the
    navigator), until the next teleop command."""

    def __init__(self) -> None:
        self.last: float | None = None  # monotonic time of the last teleop forwarded

    def teleop(self, now: float) -> None:
        self.last = now

    def fires(self, now: float, manual: bool, timeout: float) -> bool:
        if self.last is not None and manual and now - self.last > timeout:
            self.last = None
            return True
        return False
