# SPDX-License-Identifier: MIT
# `mpirun -np R ness train` (docs/training.md, section "Data-parallel training") against the
# one-process run with the same batch: the loss curve and the weights agree to float rounding
# (stated tolerances below), a run is bitwise reproducible for a given R, rank 0 alone writes the
# log and checkpoints, a checkpoint of R ranks resumes on another R, a device list gives each
# rank its entry, and a batch smaller than the number of ranks is a clear error on every rank.
# Usage: data_parallel_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR MPIRUN [TEST_NAME...]
import json
import os
import re
import shutil
import struct
import subprocess
import sys

import numpy as np

MPIRUN = sys.argv.pop(4)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "cli"))
from cli_harness import BUILDING, ENV, NESS, SCRATCH, check, run_tests, write_ppm  # noqa: E402

# Open MPI refuses root unless told; CI runs as root.
MPI_ENV = dict(ENV, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
# Float rounding only: the ranks sum their gradient shares in another order than one process.
LOSS_RTOL = 1e-4
WEIGHT_RTOL = 1e-4
# The bias of a block's last convolution feeds a BatchNorm (the next block's, after the pooling
# or not), so its exact gradient is 0 and Adam turns rounding noise into steps of up to lr
# (default 1e-4) in each run, in either direction; the running means take 0.1 of that shift.
# Those tensors are held to |difference| <= 2 lr per iteration instead.
LR = 1e-4
ZERO_GRADIENT = re.compile(r"unet\.(down_layers\.\d+\.[14]\.0|up_layers\.[0-2]\.conv\.1\.0)\.bias"
                           r"|.*running_mean")


def images():
    d = os.path.join(SCRATCH, "images")
    if not os.path.isdir(d):
        os.makedirs(d)
        shutil.copy(BUILDING, d)
        rng = np.random.default_rng(7)
        for i in range(2):
            write_ppm(os.path.join(d, f"noise{i}.ppm"), rng.integers(0, 256, size=(96, 128, 3)))
    return d


def train(out, ranks, iterations, resume=False, batch=2, expect=0, extra=()):
    args = [NESS, "train", "--train-list", images(), "--output", out, "--crop", "64", "--batch",
            str(batch), "--iterations", str(iterations), "--width", "4", "--keypoints", "64",
            "--homographies", "8", "--validate-every", "0", "--log-every", "1", "--workers", "1",
            "--checkpoint-every", "2", "--seed", "3"]
    if resume:
        args.append("--resume")
    args += list(extra)
    if ranks > 1:
        args = [MPIRUN, "--oversubscribe", "-np", str(ranks)] + args
    p = subprocess.run(args, capture_output=True, text=True, env=MPI_ENV, timeout=900)
    check(p.returncode == expect if expect == 0 else p.returncode != 0,
          f"{' '.join(args[:6])}... exit {p.returncode}, expected {expect}: {p.stderr[-3000:]}")
    return p


def losses(out):
    with open(os.path.join(out, "log.jsonl")) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    steps = [r for r in rows if r["type"] == "step"]
    return [r["iteration"] for r in steps], np.array([r["loss"] for r in steps])


def tensors(path):
    """The tensors of a safetensors file (F32 and I64) by name."""
    with open(path, "rb") as f:
        data = f.read()
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    body = data[8 + n:]
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        a, b = t["data_offsets"]
        dtype = {"F32": np.float32, "I64": np.int64}[t["dtype"]]
        out[name] = np.frombuffer(body[a:b], dtype=dtype).reshape(t["shape"])
    return out


def model(out):
    return {k: v for k, v in tensors(os.path.join(out, "checkpoint.safetensors")).items()
            if not k.startswith("train.")}


def rel(a, b):
    return float(np.linalg.norm(a.astype(np.float64) - b) / max(np.linalg.norm(b), 1e-12))


def compare(a, b, what):
    ia, la = losses(a)
    ib, lb = losses(b)
    check(ia == ib, f"{what}: logged iterations {ia} vs {ib}")
    if len(la) == len(lb) and len(la) > 0:
        worst = float(np.max(np.abs(la - lb) / np.abs(lb)))
        print(f"{what}: loss curves {la} vs {lb}, largest relative difference {worst:.3g}")
        check(worst <= LOSS_RTOL, f"{what}: loss curves differ by {worst:.3g} > {LOSS_RTOL}")
    ma, mb = model(a), model(b)
    check(ma.keys() == mb.keys(), f"{what}: checkpoint tensors differ")
    worst, name = 0.0, ""
    iterations = len(lb)
    for k in mb:
        if mb[k].dtype == np.int64:
            check(np.array_equal(ma[k], mb[k]), f"{what}: {k} {ma[k]} vs {mb[k]}")
        elif ZERO_GRADIENT.fullmatch(k):
            d = float(np.max(np.abs(ma[k].astype(np.float64) - mb[k])))
            check(d <= 2 * LR * iterations * 1.001, f"{what}: {k} differs by {d:.3g}")
        elif rel(ma[k], mb[k]) > worst:
            worst, name = rel(ma[k], mb[k]), k
    print(f"{what}: largest relative weight difference {worst:.3g} ({name})")
    check(worst <= WEIGHT_RTOL, f"{what}: weights differ by {worst:.3g} ({name}) > {WEIGHT_RTOL}")


def test_two_ranks_match_one_process():
    one = os.path.join(SCRATCH, "one")
    two = os.path.join(SCRATCH, "two")
    train(one, 1, 4)
    p = train(two, 2, 4)
    check(p.stdout.count("iterations 0 -> 4") == 1, "one summary, from rank 0: " + p.stdout)
    check("data-parallel over 2 ranks" in p.stdout and "bytes sent per iteration" in p.stdout,
          "the summary gives the exchange: " + p.stdout)
    it, _ = losses(two)
    check(it == [1, 2, 3, 4], f"rank 0 alone logs every step once: {it}")
    check(not [f for f in os.listdir(two) if ".tmp" in f], "no temporary files left")
    compare(two, one, "R=2 vs R=1")


def test_two_rank_runs_are_bitwise_equal():
    a = os.path.join(SCRATCH, "two_a")
    b = os.path.join(SCRATCH, "two_b")
    train(a, 2, 3)
    # A device list gives each rank its entry: here twice the one device, so the same bits.
    train(b, 2, 3, extra=["--device", "0,0"])
    check(np.array_equal(losses(a)[1], losses(b)[1]), "same losses bit for bit")
    ma, mb = model(a), model(b)
    check(all(np.array_equal(ma[k], mb[k]) for k in ma), "same weights bit for bit")


def test_resume_across_rank_counts():
    one = os.path.join(SCRATCH, "one")
    if not os.path.exists(os.path.join(one, "checkpoint.safetensors")):
        train(one, 1, 4)
    # 2 iterations on 2 ranks, then on to 4 in one process; and the other way round.
    for first, second, name in [(2, 1, "r2_then_r1"), (1, 2, "r1_then_r2")]:
        out = os.path.join(SCRATCH, name)
        train(out, first, 2)
        train(out, second, 4, resume=True)
        compare(out, one, f"R={first} -> R={second} resume vs R=1")


def test_batch_smaller_than_ranks():
    p = train(os.path.join(SCRATCH, "too_few"), 2, 2, batch=1, expect=1)
    check("cannot be split over 2 ranks" in p.stderr, "clear error: " + p.stderr[-2000:])


TESTS = [test_two_ranks_match_one_process, test_two_rank_runs_are_bitwise_equal,
         test_resume_across_rank_counts, test_batch_smaller_than_ranks]
run_tests("data_parallel_cli_test", TESTS)
