#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Runs an ONNX graph of a ness model (scripts/export_onnx.py) once with onnxruntime's CPU
# execution provider: input "image" from a .npy file (float32 N x 3 x H x W), output "ness"
# written as a float32 .npy (temp file, then renamed). Needs onnxruntime, which Debian 12 lacks:
# run it with the Python of scripts/setup_onnx_venv.sh. Used by the export check and by
# tests/python/onnx_export_test.py.
# Usage: build/onnx-venv/bin/python scripts/run_onnx.py MODEL.onnx INPUT.npy OUTPUT.npy
import os
import sys

import numpy as np


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: run_onnx.py MODEL.onnx INPUT.npy OUTPUT.npy")
    model, src, dst = sys.argv[1:]
    try:
        import onnxruntime as ort
    except ImportError as e:
        sys.exit(f"run_onnx.py: onnxruntime is not importable by {sys.executable} ({e}); "
                 "make the venv with scripts/setup_onnx_venv.sh")
    try:
        x = np.load(src)
    except (OSError, ValueError) as e:
        sys.exit(f"{src}: cannot read the input array: {e}")
    if x.dtype != np.float32 or x.ndim != 4:
        sys.exit(f"{src}: input must be float32 N x 3 x H x W, is {x.dtype} {x.shape}")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 2
    try:
        session = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
        (y,) = session.run(["ness"], {"image": x})
    except Exception as e:  # onnxruntime raises its own exception types
        sys.exit(f"{model}: onnxruntime failed on {src} {x.shape}: {e}")
    tmp = dst + ".tmp.npy"
    np.save(tmp, y.astype(np.float32))
    os.replace(tmp, dst)
    print(f"run_onnx: onnxruntime {ort.__version__}, {model}: {x.shape} -> {y.shape}")


if __name__ == "__main__":
    main()
