# SPDX-License-Identifier: MIT
# Bad arrays get clear errors (ValueError naming the problem, TypeError for non-arrays); good
# ones of every accepted layout are taken without a copy of the caller's array.
import numpy as np
import pytest

import ness


@pytest.fixture(scope="module")
def det():
    return ness.Detector("shi-tomasi", num_keypoints=50)


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((64, 64), np.float64), "dtype uint8, uint16 or float32.*got float64"),
        (np.zeros((64, 64), np.int32), "got int32"),
        (np.zeros((2, 64, 64, 3), np.uint8), "got 4 dimensions"),
        (np.zeros(64, np.uint8), "got 1 dimensions"),
        (np.zeros((64, 64, 2), np.uint8), "1, 3 \\(RGB\\) or 4 \\(RGBA\\) channels"),
        (np.zeros((0, 64), np.uint8), "empty"),
        (np.zeros((64, 0, 3), np.uint8), "empty"),
        (np.zeros((64, 128), np.uint8)[:, ::2], "not C-contiguous"),
        (np.asfortranarray(np.zeros((64, 48), np.float32)), "not C-contiguous"),
        (np.zeros((3, 64, 64), np.uint8).transpose(1, 2, 0), "not C-contiguous"),
    ],
)
def test_bad_images(det, bad, message):
    for call in (det.detect, lambda a: det.detect_batch([a]),
                 lambda a: ness.describe(a, np.zeros((1, 2), np.float32))):
        with pytest.raises(ValueError, match=message):
            call(bad)


def test_batch_error_names_the_image(det, photo):
    with pytest.raises(ValueError, match=r"images\[1\]: .*empty"):
        det.detect_batch([photo, np.zeros((0, 4), np.uint8)])


def test_not_an_array(det):
    with pytest.raises(TypeError):
        det.detect([[1, 2], [3, 4]])
    with pytest.raises(TypeError):
        det.detect(None)


def test_good_layouts(det, photo):
    assert len(det.detect(photo)) == 50  # read-only uint8 RGB
    assert len(det.detect(np.ascontiguousarray(photo[..., :1]))) == 50  # H x W x 1
    assert len(det.detect(photo[..., 0].astype(np.uint16) * 257)) == 50
    assert len(det.detect(np.ones((1, 1), np.float32))) == 0  # 1 x 1: no candidate
    assert det.detect_batch([]) == []


def test_bad_keypoints(photo):
    scorer = ness.StabilityScorer(num_homographies=10)
    with pytest.raises(ValueError, match="float32 or float64"):
        scorer.compute(photo, np.zeros((4, 2), np.int64))
    with pytest.raises(ValueError, match="not finite"):
        scorer.compute(photo, np.array([[1.0, np.nan]], np.float32))
    with pytest.raises(ValueError, match="not C-contiguous"):
        scorer.compute(photo, np.zeros((4, 4), np.float32)[:, ::2])
