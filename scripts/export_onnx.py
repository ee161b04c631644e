#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Exports a ness model (safetensors, e.g. models/ness-st.safetensors, or a `ness train`
# checkpoint) as an ONNX graph through the PyTorch U-Net of tests/python/ness_unet_torch.py.
# Input "image": float32 N x 3 x H x W, RGB in [0, 1], H and W multiples of 16. The graph holds
# the U-Net and the NeSS clamp [0, 32]; it does not hold what NessModel does around the network
# (BGR -> RGB, scaling by 1/255, zero padding right / bottom to a multiple of 16, cropping the map
# back): the caller does those (docs/engine.md section 8). Output "ness": float32 N x 1 x H x W.
# N, H and W are dynamic axes unless --height/--width fix them. The graph is written to a temp
# file and checked against PyTorch on a random input (max abs diff printed; more than 1e-4 of
# the largest map value fails) with onnxruntime, in process when importable, else through
# scripts/run_onnx.py with --check-python or build/onnx-venv/bin/python (scripts/setup_onnx_venv.sh).
# Run it with Debian's /usr/bin/python3 (python3-torch 1.13, numpy).
# Usage: scripts/export_onnx.py MODEL.safetensors OUTPUT.onnx [--height H --width W | --dynamic]
#        [--opset 17] [--check-python PY]
import argparse
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "python"))
from ness_unet_torch import load_net  # noqa: E402

TOLERANCE = 1e-4  # of the largest |map value| of PyTorch on the check input


def parse_args():
    p = argparse.ArgumentParser(description="Export a ness model as ONNX (docs/engine.md section 8).")
    p.add_argument("model", help="safetensors model or checkpoint")
    p.add_argument("output", help="ONNX file to write")
    p.add_argument("--height", type=int, help="fixed input height (multiple of 16)")
    p.add_argument("--width", type=int, help="fixed input width (multiple of 16)")
    p.add_argument("--dynamic", action="store_true", help="dynamic N, H, W (the default)")
    p.add_argument("--opset", type=int, default=17, help="ONNX opset (default 17)")
    p.add_argument("--check-python", help="Python with onnxruntime for the check "
                   "(default: in process, else build/onnx-venv/bin/python)")
    a = p.parse_args()
    fixed = a.height is not None or a.width is not None
    if fixed and a.dynamic:
        p.error("--dynamic and --height/--width exclude each other")
    if fixed and (a.height is None or a.width is None):
        p.error("--height and --width go together")
    for name in ("height", "width"):
        v = getattr(a, name)
        if v is not None and (v < 16 or v % 16 != 0):
            p.error(f"--{name} {v}: must be a positive multiple of 16 (the U-Net pools 4 times)")
    return a


def run_onnx(path, x, check_python):
    """The graph's output on x with onnxruntime, or None (with the reason) when none is available."""
    if check_python is None:
        try:
            import onnxruntime as ort
        except ImportError:
            venv = os.path.normpath(os.path.join(HERE, "..", "build", "onnx-venv", "bin", "python"))
            if not os.path.exists(venv):
                return None, ("onnxruntime is not importable and build/onnx-venv does not exist "
                              "(scripts/setup_onnx_venv.sh)")
            check_python = venv
        else:
            try:
                session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
                return session.run(["ness"], {"image": x})[0], f"onnxruntime {ort.__version__}"
            except Exception as e:  # onnxruntime raises its own exception types
                sys.exit(f"export_onnx: onnxruntime cannot run the exported graph {path}: {e}")
    with tempfile.TemporaryDirectory() as d:
        src, dst = os.path.join(d, "x.npy"), os.path.join(d, "y.npy")
        np.save(src, x)
        r = subprocess.run([check_python, os.path.join(HERE, "run_onnx.py"), path, src, dst],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"export_onnx: checking {path} with {check_python} failed:\n{r.stderr.strip()}")
        return np.load(dst), r.stdout.strip().split(",")[0].replace("run_onnx: ", "") + f" ({check_python})"


def main():
    a = parse_args()
    try:
        net = load_net(a.model).eval()
    except (OSError, ValueError, KeyError, RuntimeError, struct.error) as e:
        sys.exit(f"{a.model}: not a readable ness U-Net safetensors file: {e}")
    h, w = (a.height, a.width) if a.height else (96, 160)
    cin = net.unet.down_layers[0][0][0].in_channels
    dynamic = None if a.height else {"image": {0: "batch", 2: "height", 3: "width"},
                                     "ness": {0: "batch", 2: "height", 3: "width"}}
    out_dir = os.path.dirname(os.path.abspath(a.output))
    if not os.path.isdir(out_dir):
        sys.exit(f"{a.output}: folder {out_dir} does not exist")
    tmp = a.output + ".tmp"
    try:
        with torch.no_grad():
            torch.onnx.export(net, torch.zeros(1, cin, h, w), tmp, input_names=["image"],
                              output_names=["ness"], dynamic_axes=dynamic, opset_version=a.opset,
                              do_constant_folding=True)
        # The check: a random image of another size than the trace's when the axes are dynamic.
        gen = torch.Generator().manual_seed(0)
        ch, cw = (h, w) if a.height else (128, 208)
        x = torch.rand(2 if dynamic else 1, cin, ch, cw, generator=gen)
        with torch.no_grad():
            ref = net(x).numpy()
        got, runtime = run_onnx(tmp, x.numpy(), a.check_python)
        if got is None:
            print(f"export_onnx: not checked: {runtime}")
        else:
            diff = float(np.abs(got - ref).max()) if got.shape == ref.shape else float("inf")
            scale = float(np.abs(ref).max())
            print(f"export_onnx: check {tuple(x.shape)} with {runtime}: max abs diff {diff:.3g} "
                  f"(max |ness| {scale:.3g}, tolerance {TOLERANCE:g} of it)")
            if not diff <= TOLERANCE * max(scale, 1.0):
                sys.exit(f"export_onnx: {a.output}: the ONNX graph differs from PyTorch "
                         f"(shapes {got.shape} / {ref.shape}, max abs diff {diff:.3g}); not written")
        os.replace(tmp, a.output)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    shape = f"1x{cin}x{h}x{w}" if a.height else f"Nx{cin}xHxW, dynamic N, H, W (multiples of 16)"
    print(f"export_onnx: wrote {a.output} (opset {a.opset}, torch {torch.__version__}, input image {shape})")

if __name__ == "__main__":
    main()
