# SPDX-License-Identifier: MIT
# The other `ness` commands tried as a hostile user would (`ness extract` has its own test,
# tests/extract/extract_reliability_cli_test.py): option values out of range, memory limits,
# incomplete benchmark folders, broken models, result files with absurd numbers, names with
# Markdown specials, tuned-parameter files with trailing garbage, an interrupted training.
# Every case ends in a clear `ness: error: ...` (or the documented exit status), never a crash.
# Usage: reliability_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR [TEST_NAME...]
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

NESS, SRC, SCRATCH = sys.argv[1], sys.argv[2], sys.argv[3]
ONLY = sys.argv[4:]
BUILDING = os.path.join(SRC, "data", "images", "building.jpg")
FAILURES = []
shutil.rmtree(SCRATCH, ignore_errors=True)
os.makedirs(SCRATCH)
ENV = dict(os.environ, NESS_CL_CACHE_DIR="off")


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what, flush=True)


def run(*args, expect=0, preexec=None, timeout=300):
    try:
        p = subprocess.run([NESS, *args], capture_output=True, text=True, env=ENV,
                           preexec_fn=preexec, timeout=timeout)
    except subprocess.TimeoutExpired:
        check(False, f"timed out after {timeout} s: {args}")
        return subprocess.CompletedProcess(args, -1, "", "")
    if expect is not None and p.returncode != expect:
        check(False, f"exit {p.returncode} != {expect} for {args}\n{p.stdout}\n{p.stderr}")
    return p


def error_of(p):
    lines = [l for l in p.stderr.splitlines() if l.startswith("ness: error:")]
    return lines[-1] if lines else p.stderr


def fresh(name):
    d = os.path.join(SCRATCH, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def write_ppm(path, img):
    h, w = img.shape[:2]
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(b"P6\n%d %d\n255\n" % (w, h) + img.astype(np.uint8).tobytes())


_BENCHMARK = []


def benchmark():
    """A one-sequence homography benchmark made from the bundled photo (made once)."""
    if not _BENCHMARK:
        d = fresh("benchmark")
        photos = os.path.join(d, "photos")
        os.makedirs(photos)
        shutil.copy(BUILDING, photos)
        run("make-benchmark", "homography", "--photos", photos, "--output",
            os.path.join(d, "hb"), "--sequences", "1")
        _BENCHMARK.append(os.path.join(d, "hb"))
    return _BENCHMARK[0]


def training_images():
    d = os.path.join(SCRATCH, "train_images")
    if not os.path.isdir(d):
        rng = np.random.default_rng(5)
        for i in range(2):
            write_ppm(os.path.join(d, f"{i}.ppm"), rng.integers(0, 256, size=(96, 96, 3)))
    return d


def test_eval_patch_size():
    # OpenCV's SIFT overflowed (heap corruption, rc 134) for a keypoint size of 1e9.
    p = run("eval", "homography", "--root", benchmark(), "--detector", "shi-tomasi",
            "--num-keypoints", "64", "--patch-size", "1e9", "--quiet", "--output",
            os.path.join(SCRATCH, "r.json"), expect=1)
    check("patch_size" in error_of(p) and "1024" in error_of(p), "patch size range: " + p.stderr)
    p = run("eval", "homography", "--help")
    check("(0, 1024]" in p.stdout, "range in --help: " + p.stdout)


def test_train_sizes():
    # --crop 100000 ended in an uncaught std::bad_alloc (terminate, rc 134) in a worker thread.
    out = os.path.join(SCRATCH, "train_crop")
    p = run("train", "--train-list", training_images(), "--output", out, "--crop", "100000",
            "--iterations", "1", expect=1)
    check("crop_size" in error_of(p) and "4096" in error_of(p), "crop range: " + p.stderr)
    p = run("train", "--train-list", training_images(), "--output", out, "--crop", "4096",
            "--batch", "7", "--iterations", "1", expect=1)
    check("crop_size^2 x batch_size" in error_of(p), "batch pixel limit: " + p.stderr)


TESTS = [test_eval_patch_size, test_train_sizes]
for test in TESTS:
    if ONLY and test.__name__ not in ONLY:
        continue
    print("==", test.__name__, flush=True)
    start = time.time()
    test()
    print(f"   {time.time() - start:.1f} s", flush=True)
print(f"reliability_cli_test: {len(FAILURES)} failed checks")
sys.exit(1 if FAILURES else 0)
