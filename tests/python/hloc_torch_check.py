# SPDX-License-Identifier: MIT
# ness.hloc.NeSS handed torch tensors, as hloc's extract_features does: Debian's python3 with its
# PyTorch (python3-torch) and NumPy, the ness package taken from the package venv (appended to
# sys.path, so Debian's NumPy, which its torch was built with, comes first). The torch outputs
# must be tensors on the input's device, equal to the NumPy path's arrays.
# Usage: /usr/bin/python3 hloc_torch_check.py VENV_PYTHON
import subprocess
import sys

sys.path.append(subprocess.check_output(
    [sys.argv[1], "-c", "import sysconfig; print(sysconfig.get_paths()['platlib'])"],
    text=True).strip())
import numpy as np  # noqa: E402
import torch  # noqa: E402

from ness.hloc import NeSS  # noqa: E402

rng = np.random.default_rng(3)
coarse = rng.random((26, 34, 3))
photo = np.kron(coarse, np.ones((8, 8, 1)))[:200, :264]  # blocky texture: corners everywhere
image = np.ascontiguousarray(photo.transpose(2, 0, 1)[None].astype(np.float32))  # B x C x H x W

model = NeSS({"num_keypoints": 100, "detector": "shi-tomasi"}).eval()
want = model({"image": image})
got = model({"image": torch.from_numpy(image)})
failures = []
for key in ("keypoints", "scores", "descriptors"):
    t = got[key]
    if not isinstance(t, torch.Tensor) or t.device != torch.device("cpu"):
        failures.append(f"{key}: {type(t)} on {getattr(t, 'device', '?')}, expected a CPU tensor")
    elif not np.array_equal(t.numpy(), want[key]):
        failures.append(f"{key}: the torch path differs from the NumPy path")
if got["keypoints"].shape != (1, 100, 2):
    failures.append(f"keypoints shape {tuple(got['keypoints'].shape)}")
print(f"torch {torch.__version__}, numpy {np.__version__}:", failures or "ok")
sys.exit(1 if failures else 0)
