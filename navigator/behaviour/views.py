"""The row in a frame as behaviour trusts it, and the ground geometry of rows in the image."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from navigator.control.row_following import RowFollower
from navigator.core.geometry import (
    CameraIntrinsics,
    CameraMount,
    Line2D,
    RowPose,
    image_line_from_row_pose,
    row_pose_from_image_line,
    wrap_angle,
)
from navigator.perception.pipeline import Detection, RowCandidate
from navigator.perception.triangle_scan import RowLine


@dataclass(frozen=True)
class RowView:
    """The central row of one frame as the behaviour trusts it."""

    line: RowLine  # image pixels
    mask_line: RowLine | None  # the same in the mask's pixels
    eor_y: float | None  # EOR line, image pixels
    source: str  # "tsm" (this frame's TSM), "tracked" (searched near the last line) or "expected" (near the row line)
    width: int
    height: int

    @classmethod
    def of(cls, found: RowCandidate, source: str, det: Detection) -> RowView:
        """A row found near a line, once it passed as plausible: its own EOR looked for then."""
        return cls(found.line, found.mask_line, det.eor_of(found.mask_line), source, det.width, det.height)


class GroundView:
    """Rows in the image against the ground, for one camera (its intrinsics and mount)."""

    def __init__(self, intrinsics: CameraIntrinsics, mount: CameraMount) -> None:
        self.k = intrinsics
        self.mount = mount

    def row_pose(self, view: RowView) -> RowPose | None:
        """The robot against the row in view (None: its line does not reach the ground)."""
        return row_pose_from_image_line(self.k.scaled(view.width, view.height), self.mount, view.line.top_x, view.line.bottom_x)

    def tangent_line(self, view: RowView, tangent: RowPose) -> RowLine | None:
        """The image line (the view's pixels) of a straight row with the robot at ``tangent``
        against it: where the robot is against a bending row's tangent at the robot."""
        k = self.k.scaled(view.width, view.height)
        ends = image_line_from_row_pose(k, self.mount, tangent.heading_error, tangent.lateral_offset)
        return None if ends is None else replace(view.line, top_x=ends[0], bottom_x=ends[1])

    def eor_distance(self, view: RowView) -> float | None:
        """Metres ahead of the robot centre to the row's end in view."""
        if view.eor_y is None:
            return None
        g = self.mount.ground_point(self.k.scaled(view.width, view.height), view.line.x_at(view.eor_y), view.eor_y)
        return None if g is None else g[0]

    def bottom_view(self) -> float:
        """Metres from the robot centre to the ground at the middle of the image's bottom edge."""
        k = self.k
        bottom = self.mount.ground_point(k, (k.width - 1) / 2, k.height - 1)
        return bottom[0] if bottom else 1.0

    def expected_mask_line(self, pose, line: Line2D, det: Detection) -> tuple[float, float] | None:
        """Where a row on ``line`` appears in the mask seen from ``pose``: (x at the top, x at the bottom)."""
        mw, mh = det.mask_size
        return image_line_from_row_pose(self.k.scaled(mw, mh), self.mount, wrap_angle(pose.yaw - line.heading), line.lateral(pose))


def tsm_or_tracked(follower: RowFollower, det: Detection | None) -> RowView | None:
    """This frame's row if it is plausibly the row being followed: TSM's line, or when TSM
    jumped to a neighbour, the best line near the tracked one (with its own EOR)."""
    if det is None:
        return None
    if follower.plausible(det.line):
        return RowView(det.line, det.mask_line, det.eor_y, "tsm", det.width, det.height)
    if not follower.tracking or det.mask is None or follower.last_line is None:
        return None
    prior = det.to_mask(follower.last_line)
    found = det.row_near(prior.top_x, prior.bottom_x)
    if found is None or not follower.plausible(found.line):
        return None
    return RowView.of(found, "tracked", det)


def on_expected_line(follower: RowFollower, ground: GroundView, pose, det: Detection | None, line: Line2D | None) -> RowView | None:
    """The row searched in the mask near where the row line being followed should appear: for
    frames where TSM found nothing or chose a neighbour (a sparse row beside a dense one, a
    row's start in a gap), the row on the line is taken if the mask shows it."""
    if det is None or det.mask is None or line is None:
        return None
    expected = ground.expected_mask_line(pose, line, det)
    if expected is None:
        return None
    found = det.row_near(*expected)
    if found is None or not follower.plausible(found.line):
        return None
    return RowView.of(found, "expected", det)


def reentry_in_odometry(ground: GroundView, pose, frame, det: Detection | None, view: RowView | None, side: str):
    """The next row's re-entry point R of this frame in the odometry frame and its image pixel,
    or (None, None)."""
    if frame is None or det is None or det.mask is None or view is None or view.mask_line is None or view.eor_y is None:
        return None, None
    r = det.reentry(view.mask_line, view.eor_y, side, frame.depth, frame.intrinsics)
    if not r.found or r.point_3d is None:
        return None, None
    fx, fy, _ = ground.mount.to_robot(r.point_3d)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return (pose.x + c * fx - s * fy, pose.y + s * fx + c * fy), det.point_to_image(r.x, r.y)
