# SPDX-License-Identifier: MIT
# Detector.detect / detect_batch against `ness extract` (the C++ API's results, written by the
# npz output in hloc's convention): equal keypoints, scores and base scores; the maps.
import numpy as np
import pytest

import ness


@pytest.mark.parametrize("detector", ["shi-tomasi", "harris", "ness-st"])
def test_detect_equals_cli(detector, photo, extract):
    want = extract("--detector", detector, "--num-keypoints", "500")
    got = ness.Detector(detector, num_keypoints=500).detect(photo)
    assert got.keypoints.dtype == np.float32 and got.keypoints.shape == (500, 2)
    np.testing.assert_array_equal(got.keypoints, want["keypoints"])
    np.testing.assert_array_equal(got.scores, want["scores"])
    np.testing.assert_array_equal(got.base_scores, want["base_scores"])
    assert got.image_size == tuple(want["image_size"])


def test_tensor_subpixel_equals_cli(photo, extract):
    want = extract("--detector", "shi-tomasi", "--num-keypoints", "300", "--subpixel", "tensor")
    got = ness.Detector("shi-tomasi", 300, subpixel="tensor").detect(photo)
    np.testing.assert_array_equal(got.keypoints, want["keypoints"])


def test_no_subpixel_is_on_pixel_centres(photo):
    got = ness.Detector("shi-tomasi", 200, subpixel=None).detect(photo)
    np.testing.assert_array_equal(got.keypoints, np.round(got.keypoints))


def test_batch_equals_single(photo):
    det = ness.Detector("shi-tomasi", num_keypoints=400)
    grey = np.ascontiguousarray(photo[..., 1])
    singles = [det.detect(photo), det.detect(grey)]
    batch = det.detect_batch([photo, grey])
    assert len(batch) == 2
    for a, b in zip(singles, batch):
        np.testing.assert_array_equal(a.keypoints, b.keypoints)
        np.testing.assert_array_equal(a.scores, b.scores)


def test_float32_and_rgba_inputs(photo):
    det = ness.Detector("shi-tomasi", num_keypoints=300)
    ref = det.detect(photo)
    rgba = np.ascontiguousarray(np.dstack([photo, np.full(photo.shape[:2], 255, np.uint8)]))
    np.testing.assert_array_equal(det.detect(rgba).keypoints, ref.keypoints)
    as_float = (photo.astype(np.float32) / 255).astype(np.float32)
    got = det.detect(as_float)
    assert len(got) == 300
    # The same points up to float rounding of the grey image.
    assert np.mean(np.all(np.abs(got.keypoints - ref.keypoints) < 0.05, axis=1)) > 0.9


def test_maps(photo):
    det = ness.Detector("ness-st", num_keypoints=100)
    d = det.detect(photo, return_maps=True)
    h, w, _ = photo.shape
    assert d.score_map.shape == (h, w) and d.ness_map.shape == (h, w)
    assert d.score_map.dtype == np.float32
    assert det.detect(photo).ness_map is None
    np.testing.assert_array_equal(ness.NessModel().compute(photo), d.ness_map)
    np.testing.assert_array_equal(ness.ness_map(photo), d.ness_map)
    # Each keypoint's score is exp(-NeSS), NeSS read from the map at its pixel.
    np.testing.assert_allclose(d.scores, np.exp(-d.ness), rtol=1e-5)
    assert np.all(np.isin(d.ness, d.ness_map))


def test_properties_and_devices(photo):
    det = ness.Detector("harris", num_keypoints=10, subpixel="tensor")
    assert det.detector == "harris" and det.num_keypoints == 10 and det.subpixel == "tensor"
    assert det.model is None
    assert ness.Detector("ness-st").model.endswith("ness-st.safetensors")
    devs = ness.devices()
    assert devs and any(d.index == det.device.index for d in devs)
    assert ness.select_device().index == det.device.index
    assert "keypoints" in repr(det.detect(photo))
