# SPDX-License-Identifier: MIT
# The NeSS U-Net of docs/algorithm.md section 6 built in PyTorch with the authors' module structure
# (so that state_dict names are exactly unet.down_layers.<i>..., unet.up_layers.<i>.up_conv...),
# the masked keypoint loss of docs/algorithm.md section 7, and a dependency-free safetensors reader/writer (numpy).
# Used by the C++ cross-check test, the benchmark comparison and the ONNX export
# (scripts/export_onnx.py); never by the library.
import json
import os
import struct

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def conv(cin, cout):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1))


class Up(nn.Module):
    def __init__(self, cin, cskip, cout):
        super().__init__()
        self.up_conv = nn.Sequential(nn.BatchNorm2d(cin), nn.ReLU(), nn.ConvTranspose2d(cin, cin, 2, 2))
        self.conv = nn.Sequential(conv(cin + cskip, cin + cskip), conv(cin + cskip, cout))

    def forward(self, x, skip):
        return self.conv(torch.cat([self.up_conv(x), skip], dim=1))


class UNet(nn.Module):
    def __init__(self, in_channels, down, up):
        super().__init__()
        layers = [nn.Sequential(conv(in_channels, down[0]), conv(down[0], down[0]))]
        for l in range(1, len(down)):
            layers.append(nn.Sequential(nn.BatchNorm2d(down[l - 1]), nn.ReLU(), nn.MaxPool2d(2, 2),
                                        conv(down[l - 1], down[l]), conv(down[l], down[l])))
        self.down_layers = nn.ModuleList(layers)
        ups = []
        for i in range(len(up)):
            cin = down[-1] if i == 0 else up[i - 1]
            ups.append(Up(cin, down[len(down) - 2 - i], up[i]))
        self.up_layers = nn.ModuleList(ups)

    def forward(self, x):
        skips = []
        for layer in self.down_layers:
            x = layer(x)
            skips.append(x)
        for i, layer in enumerate(self.up_layers):
            x = layer(x, skips[len(skips) - 2 - i])
        return x


class NessNet(nn.Module):
    def __init__(self, in_channels=3, down=(16, 32, 64, 64, 64), up=(64, 64, 64, 1), lo=0.0, hi=32.0):
        super().__init__()
        self.unet = UNet(in_channels, list(down), list(up))
        self.lo, self.hi = lo, hi

    def forward(self, x):
        return torch.clamp(self.unet(x), self.lo, self.hi)


def arch_from_state(state):
    """(in_channels, down, up) from the weight shapes, as host/nn/unet_arch.cpp InferArch."""
    first = state["unet.down_layers.0.0.0.weight"]
    down, up = [first.shape[0]], []
    l = 1
    while f"unet.down_layers.{l}.3.0.weight" in state:
        down.append(state[f"unet.down_layers.{l}.3.0.weight"].shape[0])
        l += 1
    i = 0
    while f"unet.up_layers.{i}.conv.1.0.weight" in state:
        up.append(state[f"unet.up_layers.{i}.conv.1.0.weight"].shape[0])
        i += 1
    return first.shape[1], down, up


def masked_loss(out, keypoints, targets, mask):
    """docs/algorithm.md section 7: out (N,1,H,W); keypoints (N,K,2) pixel-centre (x, y); targets, mask (N,K)."""
    n, _, h, w = out.shape
    grid = torch.empty_like(keypoints)
    grid[..., 0] = 2.0 * keypoints[..., 0] / w - 1.0
    grid[..., 1] = 2.0 * keypoints[..., 1] / h - 1.0
    values = F.grid_sample(out, grid.unsqueeze(1), mode="bilinear", padding_mode="zeros",
                           align_corners=False)[:, 0, 0, :]
    msum = mask.sum(dim=1)
    counted = msum > 0
    if not bool(counted.any()):
        return out.sum() * 0.0
    per = 0.5 * (mask * (values - targets) ** 2).sum(dim=1)
    return (per[counted] / msum[counted]).mean()


_DTYPES = {"F32": np.float32, "I64": np.int64, "F64": np.float64}


def read_safetensors(path):
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    base = 8 + n
    out = {}
    for name, e in header.items():
        if name == "__metadata__":
            continue
        b, en = e["data_offsets"]
        arr = np.frombuffer(data[base + b:base + en], dtype=_DTYPES[e["dtype"]]).reshape(e["shape"])
        out[name] = torch.from_numpy(arr.copy())
    return out


def write_safetensors(path, tensors):
    header, blobs, offset = {}, [], 0
    for name in sorted(tensors):
        t = tensors[name].detach().cpu().contiguous()
        if t.dtype == torch.int64:
            arr, dt = t.numpy().astype("<i8"), "I64"
        else:
            arr, dt = t.to(torch.float32).numpy().astype("<f4"), "F32"
        raw = arr.tobytes()
        header[name] = {"dtype": dt, "shape": list(t.shape), "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for raw in blobs:
            f.write(raw)
    os.replace(tmp, path)


def load_net(path):
    """A model or a `ness train` checkpoint (its "train.*" tensors are dropped, as NessModel does)."""
    state = {k: v for k, v in read_safetensors(path).items() if not k.startswith("train.")}
    cin, down, up = arch_from_state(state)
    net = NessNet(cin, down, up)
    net.load_state_dict(state, strict=True)  # names and shapes must be PyTorch's own
    return net
