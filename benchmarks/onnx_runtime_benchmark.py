#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# ONNX runtime anchors for benchmarks/unet_benchmark.cpp: the inference forward of an exported
# ness model (scripts/export_onnx.py) at 640x480 / 1920x1080 (padded to 1088 as NessModel pads)
# with onnxruntime (CPU execution provider, intra-op threads 2) and OpenVINO (CPU, 2 threads,
# inference precision f32 set explicitly, so that no bf16 is used; static shape per case).
# Needs the venv of scripts/setup_onnx_venv.sh; run through scripts/bench_unet.sh.
# Prints, per runtime, a header line and one line per case: name, best wall time of N runs
# after a warm-up (ms), and their median. Env: NESS_BENCH_RUNS (default 3), NESS_ONNX_THREADS (2).
# Usage: build/onnx-venv/bin/python benchmarks/onnx_runtime_benchmark.py MODEL.onnx [fwdWxH ...]
import os
import statistics
import sys
import time

import numpy as np


def timed(fn, runs):
    fn()  # warm-up
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000 * min(times), 1000 * statistics.median(times)


def onnxruntime_runner(path, threads):
    import onnxruntime as ort
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    session = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    header = f"onnxruntime {ort.__version__} CPUExecutionProvider intra-op threads {threads}"

    def prepare(x):
        return lambda: session.run(["ness"], {"image": x})[0]
    return header, prepare


def openvino_runner(path, threads):
    import openvino as ov
    core = ov.Core()
    config = {"INFERENCE_NUM_THREADS": threads, "INFERENCE_PRECISION_HINT": "f32",
              "PERFORMANCE_HINT": "LATENCY", "NUM_STREAMS": 1}
    header = f"openvino {ov.get_version()} CPU threads {threads}"

    def prepare(x):
        model = core.read_model(path)
        model.reshape({"image": list(x.shape)})
        compiled = core.compile_model(model, "CPU", config)
        precision = compiled.get_property("INFERENCE_PRECISION_HINT")
        if precision != ov.Type.f32:
            sys.exit(f"openvino: {path}: inference precision is {precision}, not f32")
        request = compiled.create_infer_request()
        return lambda: request.infer({"image": x})[compiled.output("ness")]
    return header, prepare


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: onnx_runtime_benchmark.py MODEL.onnx [fwdWxH ...]")
    path = sys.argv[1]
    if not os.path.isfile(path):
        sys.exit(f"{path}: no such ONNX file (scripts/export_onnx.py makes one)")
    cases = sys.argv[2:] or ["fwd640x480", "fwd1920x1080"]
    sizes = []
    for case in cases:
        try:
            w, h = map(int, case[3:].split("x")) if case.startswith("fwd") else (0, 0)
        except ValueError:
            w = h = 0
        if w <= 0 or h <= 0:
            sys.exit(f"onnx_runtime_benchmark: case '{case}': only inference cases fwdWxH")
        sizes.append((case, (h + 15) // 16 * 16, (w + 15) // 16 * 16))
    runs = int(os.environ.get("NESS_BENCH_RUNS", "3"))
    threads = int(os.environ.get("NESS_ONNX_THREADS", "2"))
    rng = np.random.default_rng(0)
    inputs = {case: rng.random((1, 3, h, w), dtype=np.float32) for case, h, w in sizes}
    outputs = {}
    for make in (onnxruntime_runner, openvino_runner):
        header, prepare = make(path, threads)
        print(header, flush=True)
        for case, _, _ in sizes:
            fn = prepare(inputs[case])
            best, median = timed(fn, runs)
            out = fn()
            if case in outputs:  # the two runtimes must compute the same map
                diff = float(np.abs(out - outputs[case]).max())
                note = f", max abs diff to onnxruntime {diff:.2g}"
            else:
                outputs[case], note = out, ""
            print(f"{case} {best:.1f} ms (median {median:.1f} ms of {runs}{note})", flush=True)


if __name__ == "__main__":
    main()
