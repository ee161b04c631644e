# SPDX-License-Identifier: MIT
# Type stubs of the package ness (python/ness/__init__.py; docs/python.md).
from __future__ import annotations

from typing import Optional

from ._ness import (
    BuildError as BuildError,
    Detection as Detection,
    Detector as Detector,
    DeviceError as DeviceError,
    DeviceInfo as DeviceInfo,
    FloatArray,
    ImageArray,
    NessModel as NessModel,
    PointArray,
    StabilityScorer as StabilityScorer,
    __version__ as __version__,
    default_model_path as default_model_path,
    describe as describe,
    devices as devices,
    select_device as select_device,
)

def cli_path() -> str: ...
def stability(
    image: ImageArray,
    keypoints: PointArray,
    num_homographies: int = 100,
    seed: int = 0,
    device: Optional[str] = None,
) -> tuple[FloatArray, FloatArray]: ...
def ness_map(
    image: ImageArray, model: Optional[str] = None, device: Optional[str] = None
) -> FloatArray: ...
