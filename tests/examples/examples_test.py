# SPDX-License-Identifier: MIT
# The two examples of examples/ (examples/README.md) on a small scene of `ness make-benchmark sfm`
# (6 views, 400 x 300): the Python one (ness package + pycolmap, in the package's venv) and the
# command-line one (ness + Debian's colmap) must each register every view with a sub-pixel mean
# reprojection error.
# Usage: examples_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR VENV_PYTHON (tests/cli/cli_harness.py)
import os
import re
import shutil
import subprocess
import sys

VENV_PYTHON = sys.argv.pop(4)
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cli"))
from cli_harness import ENV, NESS, SCRATCH, SRC, check, fresh, run_ness, run_tests  # noqa: E402

PHOTOS = os.path.join(SRC, "data", "debian", "root", "usr", "share", "doc", "opencv-doc",
                      "examples", "data")
IMAGES = os.path.join(SCRATCH, "bench", "scene_000", "images")


def scene():
    if not os.path.isdir(IMAGES):
        photos = fresh("photos")
        for f in ("graf1.png", "baboon.jpg", "fruits.jpg", "building.jpg"):
            shutil.copy(os.path.join(PHOTOS, f), photos)
        run_ness(["make-benchmark", "sfm", "--photos", photos, "--output",
                  os.path.join(SCRATCH, "bench"), "--scenes", "1", "--views", "6", "--width",
                  "400", "--height", "300", "--focal", "325"], timeout=None)
    return IMAGES


def test_python_example():
    work = fresh("python_example")
    p = subprocess.run([VENV_PYTHON, os.path.join(SRC, "examples", "reconstruct.py"), scene(),
                        work, "--num-keypoints", "1024"], capture_output=True, text=True,
                       env=ENV, timeout=1800)
    check(p.returncode == 0, f"reconstruct.py exit {p.returncode}: {p.stdout[-2000:]}\n"
          f"{p.stderr[-3000:]}")
    m = re.search(r"registered (\d+) of (\d+) images, (\d+) points, mean reprojection error "
                  r"([0-9.]+) px", p.stdout)
    check(m is not None, "summary line: " + p.stdout[-2000:])
    if m:
        print(m.group(0))
        check(m.group(1) == "6" and m.group(2) == "6", "every view registered")
        check(int(m.group(3)) >= 100 and float(m.group(4)) < 1.0, "points, reprojection error")


def test_cli_example():
    work = fresh("cli_example")
    p = subprocess.run(["bash", os.path.join(SRC, "examples", "reconstruct_cli.sh"), scene(),
                        work, NESS], capture_output=True, text=True, env=ENV, timeout=1800)
    check(p.returncode == 0, f"reconstruct_cli.sh exit {p.returncode}: {p.stdout[-2000:]}\n"
          f"{p.stderr[-3000:]}")
    text = p.stdout + p.stderr  # model_analyzer logs through glog (stderr)
    reg = re.search(r"Registered images: (\d+)", text)
    err = re.search(r"Mean reprojection error: ([0-9.]+)px", text)
    check(reg is not None and reg.group(1) == "6", "every view registered: " + text[-2000:])
    check(err is not None and float(err.group(1)) < 1.0, "sub-pixel reprojection error")
    if reg and err:
        print(f"colmap: {reg.group(1)} images, mean reprojection error {err.group(1)} px")


run_tests("examples_test", [test_python_example, test_cli_example])
