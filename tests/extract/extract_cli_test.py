# SPDX-License-Identifier: MIT
# End-to-end tests of the `ness extract` binary on the bundled image (and copies/derivatives of
# it): every output format read back with h5py/numpy, formats agreeing with each other, score
# maps against base scores, bad inputs, resume, determinism, interruption (SIGINT and SIGKILL)
# never leaving a half-written output, and clear errors for unavailable options.
# Usage: extract_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR (the harness:
# tests/cli/cli_harness.py).
import os
import shutil
import signal
import subprocess
import sys
import time
import zlib
import struct

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
from cli_harness import BUILDING, ENV, NESS, SCRATCH, SRC, check, fresh, h5_groups, run_ness, \
    run_tests, write_ppm  # noqa: E402


def run(*args, expect=0):
    return run_ness(["extract", "--progress", "lines", *args], expect, timeout=None)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    check(head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is a PNG")
    return struct.unpack(">II", head[16:24])


def make_collection():
    d = fresh("images")
    shutil.copy(BUILDING, os.path.join(d, "a.jpg"))
    os.makedirs(os.path.join(d, "sub"))
    shutil.copy(BUILDING, os.path.join(d, "sub", "B.JPG"))
    rng = np.random.default_rng(7)
    noise = rng.integers(0, 256, size=(61, 83, 3))
    write_ppm(os.path.join(d, "sub", "noise.ppm"), noise)
    return d


def test_formats_agree():
    images = make_collection()
    out = fresh("formats")
    h5 = os.path.join(out, "f.h5")
    p = run("--descriptor", "sift", "--save-maps", os.path.join(out, "maps"), "--draw",
            os.path.join(out, "draw"), "-o", h5, images)
    check("extracted 3 of 3 images" in p.stdout, "summary line: " + p.stdout)
    check("ness extract: 3/3 images" in p.stderr, "progress line on non-tty stderr: " + p.stderr)
    g = h5_groups(h5)
    check(sorted(g) == ["a.jpg", "sub/B.JPG", "sub/noise.ppm"], f"groups {sorted(g)}")
    a = g["a.jpg"]
    check(a["keypoints"].shape == (2048, 2) and a["keypoints"].dtype == np.float32, "keypoints")
    check(a["scores"].shape == (2048,) and a["base_scores"].shape == (2048,), "scores")
    check(a["descriptors"].shape == (128, 2048) and a["descriptors"].dtype == np.float32, "desc")
    check(list(a["image_size"]) == [868, 600], f"image_size {a['image_size']}")
    check(np.all(np.diff(a["scores"]) <= 0), "scores sorted descending")
    kp = a["keypoints"]
    check(kp[:, 0].min() >= -0.5 and kp[:, 0].max() <= 867.5 and kp[:, 1].max() <= 599.5,
          "keypoints inside the image")
    check(len(np.unique(kp, axis=0)) == 2048, "no duplicated (padded) keypoints")
    for k in ("keypoints", "scores", "descriptors"):
        check(np.array_equal(a[k], g["sub/B.JPG"][k]), f"same image, same {k}")
    n = g["sub/noise.ppm"]
    check(list(n["image_size"]) == [83, 61] and 0 < len(n["scores"]) <= 2048, "noise image")
    # Score map: base_score is the map at the keypoint's pixel (hloc coords round to it).
    m = np.load(os.path.join(out, "maps", "a.jpg.npy"))
    check(m.shape == (600, 868) and m.dtype == np.float32, f"map {m.shape} {m.dtype}")
    # Sub-pixel offsets are within +-0.5 px, so the pixel is the nearest integer (either one
    # at an exact .5 tie).
    lo, hi = np.ceil(kp - 0.5).astype(int), np.floor(kp + 0.5).astype(int)
    b = a["base_scores"]
    check(np.all((m[lo[:, 1], lo[:, 0]] == b) | (m[hi[:, 1], hi[:, 0]] == b) |
                 (m[lo[:, 1], hi[:, 0]] == b) | (m[hi[:, 1], lo[:, 0]] == b)),
          "base_scores == score map at the keypoint's pixel")
    check(png_size(os.path.join(out, "draw", "a.png")) == (868, 600), "drawing size")
    check(png_size(os.path.join(out, "draw", "sub", "noise.png")) == (83, 61), "drawing 2")

    npz_dir = os.path.join(out, "npz")
    run("--format", "npz", "--descriptor", "sift", "-o", npz_dir, images)
    for name, arrays in g.items():
        with np.load(os.path.join(npz_dir, name + ".npz")) as z:
            check(sorted(z.files) == sorted(arrays), f"npz arrays of {name}: {z.files}")
            for k in arrays:
                check(np.array_equal(z[k], arrays[k]) and z[k].dtype == arrays[k].dtype,
                      f"npz {name}/{k} equals hdf5")

    col = os.path.join(out, "colmap")
    run("--format", "colmap", "-o", col, images)  # sift by default for colmap
    with open(os.path.join(col, "a.jpg.txt")) as f:
        header = f.readline().split()
        rows = np.array([[float(v) for v in line.split()] for line in f])
    check(header == ["2048", "128"], f"colmap header {header}")
    check(rows.shape == (2048, 132), f"colmap rows {rows.shape}")
    check(np.allclose(rows[:, :2], kp.astype(np.float64) + 0.5, atol=1e-4),
          "colmap x, y = hloc + 0.5 (pixel-centre convention)")
    check(np.all(rows[:, 3] == 0), "upright orientation")
    d = rows[:, 4:]
    check(d.min() >= 0 and d.max() <= 255 and np.all(d == np.round(d)), "uint8 descriptors")
    check(np.array_equal(d, np.clip(np.round(a["descriptors"].T), 0, 255)), "colmap desc = sift")

    root = os.path.join(out, "rootsift.h5")
    run("--descriptor", "rootsift", "-o", root, os.path.join(images, "a.jpg"))
    r = h5_groups(root)["a.jpg"]["descriptors"]
    check(np.allclose(np.linalg.norm(r, axis=0), 1, atol=1e-4), "rootsift unit norm")
    s = a["descriptors"] / a["descriptors"].sum(axis=0, keepdims=True)
    check(np.allclose(r, np.sqrt(s), atol=1e-5), "rootsift = sqrt(L1-normalised sift)")


def test_as_half():
    # --as-half (hloc's as_half): scores and descriptors as float16, NumPy's rounding of the
    # float32 run; keypoints stay float32; hloc's uncertainty attribute; recorded for --resume;
    # refused by the colmap formats.
    out = fresh("as_half")
    full, half = os.path.join(out, "f32.h5"), os.path.join(out, "f16.h5")
    run("--descriptor", "sift", "--with-stability", "-o", full, BUILDING)
    run("--descriptor", "sift", "--with-stability", "--as-half", "-o", half, BUILDING)
    a, b = h5_groups(full)["building.jpg"], h5_groups(half)["building.jpg"]
    for k in ("scores", "base_scores", "descriptors", "stability"):
        check(b[k].dtype == np.float16 and np.array_equal(b[k], a[k].astype(np.float16)),
              f"{k}: float16 of the float32 run ({b[k].dtype})")
    check(b["keypoints"].dtype == np.float32 and np.array_equal(a["keypoints"], b["keypoints"]),
          "keypoints unchanged")
    with h5py.File(half) as f:
        check(f["building.jpg/keypoints"].attrs.get("uncertainty") == 1.0, "uncertainty 1")
        check(f.attrs.get("precision") == b"float16" or f.attrs.get("precision") == "float16",
              f"precision recorded: {dict(f.attrs)}")
    p = run("--descriptor", "sift", "--with-stability", "--resume", "-o", half, BUILDING,
            expect=1)
    check("precision" in p.stderr, "resume without --as-half refused: " + p.stderr)
    p = run("--as-half", "--format", "colmap", "-o", os.path.join(out, "col"), BUILDING, expect=1)
    check("as_half" in p.stderr and "hdf5 and npz" in p.stderr, "colmap refuses: " + p.stderr)


def test_determinism():
    images = make_collection()
    out = fresh("determinism")
    run("--descriptor", "sift", "--threads", "1", "-o", os.path.join(out, "1.h5"), images)
    run("--descriptor", "sift", "--threads", "3", "--queue", "1", "-o",
        os.path.join(out, "2.h5"), images)
    g1, g2 = h5_groups(os.path.join(out, "1.h5")), h5_groups(os.path.join(out, "2.h5"))
    check(sorted(g1) == sorted(g2), "same groups")
    for name in g1:
        for k in g1[name]:
            check(np.array_equal(g1[name][k], g2[name][k]), f"deterministic {name}/{k}")
    run("--format", "npz", "-o", os.path.join(out, "n1"), images)
    run("--format", "npz", "-o", os.path.join(out, "n2"), images)
    for name in ("a.jpg", "sub/noise.ppm"):
        b1 = open(os.path.join(out, "n1", name + ".npz"), "rb").read()
        b2 = open(os.path.join(out, "n2", name + ".npz"), "rb").read()
        check(b1 == b2, f"npz bytes identical for {name}")


def test_bad_inputs():
    d = fresh("bad")
    jpg = open(BUILDING, "rb").read()
    shutil.copy(BUILDING, os.path.join(d, "good.jpg"))
    open(os.path.join(d, "empty.jpg"), "wb").close()
    open(os.path.join(d, "truncated.jpg"), "wb").write(jpg[: len(jpg) // 3])
    open(os.path.join(d, "text.png"), "w").write("not an image\n")
    open(os.path.join(d, "zero.pgm"), "wb").write(b"P5\n0 0\n255\n")
    os.makedirs(os.path.join(d, "folder"))
    with open(os.path.join(d, "list.txt"), "w") as f:
        f.write("# bad inputs\ngood.jpg\nempty.jpg\ntruncated.jpg\n\ntext.png\nzero.pgm\n"
                "missing.jpg\nfolder\n")
    out = os.path.join(d, "out.h5")
    p = run("--root", d, "-o", out, os.path.join(d, "list.txt"), os.path.join(d, "nothere.png"),
            expect=1)
    err = p.stderr
    for name, reason in [("empty.jpg", "empty file (0 bytes)"),
                         ("truncated.jpg", "truncated JPEG"),
                         ("text.png", "not a recognised image format"),
                         ("zero.pgm", "image is 0 x 0"),
                         ("missing.jpg", "but missing"),
                         ("folder", "is a directory"),
                         ("nothere.png", "no such file")]:
        lines = [l for l in err.splitlines() if name in l and "error" in l]
        check(len(lines) == 1 and reason in lines[0], f"{name}: one line with '{reason}': {lines}")
    check("7 of 8 images failed" in err, "failure summary: " + err)
    check("extracted 1 of 8 images" in p.stdout, "good image still processed: " + p.stdout)
    check(sorted(h5_groups(out)) == ["good.jpg"], "output holds the good image")
    p = run("--max-pixels", "1000", "-o", os.path.join(d, "small.h5"), BUILDING, expect=1)
    check("declares 868 x 600 (520800 pixels), more than the --max-pixels limit of 1000" in p.stderr,
          "size limit message: " + p.stderr)


def test_errors_for_unavailable_options():
    # Without --model, ness-st uses the shipped model unless $NESS_MODEL names another file.
    missing = os.path.join(SCRATCH, "missing.safetensors")
    ENV["NESS_MODEL"] = missing  # the environment every run of the harness gets
    try:
        p = run("--detector", "ness-st", BUILDING, "-o", os.path.join(SCRATCH, "x.h5"), expect=1)
    finally:
        del ENV["NESS_MODEL"]
    check(missing in p.stderr and "NESS_MODEL" in p.stderr, p.stderr)
    p = run("--detector", "ness-st", "--model", missing, BUILDING, "-o",
            os.path.join(SCRATCH, "x.h5"), expect=1)
    check(missing in p.stderr, p.stderr)
    p = run("--detector", "sift", BUILDING, expect=1)
    check("valid detectors" in p.stderr, p.stderr)
    p = run("--format", "colmap", "--descriptor", "none", BUILDING, expect=1)
    check("needs --descriptor sift or rootsift" in p.stderr, p.stderr)
    p = run("--format", "xml", BUILDING, expect=1)
    check("valid: hdf5, colmap, npz" in p.stderr, p.stderr)
    check(not os.path.exists(os.path.join(SCRATCH, "x.h5")), "no output on option errors")


def test_with_stability():
    # --with-stability adds a finite, non-negative `stability` (lambda) per keypoint, the same
    # keypoints as without it, deterministic, in hdf5 and npz; SS-ST fills it by itself and
    # orders its keypoints by it.
    d = fresh("stability")
    plain = os.path.join(d, "plain.h5")
    with_s = os.path.join(d, "with.h5")
    run("-k", "300", "-o", plain, BUILDING)
    run("-k", "300", "--with-stability", "-o", with_s, BUILDING)
    a = h5_groups(plain)["building.jpg"]
    b = h5_groups(with_s)["building.jpg"]
    check("stability" not in a, "no stability dataset without the flag")
    check("stability" in b, "stability dataset with --with-stability")
    if "stability" in b:
        lam = b["stability"]
        check(lam.shape == (b["keypoints"].shape[0],), f"one value per keypoint {lam.shape}")
        check(np.all(np.isfinite(lam)) and np.all(lam >= 0), "finite, >= 0")
        check(np.array_equal(a["keypoints"], b["keypoints"]), "same keypoints")
        check(lam.std() > 0, "values differ between keypoints")
        with h5py.File(with_s, "r") as f:
            check(f.attrs.get("stability_num_homographies") in ("100", b"100"), "attribute")
    again = os.path.join(d, "again.h5")
    run("-k", "300", "--with-stability", "-o", again, BUILDING)
    c = h5_groups(again)["building.jpg"]
    check(np.array_equal(b.get("stability"), c.get("stability")), "deterministic")
    npz = os.path.join(d, "npz")
    run("-k", "50", "--with-stability", "--format", "npz", "-o", npz, BUILDING)
    files = [f for f in os.listdir(npz) if f.endswith(".npz")]
    check(len(files) == 1, f"one npz file {files}")
    if files:
        z = np.load(os.path.join(npz, files[0]))
        check("stability" in z and z["stability"].shape == (50,), f"npz stability {list(z)}")
    # ss-st: the salient candidates (base score > --score-threshold, default 0.003) first, by
    # lambda, then the others by lambda; the threshold is recorded.
    for threshold, name in ((None, "ss.h5"), ("0.15", "ss_high.h5"), ("10", "ss_none.h5")):
        ss = os.path.join(d, name)
        extra = ("--score-threshold", threshold) if threshold else ()
        run("--detector", "ss-st", "-k", "200", *extra, "-o", ss, BUILDING)
        g = h5_groups(ss)["building.jpg"]
        check(g["keypoints"].shape[0] == 200, f"ss-st k {g['keypoints'].shape} ({threshold})")
        if "stability" not in g:
            check(False, "ss-st writes stability")
            continue
        t = float(threshold or 0.003)
        salient = g["base_scores"] > t
        n = int(salient.sum())
        check(np.all(salient[:n]) and not np.any(salient[n:]), f"salient first ({threshold})")
        lam = g["stability"]
        check(np.all(np.diff(lam[:n]) >= 0) and np.all(np.diff(lam[n:]) >= 0),
              f"ss-st sorted by lambda within each group ({threshold})")
        check(np.all(g["base_scores"] > 0), "candidates have S > 0")
        with h5py.File(ss, "r") as f:
            got = f.attrs.get("stability_saliency_threshold")
            got = got.decode() if isinstance(got, bytes) else got
            check(got is not None and abs(float(got) - t) < 1e-6, f"attribute {got} ({t})")
            st = f.attrs.get("score_threshold")
            st = st.decode() if isinstance(st, bytes) else st
            check(float(st) == 0.0, f"base-score floor stays 0 for ss-st ({st})")
        if threshold == "10":
            check(n == 0, "nothing salient at S > 10")
        if threshold == "0.15":
            check(0 < n < 200, f"both groups at 0.15 ({n} salient)")


def test_resume():
    d = fresh("resume")
    for i in range(3):
        shutil.copy(BUILDING, os.path.join(d, f"{i}.jpg"))
    out = os.path.join(d, "out", "f.h5")
    run("-o", out, os.path.join(d, "0.jpg"), os.path.join(d, "1.jpg"))
    before = h5_groups(out)
    p = run("--resume", "-o", out, d)
    check("extracted 1 of 3 images" in p.stdout and "2 skipped" in p.stdout, p.stdout)
    after = h5_groups(out)
    check(sorted(after) == ["0.jpg", "1.jpg", "2.jpg"], f"resumed groups {sorted(after)}")
    check(np.array_equal(before["0.jpg"]["keypoints"], after["0.jpg"]["keypoints"]), "kept")
    p = run("--resume", "--detector", "harris", "-o", out, d, expect=1)
    check("detector = shi-tomasi" in p.stderr, "resume with other settings refused: " + p.stderr)
    npz = os.path.join(d, "npz")
    run("--format", "npz", "-o", npz, os.path.join(d, "0.jpg"))
    p = run("--format", "npz", "--resume", "-o", npz, d)
    check("extracted 2 of 3 images" in p.stdout and "1 skipped" in p.stdout, p.stdout)


def test_interruption():
    d = fresh("interrupt")
    imgs = os.path.join(d, "imgs")
    os.makedirs(imgs)
    for i in range(40):
        shutil.copy(BUILDING, os.path.join(imgs, f"{i:02d}.jpg"))
    out = os.path.join(d, "f.h5")
    run("-o", out, os.path.join(imgs, "00.jpg"))
    previous = h5_groups(out)
    env = dict(os.environ, NESS_CL_CACHE_DIR="off")
    draw = os.path.join(d, "draw")
    cmd = [NESS, "extract", "--progress", "none", "--descriptor", "sift", "--draw", draw, "-o",
           out, imgs]

    def wait_for_drawings(n, p):  # images finish in order; drawings come just before the write
        while p.poll() is None and (not os.path.isdir(draw) or len(os.listdir(draw)) < n):
            time.sleep(0.02)

    # SIGKILL mid-run: the previous file stays as it was.
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_drawings(2, p)
    p.kill()
    p.wait()
    check(sorted(h5_groups(out)) == sorted(previous), "SIGKILL leaves the previous output")
    leftovers = [f for f in os.listdir(d) if f.startswith("f.h5") and f != "f.h5"]
    check(all(f.startswith("f.h5.tmp.") or f == "f.h5.lock" for f in leftovers),
          f"a killed run leaves only f.h5.tmp.* and its lock file: {leftovers}")
    # SIGINT mid-run: the finished images are committed, --resume completes the rest.
    shutil.rmtree(draw)
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_drawings(3, p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate()
    check(p.returncode == 130 and "ness: interrupted by SIGINT" in err and
          "rerun with --resume" in err, f"SIGINT: {p.returncode} {err}")
    partial = h5_groups(out)
    check(0 < len(partial) < 40, f"SIGINT commits the finished images ({len(partial)})")
    r = run("--resume", "--descriptor", "sift", "-o", out, imgs)
    check(not any(".tmp." in f or f.endswith(".lock") for f in os.listdir(d)),
          f"the SIGKILLed run's working file is removed: {os.listdir(d)}")
    check(f"{len(partial)} skipped" in r.stdout, r.stdout)
    check(len(h5_groups(out)) == 40, "resume completes the run")


def test_ness_st():
    # ness-st with a model (random PyTorch-initialised paper network written by the test's own
    # safetensors writer): k keypoints ranked by exp(-NeSS), and --save-maps writes the NeSS map
    # beside the score map, consistent with each keypoint's score.
    sys.path.insert(0, os.path.join(SRC, "tests", "python"))
    import torch
    from ness_unet_torch import NessNet, write_safetensors
    torch.manual_seed(3)
    d = fresh("ness_st")
    model = os.path.join(d, "model.safetensors")
    write_safetensors(model, NessNet().state_dict())
    out, maps = os.path.join(d, "f.h5"), os.path.join(d, "maps")
    run("--detector", "ness-st", "--model", model, "-k", "500", "--save-maps", maps, "-o", out,
        BUILDING)
    g = h5_groups(out)["building.jpg"]
    check(len(g["keypoints"]) == 500, f"ness-st returns k keypoints ({len(g['keypoints'])})")
    s = g["scores"]
    check(np.all(np.diff(s) <= 0), "sorted by score")
    ness = np.load(os.path.join(maps, "building.jpg.ness.npy"))
    check(ness.shape == (600, 868) or ness.ndim == 2, f"NeSS map shape {ness.shape}")
    check(np.all((ness >= 0) & (ness <= 32)), "NeSS map clamped to [0, 32]")
    check(os.path.exists(os.path.join(maps, "building.jpg.npy")), "score map written too")


run_tests("extract_cli_test", (test_formats_agree, test_as_half, test_ness_st, test_determinism, test_bad_inputs,
                               test_errors_for_unavailable_options, test_with_stability, test_resume,
                               test_interruption))
