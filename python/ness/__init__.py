# SPDX-License-Identifier: MIT
"""NeSS-ST keypoints on OpenCL: the Python package of libness (docs/python.md).

Images are NumPy arrays, H x W (grey) or H x W x 3 (RGB), uint8 or float32 in [0, 1],
C-contiguous. Keypoints are N x 2 float32 (x, y) in hloc's convention: pixel centres at integer
coordinates, as OpenCV and as the hdf5 output of ``ness extract``.

>>> import ness, numpy as np
>>> det = ness.Detector("ness-st", num_keypoints=2048)
>>> d = det.detect(image)                      # d.keypoints, d.scores, d.base_scores
>>> desc = ness.describe(image, d.keypoints, "rootsift")   # N x 128

Errors keep libness's message: ValueError (invalid argument), OSError (files),
ness.DeviceError / ness.BuildError (RuntimeError subclasses: OpenCL trouble).
"""
from __future__ import annotations

import os as _os

from . import _ness
from ._ness import (
    BuildError,
    Detection,
    Detector,
    DeviceError,
    DeviceInfo,
    NessModel,
    StabilityScorer,
    __version__,
    default_model_path,
    describe,
    devices,
    select_device,
)

_HERE = _os.path.dirname(_os.path.abspath(__file__))
# The shipped NeSS-ST model (models/ness-st.safetensors, installed into the package): the
# default of Detector("ness-st") and NessModel() when $NESS_MODEL is not set.
_ness._set_package_model(_os.path.join(_HERE, "models", "ness-st.safetensors"))


def cli_path() -> str:
    """The path of the ``ness`` command-line binary shipped in the package (``python -m ness``)."""
    return _os.path.join(_HERE, "bin", "ness")


def stability(image, keypoints, num_homographies: int = 100, seed: int = 0, device=None):
    """(lambda, repeatability) at N x 2 keypoints (hloc's convention) of one image.

    A one-off ``StabilityScorer(num_homographies, seed, device=device).compute(image, keypoints)``;
    create a StabilityScorer to score many images (it keeps its device and homographies).
    """
    return StabilityScorer(num_homographies, seed, device=device).compute(image, keypoints)


def ness_map(image, model=None, device=None):
    """The NeSS map (H x W float32, smaller = more stable) of one image.

    A one-off ``NessModel(model, device).compute(image)``; create a NessModel for many images.
    """
    return NessModel(model, device).compute(image)


__all__ = [
    "BuildError",
    "Detection",
    "Detector",
    "DeviceError",
    "DeviceInfo",
    "NessModel",
    "StabilityScorer",
    "__version__",
    "cli_path",
    "default_model_path",
    "describe",
    "devices",
    "ness_map",
    "select_device",
    "stability",
]
