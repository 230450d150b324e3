import numpy as np
import pytest

from navigator.perception.similarity import SiftSimilarity
from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import generate_field, load_field_config
from navigator.robot.sim.render import FieldRenderer


@pytest.fixture(scope="module")
def drive():
    f = generate_field(load_field_config("paper-sugar-beet"), 3)
    r = FieldRenderer(f)
    y = float(f.row_y(4, 3.0))
    frames = [r.render(Pose2D(3.0 + d, y, 0.0), i).rgb for i, d in enumerate((0.0, 0.15, 0.6, 1.5))]
    return r, frames, r.ground_truth(Pose2D(3.0, y, 0.0))[2]


def test_score_falls_as_the_robot_drives_over_the_reference(drive):
    _, frames, eor_y = drive
    assert eor_y is not None
    sim = SiftSimilarity()
    assert sim.set_reference(frames[0], eor_y) > 20
    scores = [sim.score(f).score for f in frames]
    assert scores[0] > 0.8  # the reference frame itself
    assert scores[0] > scores[1] > scores[3]
    assert scores[3] < 0.25


def test_featureless_frames_and_missing_reference():
    sim = SiftSimilarity()
    with pytest.raises(RuntimeError):
        sim.score(np.zeros((480, 640, 3), np.uint8))
    sim.set_reference(np.zeros((480, 640, 3), np.uint8))
    assert sim.score(np.zeros((480, 640, 3), np.uint8)).score == 0.0
    sim.clear()
    assert not sim.has_reference
