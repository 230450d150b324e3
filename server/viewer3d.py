"""The viser 3D view: the field (rows, plants, headlands), the robot with its camera frustum,
the driven trajectory and the planned switching path, updated live from the states."""

from __future__ import annotations

import math
import time

import numpy as np


def _segments(polyline: np.ndarray) -> np.ndarray:
    """(N,3) polyline -> (N-1,2,3) segments for viser."""
    return np.stack([polyline[:-1], polyline[1:]], axis=1)


def planned_path(field, state) -> np.ndarray | None:
    """The switching manoeuvre still ahead, in world coordinates (simulation: from the true
    pose and the field's rows), while the robot is switching rows or near the end of one."""
    if state is None or state.pose_true is None or state.direction is None:
        return None
    if state.behaviour != "row_switching" and (state.perception.eor_distance_m is None):
        return None
    p = state.pose_true
    forward = math.cos(p.yaw) >= 0
    i = int(field.nearest_row(p.x, p.y))
    x0, x1 = field.row_extent(i)
    x_end = x1 if forward else x0
    s = 1.0 if forward else -1.0
    left_up = forward
    j = i + (1 if (state.direction == "left") == left_up else -1)
    if not (0 <= j < field.rows):
        return None
    xc = x_end + s * (0.263 + 0.526 + 0.5)
    y_i, y_j = float(field.row_y(i, x_end)), float(field.row_y(j, x_end))
    pts = [(p.x, p.y), (xc, y_i), (xc, y_j), (x_end - s * 1.0, y_j)]
    if state.fsm_state in ("D", "E", "F", "G"):
        pts = [(p.x, p.y)] + pts[2:]
    if state.fsm_state == "G":
        pts = [(p.x, p.y), pts[-1]]
    return np.array([(x, y, 0.02) for x, y in pts])


class FieldScene:
    def __init__(self, field, host: str = "127.0.0.1", port: int = 8081) -> None:
        import viser

        self.field = field
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        sc = self.server.scene
        c = field.config
        sc.set_up_direction("+z")
        rows = []
        for i in range(field.rows):
            a, b = field.row_extent(i)
            xs = np.linspace(a, b, max(2, int((b - a) / 0.25) + 1))
            rows.append(_segments(np.stack([xs, field.row_y(i, xs), np.zeros_like(xs)], axis=1)))
        sc.add_line_segments("/field/rows", np.concatenate(rows), colors=(90, 180, 90), thickness=0.01)
        plants = field.plant_positions()
        sc.add_point_cloud("/field/plants", np.c_[plants, np.full(len(plants), 0.04)], colors=(40, 140, 40), point_size=0.05)
        y0 = float(field.row_y(0, 0.0)) - c.verge - c.row_spacing / 2
        y1 = float(field.row_y(field.rows - 1, 0.0)) + c.verge + c.row_spacing / 2
        xa, xb = -c.headland, c.row_length + c.headland
        outline = np.array([[xa, y0, 0], [xb, y0, 0], [xb, y1, 0], [xa, y1, 0], [xa, y0, 0]], float)
        sc.add_line_segments("/field/outline", _segments(outline), colors=(150, 120, 80), thickness=0.02)
        sc.add_line_segments(
            "/field/headland_lines",
            np.array([[[0, y0, 0], [0, y1, 0]], [[c.row_length, y0, 0], [c.row_length, y1, 0]]], float),
            colors=(190, 160, 110),
            thickness=0.01,
        )
        self.robot = sc.add_box("/robot", color=(230, 120, 30), dimensions=(0.526, 0.507, 0.3), position=(0, 0, 0.15))
        self.frustum = sc.add_camera_frustum("/robot/camera", fov=math.radians(42), aspect=4 / 3, scale=0.25, color=(30, 30, 30))
        self._track_handle = None
        self._path_handle = None
        self._last_track = 0.0

    def update(self, snap) -> None:
        st = snap.state
        if st is None:
            return
        p = st.pose_true or st.pose
        half = p.yaw / 2
        wxyz = (math.cos(half), 0.0, 0.0, math.sin(half))
        self.robot.position = (p.x, p.y, 0.15)
        self.robot.wxyz = wxyz
        # camera: 0.28 m ahead, 0.75 m up, pitched 17° down; viser frustums look along +z
        self.frustum.position = (0.28, 0.0, 0.6)  # relative to the box's centre, 0.15 m up
        self.frustum.wxyz = _camera_wxyz(math.radians(17.0))
        now = time.monotonic()
        if now - self._last_track > 0.5 and len(snap.history) >= 2:
            self._last_track = now
            h = np.array([(x, y, 0.03) for _, x, y in snap.history[-4000:]], float)
            if self._track_handle is not None:
                self._track_handle.remove()
            self._track_handle = self.server.scene.add_line_segments("/trajectory", _segments(h), colors=(220, 50, 50), thickness=0.02)
            path = planned_path(self.field, st)
            if self._path_handle is not None:
                self._path_handle.remove()
                self._path_handle = None
            if path is not None and len(path) >= 2:
                self._path_handle = self.server.scene.add_line_segments("/planned", _segments(path), colors=(60, 120, 255), thickness=0.02)

    def stop(self) -> None:
        self.server.stop()


def _camera_wxyz(pitch: float) -> tuple[float, float, float, float]:
    """Quaternion turning the frustum's +z (view) axis to the robot's +x, pitched down, in the
    robot box's frame (camera x right = robot -y, camera y down)."""
    # rotation matrix columns: camera axes in robot frame
    z = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    x = np.array([0.0, -1.0, 0.0])
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w < 1e-6:
        return (0.0, 1.0, 0.0, 0.0)
    return (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
