"""What a viewer on a field link is sent (``server.link``): camera variants made once per frame,
one page's pulls given different frames, and the state as what changed."""

from __future__ import annotations

import cv2
import numpy as np

from server.link import MAX_VARIANTS, CameraVariants, StateDiff, ViewerFrames


def _jpeg(w: int = 640, h: int = 480, quality: int = 90) -> bytes:
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.integers(0, 255, (h, w, 3), dtype=np.uint8), (9, 9), 3)
    return cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])[1].tobytes()


def test_a_variant_is_made_once_per_frame_and_is_never_larger_than_the_frame():
    src, v = _jpeg(), CameraVariants()
    assert v.get(1, src, None, None) is src  # nothing asked: the frame as sent
    small = v.get(1, src, 40, 160)
    assert cv2.imdecode(np.frombuffer(small, np.uint8), cv2.IMREAD_COLOR).shape[:2] == (120, 160)
    assert len(small) < len(src) and v.get(1, src, 40, 160) is small  # shared by every viewer asking for it
    assert v.get(1, src, 95, 4000) is src  # a "variant" larger than the frame is the frame
    nxt = _jpeg(quality=80)
    assert v.get(2, nxt, 40, 160) is not small  # a new frame: new variants
    assert CameraVariants().get(3, b"not a jpeg", 40, 160) == b"not a jpeg"
    many = CameraVariants()
    made = [many.get(4, nxt, 30, 100 + 4 * i) for i in range(MAX_VARIANTS + 3)]
    assert len(many.made) == MAX_VARIANTS and made[-1] is nxt  # no encoding without end for one frame


def test_one_pages_pulls_get_different_frames_and_old_viewers_are_forgotten():
    f = ViewerFrames(keep=2)
    assert f.after("a", -1) == -1
    f.gave("a", 7)
    assert f.after("a", 5) == 7 and f.after("a", 9) == 9 and f.after(None, 5) == 5
    f.gave("b", 8)
    f.gave("c", 9)
    assert f.after("a", -1) == -1 and f.after("c", -1) == 9  # "a" was the oldest


def test_the_state_after_the_first_is_what_changed():
    d = StateDiff()
    first = {"seq": 1, "server_time": 1.0, "mode": "auto", "pose": {"x": 0.0}, "alerts": []}
    assert d.message(first) is first
    msg = d.message({"seq": 2, "server_time": 1.1, "mode": "auto", "pose": {"x": 0.1}, "alerts": []})
    assert msg == {"delta": {"seq": 2, "server_time": 1.1, "pose": {"x": 0.1}}, "gone": []}
    msg = d.message({"seq": 3, "server_time": 1.2, "mode": "paused", "pose": {"x": 0.1}})
    assert msg == {"delta": {"seq": 3, "server_time": 1.2, "mode": "paused"}, "gone": ["alerts"]}
