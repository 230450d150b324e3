"""Distillation: a student network learns the teacher's mirror-averaged prediction, so that one
pass of the student does what two passes of the teacher (the frame and its mirror image) did."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


class Teacher:
    """The teacher's mirror-averaged row probabilities for a batch of the student's inputs."""

    def __init__(self, onnx_path: Path, threads: int = 1) -> None:
        from navigator.perception.segment import RowSegmenter

        self._seg = RowSegmenter(onnx_path, threads=threads, flip=True)

    def __call__(self, xs: list[np.ndarray], target_shape: tuple[int, int]) -> np.ndarray:
        """(N, 1, h, w) float32 probabilities at the student's target resolution."""
        out = []
        for x in xs:
            p = self._seg(x).prob
            if p.shape != target_shape:
                p = cv2.resize(p, target_shape[::-1], interpolation=cv2.INTER_AREA)
            out.append(p)
        return np.stack(out)[:, None].astype(np.float32)
