# SPDX-License-Identifier: MIT
# End-to-end tests of the `ness match` binary: features of the bundled image, a copy of it and
# views of `ness make-benchmark homography` (exact homographies) extracted with shi-tomasi +
# RootSIFT, matched and read back as hloc reads matches (tests/match/hloc_matches.py): the
# layout and dtypes, a known answer (an image against itself and against a copy), matches that
# agree with the true homography under --verify homography, --mutual / --ratio and their
# recorded settings, the pair generators, thread independence, resume without recomputation,
# Ctrl-C, and clear errors for bad inputs (a damaged features file included).
# Usage: match_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR (the harness:
# tests/cli/cli_harness.py).
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cli"))
sys.path.insert(0, HERE)
from cli_harness import BUILDING, ENV, NESS, SCRATCH, SRC, check, error_of, fresh, run_ness, \
    run_tests  # noqa: E402
from hloc_matches import get_features, get_matches, layout_problems, names_to_pair, \
    pair_groups  # noqa: E402

IMAGES = os.path.join(SCRATCH, "images")
FEATURES = os.path.join(SCRATCH, "features.h5")
NAMES = []  # the images of FEATURES, sorted


def setup():
    """FEATURES: a.jpg, copy/a.jpg (the same file), v/1..3.ppm (viewpoint changes of the
    bundled image with exact homographies) and i/1..2.ppm (an illumination change)."""
    bench = os.path.join(SCRATCH, "bench")
    photos = fresh("photos")
    shutil.copy(BUILDING, os.path.join(photos, "building.jpg"))
    run_ness(["make-benchmark", "homography", "--photos", photos, "--output", bench,
              "--kinds", "both", "--seed", "3"])
    os.makedirs(os.path.join(IMAGES, "copy"))
    shutil.copy(BUILDING, os.path.join(IMAGES, "a.jpg"))
    shutil.copy(BUILDING, os.path.join(IMAGES, "copy", "a.jpg"))
    for kind, count in (("v", 3), ("i", 2)):
        seq = [d for d in os.listdir(bench) if d.startswith(kind + "_")][0]
        os.makedirs(os.path.join(IMAGES, kind))
        for k in range(1, count + 1):
            shutil.copy(os.path.join(bench, seq, f"{k}.ppm"), os.path.join(IMAGES, kind))
            if k > 1:
                shutil.copy(os.path.join(bench, seq, f"H_1_{k}"), os.path.join(IMAGES, kind))
    run_ness(["extract", "--progress", "none", "--detector", "shi-tomasi", "-k", "1024",
              "--descriptor", "rootsift", "--output", FEATURES, IMAGES], timeout=None)
    with h5py.File(FEATURES, "r") as f:
        f.visititems(lambda n, o: NAMES.append(n.rsplit("/", 1)[0])
                     if isinstance(o, h5py.Dataset) and n.endswith("/keypoints") else None)
    NAMES.sort()
    check(NAMES == ["a.jpg", "copy/a.jpg", "i/1.ppm", "i/2.ppm", "v/1.ppm", "v/2.ppm",
                    "v/3.ppm"], f"the features hold the images: {NAMES}")


def match(*args, expect=0):
    return run_ness(["match", "--progress", "lines", "--features", FEATURES, *args], expect,
                    timeout=None)


def write_pairs(name, lines):
    path = os.path.join(SCRATCH, name)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def all_contents(path):
    return {k: (m.tolist(), s.tolist()) for k, (m, s) in pair_groups(path).items()}


def test_self_and_copy_known_answer():
    pairs = write_pairs("self.txt", ["# an image with itself, and with a copy", "a.jpg a.jpg",
                                     "a.jpg copy/a.jpg"])
    out = os.path.join(SCRATCH, "self.h5")
    match("--pairs", pairs, "--output", out)
    check(layout_problems(out) == [], f"hloc layout: {layout_problems(out)}")
    check(set(pair_groups(out)) == {"a.jpg/a.jpg", "a.jpg/copy-a.jpg"},
          f"the groups are hloc's pair keys: {sorted(pair_groups(out))}")
    _, desc = get_features(FEATURES, "a.jpg")
    for key, (m, s) in pair_groups(out).items():
        n = len(desc)
        check(len(m) == n, f"{key}: matches0 has one entry per keypoint ({len(m)} vs {n})")
        same = m == np.arange(n)
        # An entry may be -1 only where another keypoint has the very same descriptor (the
        # nearest neighbour is then ambiguous and the mutual check drops it).
        for i in np.where(~same)[0]:
            twins = np.where(np.all(desc == desc[i], axis=1))[0]
            check(m[i] == -1 and len(twins) > 1,
                  f"{key}: matches0[{i}] = {m[i]}, not {i}, without a duplicate descriptor")
        check(same.mean() > 0.95, f"{key}: {same.mean():.3f} of the keypoints match themselves")
        check(np.allclose(s[same], 1, atol=1e-5) and np.all(s[~same] == 0),
              f"{key}: scores 1 for identical descriptors, 0 unmatched")


def homography(name):
    k = name.split("/")[1].split(".")[0]
    return np.loadtxt(os.path.join(IMAGES, "v", f"H_1_{k}"))


def test_viewpoint_matches_agree_with_the_homography():
    threshold = 3.0
    for verify in ("none", "homography"):
        out = os.path.join(SCRATCH, f"view_{verify}.h5")
        pairs = write_pairs("view.txt", ["v/1.ppm v/2.ppm", "v/1.ppm v/3.ppm"])
        match("--pairs", pairs, "--output", out, "--verify", verify, "--ransac-threshold",
              str(threshold))
        check(layout_problems(out) == [], f"hloc layout: {layout_problems(out)}")
        kp0, _ = get_features(FEATURES, "v/1.ppm")
        for other in ("v/2.ppm", "v/3.ppm"):
            kp1, _ = get_features(FEATURES, other)
            m, _ = get_matches(out, "v/1.ppm", other)
            p = np.c_[kp0[m[:, 0]], np.ones(len(m))] @ homography(other).T
            err = np.linalg.norm(p[:, :2] / p[:, 2:] - kp1[m[:, 1]], axis=1)
            good = np.mean(err < threshold) if len(m) else 0
            print(f"   {verify} v/1 -> {other}: {len(m)} matches, {good:.3f} within {threshold}"
                  f" px of the true homography")
            check(len(m) >= 100, f"{verify} v/1 -> {other}: {len(m)} matches, expected >= 100")
            if verify == "homography":
                # The inliers of the estimated homography; the true one is within a pixel.
                check(good >= 0.98, f"{other}: {good:.3f} of the inliers within {threshold} px")
                check(np.all(err < threshold + 1.5), f"{other}: inlier errors up to {err.max()}")
            else:
                check(good >= 0.7, f"{other}: {good:.3f} of the matches are correct")
    # Verification only removes matches.
    a = pair_groups(os.path.join(SCRATCH, "view_none.h5"))
    b = pair_groups(os.path.join(SCRATCH, "view_homography.h5"))
    for key in a:
        kept = b[key][0] >= 0
        check(np.all(b[key][0][kept] == a[key][0][kept]) and kept.sum() < (a[key][0] >= 0).sum(),
              f"{key}: the verified matches are a proper subset")
    out = os.path.join(SCRATCH, "view_fundamental.h5")
    match("--pairs", pairs, "--output", out, "--verify", "fundamental")
    for key, (m, _) in pair_groups(out).items():
        check((m >= 0).sum() >= 100, f"fundamental {key}: {(m >= 0).sum()} inliers")


def test_mutual_and_ratio_options():
    pairs = write_pairs("one_pair.txt", ["v/1.ppm v/2.ppm"])
    key = names_to_pair("v/1.ppm", "v/2.ppm")
    got = {}
    for name, args in (("nn", ["--ratio", "none", "--no-mutual"]),
                       ("mutual", ["--ratio", "none"]),
                       ("ratio", ["--ratio", "0.8"])):
        out = os.path.join(SCRATCH, f"rule_{name}.h5")
        match("--pairs", pairs, "--output", out, *args)
        got[name] = pair_groups(out)[key][0]
        with h5py.File(out, "r") as f:
            attrs = {k: v.decode() if isinstance(v, bytes) else str(v) for k, v in f.attrs.items()}
        print(f"   {name}: {(got[name] >= 0).sum()} matches, settings {attrs}")
        check(attrs.get("mutual") == ("off" if name == "nn" else "on") and
              attrs.get("ratio") == ("0.8" if name == "ratio" else "none"),
              f"{name}: the settings are recorded: {attrs}")
    check(np.all(got["nn"] >= 0), "no mutual check, no ratio: every keypoint has its neighbour")
    for strict, loose in (("mutual", "nn"), ("ratio", "mutual")):
        kept = got[strict] >= 0
        check(np.all(got[strict][kept] == got[loose][kept]) and
              kept.sum() < (got[loose] >= 0).sum(), f"{strict} keeps a subset of {loose}")


def test_exhaustive_and_sequential_pairs():
    out = os.path.join(SCRATCH, "exhaustive.h5")
    match("--exhaustive", "--output", out)
    expected = {names_to_pair(NAMES[i], NAMES[j]) for i in range(7) for j in range(i + 1, 7)}
    check(set(pair_groups(out)) == expected and len(expected) == 21,
          f"exhaustive: 21 pairs, got {len(pair_groups(out))}")
    check(layout_problems(out) == [], f"hloc layout: {layout_problems(out)}")
    out = os.path.join(SCRATCH, "sequential.h5")
    p = match("--sequential", "2", "--output", out)
    expected = {names_to_pair(NAMES[i], NAMES[j]) for i in range(7) for j in (i + 1, i + 2)
                if j < 7}
    check(set(pair_groups(out)) == expected and len(expected) == 11,
          f"sequential 2: 11 pairs, got {sorted(pair_groups(out))}")
    check("matched 11 of 11 pairs" in p.stdout, f"summary line: {p.stdout}")


def test_threads_give_identical_contents():
    outs = []
    for threads in ("1", "2"):
        out = os.path.join(SCRATCH, f"threads{threads}.h5")
        match("--exhaustive", "--verify", "homography", "--threads", threads, "--output", out)
        outs.append(all_contents(out))
    check(len(outs[0]) == 21 and outs[0] == outs[1], "--threads 1 and 2 give the same matches")
    with h5py.File(os.path.join(SCRATCH, "threads1.h5"), "r") as f1, \
            h5py.File(os.path.join(SCRATCH, "threads2.h5"), "r") as f2:
        check(dict(f1.attrs) == dict(f2.attrs), "and the same settings")


def test_resume_completes_without_recomputing():
    out = os.path.join(SCRATCH, "resume.h5")
    first = [f"{NAMES[0]} {NAMES[j]}" for j in range(1, 4)]
    match("--pairs", write_pairs("first.txt", first), "--output", out)
    # Mark a stored group: a recomputed pair would lose the mark.
    key = names_to_pair(NAMES[0], NAMES[1])
    with h5py.File(out, "r+") as f:
        f[key]["matching_scores0"][...] = 0.25
    before = all_contents(out)
    p = match("--exhaustive", "--resume", "--output", out)
    check("matched 18 of 21 pairs" in p.stdout and "3 skipped" in p.stdout,
          f"resume matches the 18 others: {p.stdout}")
    after = all_contents(out)
    check(all(after[k] == before[k] for k in before), "the stored groups are unchanged")
    check(len(after) == 21, f"the output holds every pair: {len(after)}")
    plain = os.path.join(SCRATCH, "plain.h5")
    match("--exhaustive", "--output", plain)
    expected = all_contents(plain)
    check(all(after[k] == expected[k] for k in expected if k != key),
          "the added pairs equal a fresh run's")
    p = match("--exhaustive", "--resume", "--output", out, "--ratio", "0.9", expect=1)
    check("ratio" in error_of(p) and out in error_of(p),
          f"resume with another ratio is refused: {error_of(p)}")
    p = match("--exhaustive", "--resume", "--output", out)
    check("matched 0 of 21 pairs" in p.stdout and "21 skipped" in p.stdout,
          f"a complete output: nothing to do: {p.stdout}")


def test_interrupt_commits_the_pairs_done():
    out = os.path.join(SCRATCH, "interrupted.h5")
    # 49 lines, 28 distinct pairs (21 and 7 self-pairs), in batches of 8 with --threads 1.
    pairs = write_pairs("many.txt", [f"{a} {b}" for a in NAMES for b in NAMES])
    proc = subprocess.Popen([NESS, "match", "--progress", "none", "--features", FEATURES,
                             "--pairs", pairs, "--output", out, "--verify", "fundamental",
                             "--threads", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    # The working file exists once the run has started (its signal handler is set by then).
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not any(
            f.startswith("interrupted.h5.tmp.") for f in os.listdir(SCRATCH)):
        time.sleep(0.005)
    time.sleep(1.5)  # usually a batch or two (8 pairs each) are done by then
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    if proc.returncode == 0:
        # Finished before the signal came: the output is complete.
        check(len(pair_groups(out)) == 28, f"a finished run holds 28 pairs: {stdout}")
        return
    check(proc.returncode == 130 and "rerun with --resume" in stderr,
          f"Ctrl-C: exit {proc.returncode}, {stderr}")
    done = len(pair_groups(out))
    print(f"   interrupted with {done} of 28 pairs done")
    check(0 <= done < 28, f"the output holds the {done} pairs done")
    p = match("--pairs", pairs, "--output", out, "--verify", "fundamental", "--resume")
    check(f"{done} skipped" in p.stdout and len(pair_groups(out)) == 28,
          f"resume completes it: {p.stdout}")


def test_bad_inputs_are_clear_errors():
    out = os.path.join(SCRATCH, "bad.h5")
    bad = write_pairs("bad_pairs.txt", ["a.jpg copy/a.jpg", "a.jpg v/1.ppm i/1.ppm"])
    p = match("--pairs", bad, "--output", out, expect=1)
    check(f"{bad}:2:" in error_of(p), f"a bad line names the file and line: {error_of(p)}")
    unknown = write_pairs("unknown.txt", ["a.jpg v/1.ppm", "", "a.jpg nope.jpg"])
    p = match("--pairs", unknown, "--output", out, expect=1)
    check(f"{unknown}:3: image 'nope.jpg' is not in the features file {FEATURES}" in error_of(p),
          f"an unknown image names the file, line and image: {error_of(p)}")
    p = match("--pairs", os.path.join(SCRATCH, "missing.txt"), "--output", out, expect=1)
    check("missing.txt" in error_of(p), f"a missing pairs file is named: {error_of(p)}")
    nodesc = os.path.join(SCRATCH, "nodesc.h5")
    run_ness(["extract", "--progress", "none", "-k", "64", "--output", nodesc,
              os.path.join(IMAGES, "a.jpg")], timeout=None)
    p = run_ness(["match", "--features", nodesc, "--pairs", write_pairs("aa.txt", ["a.jpg a.jpg"]),
                  "--output", out], 1)
    check(nodesc in error_of(p) and "no descriptors" in error_of(p),
          f"missing descriptors name the file: {error_of(p)}")
    p = run_ness(["match", "--features", os.path.join(SCRATCH, "none.h5"), "--exhaustive",
                  "--output", out], 1)
    check("none.h5" in error_of(p), f"a missing features file is named: {error_of(p)}")
    notes = write_pairs("not_hdf5.h5", ["not an hdf5 file"])
    p = run_ness(["match", "--features", notes, "--exhaustive", "--output", out], 1)
    check("not_hdf5.h5" in error_of(p), f"a non-HDF5 features file is named: {error_of(p)}")
    # A damaged file (one that crashes libhdf5's group lookup in-process): an error naming it.
    damaged = os.path.join(SCRATCH, "damaged.h5")
    shutil.copy(os.path.join(SRC, "tests", "extract", "data", "libhdf5_crash.h5"), damaged)
    p = run_ness(["match", "--features", damaged, "--pairs", write_pairs("ab.txt", ["a b"]),
                  "--output", out], 1)
    check(damaged in error_of(p), f"a damaged features file is named: {error_of(p)}")
    p = match("--exhaustive", "--output", FEATURES, expect=1)
    check("the output is the features file" in error_of(p), f"output = features: {error_of(p)}")
    p = match("--output", out, expect=1)
    check("exactly one of" in error_of(p), f"no pair source: {error_of(p)}")
    p = match("--exhaustive", "--sequential", "2", "--output", out, expect=1)
    check("exactly one of" in error_of(p), f"two pair sources: {error_of(p)}")
    for args, what in ((["--ratio", "0"], "--ratio"), (["--ratio", "x"], "--ratio"),
                       (["--threads", "0"], "--threads"), (["--verify", "affine"], "affine"),
                       (["--sequential", "-1"], "--sequential")):
        argv = args if "--sequential" in args else ["--exhaustive", *args]
        p = match(*argv, "--output", out, expect=1)
        check(what in error_of(p), f"{args}: {error_of(p)}")
    check(not os.path.exists(out), "no output was written by the failed runs")


if __name__ == "__main__":
    setup()
    run_tests("match_cli_test", [
        test_self_and_copy_known_answer,
        test_viewpoint_matches_agree_with_the_homography,
        test_mutual_and_ratio_options,
        test_exhaustive_and_sequential_pairs,
        test_threads_give_identical_contents,
        test_resume_completes_without_recomputing,
        test_interrupt_commits_the_pairs_done,
        test_bad_inputs_are_clear_errors,
    ])
