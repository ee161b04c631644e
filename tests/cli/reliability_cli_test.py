# SPDX-License-Identifier: MIT
# The other `ness` commands tried as a hostile user would (`ness extract` has its own test,
# tests/extract/extract_reliability_cli_test.py): option values out of range, memory limits,
# incomplete benchmark folders, broken models, result files with absurd numbers, names with
# Markdown specials, tuned-parameter files with trailing garbage, an interrupted training.
# Every case ends in a clear `ness: error: ...` (or the documented exit status), never a crash.
# Usage: reliability_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR [TEST_NAME...] (the harness:
# cli_harness.py).
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

from cli_harness import BUILDING, ENV, NESS, SCRATCH, SRC, check, error_of, fresh, run_ness, \
    run_tests, write_ppm


def run(*args, expect=0, preexec=None, timeout=300):
    return run_ness(args, expect, preexec, timeout)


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


def test_missing_homography():
    # A missing H_1_j made `ness eval homography --root` drop the pair, rc 0.
    d = fresh("incomplete")
    hb = os.path.join(d, "hb")
    shutil.copytree(benchmark(), hb)
    seq = [e for e in os.listdir(hb) if os.path.isdir(os.path.join(hb, e))][0]
    os.remove(os.path.join(hb, seq, "H_1_3"))
    p = run("eval", "homography", "--root", hb, "--detector", "shi-tomasi", "--num-keypoints",
            "64", "--quiet", "--output", os.path.join(d, "r.json"), expect=1)
    check("missing: " + os.path.join(hb, seq, "H_1_3") in error_of(p), "missing H_1_3: " + p.stderr)
    check(not os.path.exists(os.path.join(d, "r.json")), "no result written")


def test_params_trailing_garbage():
    d = fresh("params")
    params = os.path.join(d, "p.json")
    with open(params, "w") as f:
        f.write('{"lowe_ratio": 0.9, "inlier_threshold_px": 3.0} and then some garbage\n')
    p = run("eval", "homography", "--root", benchmark(), "--detector", "shi-tomasi",
            "--num-keypoints", "64", "--params", params, "--quiet", "--output",
            os.path.join(d, "r.json"), expect=1)
    check(params + ": not valid JSON" in error_of(p), "trailing garbage refused: " + p.stderr)


def test_broken_models():
    # NaN / Inf weights and 2 or 16 output channels were accepted; 1 or 4 input channels failed
    # on every image with an internal size message.
    sys.path.insert(0, os.path.join(SRC, "tests", "python"))
    import torch
    from ness_unet_torch import NessNet, write_safetensors
    d = fresh("models")
    img = os.path.join(d, "small.ppm")
    write_ppm(img, np.random.default_rng(2).integers(0, 256, size=(64, 80, 3)))
    cases = []
    for value, word in ((float("nan"), "NaN"), (float("inf"), "inf")):
        state = NessNet().state_dict()
        state["unet.down_layers.1.3.0.weight"].view(-1)[7] = value
        cases.append((f"bad_{word}.safetensors", state,
                      f"tensor 'unet.down_layers.1.3.0.weight' holds {word} (at index 7"))
    for out in (2, 16):
        cases.append((f"out{out}.safetensors", NessNet(up=(64, 64, 64, out)).state_dict(),
                      f"tensor 'unet.up_layers.3.conv.1.0.weight' gives {out} output channels"))
    for cin in (1, 4):
        cases.append((f"in{cin}.safetensors", NessNet(in_channels=cin).state_dict(),
                      f"tensor 'unet.down_layers.0.0.0.weight' takes {cin} input channels"))
    for name, state, message in cases:
        model = os.path.join(d, name)
        with torch.no_grad():
            write_safetensors(model, state)
        p = run("extract", "--progress", "none", "--detector", "ness-st", "--model", model, "-o",
                os.path.join(d, "f.h5"), img, expect=1)
        check(model in error_of(p) and message in error_of(p), f"{name}: {p.stderr}")


def test_report_of_hostile_results():
    # num_failures 1e300 showed as -2147483648; '|' in a method name broke report.md's tables.
    d = fresh("report")
    good = {"method": "a|b *x*", "dataset": "set|1", "protocol": "homography", "num_pairs": 5,
            "num_failures": 0, "h_maa": {"all": 0.5}}
    with open(os.path.join(d, "good.json"), "w") as f:
        json.dump(good, f)
    run("report", os.path.join(d, "good.json"), "--output", os.path.join(d, "r.html"))
    md = open(os.path.join(d, "report.md")).read()
    check("| a\\|b \\*x\\* |" in md and "## set\\|1 (" in md, "escaped names:\n" + md)
    bad = dict(good, num_failures=1e300)
    with open(os.path.join(d, "bad.json"), "w") as f:
        json.dump(bad, f)
    p = run("report", os.path.join(d, "bad.json"), "--output", os.path.join(d, "r2.html"),
            expect=1)
    check(os.path.join(d, "bad.json") + ": 'num_failures' = 1e+300 is not a whole number"
          in error_of(p), "absurd count refused: " + p.stderr)


def test_interrupted_training_exits_non_zero():
    # An interrupted `ness train` wrote its checkpoint and exited 0.
    out = os.path.join(SCRATCH, "train_stop")
    shutil.rmtree(out, ignore_errors=True)
    p = subprocess.Popen([NESS, "train", "--train-list", training_images(), "--output", out,
                          "--crop", "64", "--batch", "1", "--iterations", "1000000", "--width",
                          "4", "--validate-every", "0", "--log-every", "1", "--workers", "1"],
                         env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = os.path.join(out, "log.jsonl")
    end = time.time() + 300
    while p.poll() is None and time.time() < end:
        if os.path.exists(log) and os.path.getsize(log) > 0:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    check(p.returncode == 130, f"exit status 130 after SIGINT, got {p.returncode}: {err[-2000:]}")
    check("ness: interrupted by SIGINT after iteration" in err and "--resume" in err,
          "says so: " + err[-2000:])
    check(os.path.exists(os.path.join(out, "checkpoint.safetensors")), "checkpoint written")


TESTS = [test_eval_patch_size, test_train_sizes, test_missing_homography,
         test_params_trailing_garbage, test_broken_models, test_report_of_hostile_results,
         test_interrupted_training_exits_non_zero]
run_tests("reliability_cli_test", TESTS)
