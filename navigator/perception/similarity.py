"""Image similarity for row exit (A -> B): SIFT features of the reference image (the part of
the frame below the EOR line, saved when the end of row is first seen) matched in each new
frame. As the robot drives over the reference ground it leaves the view and the score falls;
below a threshold the robot is at the end of the row (state B).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SimilarityScore:
    score: float  # good matches / reference keypoints, in [0, 1]
    matches: int
    reference_keypoints: int


class SiftSimilarity:
    """Reference-to-frame similarity from SIFT matches with Lowe's ratio test."""

    def __init__(self, max_features: int = 500, ratio: float = 0.75, work_width: int = 320) -> None:
        self._sift = cv2.SIFT_create(nfeatures=max_features)
        self._matcher = cv2.BFMatcher(cv2.NORM_L2)
        self.ratio = ratio
        self.work_width = work_width
        self._ref_desc: np.ndarray | None = None
        self._ref_count = 0

    def _grey(self, rgb: np.ndarray) -> np.ndarray:
        g = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
        if g.shape[1] > self.work_width:
            s = self.work_width / g.shape[1]
            g = cv2.resize(g, (self.work_width, max(8, int(round(g.shape[0] * s)))), interpolation=cv2.INTER_AREA)
        return g

    @property
    def has_reference(self) -> bool:
        return self._ref_desc is not None

    def set_reference(self, rgb: np.ndarray, eor_y: float | None = None) -> int:
        """Save the reference: the frame below the EOR line (all of it without one).
        Returns the number of reference keypoints."""
        img = rgb
        if eor_y is not None:
            y = int(np.clip(round(eor_y), 0, rgb.shape[0] - 8))
            img = rgb[y:]
        _, desc = self._sift.detectAndCompute(self._grey(img), None)
        self._ref_desc = desc if desc is not None else np.zeros((0, 128), np.float32)
        self._ref_count = len(self._ref_desc)
        return self._ref_count

    def clear(self) -> None:
        self._ref_desc, self._ref_count = None, 0

    def score(self, rgb: np.ndarray) -> SimilarityScore:
        if self._ref_desc is None:
            raise RuntimeError("no reference image: call set_reference first")
        if self._ref_count < 2:
            return SimilarityScore(0.0, 0, self._ref_count)
        _, desc = self._sift.detectAndCompute(self._grey(rgb), None)
        if desc is None or len(desc) < 2:
            return SimilarityScore(0.0, 0, self._ref_count)
        pairs = self._matcher.knnMatch(self._ref_desc, desc, k=2)
        good = sum(1 for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance)
        return SimilarityScore(good / self._ref_count, good, self._ref_count)
