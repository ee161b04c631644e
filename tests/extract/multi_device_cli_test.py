# SPDX-License-Identifier: MIT
# End-to-end tests of `ness extract` on several devices (docs/extraction.md section Several
# devices): two runtimes on the one PoCL device (`--device 0,0`) write, image for image, the
# file one device writes (shi-tomasi with SIFT and stability, ness-st, ss-st), and each
# device's share is printed; `--device all` runs; --resume, checkpoints, SIGINT and --shard
# work with a device list; bad device lists are clear errors (exit 1) that write nothing, and
# the one-device commands refuse lists.
# Usage: multi_device_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR (the harness:
# tests/cli/cli_harness.py).
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
from cli_harness import BUILDING, ENV, NESS, check, error_of, fresh, h5_groups, run_ness, \
    run_tests, write_ppm  # noqa: E402


def extract(*args, expect=0):
    return run_ness(["extract", "--progress", "none", *args], expect, timeout=None)


def collection(n_noise=10):
    """The bundled image and smooth noise of several sizes, some in a sub-folder."""
    d = fresh("images")
    shutil.copy(BUILDING, os.path.join(d, "a.jpg"))
    rng = np.random.default_rng(5)
    for i in range(n_noise):
        noise = rng.integers(0, 256, size=(64 + 8 * i, 96 - 4 * i, 3)).astype(np.float64)
        noise = (noise + np.roll(noise, 1, 0) + np.roll(noise, 1, 1)) / 3
        write_ppm(os.path.join(d, "sub" if i % 2 else "", f"noise{i}.ppm"), noise)
    return d


def device_shares(stdout):
    """{device line's name: images} of the per-device summary lines."""
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"^device (#\d+ .*?): (\d+) images", stdout, re.M)}


def same_groups(a, b, what):
    ga, gb = h5_groups(a), h5_groups(b)
    check(sorted(ga) == sorted(gb), f"{what}: the same images ({sorted(ga)} vs {sorted(gb)})")
    for name in ga:
        if name not in gb:
            continue
        check(sorted(ga[name]) == sorted(gb[name]), f"{what}: {name} has the same datasets")
        for key, value in ga[name].items():
            other = gb[name].get(key)
            check(other is not None and value.dtype == other.dtype and
                  np.array_equal(value, other),
                  f"{what}: {name}/{key} is bit for bit the one-device run's")
    return ga


def test_two_runtimes_write_what_one_writes():
    images = collection()
    d = fresh("two")
    one, two = os.path.join(d, "one.h5"), os.path.join(d, "two.h5")
    common = ["-k", "256", "--descriptor", "sift", "--with-stability"]
    p1 = extract(*common, "--device", "0", "-o", one, images)
    check(device_shares(p1.stdout) == {}, f"one device prints no share lines: {p1.stdout}")
    p2 = extract(*common, "--device", "0,0", "-o", two, images)
    check("devices " in p2.stderr, f"the header names both devices: {p2.stderr}")
    groups = same_groups(one, two, "--device 0,0")
    check(len(groups) == 11, f"11 images written ({len(groups)})")
    shares = re.findall(r"^device #0 .*?: (\d+) images", p2.stdout, re.M)
    check(len(shares) == 2, f"a share line per device: {p2.stdout}")
    check(sum(int(s) for s in shares) == 11, f"the shares add up to the images: {shares}")
    check(all(int(s) > 0 for s in shares), f"both runtimes detected images: {shares}")


def test_ness_st_and_ss_st_on_two_runtimes():
    d = fresh("ness_st")
    imgs = os.path.join(d, "imgs")
    rng = np.random.default_rng(9)
    for i in range(4):
        noise = rng.integers(0, 256, size=(80 + 16 * i, 112, 3)).astype(np.float64)
        write_ppm(os.path.join(imgs, f"n{i}.ppm"), (noise + np.roll(noise, 1, 1)) / 2)
    one, two = os.path.join(d, "one.h5"), os.path.join(d, "two.h5")
    extract("--detector", "ness-st", "-k", "200", "--device", "0", "-o", one, imgs)
    extract("--detector", "ness-st", "-k", "200", "--device", "0,0", "-o", two, imgs)
    check(len(same_groups(one, two, "ness-st on --device 0,0")) == 4, "4 images")
    # SS-ST draws its homographies when each detector is made: the same on every runtime.
    extract("--detector", "ss-st", "-k", "50", "--device", "0", "-o", one + ".ss.h5", imgs)
    extract("--detector", "ss-st", "-k", "50", "--device", "0,0", "-o", two + ".ss.h5", imgs)
    check(len(same_groups(one + ".ss.h5", two + ".ss.h5", "ss-st on --device 0,0")) == 4,
          "4 images")


def test_all_devices_resume_and_shard():
    images = collection(4)
    d = fresh("all")
    one, every = os.path.join(d, "one.h5"), os.path.join(d, "all.h5")
    extract("-k", "128", "-o", one, images)
    p = extract("-k", "128", "--device", "all", "-o", every, images)
    same_groups(one, every, "--device all")
    check("extracted 5 of 5" in p.stdout, p.stdout)
    # --resume with a device list: nothing left to do; a partial output is completed.
    p = extract("-k", "128", "--device", "0,0", "--resume", "-o", every, images)
    check("5 skipped" in p.stdout, f"resume skips the finished images: {p.stdout}")
    partial = os.path.join(d, "partial.h5")
    extract("-k", "128", "-o", partial, os.path.join(images, "a.jpg"))
    p = extract("-k", "128", "--device", "0, 0", "--resume", "--checkpoint-every", "1", "-o",
                partial, images)
    check("1 skipped" in p.stdout, p.stdout)
    same_groups(one, partial, "--resume on two runtimes")
    # --shard with a device list: the shards are the one-device shards.
    for k in range(2):
        extract("-k", "128", "--shard", f"{k}/2", "-o", os.path.join(d, "s1.h5"), images)
        extract("-k", "128", "--shard", f"{k}/2", "--device", "0,0", "-o",
                os.path.join(d, "s2.h5"), images)
        same_groups(os.path.join(d, f"s1.{k}-of-2.h5"), os.path.join(d, f"s2.{k}-of-2.h5"),
                    f"shard {k}/2 on two runtimes")


def test_interruption_and_resume():
    # SIGINT mid-run on two runtimes: exit 130, the output holds an input-order prefix of the
    # finished images; --resume on two runtimes completes it into the one-device file.
    d = fresh("interrupt")
    imgs = os.path.join(d, "imgs")
    os.makedirs(imgs)
    for i in range(30):
        shutil.copy(BUILDING, os.path.join(imgs, f"{i:02d}.jpg"))
    one, out, draw = os.path.join(d, "one.h5"), os.path.join(d, "f.h5"), os.path.join(d, "draw")
    extract("--descriptor", "sift", "-o", one, imgs)
    p = subprocess.Popen([NESS, "extract", "--progress", "none", "--descriptor", "sift",
                          "--device", "0,0", "--draw", draw, "-o", out, imgs],
                         env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while p.poll() is None and (not os.path.isdir(draw) or len(os.listdir(draw)) < 3):
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate()
    check(p.returncode == 130 and "interrupted by SIGINT" in err, f"SIGINT: {p.returncode} {err}")
    partial = sorted(h5_groups(out))
    print(f"   SIGINT after {len(partial)} of 30 images", flush=True)
    check(0 < len(partial) < 30, f"SIGINT commits the finished images ({len(partial)})")
    check(partial == [f"{i:02d}.jpg" for i in range(len(partial))],
          f"the finished images are an input-order prefix: {partial}")
    r = extract("--resume", "--descriptor", "sift", "--device", "0,0", "--draw", draw, "-o", out,
                imgs)
    check(f"{len(partial)} skipped" in r.stdout, r.stdout)
    same_groups(one, out, "interrupted and resumed on two runtimes")


def test_bad_device_lists():
    images = collection(1)
    d = fresh("bad")
    out = os.path.join(d, "f.h5")
    for bad, says in [("0,", "an empty entry"), (",0", "an empty entry"),
                      ("0,,0", "an empty entry"), ("all,0", "'all' stands alone"),
                      ("0,nonsense-xyz", "'nonsense-xyz' matches no OpenCL device"),
                      ("0,999", "999: no device with that index"),
                      (",".join(["0"] * 65), "more than 64 entries")]:
        p = extract("--device", bad, "-o", out, images, expect=1)
        e = error_of(p)
        check(e.startswith("ness: error: --device") and says in e,
              f"--device {bad!r}: {says!r} in {e!r}")
        check(not os.path.exists(out), f"--device {bad!r} writes nothing")
    # The one-device commands refuse a list; `ness devices` marks the listed devices.
    p = run_ness(["selfcheck", "--device", "0,0"], expect=1)
    check("names several devices" in error_of(p), error_of(p))
    p = run_ness(["devices", "--device", "0,0"])
    check(re.search(r"^selected: #0 .*, #0 ", p.stdout, re.M) is not None, p.stdout)
    p = run_ness(["devices", "--device", "0,nonsense-xyz"], expect=1)
    check("'nonsense-xyz' matches no OpenCL device" in error_of(p), error_of(p))


run_tests("multi_device_cli_test", [test_two_runtimes_write_what_one_writes,
                                    test_ness_st_and_ss_st_on_two_runtimes,
                                    test_all_devices_resume_and_shard,
                                    test_interruption_and_resume, test_bad_device_lists])
