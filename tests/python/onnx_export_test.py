#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# The ONNX export (scripts/export_onnx.py, docs/engine.md section 8) checked on a real photo:
# the shipped model is exported with this interpreter (Debian's python3-torch), the graph is run
# with onnxruntime from ONNX_PYTHON (Debian 12 has nothing that runs ONNX; scripts/run_tests.sh
# makes build/onnx-venv), and its NeSS map of graf1.png (Debian opencv-doc, decoded exactly by
# tests/python/png_read.py, fed as NessModel feeds it) must match both the C++ engine's map
# (`ness extract --save-maps`, the .ness.npy file) and the PyTorch module's: relative error
# ||a - b|| / ||b|| <= 1e-4 (as host/nn/unet_torch_test). A missing runtime or photo fails.
# Usage: onnx_export_test.py NESS_CLI SOURCE_DIR SCRATCH_DIR ONNX_PYTHON
import os
import shutil
import subprocess
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ness_unet_torch import load_net  # noqa: E402
from png_read import read_png  # noqa: E402

TOLERANCE = 1e-4
PHOTO = "data/debian/root/usr/share/doc/opencv-doc/examples/data/graf1.png"


def run(cmd, what):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"FAIL: {what} (exit {r.returncode}): {' '.join(cmd)}\n{r.stdout}{r.stderr}")
    return r.stdout


def relative_error(a, b):
    return float(np.linalg.norm((a - b).ravel().astype(np.float64)) /
                 np.linalg.norm(b.ravel().astype(np.float64)))


def main():
    if len(sys.argv) != 5:
        sys.exit("usage: onnx_export_test.py NESS_CLI SOURCE_DIR SCRATCH_DIR ONNX_PYTHON")
    ness, src, scratch, onnx_python = sys.argv[1:]
    photo, model = os.path.join(src, PHOTO), os.path.join(src, "models", "ness-st.safetensors")
    if not os.path.isfile(photo):
        sys.exit(f"FAIL: {photo} missing (scripts/fetch_photos.sh --opencv-doc-only fetches it)")
    if not os.access(onnx_python, os.X_OK):
        sys.exit(f"FAIL: {onnx_python}: no Python with onnxruntime (scripts/setup_onnx_venv.sh, "
                 "which scripts/run_tests.sh runs, makes it)")
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    onnx = os.path.join(scratch, "ness-st.onnx")
    print(run([sys.executable, os.path.join(src, "scripts", "export_onnx.py"), model, onnx,
               "--check-python", onnx_python], "export").strip())

    # The C++ engine's NeSS map of the photo.
    maps = os.path.join(scratch, "maps")
    run([ness, "extract", "--detector", "ness-st", "--model", model, "-k", "64", "--format", "npz",
         "-o", os.path.join(scratch, "features"), "--save-maps", maps, "--progress", "none", photo],
        "ness extract")
    found = [f for f in os.listdir(maps) if f.endswith(".ness.npy")]
    if len(found) != 1:
        sys.exit(f"FAIL: {maps}: expected one .ness.npy map, found {sorted(os.listdir(maps))}")
    engine = np.load(os.path.join(maps, found[0]))

    # The same input as NessModel: RGB in [0, 1], zero padding right / bottom to a multiple of 16.
    rgb = read_png(photo).astype(np.float32) / 255
    h, w = rgb.shape[:2]
    if engine.shape != (h, w):
        sys.exit(f"FAIL: the engine's map is {engine.shape}, the photo {h} x {w}")
    ph, pw = (h + 15) // 16 * 16, (w + 15) // 16 * 16
    x = np.zeros((1, 3, ph, pw), np.float32)
    x[0, :, :h, :w] = rgb.transpose(2, 0, 1)
    np.save(os.path.join(scratch, "x.npy"), x)
    print(run([onnx_python, os.path.join(src, "scripts", "run_onnx.py"), onnx,
               os.path.join(scratch, "x.npy"), os.path.join(scratch, "y.npy")], "onnxruntime").strip())
    got = np.load(os.path.join(scratch, "y.npy"))[0, 0, :h, :w]
    torch.set_num_threads(2)
    with torch.no_grad():
        ref = load_net(model).eval()(torch.from_numpy(x)).numpy()[0, 0, :h, :w]

    # A map that says something: most pixels inside the clamp range (0, 32), not constant.
    inside = float(np.mean((engine > 0) & (engine < 32)))
    failed = inside < 0.5 or float(engine.std()) < 0.1
    print(f"engine map {h}x{w}: mean {engine.mean():.3f}, std {engine.std():.3f}, "
          f"{100 * inside:.1f} % inside (0, 32)")
    for name, want in (("the C++ engine", engine), ("PyTorch", ref)):
        err, diff = relative_error(got, want), float(np.abs(got - want).max())
        ok = err <= TOLERANCE
        failed |= not ok
        print(f"{'ok' if ok else 'FAIL'}: ONNX vs {name}: relative error {err:.2e} "
              f"(tolerance {TOLERANCE:g}), max abs diff {diff:.2e}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
