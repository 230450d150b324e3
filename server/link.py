"""What a viewer on a field link (a phone on the robot's Wi-Fi, a tablet on a mobile link) is
sent: the camera frame at the quality and size its page asks for, and the state as what changed
since the state it last took. Pure helpers; the routes in ``server.routes.state`` use them."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

QUALITY_RANGE = (10, 95)  # JPEG quality a viewer may ask for
MIN_WIDTH = 80  # px: narrower is no picture
MAX_VARIANTS = 12  # variants made of one frame at most (the dashboard's levels are 8)


@dataclass
class CameraVariants:
    """The newest annotated frame re-encoded per (quality, width) asked for, each variant made
    once per frame and shared by every viewer that asks for it (the navigator's JPEG is the
    source; a variant at least as large as it is the source itself)."""

    seq: int = -1
    source: bytes | None = None
    made: dict[tuple[int, int], bytes] = field(default_factory=dict)
    _image: np.ndarray | None = None

    def get(self, seq: int, jpeg: bytes, quality: int | None, width: int | None) -> bytes:
        if seq != self.seq or jpeg is not self.source:
            self.seq, self.source, self.made, self._image = seq, jpeg, {}, None
        if quality is None and width is None:
            return jpeg
        q = int(np.clip(quality if quality is not None else 75, *QUALITY_RANGE))
        key = (q, int(width or 0))
        if key not in self.made:
            if len(self.made) >= MAX_VARIANTS:  # viewers asking for ever other sizes: no more encoding this frame
                return jpeg
            self.made[key] = self._encode(q, width)
        return self.made[key]

    def _encode(self, quality: int, width: int | None) -> bytes:
        if self._image is None:
            self._image = cv2.imdecode(np.frombuffer(self.source or b"", np.uint8), cv2.IMREAD_COLOR)
        img = self._image
        if img is None:  # not a JPEG this module can read: the source as it is
            return self.source or b""
        h, w = img.shape[:2]
        if width is not None and MIN_WIDTH <= width < w:
            img = cv2.resize(img, (int(width), max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
        out = buf.tobytes() if ok else (self.source or b"")
        return out if len(out) < len(self.source or b"") else (self.source or b"")


class ViewerFrames:
    """Which frame each pulling viewer was given last, so that two requests in flight from one
    page (hiding the link's round trip) get two different frames, not the same one twice."""

    def __init__(self, keep: int = 64) -> None:
        self.keep = keep
        self.last: dict[str, int] = {}

    def after(self, viewer: str | None, asked: int) -> int:
        """The newest frame this request must be newer than."""
        return max(asked, self.last.get(viewer, -1)) if viewer else asked

    def gave(self, viewer: str | None, seq: int) -> None:
        if not viewer:
            return
        self.last.pop(viewer, None)
        self.last[viewer] = seq
        while len(self.last) > self.keep:  # the oldest viewers first (dicts keep insertion order)
            self.last.pop(next(iter(self.last)))


class StateDiff:
    """The state as what changed since the last one sent to this viewer: the first message is
    whole, later ones carry ``delta`` (the top-level keys whose value changed) and ``gone`` (the
    keys no longer there), with ``seq`` and ``server_time`` always. The page merges them into its
    copy. On a link of 1 Mbit/s the whole state at 10 Hz is a sixth of it."""

    ALWAYS = ("seq", "server_time")

    def __init__(self) -> None:
        self.last: dict | None = None

    def message(self, state: dict) -> dict:
        prev, self.last = self.last, state
        if prev is None:
            return state
        delta = {k: v for k, v in state.items() if k in self.ALWAYS or prev.get(k, _MISSING) != v}
        gone = [k for k in prev if k not in state]
        return {"delta": delta, "gone": gone}


_MISSING = object()
