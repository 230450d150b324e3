"""The viser 3D view: the field (rows, plants, headlands), the robot with its camera frustum,
the driven trajectory and the switch's planned path, updated live from the states. It draws
what it is sent: the robot's footprint and camera mount come with the navigator's hello, the
planned path with each state."""

from __future__ import annotations

import math
import time

import numpy as np


def _segments(polyline: np.ndarray) -> np.ndarray:
    """(N,3) polyline -> (N-1,2,3) segments for viser."""
    return np.stack([polyline[:-1], polyline[1:]], axis=1)


def planned_path(state) -> np.ndarray | None:
    """The switch still ahead as the navigator planned it (the state carries it)."""
    if state is None or not state.planned_path or len(state.planned_path) < 2:
        return None
    return np.array([(x, y, 0.02) for x, y in state.planned_path])


class FieldScene:
    def __init__(self, field, host: str = "127.0.0.1", port: int = 8081, robot: dict | None = None) -> None:
        import viser

        from navigator.core.geometry import CameraMount
        from navigator.robot.body import HEXMAN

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
        robot = robot or {}
        length, width = robot.get("length", HEXMAN.length), robot.get("width", HEXMAN.width)
        self.mount = CameraMount(**robot["camera_mount"]) if robot.get("camera_mount") else CameraMount()
        self.robot = sc.add_box("/robot", color=(230, 120, 30), dimensions=(length, width, 0.3), position=(0, 0, 0.15))
        vfov, aspect = robot.get("camera_vfov_deg", 42.0), robot.get("camera_aspect", 4 / 3)
        self.frustum = sc.add_camera_frustum("/robot/camera", fov=math.radians(vfov), aspect=aspect, scale=0.25, color=(30, 30, 30))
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
        # the camera where it is mounted (relative to the box's centre, 0.15 m up); viser frustums look along +z
        m = self.mount
        self.frustum.position = (m.forward, m.lateral, m.height - 0.15)
        self.frustum.wxyz = _camera_wxyz(math.radians(m.pitch_deg))
        now = time.monotonic()
        if now - self._last_track > 0.5 and len(snap.history) >= 2:
            self._last_track = now
            h = np.array([(x, y, 0.03) for _, x, y in snap.history[-4000:]], float)
            if self._track_handle is not None:
                self._track_handle.remove()
            self._track_handle = self.server.scene.add_line_segments("/trajectory", _segments(h), colors=(220, 50, 50), thickness=0.02)
            path = planned_path(st)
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
