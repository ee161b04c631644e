# SPDX-License-Identifier: MIT
# `python -m ness ...` runs the package's ness binary: same output as the tree's CLI, its exit
# status and its error messages.
import subprocess
import sys

import numpy as np

import ness


def run(*args):
    return subprocess.run([sys.executable, "-m", "ness", *args], capture_output=True, text=True)


def test_python_m_ness_extract(photo_file, extract, tmp_path):
    out = tmp_path / "features"
    r = run("extract", "--detector", "ness-st", "--num-keypoints", "500", "--format", "npz",
            "--output", str(out), str(photo_file))
    assert r.returncode == 0, r.stdout + r.stderr
    want = extract("--detector", "ness-st", "--num-keypoints", "500")
    with np.load(out / "photo.ppm.npz") as got:
        np.testing.assert_array_equal(got["keypoints"], want["keypoints"])
        np.testing.assert_array_equal(got["scores"], want["scores"])


def test_python_m_ness_errors_and_devices():
    r = run("extract", "--detector", "nope", "x.png")
    assert r.returncode != 0 and "nope" in r.stderr
    r = run("devices")
    assert r.returncode == 0 and ness.devices()[0].name in r.stdout
