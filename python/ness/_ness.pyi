# SPDX-License-Identifier: MIT
# Type stubs of the extension module ness._ness (python/src/*.cpp; docs/python.md).
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

ImageArray = npt.NDArray[np.uint8] | npt.NDArray[np.uint16] | npt.NDArray[np.float32]
FloatArray = npt.NDArray[np.float32]
PointArray = npt.NDArray[np.float32] | npt.NDArray[np.float64]

class DeviceError(RuntimeError):
    """An OpenCL call failed: .status is the OpenCL error code, .call the API function."""

    status: int
    call: str

class BuildError(DeviceError):
    """A kernel program failed to build."""

    kernel_file: str
    options: str
    build_log: str

class DeviceInfo:
    """One OpenCL device (ness::DeviceInfo)."""

    @property
    def index(self) -> int: ...
    @property
    def platform_index(self) -> int: ...
    @property
    def platform_name(self) -> str: ...
    @property
    def platform_version(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def vendor(self) -> str: ...
    @property
    def driver_version(self) -> str: ...
    @property
    def type(self) -> str: ...
    @property
    def compute_units(self) -> int: ...
    @property
    def global_memory_bytes(self) -> int: ...
    @property
    def max_alloc_bytes(self) -> int: ...

def devices() -> list[DeviceInfo]:
    """Every OpenCL device of every platform ([] when no OpenCL driver is installed)."""

def select_device(device: Optional[str] = None, kernel_dir: Optional[str] = None) -> DeviceInfo:
    """The device a class given `device` would use; ValueError when nothing matches."""

def default_model_path() -> str:
    """The NeSS-ST model used when none is given ($NESS_MODEL, else the shipped model)."""

def _set_package_model(path: str) -> None: ...

class Detection:
    """The keypoints of one image, best first, in hloc's convention."""

    @property
    def keypoints(self) -> FloatArray:
        """N x 2 float32 (x, y), pixel centres at integer coordinates."""
    @property
    def scores(self) -> FloatArray:
        """N float32: the ranking value (exp(-NeSS) for ness-st)."""
    @property
    def base_scores(self) -> FloatArray:
        """N float32: the base score S."""
    @property
    def stability(self) -> FloatArray:
        """N float32: lambda (ss-st / rs-st), else NaN."""
    @property
    def ness(self) -> FloatArray:
        """N float32: the NeSS value (ness-st), else NaN."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height)."""
    @property
    def score_map(self) -> Optional[FloatArray]:
        """H x W float32 with return_maps=True, else None."""
    @property
    def ness_map(self) -> Optional[FloatArray]:
        """H x W float32 NeSS map (ness-st, return_maps=True), else None."""
    def __len__(self) -> int: ...

class Detector:
    """A keypoint detector on one OpenCL device (ness::Detector)."""

    def __init__(
        self,
        detector: str = "ness-st",
        num_keypoints: int = 2048,
        model: Optional[str] = None,
        subpixel: Optional[str] = "newton",
        device: Optional[str] = None,
        *,
        nms_size: int = 5,
        score_threshold: float = 0.0,
        border: int = 2,
        subpixel_outlier: str = "clamp",
        subpixel_min_det: float = 0.0,
        subpixel_min_rel_det: float = 1e-3,
        harris_k: float = 0.04,
        stability_saliency_threshold: float = 0.003,
        ness_saliency_threshold: float = 0.0,
        num_homographies: int = 100,
        stability_seed: int = 0,
        select_on_device: bool = False,
        kernel_dir: Optional[str] = None,
        device_memory_limit_bytes: int = 0,
    ) -> None: ...
    def detect(self, image: ImageArray, return_maps: bool = False) -> Detection:
        """Keypoints of an H x W or H x W x 3 (RGB) uint8 / float32 image; GIL released."""
    def detect_batch(
        self, images: Sequence[ImageArray], return_maps: bool = False
    ) -> list[Detection]:
        """detect() for several images, results identical to detect() on each."""
    def last_timings(self) -> dict[str, float]: ...
    @property
    def detector(self) -> str: ...
    @property
    def num_keypoints(self) -> int: ...
    @property
    def model(self) -> Optional[str]: ...
    @property
    def subpixel(self) -> Optional[str]: ...
    @property
    def subpixel_outlier(self) -> str: ...
    @property
    def device(self) -> DeviceInfo: ...

def describe(
    image: ImageArray,
    keypoints: PointArray,
    descriptor: str = "rootsift",
    keypoint_size: float = 8.0,
) -> FloatArray:
    """N x 128 float32 SIFT / RootSIFT descriptors at N x 2 keypoints (hloc's convention)."""

class StabilityScorer:
    """lambda (pixels^2, smaller = more stable) and RS at given keypoints."""

    def __init__(
        self,
        num_homographies: int = 100,
        seed: int = 0,
        *,
        nms_size: int = 5,
        border: int = 2,
        scale_factor: float = 2.0,
        repeat_epsilon: float = 0.5,
        device: Optional[str] = None,
        kernel_dir: Optional[str] = None,
    ) -> None: ...
    def compute(self, image: ImageArray, keypoints: PointArray) -> tuple[FloatArray, FloatArray]:
        """(lambda, repeatability), N float32 each."""
    @property
    def num_homographies(self) -> int: ...
    @property
    def device(self) -> DeviceInfo: ...

class NessModel:
    """The NeSS regressor (U-Net) of NeSS-ST."""

    def __init__(
        self,
        model: Optional[str] = None,
        device: Optional[str] = None,
        *,
        kernel_dir: Optional[str] = None,
    ) -> None: ...
    def compute(self, image: ImageArray) -> FloatArray:
        """The NeSS map, H x W float32 in [0, 32]."""
    @property
    def path(self) -> str: ...
    @property
    def architecture(self) -> str: ...
    @property
    def parameter_count(self) -> int: ...
    @property
    def device(self) -> DeviceInfo: ...
