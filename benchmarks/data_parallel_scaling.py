#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Data-parallel `ness train` scaling (docs/training.md, section "Data-parallel training"): runs
# the same training for R = 1 and R = 2 ranks (mpirun) on this machine, reports iterations per
# second, the bytes each rank sends per iteration (from ness train's summary) and a model of the
# speed-up for R up to 64 ranks on a network of --bandwidth bits per second:
#   T(R) = b * t_img + (R - 1) * (G + b * P) * 8 / bandwidth + E * (R - 1) * latency
# with b images per rank (weak scaling: the batch grows with R), t_img the measured compute time
# per image of one rank, G the gradient bytes, P the BatchNorm partial bytes per image, E the
# exchanges per iteration (the all-gather receives every other rank's bytes; a ring all-reduce
# would receive 2 (R - 1) / R * G instead, printed beside it).
# Usage: benchmarks/data_parallel_scaling.py --ness build/bin/ness --images DIR [--crop 256]
#        [--batch 2] [--iterations 8] [--width 16]
import argparse
import json
import math
import os
import re
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile

EXCHANGES_PER_ITERATION = 2 * 8 + 5  # 8 BatchNorm layers (paper width), counts, grads, loss, stop


def run(ness, images, ranks, args, out):
    cmd = [ness, "train", "--train-list", images, "--output", out, "--crop", str(args.crop),
           "--batch", str(args.batch * ranks), "--iterations", str(args.iterations), "--width",
           str(args.width), "--validate-every", "0", "--log-every", str(args.iterations),
           "--seed", "1", "--checkpoint-every", str(args.iterations)]
    if ranks > 1:
        cmd = ["mpirun", "--oversubscribe", "-np", str(ranks)] + cmd
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"ness train (R={ranks}) failed: {p.stderr[-2000:]}")
    with open(os.path.join(out, "log.jsonl")) as f:
        steps = [json.loads(line) for line in f if '"step"' in line]
    times = [s["step_s"] for s in steps[1:]]  # the first iteration builds programs and pools
    sent = re.search(r"([0-9.e+]+) bytes sent per iteration", p.stdout)
    return statistics.median(times), float(sent.group(1)) if sent else 0.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ness", default="build/bin/ness")
    ap.add_argument("--images", required=True)
    ap.add_argument("--crop", type=int, default=256)
    ap.add_argument("--batch", type=int, default=2, help="images per rank")
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--width", type=int, default=16)
    ap.add_argument("--bandwidth", type=float, default=10e9, help="bits per second")
    ap.add_argument("--latency", type=float, default=50e-6, help="seconds per exchange step")
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="ness_dp_")
    try:
        devices = subprocess.run([args.ness, "devices"], capture_output=True, text=True).stdout
        print("device:", next((l.strip() for l in devices.splitlines() if "*" in l), "?"))
        t1, _ = run(args.ness, args.images, 1, args, os.path.join(work, "r1"))
        t2, sent = run(args.ness, args.images, 2, args, os.path.join(work, "r2"))
        ckpt = os.path.join(work, "r1", "checkpoint.safetensors")
        with open(ckpt, "rb") as f:
            header = json.loads(f.read(struct.unpack("<Q", f.read(8))[0]))
        params = sum(
            math.prod(t["shape"]) for k, t in header.items()
            if k != "__metadata__" and not k.startswith("train.") and "running" not in k
            and "num_batches" not in k)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    b = args.batch
    grad = 4.0 * params
    partial = max(0.0, (sent - grad - 64) / b)  # per image; 64: counts, loss, stop flags
    print(f"crop {args.crop}, {b} images per rank, width {args.width}, {params} parameters")
    print(f"R=1: {t1:.3f} s/iteration, {1 / t1:.3f} it/s, {b / t1:.2f} images/s")
    print(f"R=2: {t2:.3f} s/iteration, {1 / t2:.3f} it/s, {2 * b / t2:.2f} images/s "
          f"(both ranks on this machine's cores), {sent:.0f} bytes sent per rank per iteration "
          f"(gradients {grad:.0f}, BatchNorm partials {partial * b:.0f})")
    t_img = t1 / b
    print(f"model, {args.bandwidth / 1e9:g} Gb/s, {args.latency * 1e6:g} us per exchange step, "
          f"{EXCHANGES_PER_ITERATION} exchanges per iteration, one device per rank:")
    print("   R   T(R) s  speed-up  efficiency   ring all-reduce speed-up")
    for r in [1, 2, 4, 8, 16, 32, 64]:
        lat = EXCHANGES_PER_ITERATION * (r - 1) * args.latency
        t = b * t_img + (r - 1) * (grad + b * partial) * 8 / args.bandwidth + lat
        ring = b * t_img + (2 * (r - 1) / r * grad + (r - 1) * b * partial) * 8 / args.bandwidth
        ring += lat
        s, sr = r * b * t_img / t, r * b * t_img / ring
        print(f"{r:4d} {t:8.3f} {s:9.2f} {s / r:11.2f} {sr:14.2f}")


if __name__ == "__main__":
    main()
