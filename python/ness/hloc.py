# SPDX-License-Identifier: MIT
"""An hloc feature extractor for NeSS-ST (and the other ness detectors) with SIFT / RootSIFT.

hloc's ``BaseModel`` interface: ``default_conf``, ``required_inputs``, ``_init(conf)`` and
``_forward(data)`` returning ``keypoints`` (B x N x 2, hloc's convention), ``scores`` (B x N) and
``descriptors`` (B x D x N). With hloc installed the class derives from
``hloc.utils.base_model.BaseModel`` (so ``extract_features`` loads it); without hloc it derives
from a stand-in with the same interface and needs neither hloc nor torch: NumPy inputs give NumPy
outputs, torch tensors give torch tensors (torch is imported only then). docs/python.md, section
"hloc", gives the conf and the two-line extractor file hloc's ``dynamic_load`` needs.
"""
from __future__ import annotations

import numpy as np

import ness

try:  # hloc's own base class, so that hloc.extract_features finds the extractor
    from hloc.utils.base_model import BaseModel
except ImportError:  # no hloc (and maybe no torch): the same interface, without nn.Module

    class BaseModel:  # type: ignore[no-redef]
        """hloc's BaseModel interface without torch: conf merging, input checks, forward."""

        default_conf: dict = {}
        required_inputs: list = []

        def __init__(self, conf: dict | None = None):
            self.conf = conf = {**self.default_conf, **(conf or {})}
            self.required_inputs = list(self.required_inputs)
            self._init(conf)

        def forward(self, data: dict) -> dict:
            for key in self.required_inputs:
                assert key in data, f"Missing key {key} in data"
            return self._forward(data)

        __call__ = forward

        def eval(self):  # noqa: A003 - torch.nn.Module's name
            return self

        def to(self, *args, **kwargs):
            return self

        def _init(self, conf: dict) -> None:
            raise NotImplementedError

        def _forward(self, data: dict) -> dict:
            raise NotImplementedError


class NeSS(BaseModel):
    """ness.Detector + ness.describe as an hloc extractor (one Detector, kept between images)."""

    default_conf = {
        "detector": "ness-st",  # shi-tomasi, harris, doh, log, ss-st, rs-st, ness-st
        "num_keypoints": 2048,
        "model": None,  # NeSS-ST safetensors; None: $NESS_MODEL, else the shipped model
        "subpixel": "newton",  # newton, tensor or None
        "device": None,  # index or name substring; None: $NESS_DEVICE, else the default rule
        "descriptor": "rootsift",  # rootsift, sift or none
        "keypoint_size": 8.0,  # descriptor support, cv::KeyPoint::size in pixels
        "options": {},  # further ness.Detector keywords (nms_size, score_threshold, ...)
    }
    required_inputs = ["image"]

    def _init(self, conf: dict) -> None:
        self.detector = ness.Detector(
            conf["detector"],
            num_keypoints=conf["num_keypoints"],
            model=conf["model"],
            subpixel=conf["subpixel"],
            device=conf["device"],
            **dict(conf.get("options") or {}),
        )
        if conf["descriptor"] not in ("rootsift", "sift", "none", None):
            raise ValueError(f"Unknown descriptor '{conf['descriptor']}'; valid: rootsift, sift, none")

    def _forward(self, data: dict) -> dict:
        image = data["image"]
        is_torch = hasattr(image, "detach")  # a torch.Tensor, without importing torch
        array = image.detach().cpu().numpy() if is_torch else np.asarray(image)
        if array.ndim != 4 or array.shape[1] not in (1, 3):
            raise ValueError(f"image: expected B x C x H x W with C = 1 or 3, got {array.shape}")
        images = [np.ascontiguousarray(np.moveaxis(b, 0, -1), dtype=np.float32) for b in array]
        images = [im[..., 0] if im.shape[-1] == 1 else im for im in images]
        detections = self.detector.detect_batch(images)
        if len({len(d) for d in detections}) > 1:
            raise ValueError("a batch whose images have different keypoint counts: use batch 1")
        keypoints = np.stack([d.keypoints for d in detections])
        scores = np.stack([d.scores for d in detections])
        kind = self.conf["descriptor"]
        if kind in (None, "none"):
            descriptors = np.zeros((len(images), 0, keypoints.shape[1]), np.float32)
        else:
            size = self.conf["keypoint_size"]
            descriptors = np.stack(
                [ness.describe(im, d.keypoints, kind, size).T for im, d in zip(images, detections)]
            )
        out = {"keypoints": keypoints, "scores": scores, "descriptors": descriptors}
        if is_torch:
            import torch  # only when hloc hands us tensors

            out = {k: torch.from_numpy(np.ascontiguousarray(v)).to(image.device) for k, v in out.items()}
        return out


__all__ = ["BaseModel", "NeSS"]
