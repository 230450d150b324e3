"""Would the image show a row beside the central one, were there one?

O_F calls a field edge on the side where it finds no row. Where the central row runs close to an
image border (the camera looking along a tyre track between two rows, a frame cropped off-centre),
that side has no room for a neighbour row: finding none there says nothing about the field.

On flat ground, seen by a camera without roll, parallel rows through the vanishing point cross any
image row at x offsets linear in their lateral offsets: the tangents of their angles from the
vertical are equally spaced. With the central row at tangent t0 and its nearest neighbour on the
other side at t1, a neighbour on this side would lie at 2 t0 - t1. How much of that line the image
holds, against how much of the seen neighbour it holds, says whether this side was looked at.
"""

from __future__ import annotations

import math

import numpy as np

from navigator.perception.triangle_scan import RowLine


def ray_length_in_view(ax: float, ay: float, tan: float, width: int, height: int) -> float:
    """Length from A = (ax, ay) downwards along dx/dy = ``tan`` to the image border."""
    dy = float(height - 1 - ay)
    if tan > 1e-9:
        dy = min(dy, (width - 1 - ax) / tan)
    elif tan < -1e-9:
        dy = min(dy, -ax / tan)
    return max(0.0, dy) * math.hypot(1.0, tan)


def nearest_row_point(pts: np.ndarray, sums: np.ndarray, rel: float) -> np.ndarray | None:
    """The border point of the innermost hill of a side sweep of at least ``rel`` of its highest
    (the sweep runs from the side edge's top inwards, so the last such hill is nearest the row)."""
    if sums.size == 0 or sums.max() <= 0:
        return None
    big = np.flatnonzero(sums >= rel * float(sums.max()))
    i = int(big[-1])
    while i > 0 and sums[i - 1] >= sums[i]:  # climb outwards to the top of that hill
        i -= 1
    return pts[i]


def neighbour_view_share(line: RowLine, other_row: np.ndarray, width: int, height: int) -> float:
    """In-view length of the row expected on the far side of the central row from ``other_row``
    (a border point of the nearest row seen on the other side), over that row's in-view length."""
    ax, ay = float(line.anchor_x), float(line.anchor_y)
    t0 = (line.bottom_x - ax) / max(1e-6, height - 1 - ay)
    t1 = (float(other_row[0]) - ax) / max(1e-6, float(other_row[1]) - ay)
    seen = ray_length_in_view(ax, ay, t1, width, height)
    if seen <= 0:
        return 0.0
    return ray_length_in_view(ax, ay, 2.0 * t0 - t1, width, height) / seen
