"""Navigation metrics as the paper measures them, from ground-truth trajectories.

- In-row accuracy: the robot's trajectory along a row is smoothed with a cubic smoothing
  spline (scipy ``UnivariateSpline``, as the paper fits its GNSS tracks); the cross-track
  error is the perpendicular distance of each point to the row's centre line and the heading
  error the angle between the spline's tangent and the row's.
- Row switching: per transition A->B ... E->F a signed error (distances in cm, angles in
  degrees), their median and median absolute value, and the normalised median percentage
  error alpha = median / max|error of that type over the whole manoeuvre|.
- Field coverage: a row is traversed when one pass of the robot stays within a third of the
  row spacing of its centre line over >= 90 % of its length; a second full pass is overlap.

Everything here is a pure function of arrays, so tests can check it against hand-computed
trajectories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import UnivariateSpline

from navigator.core.messages import SWITCH_POSITIONS
from navigator.core.messages import RowSwitchState as S


def transition(a: S, b: S) -> str:
    """A transition's name in the paper's table: ``A->B``."""
    return f"{a.value}->{b.value}"


A_B, B_C, C_D, D_E, E_F = (transition(a, b) for a, b in zip(SWITCH_POSITIONS, SWITCH_POSITIONS[1:6]))
TRANSITIONS = (A_B, B_C, C_D, D_E, E_F)
DISTANCE_TRANSITIONS = (A_B, B_C, D_E)
ANGLE_TRANSITIONS = (C_D, E_F)


def _segment_projection(points: np.ndarray, polyline: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point: signed perpendicular distance to the polyline (left of its direction
    positive), the index of the nearest segment, and that segment's unit direction."""
    p = np.asarray(points, np.float64)[:, None, :]
    a = polyline[:-1][None, :, :]
    d = (polyline[1:] - polyline[:-1])[None, :, :]
    L2 = np.maximum((d**2).sum(-1), 1e-18)
    t = np.clip(((p - a) * d).sum(-1) / L2, 0.0, 1.0)
    closest = a + t[..., None] * d
    dist2 = ((p - closest) ** 2).sum(-1)
    k = np.argmin(dist2, axis=1)
    seg = (polyline[1:] - polyline[:-1])[k]
    u = seg / np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-12)
    rel = np.asarray(points, np.float64) - closest[np.arange(len(k)), k]
    signed = u[:, 0] * rel[:, 1] - u[:, 1] * rel[:, 0]
    return signed, k, u


def track_errors(trajectory: np.ndarray, row: np.ndarray, smoothing_m: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """Cross-track (m, unsigned) and heading (rad, unsigned) error of each trajectory point
    against a row centre line (polyline, (M,2)). The trajectory is smoothed with a cubic
    spline across the row's axis, with smoothing s = n * smoothing_m**2 (the simulator's
    track is exact, so only a few millimetres of smoothing, where the paper's GNSS tracks
    needed s = 0.5 m**2)."""
    traj = np.asarray(trajectory, np.float64)
    row = np.asarray(row, np.float64)
    if len(traj) < 5 or len(row) < 2:
        raise ValueError("need at least 5 trajectory points and a row of 2 points")
    axis = row[-1] - row[0]
    axis /= np.linalg.norm(axis)
    normal = np.array([-axis[1], axis[0]])
    along = traj @ axis
    across = traj @ normal
    order = np.argsort(along, kind="stable")
    u, v = along[order], across[order]
    keep = np.concatenate([[True], np.diff(u) > 1e-9])  # a spline wants strictly increasing x
    u, v = u[keep], v[keep]
    if len(u) < 5:
        raise ValueError("trajectory does not advance along the row")
    spline = UnivariateSpline(u, v, k=3, s=len(u) * smoothing_m**2)
    smooth = np.outer(u, axis) + np.outer(spline(u), normal)
    slope = spline.derivative()(u)
    signed, _, seg_dir = _segment_projection(smooth, row)
    traj_angle = np.arctan2(slope, 1.0)  # relative to the row axis
    row_angle = np.arctan2(seg_dir @ normal, seg_dir @ axis)
    heading = np.abs((traj_angle - row_angle + np.pi / 2) % np.pi - np.pi / 2)  # direction of travel does not matter
    xte = np.abs(signed)
    # back to the caller's order (points dropped as duplicates take their neighbour's value)
    out_x = np.empty(len(traj))
    out_h = np.empty(len(traj))
    idx = np.cumsum(keep) - 1
    out_x[order] = xte[idx]
    out_h[order] = heading[idx]
    return out_x, out_h


@dataclass(frozen=True)
class RowDoneRule:
    """When a row counts as done: one pass stays within ``spacing / corridor_divisor`` of its
    centre line over at least ``full_share`` of its length (measured in bins of ``bin_m``).
    The one definition: the trial's figures, a run's figures and the dashboard's map use it."""

    full_share: float = 0.9
    corridor_divisor: float = 3.0
    bin_m: float = 0.05

    def corridor(self, spacing: float) -> float:
        return spacing / self.corridor_divisor


ROW_DONE = RowDoneRule()


@dataclass(frozen=True)
class Traversal:
    row: int
    start: int  # index into the trajectory
    end: int  # exclusive
    coverage: float  # share of the row's length passed within the corridor

    @property
    def full(self) -> bool:
        return self.coverage >= ROW_DONE.full_share


def row_traversals(
    trajectory: np.ndarray, row: np.ndarray, row_index: int, corridor: float, bin_m: float = ROW_DONE.bin_m, min_gap: int = 20
) -> list[Traversal]:
    """Passes of the trajectory along a row: runs of points within ``corridor`` of the centre
    line and between its ends (runs separated by fewer than ``min_gap`` points outside are
    one pass); each with the share of the row's length it covered."""
    traj = np.asarray(trajectory, np.float64)
    row = np.asarray(row, np.float64)
    seg_len = np.linalg.norm(np.diff(row, axis=0), axis=1)
    length = float(seg_len.sum())
    if len(traj) == 0 or length <= 0:
        return []
    signed, k, _ = _segment_projection(traj, row)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    a = row[k]
    d = row[k + 1] - a
    t_raw = ((traj - a) * d).sum(1) / np.maximum((d**2).sum(1), 1e-18)
    t = np.clip(t_raw, 0.0, 1.0)
    s = cum[k] + t * seg_len[k]
    # inside: near the line and not beyond its ends
    beyond = ((k == 0) & (t_raw < 0.0)) | ((k == len(row) - 2) & (t_raw > 1.0))
    inside = (np.abs(signed) <= corridor) & ~beyond
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > min_gap)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]]) + 1
    bins = max(1, int(math.ceil(length / bin_m)))
    out = []
    for a0, b0 in zip(starts, ends):
        sel = inside[a0:b0]
        hit = np.zeros(bins, bool)
        hit[np.clip((s[a0:b0][sel] / length * bins).astype(int), 0, bins - 1)] = True
        out.append(Traversal(row_index, int(a0), int(b0), float(hit.mean())))
    return out


def coverage_summary(traversals_per_row: list[list[Traversal]], row_ids: list[int] | None = None) -> dict:
    """Rows covered among the rows given (their field indices in ``row_ids``: the sown rows)."""
    rows_total = len(traversals_per_row)
    ids = list(range(rows_total)) if row_ids is None else row_ids
    full = [sum(1 for t in ts if t.full) for ts in traversals_per_row]
    traversed = sum(1 for n in full if n >= 1)
    extra = sum(max(0, n - 1) for n in full)
    return {
        "rows_total": rows_total,
        "rows_traversed": traversed,
        "coverage_pct": 100.0 * traversed / rows_total if rows_total else 0.0,
        "overlap_pct": 100.0 * extra / rows_total if rows_total else 0.0,
        "skipped_rows": [i for i, n in zip(ids, full) if n == 0],
        "overlapped_rows": [i for i, n in zip(ids, full) if n > 1],
    }


def combined_coverage(rows_total: int, skipped: list[list[int]]) -> dict:
    """The coverage of runs that share a field (one stopped, one resumed): a row is covered when
    any of them traversed it, so the rows skipped are those every run skipped."""
    left = set(skipped[0]) if skipped else set()
    for s in skipped[1:]:
        left &= set(s)
    done = rows_total - len(left)
    return {"rows_total": rows_total, "rows_traversed": done, "coverage_pct": 100.0 * done / rows_total if rows_total else 0.0,
            "skipped_rows": sorted(left)}  # fmt: skip


def _angle_deg(a: float) -> float:
    return math.degrees((a + math.pi) % (2 * math.pi) - math.pi)


def switch_transition_errors(
    poses: dict[str, tuple[float, float, float]],
    row_direction: float,
    row_end: tuple[float, float],
    side: str,
    row_spacing: float,
    robot_length: float,
    c_distance: float,
) -> dict[str, float]:
    """Signed errors of one switch's transitions from the true poses (x, y, yaw) at the
    positions A..F, the row's direction of travel, its end point (last plant) and the true
    distance to the next row. Positive distance errors: further than intended.

    A->B: the robot's front past the row's end at B (the paper's "robot reaches the EOR").
    B->C: distance driven B->C along the row minus the intended one (c_distance).
    C->D: heading change C->D minus 90° towards the next row, degrees.
    D->E: distance D->E minus the inter-row distance (the paper's comparison).
    E->F: heading at F minus the reverse row direction, degrees (towards the turn positive).
    """
    sign = 1.0 if side == "left" else -1.0
    u = np.array([math.cos(row_direction), math.sin(row_direction)])
    B, C, D, E, F = (s.value for s in (S.B_EXIT_ROW, S.C_ENTER_HEADLAND, S.D_TURN_1, S.E_CROSS, S.F_TURN_2))
    out: dict[str, float] = {}
    if B in poses:
        bx, by, byaw = poses[B]
        front = np.array([bx, by]) + robot_length / 2 * np.array([math.cos(byaw), math.sin(byaw)])
        out[A_B] = float((front - np.array(row_end)) @ u)
    if B in poses and C in poses:
        out[B_C] = float((np.array(poses[C][:2]) - np.array(poses[B][:2])) @ u) - c_distance
    if C in poses and D in poses:
        out[C_D] = sign * _angle_deg(poses[D][2] - poses[C][2]) - 90.0
    if D in poses and E in poses:
        out[D_E] = float(np.hypot(poses[E][0] - poses[D][0], poses[E][1] - poses[D][1])) - row_spacing
    if F in poses:
        out[E_F] = sign * _angle_deg(poses[F][2] - (row_direction + math.pi))
    return out


def transition_table(errors: list[dict[str, float]]) -> dict[str, dict[str, float | None]]:
    """The paper's table: per transition the median error, median absolute error and alpha
    (median / max |error| of the same type - distance or angle - over all transitions)."""
    units = {t: ("cm", 100.0) if t in DISTANCE_TRANSITIONS else ("deg", 1.0) for t in TRANSITIONS}
    values = {t: np.array([e[t] * units[t][1] for e in errors if t in e and math.isfinite(e[t])]) for t in TRANSITIONS}
    max_by_type = {}
    for kind in (DISTANCE_TRANSITIONS, ANGLE_TRANSITIONS):
        allv = np.concatenate([np.abs(values[t]) for t in kind if values[t].size] or [np.zeros(0)])
        for t in kind:
            max_by_type[t] = float(allv.max()) if allv.size else None
    table: dict[str, dict[str, float | None]] = {}
    for t in TRANSITIONS:
        v = values[t]
        if v.size == 0:
            table[t] = {"unit": units[t][0], "n": 0, "median": None, "median_abs": None, "alpha_pct": None}
            continue
        med = float(np.median(v))
        m = max_by_type[t]
        table[t] = {
            "unit": units[t][0],
            "n": int(v.size),
            "median": med,
            "median_abs": float(np.median(np.abs(v))),
            "alpha_pct": 100.0 * med / m if m else 0.0,
        }
    return table
