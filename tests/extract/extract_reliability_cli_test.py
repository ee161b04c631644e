# SPDX-License-Identifier: MIT
# `ness extract` tried as a hostile user would: option values out of range, resource limits,
# inputs that are not regular files or are huge, corrupt images, list entries and names that
# would write outside the output folders or over the inputs, name collisions, concurrent
# writers, resume with other settings, and hard kills. Every case must end in a clear
# `ness: error: ...` naming the file and the problem (rc 1), never a crash, a hang or data loss.
# Usage: extract_reliability_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR [TEST_NAME...]
import hashlib
import os
import resource
import shutil
import signal
import subprocess
import sys
import time

import h5py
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


def run(*args, expect=0, preexec=None, timeout=300, command="extract"):
    try:
        p = subprocess.run([NESS, command, *(["--progress", "none"] if command == "extract"
                                             else []), *args],
                           capture_output=True, text=True, env=ENV, preexec_fn=preexec,
                           timeout=timeout)
    except subprocess.TimeoutExpired:
        check(False, f"timed out after {timeout} s: {args}")
        return subprocess.CompletedProcess(args, -1, "", "")
    if expect is not None and p.returncode != expect:
        check(False, f"exit {p.returncode} != {expect} for {args}\n{p.stdout}\n{p.stderr}")
    return p


def error_of(p):
    """The `ness: error:` line of a failed run."""
    lines = [l for l in p.stderr.splitlines() if l.startswith("ness: error:")]
    return lines[-1] if lines else p.stderr


def fresh(name):
    d = os.path.join(SCRATCH, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def tree(d):
    """Every file under d with its digest."""
    out = {}
    for base, _, files in os.walk(d):
        for f in files:
            p = os.path.join(base, f)
            out[os.path.relpath(p, d)] = digest(p)
    return out


def write_ppm(path, img):
    h, w = img.shape[:2]
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(b"P6\n%d %d\n255\n" % (w, h) + img.astype(np.uint8).tobytes())


def small_image(path, seed=1, w=96, h=80):
    rng = np.random.default_rng(seed)
    write_ppm(path, rng.integers(0, 256, size=(h, w, 3)))


def test_numeric_ranges():
    # SIFT with a keypoint size of 1e9 overflowed inside OpenCV ("double free or corruption").
    for kind in ("sift", "rootsift"):
        p = run("--descriptor", kind, "--descriptor-size", "1e9", "-o",
                os.path.join(SCRATCH, "d.h5"), BUILDING, expect=1)
        check("--descriptor-size" in error_of(p) and "1024" in error_of(p),
              f"descriptor size range ({kind}): {p.stderr}")
    for option, value in (("--threads", "100000"), ("--threads", "0"), ("--queue", "100000"),
                          ("--max-pixels", "-5")):
        p = run(option, value, "-o", os.path.join(SCRATCH, "d.h5"), BUILDING, expect=1)
        check(option in error_of(p), f"{option} {value}: {p.stderr}")
    check(not os.path.exists(os.path.join(SCRATCH, "d.h5")), "no output after option errors")
    p = subprocess.run([NESS, "extract", "--help"], capture_output=True, text=True)
    check("[1, 256]" in p.stdout and "(0, 1024]" in p.stdout, "ranges in --help: " + p.stdout)


def test_threads_under_memory_limit():
    # Thread creation failing (address space exhausted by 200 decoder stacks) is an error
    # message, not std::terminate. (Not under ASan, whose shadow memory needs the address space.)
    if os.environ.get("NESS_TEST_NO_RLIMIT"):
        return

    def limits():
        resource.setrlimit(resource.RLIMIT_STACK, (256 << 20, 256 << 20))
        resource.setrlimit(resource.RLIMIT_AS, (16 << 30, 16 << 30))

    d = fresh("threads")
    p = run("--threads", "2", "-o", os.path.join(d, "ok.h5"), BUILDING, preexec=limits)
    p = run("--threads", "200", "-o", os.path.join(d, "f.h5"), BUILDING, preexec=limits,
            expect=1)
    check("thread" in error_of(p) and "200" in error_of(p), "thread failure message: " + p.stderr)


TESTS = [test_numeric_ranges, test_threads_under_memory_limit]
for test in TESTS:
    if ONLY and test.__name__ not in ONLY:
        continue
    print("==", test.__name__, flush=True)
    start = time.time()
    test()
    print(f"   {time.time() - start:.1f} s", flush=True)
print(f"extract_reliability_cli_test: {len(FAILURES)} failed checks")
sys.exit(1 if FAILURES else 0)
