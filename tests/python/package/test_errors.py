# SPDX-License-Identifier: MIT
# ness::Error -> Python exceptions with libness's message: ValueError (InvalidArgument), OSError
# (IoError), ness.DeviceError / ness.BuildError (RuntimeError subclasses).
import os
import shutil

import pytest

import ness


def test_invalid_options_are_value_errors():
    with pytest.raises(ValueError, match=r"Invalid DetectorOptions::nms_size = 4"):
        ness.Detector("shi-tomasi", nms_size=4)
    with pytest.raises(ValueError, match=r"num_keypoints"):
        ness.Detector("shi-tomasi", num_keypoints=0)
    with pytest.raises(ValueError, match=r"Unknown detector 'sift'.*shi-tomasi"):
        ness.Detector("sift")
    with pytest.raises(ValueError, match=r"Unknown subpixel 'cubic'"):
        ness.Detector("harris", subpixel="cubic")
    with pytest.raises(ValueError, match=r"subpixel_outlier"):
        ness.Detector("harris", subpixel_outlier="wrap")
    with pytest.raises(ValueError, match=r"model is for detector='ness-st' only"):
        ness.Detector("harris", model="x.safetensors")
    with pytest.raises(ValueError, match=r"StabilityOptions::num_homographies"):
        ness.StabilityScorer(num_homographies=0)
    with pytest.raises(ValueError, match=r"no device|matches|device"):
        ness.Detector("shi-tomasi", device="no-such-device-xyz")


def test_files_are_os_errors(tmp_path):
    with pytest.raises(OSError, match="missing.safetensors"):
        ness.Detector("ness-st", model=str(tmp_path / "missing.safetensors"))
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a model")
    with pytest.raises(OSError, match="bad.safetensors"):
        ness.NessModel(str(bad))


def test_device_errors_are_runtime_errors(tmp_path):
    assert issubclass(ness.DeviceError, RuntimeError)
    assert issubclass(ness.BuildError, ness.DeviceError)
    source = os.path.join(os.environ.get("NESS_SOURCE_DIR", ""), "kernels")
    if not os.path.isdir(source):
        pytest.skip("NESS_SOURCE_DIR/kernels not found")
    kernels = tmp_path / "kernels"
    shutil.copytree(source, kernels)
    with open(kernels / "detector" / "score.cl", "a") as f:
        f.write("\nthis is not OpenCL C;\n")
    with pytest.raises(ness.BuildError) as info:
        ness.Detector("shi-tomasi", kernel_dir=str(kernels))
    assert isinstance(info.value, RuntimeError)
    assert "score.cl" in str(info.value) or "score.cl" in info.value.kernel_file
    assert info.value.call == "clBuildProgram" and info.value.build_log
