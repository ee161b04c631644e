# SPDX-License-Identifier: MIT
# describe() and StabilityScorer against `ness extract --descriptor` / `--with-stability`.
import numpy as np
import pytest

import ness


@pytest.mark.parametrize("kind", ["rootsift", "sift"])
def test_describe_equals_cli(kind, photo, extract):
    want = extract("--detector", "shi-tomasi", "--num-keypoints", "300", "--descriptor", kind)
    got = ness.describe(photo, want["keypoints"], kind)
    assert got.shape == (300, 128) and got.dtype == np.float32
    np.testing.assert_array_equal(got, want["descriptors"].T)


def test_describe_empty_and_errors(photo):
    assert ness.describe(photo, np.zeros((0, 2), np.float32)).shape == (0, 128)
    with pytest.raises(ValueError, match="Unknown descriptor"):
        ness.describe(photo, np.zeros((1, 2), np.float32), "surf")
    with pytest.raises(ValueError, match="N x 2"):
        ness.describe(photo, np.zeros((3, 3), np.float32))
    with pytest.raises(ValueError, match="keypoint_size"):
        ness.describe(photo, np.zeros((1, 2), np.float32), keypoint_size=-1)


def test_stability_equals_cli(photo, extract):
    want = extract("--detector", "shi-tomasi", "--num-keypoints", "200", "--with-stability")
    lam, rs = ness.StabilityScorer().compute(photo, want["keypoints"])
    assert lam.shape == (200,) and rs.shape == (200,)
    np.testing.assert_array_equal(lam, want["stability"])
    assert np.all((rs >= 0) & (rs <= 1))
    lam2, _ = ness.stability(photo, want["keypoints"].astype(np.float64))
    np.testing.assert_array_equal(lam2, lam)


def test_ss_st_stability_field(photo, extract):
    want = extract("--detector", "ss-st", "--num-keypoints", "100")
    got = ness.Detector("ss-st", num_keypoints=100).detect(photo)
    np.testing.assert_array_equal(got.keypoints, want["keypoints"])
    np.testing.assert_array_equal(got.stability, want["stability"])
