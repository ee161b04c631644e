# SPDX-License-Identifier: MIT
# Fixtures of the Python package's tests (docs/python.md), run by CTest python/package_test with
# the venv of scripts/setup_python_venv.sh: a synthetic RGB photo (also written as a PPM file for
# the CLI), and `ness extract` runs (the tree's binary from $NESS_CLI, else the package's) whose
# npz output the Python results must equal.
import os
import subprocess
import sys

import numpy as np
import pytest

import ness


def _photo(height=200, width=264, seed=7):
    """Smooth random texture plus a few bright rectangles: corners and blobs for every detector."""
    rng = np.random.default_rng(seed)
    coarse = rng.random((height // 8 + 2, width // 8 + 2, 3))
    up = np.kron(coarse, np.ones((8, 8, 1)))[:height, :width]
    kernel = np.ones(5) / 5
    for axis in (0, 1):
        up = np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="same"), axis, up)
    img = 40 + 150 * up
    for i in range(6):
        y, x = rng.integers(10, height - 40), rng.integers(10, width - 50)
        img[y:y + 25, x:x + 35] = rng.integers(0, 255, 3)
    return np.ascontiguousarray(np.clip(img, 0, 255).astype(np.uint8))


@pytest.fixture(scope="session")
def photo():
    image = _photo()
    image.setflags(write=False)
    return image


@pytest.fixture(scope="session")
def photo_file(photo, tmp_path_factory):
    """The photo as a binary PPM (RGB), which OpenCV decodes to the same pixels (BGR)."""
    path = tmp_path_factory.mktemp("images") / "photo.ppm"
    h, w, _ = photo.shape
    path.write_bytes(f"P6\n{w} {h}\n255\n".encode() + photo.tobytes())
    return path


@pytest.fixture(scope="session")
def cli():
    return os.environ.get("NESS_CLI") or ness.cli_path()


@pytest.fixture(scope="session")
def extract(cli, photo_file, tmp_path_factory):
    """extract(*args) -> the npz arrays of `ness extract --format npz ARGS photo.ppm`."""
    cache = {}

    def run(*args):
        if args not in cache:
            out = tmp_path_factory.mktemp("npz")
            cmd = [cli, "extract", "--format", "npz", "--output", str(out), *args, str(photo_file)]
            r = subprocess.run(cmd, capture_output=True, text=True)
            assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stdout}{r.stderr}"
            with np.load(out / "photo.ppm.npz") as z:
                cache[args] = {k: z[k] for k in z.files}
        return cache[args]

    return run


@pytest.fixture(scope="session")
def python_exe():
    return sys.executable
