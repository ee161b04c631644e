# SPDX-License-Identifier: MIT
# ness.hloc.NeSS: hloc's BaseModel interface (works without hloc and torch), equal to
# Detector + describe on the same image.
import numpy as np
import pytest

import ness
from ness.hloc import NeSS


def test_forward_numpy(photo):
    model = NeSS({"num_keypoints": 300, "detector": "shi-tomasi"}).eval()
    assert model.conf["descriptor"] == "rootsift" and model.required_inputs == ["image"]
    image = (photo.astype(np.float32) / 255).transpose(2, 0, 1)[None]  # B x C x H x W, RGB
    pred = model({"image": image})
    assert set(pred) == {"keypoints", "scores", "descriptors"}
    assert pred["keypoints"].shape == (1, 300, 2) and pred["scores"].shape == (1, 300)
    assert pred["descriptors"].shape == (1, 128, 300)
    rgb = np.ascontiguousarray(image[0].transpose(1, 2, 0))
    d = ness.Detector("shi-tomasi", 300).detect(rgb)
    np.testing.assert_array_equal(pred["keypoints"][0], d.keypoints)
    np.testing.assert_array_equal(pred["descriptors"][0], ness.describe(rgb, d.keypoints).T)


def test_forward_grey_and_errors(photo):
    model = NeSS({"num_keypoints": 50, "detector": "harris", "descriptor": "none",
                  "options": {"nms_size": 7}})
    grey = (photo[..., 1].astype(np.float32) / 255)[None, None]
    pred = model({"image": grey})
    assert pred["keypoints"].shape == (1, 50, 2) and pred["descriptors"].shape == (1, 0, 50)
    with pytest.raises(ValueError, match="B x C x H x W"):
        model({"image": grey[0]})
    with pytest.raises(AssertionError):
        model({"images": grey})
    with pytest.raises(ValueError, match="Unknown descriptor"):
        NeSS({"descriptor": "surf", "detector": "harris"})


# Torch tensors in: tests/python/hloc_torch_check.py (Debian's PyTorch, CTest python/hloc_torch_test).
