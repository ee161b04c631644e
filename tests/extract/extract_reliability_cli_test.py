# SPDX-License-Identifier: MIT
# `ness extract` tried as a hostile user would: option values out of range, resource limits,
# inputs that are not regular files or are huge, corrupt images, list entries and names that
# would write outside the output folders or over the inputs, name collisions, concurrent
# writers, resume with other settings, and hard kills. Every case must end in a clear
# `ness: error: ...` naming the file and the problem (rc 1), never a crash, a hang or data loss.
# Usage: extract_reliability_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR [TEST_NAME...] (the
# harness: tests/cli/cli_harness.py).
import hashlib
import math
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cli"))
from cli_harness import BUILDING, ENV, NESS, SCRATCH, SRC, check, error_of, fresh, run_ness, \
    run_tests, write_ppm  # noqa: E402


def run(*args, expect=0, preexec=None, timeout=300, command="extract"):
    return run_ness([command, *(["--progress", "none"] if command == "extract" else []), *args],
                    expect, preexec, timeout)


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
    p = run("--threads", "2", "-o", os.path.join(d, "ok.h5"), BUILDING, preexec=limits,
            expect=None)
    # A device driver that needs more address space than the limit would fail here: that is a
    # failure of this test's assumptions, reported as such rather than skipped.
    check(p.returncode == 0, "2 threads must run under the limits: " + p.stderr[-500:])
    p = run("--threads", "200", "-o", os.path.join(d, "f.h5"), BUILDING, preexec=limits,
            expect=1)
    check("thread" in error_of(p) and "200" in error_of(p), "thread failure message: " + p.stderr)


def test_not_regular_files():
    # A FIFO named like an image blocked the decoder for ever (and Ctrl-C with it); /dev/zero
    # was read until memory ran out (a 4 GB address-space limit keeps that from the machine).
    d = fresh("fifo")
    fifo = os.path.join(d, "fifo.png")
    os.mkfifo(fifo)
    with open(os.path.join(d, "list.txt"), "w") as f:
        f.write("fifo.png\n")

    def limit():
        if not os.environ.get("NESS_TEST_NO_RLIMIT"):
            resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    for inputs in ([fifo], ["--root", d, os.path.join(d, "list.txt")], ["/dev/zero"]):
        p = run("-o", os.path.join(d, "f.h5"), *inputs, expect=1, timeout=60, preexec=limit)
        what = "a character device" if inputs == ["/dev/zero"] else "a FIFO"
        check(f"not a regular file ({what})" in p.stderr, f"{inputs}: {p.stderr}")


def test_header_size_before_decoding():
    # A PNG whose header declares 60000 x 60000 was reported as "corrupt PNG data".
    d = fresh("huge")
    png = _png(32, 32)
    huge = bytearray(png)
    huge[16:24] = (60000).to_bytes(4, "big") * 2
    with open(os.path.join(d, "huge.png"), "wb") as f:
        f.write(bytes(huge))
    p = run("-o", os.path.join(d, "f.h5"), os.path.join(d, "huge.png"), expect=1)
    check("huge.png: the PNG header declares 60000 x 60000 (3600000000 pixels), more than the "
          "device limit of" in p.stderr, "declared size message: " + p.stderr)
    p = run("--max-pixels", "1000", "-o", os.path.join(d, "f.h5"), BUILDING, expect=1)
    check("building.jpg: the JPEG header declares 868 x 600 (520800 pixels), more than the "
          "--max-pixels limit of 1000 pixels" in p.stderr, "--max-pixels message: " + p.stderr)


def test_ness_st_memory_model():
    # NeSS-ST needs more memory per pixel than the classical detectors (docs/reliability.md,
    # section Memory of NeSS-ST): a 4000 x 4000 image ran 15 s and 7.2 GB into the U-Net, then
    # failed with "Conv3x3Forward: index 2306304576 exceeds the kernels' int range". The U-Net
    # now runs in tiles, and the pixel limit of NeSS-ST is the device's memory less one tile
    # (2.4 GB) at 150 bytes per pixel, against 40 for the others; an image between the two
    # limits is refused from its header for NeSS-ST alone, and the run's other image is
    # still written.
    devices = subprocess.run([NESS, "devices"], capture_output=True, text=True).stdout
    mib = int(re.search(r"^\* .*?(\d+) MiB;", devices, re.M).group(1))
    memory = mib << 20
    ness_limit = min((memory - 1450 * 1280 * 1280) // 150, (1 << 31) - 1)
    classic_limit = min(memory // 40, (1 << 31) - 1)
    side = int(math.sqrt(ness_limit * 1.01)) + 1  # `ness devices` rounds down to MiB
    check(side * side < classic_limit and side < 65536,
          f"a device ({mib} MiB) where the two limits differ: {ness_limit} / {classic_limit}")
    d = fresh("ness_limit")
    huge = bytearray(_png(32, 32))
    huge[16:24] = side.to_bytes(4, "big") * 2
    with open(os.path.join(d, "huge.png"), "wb") as f:
        f.write(bytes(huge))
    img = os.path.join(d, "small.ppm")
    small_image(img)
    out = os.path.join(d, "n.h5")
    p = run("--detector", "ness-st", "-k", "50", "-o", out, os.path.join(d, "huge.png"), img,
            expect=1)
    check(f"huge.png: the PNG header declares {side} x {side} ({side * side} pixels), more than "
          "the device limit of" in p.stderr and "(NeSS-ST on" in p.stderr,
          "NeSS-ST limit message: " + p.stderr)
    check(list(h5_images(out)) == ["small.ppm"], "the other image is written: " + p.stderr)
    # The classical detectors decode the same header (and find the file truncated).
    p = run("-o", os.path.join(d, "s.h5"), os.path.join(d, "huge.png"), expect=1)
    check("more than the device limit" not in p.stderr and "huge.png" in p.stderr,
          "shi-tomasi limit: " + p.stderr)


def _png(w, h):
    """An 8-bit grey PNG of w x h noise, written with zlib only."""
    import struct
    import zlib
    rng = np.random.default_rng(3)
    raw = b"".join(b"\0" + rng.integers(0, 256, w, dtype=np.uint8).tobytes() for _ in range(h))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_corrupt_jpeg():
    # Flipped bytes and a body cut short (with an end marker) decoded with only libjpeg's
    # warning on stderr, without the file name, and rc 0.
    d = fresh("corrupt")
    jpg = open(BUILDING, "rb").read()
    flipped = bytearray(jpg)
    for i in range(len(jpg) // 3, len(jpg) // 3 + 64):
        if flipped[i] not in (0x00, 0xFF):
            flipped[i] ^= 0xFF
    with open(os.path.join(d, "flipped.jpg"), "wb") as f:
        f.write(bytes(flipped))
    with open(os.path.join(d, "cut.jpg"), "wb") as f:
        f.write(jpg[: len(jpg) // 2] + b"\xff\xd9")
    for name in ("flipped.jpg", "cut.jpg"):
        path = os.path.join(d, name)
        p = run("-o", os.path.join(d, "f.h5"), path, expect=1)
        check(f"{path}: corrupt JPEG data (" in p.stderr and "--accept-corrupt" in p.stderr,
              f"{name}: {p.stderr}")
        p = run("--accept-corrupt", "-o", os.path.join(d, "f.h5"), path)
        check("extracted 1 of 1" in p.stdout, f"--accept-corrupt {name}: {p.stdout}")


def test_list_entries_outside_the_outputs():
    # An absolute list entry wrote the drawing over the input; '../' wrote outside --root and
    # outside the maps folder.
    d = fresh("outside")
    os.makedirs(os.path.join(d, "t2"))
    photo = os.path.join(d, "t2", "photo.png")
    with open(photo, "wb") as f:
        f.write(_png(64, 48))
    before = digest(photo)
    with open(os.path.join(d, "abs.txt"), "w") as f:
        f.write(photo + "\n")
    p = run("-o", os.path.join(d, "t2.h5"), "--draw", os.path.join(d, "t2draw"),
            os.path.join(d, "abs.txt"), expect=1)
    check("abs.txt:1: '" + photo + "' is an absolute path" in error_of(p), p.stderr)
    check(digest(photo) == before, "the input is untouched")
    check(not os.path.exists(os.path.join(d, "t2draw")) and
          not os.path.exists(os.path.join(d, "t2.h5")), "nothing written")
    os.makedirs(os.path.join(d, "root"))
    os.makedirs(os.path.join(d, "outside"))
    secret = os.path.join(d, "outside", "secret.png")
    shutil.copy(photo, secret)
    with open(os.path.join(d, "root", "up.txt"), "w") as f:
        f.write("../outside/secret.png\n")
    p = run("--root", os.path.join(d, "root"), "-o", os.path.join(d, "up.h5"), "--draw",
            os.path.join(d, "draw"), "--save-maps", os.path.join(d, "maps"),
            os.path.join(d, "root", "up.txt"), expect=1)
    check("up.txt:1: '../outside/secret.png' leaves the root" in error_of(p), p.stderr)
    check(digest(secret) == before and sorted(os.listdir(os.path.join(d, "outside"))) ==
          ["secret.png"], "nothing written outside: " + str(os.listdir(os.path.join(d, "outside"))))


def test_outputs_never_replace_inputs():
    # `--draw same same` replaced the input PNGs with their drawings (rc 0); the drawings of
    # x.png and x.jpg collided silently.
    d = fresh("same")
    same = os.path.join(d, "same")
    os.makedirs(same)
    for name in ("a.png", "b.png"):
        with open(os.path.join(same, name), "wb") as f:
            f.write(_png(64, 48))
    before = tree(same)
    p = run("-o", os.path.join(d, "same.h5"), "--draw", same, same, expect=1)
    check("the drawing of 'a.png' (" in error_of(p) + p.stderr and
          "would replace the input" in p.stderr, "drawing over the input: " + p.stderr)
    check(tree(same) == before and not os.path.exists(os.path.join(d, "same.h5")),
          "inputs untouched, nothing written")
    # The per-image formats and the maps: an npz output into the input folder is fine (no
    # input is named <name>.npz), a drawing folder beside it too.
    p = run("--format", "npz", "-o", same, same)
    check(sorted(os.listdir(same)) == ["a.png", "a.png.npz", "b.png", "b.png.npz",
                                       "ness_settings.json"],
          "npz beside the inputs: " + str(os.listdir(same)))
    xy = os.path.join(d, "xy")
    os.makedirs(xy)
    for name in ("x.png", "x.jpg"):
        shutil.copy(BUILDING, os.path.join(xy, name))
    p = run("-o", os.path.join(d, "xy.h5"), "--draw", os.path.join(d, "xydraw"), xy, expect=1)
    check("the drawing of 'x.png' and the drawing of 'x.jpg' would both be" in p.stderr,
          "colliding drawings: " + p.stderr)
    check(not os.path.exists(os.path.join(d, "xydraw")), "no drawing written")
    # -o naming an input image, or an existing directory, fails before any work.
    p = run("-o", os.path.join(xy, "x.png"), os.path.join(xy, "x.png"), expect=1)
    check("would replace the input" in p.stderr, "-o over an input: " + p.stderr)
    p = run("-o", xy, os.path.join(xy, "x.png"), expect=1)
    check(xy + ": is a directory" in error_of(p), "-o a directory: " + p.stderr)


def test_nested_names():
    # d1/x.jpg and d2/x.jpg/y.jpg: "extracted 2 of 2", rc 0, but the group x.jpg/y.jpg was
    # deleted by writing x.jpg.
    d = fresh("nested")
    os.makedirs(os.path.join(d, "d1"))
    os.makedirs(os.path.join(d, "d2", "x.jpg"))
    shutil.copy(BUILDING, os.path.join(d, "d1", "x.jpg"))
    shutil.copy(BUILDING, os.path.join(d, "d2", "x.jpg", "y.jpg"))
    out = os.path.join(d, "f.h5")
    p = run("-o", out, os.path.join(d, "d1"), os.path.join(d, "d2"), expect=1)
    check("image 'x.jpg/y.jpg' (" + os.path.join(d, "d2", "x.jpg", "y.jpg") +
          ") would be a group inside image 'x.jpg' (" + os.path.join(d, "d1", "x.jpg") + ")"
          in p.stderr, "nested names refused: " + p.stderr)
    check(not os.path.exists(out), "nothing written")
    # Resuming a file that holds x.jpg/y.jpg with x.jpg: refused too, the group kept.
    run("-o", out, os.path.join(d, "d2"))
    p = run("--resume", "-o", out, os.path.join(d, "d1"), expect=1)
    check("would be a group inside image 'x.jpg'" in p.stderr, "resume: " + p.stderr)
    with h5py.File(out, "r") as f:
        check("x.jpg/y.jpg/keypoints" in f, "x.jpg/y.jpg kept")
    # npz has no such problem: x.jpg.npz and x.jpg/y.jpg.npz are different files.
    p = run("--format", "npz", "-o", os.path.join(d, "npz"), os.path.join(d, "d1"),
            os.path.join(d, "d2"))
    check("extracted 2 of 2" in p.stdout, "npz: " + p.stdout)


def collection(name, n, source=BUILDING):
    d = fresh(name)
    imgs = os.path.join(d, "imgs")
    os.makedirs(imgs)
    for i in range(n):
        shutil.copy(source, os.path.join(imgs, f"{i:02d}.jpg"))
    return d, imgs


def h5_images(path):
    with h5py.File(path, "r") as f:
        out = {}
        f.visititems(lambda n, o: out.__setitem__(n.rsplit("/", 1)[0], o.shape)
                     if isinstance(o, h5py.Dataset) and n.endswith("/keypoints") else None)
        return out


def test_second_writer_is_refused():
    # Two processes on one output both reported success and the file held one run's images.
    d, imgs = collection("lock", 16)
    for fmt, out in (("hdf5", os.path.join(d, "f.h5")), ("npz", os.path.join(d, "npz"))):
        first = subprocess.Popen([NESS, "extract", "--progress", "none", "--format", fmt,
                                  "--descriptor", "sift", "-o", out, imgs], env=ENV,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        end = time.time() + 120
        while first.poll() is None and not os.path.exists(out + ".lock") and time.time() < end:
            time.sleep(0.01)
        p = run("--format", fmt, "-o", out, imgs, expect=1)
        check(f"{out} is being written by another process (pid {first.pid}, lock file "
              f"{out}.lock)" in error_of(p), f"{fmt}: second writer refused: {p.stderr}")
        stdout, stderr = first.communicate()
        check(first.returncode == 0 and "extracted 16 of 16" in stdout, f"{fmt}: first: {stderr}")
        check(not os.path.exists(out + ".lock"), f"{fmt}: lock file removed")
    check(len(h5_images(os.path.join(d, "f.h5"))) == 16, "the first run's images")


def test_resume_refuses_other_settings():
    # A different --model, or --with-stability on a file made without it, was accepted and
    # the file mixed keypoints of two configurations.
    d = fresh("settings")
    img = os.path.join(d, "small.ppm")
    small_image(img)
    out = os.path.join(d, "s.h5")
    run("-o", out, img)
    p = run("--resume", "--with-stability", "-o", out, img, BUILDING, expect=1)
    check("was made with with_stability = off, this run has with_stability = on" in error_of(p),
          "--with-stability on resume: " + p.stderr)
    model_a = os.path.join(SRC, "models", "ness-st.safetensors")
    model_b = os.path.join(d, "other.safetensors")
    data = bytearray(open(model_a, "rb").read())
    data[-4] ^= 1  # the lowest mantissa bit of the last weight: another, still finite, model
    open(model_b, "wb").write(bytes(data))
    sha_a = hashlib.sha256(open(model_a, "rb").read()).hexdigest()
    sha_b = hashlib.sha256(bytes(data)).hexdigest()
    ness = os.path.join(d, "ness.h5")
    run("--detector", "ness-st", "--model", model_a, "-k", "50", "-o", ness, img)
    with h5py.File(ness, "r") as f:
        got = f.attrs.get("model_sha256")
        check((got.decode() if isinstance(got, bytes) else got) == sha_a, "model sha256 recorded")
    p = run("--resume", "--detector", "ness-st", "--model", model_b, "-k", "50", "-o", ness, img,
            BUILDING, expect=1)
    check(f"was made with model_sha256 = {sha_a}, this run has model_sha256 = {sha_b}"
          in error_of(p), "other model on resume: " + p.stderr)
    npz = os.path.join(d, "npz")
    run("--format", "npz", "-o", npz, img)
    check(os.path.exists(os.path.join(npz, "ness_settings.json")), "npz settings file")
    p = run("--format", "npz", "--resume", "--with-stability", "-o", npz, img, BUILDING,
            expect=1)
    check("with_stability = off, this run has with_stability = on" in error_of(p),
          "npz resume: " + p.stderr)
    p = run("--format", "npz", "--detector", "harris", "-o", npz, BUILDING, expect=1)
    check("its feature files would mix" in error_of(p), "npz without resume: " + p.stderr)


def test_hard_stop_keeps_checkpointed_images():
    # kill -9 after hours of extraction left no output and an unreadable *.h5.tmp.PID.N that
    # nothing cleaned up.
    d, imgs = collection("kill", 30)
    out = os.path.join(d, "f.h5")
    cmd = [NESS, "extract", "--progress", "none", "--descriptor", "sift", "--checkpoint-every",
           "2", "-o", out, imgs]
    p = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    end = time.time() + 300
    kept = {}
    while p.poll() is None and time.time() < end:
        if os.path.exists(out):
            try:
                kept = h5_images(out)
            except OSError:
                kept = {}
            if len(kept) >= 4:
                break
        time.sleep(0.02)
    p.kill()
    p.wait()
    check(os.path.exists(out), "a checkpointed output exists after SIGKILL")
    if not os.path.exists(out):
        return
    kept = h5_images(out)
    check(4 <= len(kept) < 30 and all(s == (2048, 2) for s in kept.values()),
          f"readable, complete images after SIGKILL: {len(kept)}")
    with h5py.File(out, "r") as f:
        check(all(f[n]["descriptors"].shape == (128, 2048) for n in kept), "descriptors")
        check(f.attrs.get("detector") in ("shi-tomasi", b"shi-tomasi"), "settings recorded")
    stale = [f for f in os.listdir(d) if f.startswith("f.h5.tmp.")]
    check(len(stale) >= 1, f"the killed run's working file is left: {os.listdir(d)}")
    r = run("--descriptor", "sift", "--resume", "-o", out, imgs)
    check(all(f"removed {os.path.join(d, f)} (left by a run that ended)" in r.stderr
              for f in stale), "stale working files removed: " + r.stderr)
    check(f"{len(kept)} skipped" in r.stdout, "resume skips the checkpointed images: " + r.stdout)
    check(len(h5_images(out)) == 30, "resume completes the run")
    check(sorted(os.listdir(d)) == ["f.h5", "imgs"], f"nothing left over: {os.listdir(d)}")


def mounted_tmpfs(path, options):
    """Mounts a tmpfs at path (root in a container that allows it); False when it cannot."""
    os.makedirs(path, exist_ok=True)
    if os.geteuid() != 0:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", path],
                          capture_output=True).returncode == 0


def test_full_disk_and_read_only():
    # Full-disk and read-only file-system errors came without the reason, once per image.
    d, imgs = collection("fs", 8)
    ro, full = os.path.join(d, "ro"), os.path.join(d, "full")
    if os.environ.get("NESS_TEST_NO_MOUNT"):
        print("   (left out: NESS_TEST_NO_MOUNT is set)")
        return
    if not (mounted_tmpfs(ro, "ro,size=1m") and mounted_tmpfs(full, "size=2m")):
        subprocess.run(["umount", ro], capture_output=True)
        check(False, "this case mounts a tmpfs (root, and a container that allows mounts); "
              "set NESS_TEST_NO_MOUNT=1 to leave it out")
        return
    try:
        p = run("-o", os.path.join(ro, "f.h5"), imgs, expect=1)
        check("Read-only file system" in error_of(p), "read-only output: " + p.stderr)
        p = run("-o", os.path.join(d, "f.h5"), "--draw", os.path.join(ro, "draw"), imgs,
                expect=1)
        check("draw: cannot be written (" + ro + ": Read-only file system)" in p.stderr,
              "read-only drawing folder, before any work: " + p.stderr)
        for fmt, out in (("hdf5", os.path.join(full, "f.h5")), ("npz", os.path.join(full, "n"))):
            p = run("--format", fmt, "--descriptor", "sift", "-o", out, imgs, expect=1)
            errors = [l for l in p.stderr.splitlines() if "No space left on device" in l]
            check(len(errors) == 2 and "the output cannot take more" in error_of(p),
                  f"{fmt}: full disk stops the run with the reason: {p.stderr}")
            shutil.rmtree(out, ignore_errors=True)
            if os.path.isfile(out):
                os.remove(out)
    finally:
        subprocess.run(["umount", ro], capture_output=True)
        subprocess.run(["umount", full], capture_output=True)


TESTS = [test_full_disk_and_read_only, test_second_writer_is_refused, test_resume_refuses_other_settings,
         test_hard_stop_keeps_checkpointed_images, test_outputs_never_replace_inputs, test_nested_names, test_numeric_ranges, test_threads_under_memory_limit, test_not_regular_files,
         test_header_size_before_decoding, test_ness_st_memory_model, test_corrupt_jpeg, test_list_entries_outside_the_outputs]
run_tests("extract_reliability_cli_test", TESTS)
