#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# PyTorch CPU baseline for benchmarks/unet_benchmark.cpp: the same network (tests/python/
# ness_unet_torch.py), inference forward at 640x480 / 1920x1080 and one training step (forward,
# masked loss on 1024 keypoints per image, backward, Adam) at 256 / 560 crops, batch 1 and 7.
# Run through scripts/bench_unet.sh, which sets 2 threads and the glibc malloc tuning.
# Prints one line per case: name, best wall time of N runs (ms).
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "python"))
from ness_unet_torch import NessNet, masked_loss  # noqa: E402


def best(fn, runs):
    fn()  # warm-up
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000 * min(times)


def main():
    torch.set_num_threads(int(os.environ.get("NESS_TORCH_THREADS", "2")))
    cases = sys.argv[1:] or ["fwd640x480", "fwd1920x1080", "train256x1", "train560x1", "train256x7", "train560x7"]
    runs = int(os.environ.get("NESS_BENCH_RUNS", "3"))
    torch.manual_seed(0)
    net = NessNet()
    print("torch", torch.__version__, "threads", torch.get_num_threads(), flush=True)
    for case in cases:
        if case.startswith("fwd"):
            w, h = map(int, case[3:].split("x"))
            w, h = (w + 15) // 16 * 16, (h + 15) // 16 * 16  # padded as NessModel pads (1080 -> 1088)
            x = torch.rand(1, 3, h, w)
            net.eval()

            def fwd():
                with torch.no_grad():
                    net(x)
            ms = best(fwd, runs)
        else:
            s, n = map(int, case[5:].split("x"))
            k = 1024
            x = torch.rand(n, 3, s, s)
            kp = 0.5 + torch.rand(n, k, 2) * (s - 1)
            tg = torch.rand(n, k) * 4
            mk = torch.ones(n, k)
            net.train()
            opt = torch.optim.Adam(net.parameters(), lr=1e-4)

            def step():
                opt.zero_grad()
                loss = masked_loss(net(x), kp, tg, mk)
                loss.backward()
                opt.step()
            ms = best(step, max(1, runs - 1) if n > 1 else runs)
        print(f"{case} {ms:.1f} ms", flush=True)


if __name__ == "__main__":
    main()
