# SPDX-License-Identifier: MIT
# Shared harness of the Python tests of the `ness` binary (tests/cli/reliability_cli_test.py,
# tests/extract/extract_cli_test.py, tests/extract/extract_reliability_cli_test.py): the
# command line (NESS_BINARY SOURCE_DIR SCRATCH_DIR [TEST_NAME...]), a clean scratch folder,
# checks that collect failures, runs of the binary, and the loop over the test functions.
import os
import shutil
import subprocess
import sys
import time

import numpy as np

NESS, SRC, SCRATCH = sys.argv[1], sys.argv[2], sys.argv[3]
ONLY = sys.argv[4:]
BUILDING = os.path.join(SRC, "data", "images", "building.jpg")
FAILURES = []
ENV = dict(os.environ, NESS_CL_CACHE_DIR="off")
shutil.rmtree(SCRATCH, ignore_errors=True)  # no files of an earlier run
os.makedirs(SCRATCH)


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what, flush=True)


def run_ness(argv, expect=0, preexec=None, timeout=300):
    """Runs NESS with `argv`; a failed check when the exit status is not `expect` (None: any)."""
    try:
        p = subprocess.run([NESS, *argv], capture_output=True, text=True, env=ENV,
                           preexec_fn=preexec, timeout=timeout)
    except subprocess.TimeoutExpired:
        check(False, f"timed out after {timeout} s: {argv}")
        return subprocess.CompletedProcess(argv, -1, "", "")
    if expect is not None and p.returncode != expect:
        check(False, f"exit {p.returncode} != {expect} for {argv}\n{p.stdout}\n{p.stderr}")
    return p


def error_of(p):
    """The `ness: error:` line of a failed run."""
    lines = [l for l in p.stderr.splitlines() if l.startswith("ness: error:")]
    return lines[-1] if lines else p.stderr


def h5_groups(path):
    """{image name: {dataset: array}} of an hdf5 feature output (groups holding `keypoints`)."""
    import h5py  # only the tests that read hdf5 outputs need it
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.endswith("/keypoints"):
                g = f[name.rsplit("/", 1)[0]]
                out[g.name[1:]] = {k: v[()] for k, v in g.items()}
        f.visititems(visit)
    return out


def fresh(name):
    """An empty folder SCRATCH/name."""
    d = os.path.join(SCRATCH, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def write_ppm(path, img):
    """Writes `img` (H x W x 3) as a binary PPM, creating the folder."""
    h, w = img.shape[:2]
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(b"P6\n%d %d\n255\n" % (w, h) + img.astype(np.uint8).tobytes())


def run_tests(name, tests):
    """Runs each test (only those named on the command line, when any) and exits 1 on a failed
    check."""
    for test in tests:
        if ONLY and test.__name__ not in ONLY:
            continue
        print("==", test.__name__, flush=True)
        start = time.time()
        test()
        print(f"   {time.time() - start:.1f} s", flush=True)
    print(f"{name}: {len(FAILURES)} failed checks")
    sys.exit(1 if FAILURES else 0)
