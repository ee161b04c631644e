# SPDX-License-Identifier: MIT
# End-to-end tests of `ness extract --shard K/N` and `ness merge`: three shards of a small
# collection (shi-tomasi) are non-empty, disjoint and merge into the unsharded run's file image
# for image; --resume per shard; npz shards side by side in one folder; bad --shard values,
# merges of other settings, duplicate images, an output that is an input, a missing shard and a
# damaged input are clear errors (exit 1).
# Usage: shard_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR (the harness:
# tests/cli/cli_harness.py).
import glob
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
from cli_harness import BUILDING, ENV, NESS, SRC, check, error_of, fresh, h5_groups, run_ness, \
    run_tests, write_ppm  # noqa: E402

def fast(detector="shi-tomasi", k="128"):
    return ["--detector", detector, "-k", k, "--progress", "none"]


def extract(*args, expect=0, detector="shi-tomasi", k="128"):
    return run_ness(["extract", *fast(detector, k), *args], expect, timeout=None)


def merge(*args, expect=0):
    return run_ness(["merge", *args], expect)


def h5_attrs(path):
    with h5py.File(path, "r") as f:
        return {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f.attrs.items()}


def shard_of(name, n):
    """FNV-1a 64 of the name's bytes, modulo n (ness/shard.hpp), computed independently."""
    h = 14695981039346656037
    for byte in name.encode():
        h = ((h ^ byte) * 1099511628211) % 2**64
    return h % n


def collection():
    """Seven small images: the bundled one twice and smooth noise in sub-folders."""
    d = fresh("images")
    shutil.copy(BUILDING, os.path.join(d, "a.jpg"))
    os.makedirs(os.path.join(d, "sub"))
    shutil.copy(BUILDING, os.path.join(d, "sub", "B.JPG"))
    rng = np.random.default_rng(11)
    for i in range(5):
        noise = rng.integers(0, 256, size=(48 + 8 * i, 64, 3)).astype(np.float64)
        noise = (noise + np.roll(noise, 1, 0) + np.roll(noise, 1, 1)) / 3
        write_ppm(os.path.join(d, "sub" if i % 2 else "", f"noise{i}.ppm"), noise)
    return d


def test_shards_merge_into_the_unsharded_file():
    images = collection()
    out = fresh("shards")
    whole = os.path.join(out, "whole.h5")
    extract("-o", whole, images)
    g_whole = h5_groups(whole)
    check(len(g_whole) == 7, f"unsharded run: {sorted(g_whole)}")
    names = {}
    for k in range(3):
        p = extract("--shard", f"{k}/3", "-o", os.path.join(out, "f.h5"), images)
        shard = os.path.join(out, f"f.{k}-of-3.h5")
        check(f"output: {shard}" in p.stdout, f"shard {k} writes {shard}: {p.stdout}")
        check(f"shard {k}/3: " in p.stderr and " of the 7 image(s)" in p.stderr, p.stderr)
        names[k] = h5_groups(shard)
        check(len(names[k]) > 0, f"shard {k} is not empty")
        check(h5_attrs(shard).get("shard") == f"{k}/3", f"shard {k} records its shard")
        check(all(shard_of(n, 3) == k for n in names[k]), f"shard {k} by FNV-1a: {names[k]}")
    check(not os.path.exists(os.path.join(out, "f.h5")), "no unsharded output written")
    seen = [n for k in range(3) for n in names[k]]
    check(len(seen) == len(set(seen)), f"shards overlap: {seen}")
    check(sorted(seen) == sorted(g_whole), f"shards cover the collection: {sorted(seen)}")

    merged = os.path.join(out, "merged.h5")
    p = merge("-o", merged, *sorted(glob.glob(os.path.join(out, "f.*-of-3.h5"))))
    check("merged 7 images from 3 file(s) (shards of 3)" in p.stdout, p.stdout)
    g = h5_groups(merged)
    check(sorted(g) == sorted(g_whole), f"merged names {sorted(g)}")
    for name, arrays in g_whole.items():
        got = g.get(name, {})
        check(sorted(got) == sorted(arrays), f"datasets of {name}: {sorted(got)}")
        for key, value in arrays.items():
            check(key in got and got[key].dtype == value.dtype and np.array_equal(got[key], value),
                  f"merged {name}/{key} equals the unsharded run's")
    attrs, attrs_whole = h5_attrs(merged), h5_attrs(whole)
    check(attrs == attrs_whole, f"merged settings {attrs} != unsharded {attrs_whole}")
    # The merged file resumes as the unsharded output: nothing left to do.
    p = extract("--resume", "-o", merged, images)
    check("extracted 0 of 7 images" in p.stdout and "7 skipped" in p.stdout, p.stdout)

    # --resume per shard: shard 1 again, with one image more in the collection.
    write_ppm(os.path.join(images, "late", "new5.ppm"),
              np.random.default_rng(3).integers(0, 256, size=(40, 40, 3)))
    p = extract("--resume", "--shard", "1/3", "-o", os.path.join(out, "f.h5"), images)
    late = 1 if shard_of("late/new5.ppm", 3) == 1 else 0
    check(late == 1, "the late image falls in shard 1")
    n1 = len(names[1])
    check(f"extracted {late} of {n1 + late} images" in p.stdout and f"{n1} skipped" in p.stdout,
          "resume of shard 1: " + p.stdout)
    p = extract("--resume", "--shard", "1/3", "-o", os.path.join(out, "f.h5"), images,
                expect=1, detector="harris")
    check("detector = shi-tomasi" in p.stderr, "shard resume checks settings: " + p.stderr)


def test_npz_shards_share_one_folder():
    images = collection()
    out = fresh("npz")
    whole, shared = os.path.join(out, "whole"), os.path.join(out, "shared")
    extract("--format", "npz", "-o", whole, images)
    # The three shards at once, into one folder (one lock per shard).
    procs = [subprocess.Popen([NESS, "extract", *fast(), "--format", "npz", "--shard", f"{k}/3",
                               "-o", shared, images], env=ENV, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in range(3)]
    for k, proc in enumerate(procs):
        stdout, stderr = proc.communicate(timeout=300)
        check(proc.returncode == 0, f"npz shard {k}: exit {proc.returncode}\n{stdout}{stderr}")

    def files(d):
        return sorted(os.path.relpath(p, d) for p in glob.glob(os.path.join(d, "**", "*"),
                                                               recursive=True)
                      if os.path.isfile(p))
    check(files(shared) == files(whole), f"npz shards {files(shared)} != {files(whole)}")
    for rel in files(whole):
        if rel.endswith(".npz"):
            with np.load(os.path.join(whole, rel)) as a, np.load(os.path.join(shared, rel)) as b:
                check(np.array_equal(a["keypoints"], b["keypoints"]), f"npz {rel} keypoints")
    check(not glob.glob(os.path.join(out, "*.lock")), "locks released")


def test_bad_shards():
    images = collection()
    out = os.path.join(fresh("bad_shards"), "f.h5")
    for value, reason in [("3/3", "K must be in [0, N - 1] = [0, 2]"), ("1", "expected K/N"),
                          ("0/0", "N must be in"), ("-1/2", "decimal integers"),
                          ("a/3", "decimal integers")]:
        p = extract("--shard", value, "-o", out, images, expect=1)
        e = error_of(p)
        check(f"--shard = '{value}': " in e and reason in e, f"--shard {value}: {e}")
    check(not glob.glob(os.path.join(os.path.dirname(out), "*")), "nothing written")
    # An hdf5 --output that is a directory stays an error, sharded or not.
    p = extract("--shard", "0/2", "-o", os.path.dirname(out), images, expect=1)
    check("is a directory" in error_of(p), error_of(p))
    # A COLMAP database is one file: sharding it is refused before anything is written.
    db = os.path.join(os.path.dirname(out), "database.db")
    p = extract("--shard", "0/2", "--format", "colmap-db", "-o", db, images, expect=1)
    check("--shard with --format colmap-db" in error_of(p), error_of(p))
    check(not os.path.exists(db), "no database written")


def test_merge_refusals():
    images = collection()
    out = fresh("refusals")
    s = [os.path.join(out, f"f.{k}-of-3.h5") for k in range(3)]
    for k in range(3):
        extract("--shard", f"{k}/3", "-o", os.path.join(out, "f.h5"), images)
    merged = os.path.join(out, "m.h5")

    # Missing shard: an error naming it, unless --allow-missing.
    p = merge("-o", merged, s[0], s[2], expect=1)
    check("1 of the 3 shards are not among the inputs (K = 1 of N = 3)" in error_of(p)
          and "--allow-missing" in error_of(p), error_of(p))
    check(not os.path.exists(merged), "no output after a refused merge")
    p = merge("--allow-missing", "-o", merged, s[0], s[2])
    check("1 of the 3 shards missing (--allow-missing): K = 1" in p.stderr, p.stderr)
    check(sorted(h5_groups(merged)) == sorted(list(h5_groups(s[0])) + list(h5_groups(s[2]))),
          "merge without shard 1")

    # The output is an input.
    before = open(s[1], "rb").read()
    p = merge("-o", s[1], *s, expect=1)
    check(f"the output {s[1]} is the input {s[1]}" in error_of(p), error_of(p))
    check(open(s[1], "rb").read() == before, "the input is untouched")

    # Other settings (k): refused naming the setting.
    other = fresh("refusals_other")
    extract("--shard", "1/3", "-o", os.path.join(other, "f.h5"), images, k="64")
    p = merge("-o", merged, s[0], os.path.join(other, "f.1-of-3.h5"), s[2], expect=1)
    check("different settings" in error_of(p) and "num_keypoints = 128 vs 64" in p.stderr,
          p.stderr)

    # Duplicate images across inputs: each reported.
    one, two = os.path.join(out, "one.h5"), os.path.join(out, "two.h5")
    extract("-o", one, os.path.join(images, "a.jpg"), os.path.join(images, "noise0.ppm"))
    extract("-o", two, os.path.join(images, "a.jpg"), os.path.join(images, "noise2.ppm"))
    p = merge("-o", merged, one, two, expect=1)
    check(f"image 'a.jpg' is in both {one} and {two}" in p.stderr, p.stderr)

    # A damaged input (libhdf5 crashes on it): an error naming the file, no crash.
    crash = os.path.join(out, "crash.h5")
    shutil.copy(os.path.join(SRC, "tests", "extract", "data", "libhdf5_crash.h5"), crash)
    p = merge("-o", merged, s[0], crash, expect=1)
    check(error_of(p).startswith(f"ness: error: {crash}: "), error_of(p))
    # One whose image groups crash libhdf5's H5Ocopy (tests/extract/feature_merge_test).
    copy_crash = os.path.join(out, "copy_crash.h5")
    shutil.copy(os.path.join(SRC, "tests", "extract", "data", "libhdf5_copy_crash.h5"), copy_crash)
    p = merge("-o", merged, copy_crash, expect=1)
    check(f"{copy_crash}: ness merge: damaged file: the reader crashed" in error_of(p),
          error_of(p))
    p = merge("-o", merged, os.path.join(out, "absent.h5"), expect=1)
    check("absent.h5: no such file" in error_of(p), error_of(p))


run_tests("shard_cli_test", [test_shards_merge_into_the_unsharded_file,
                             test_npz_shards_share_one_folder, test_bad_shards,
                             test_merge_refusals])
