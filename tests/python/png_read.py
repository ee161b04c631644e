# SPDX-License-Identifier: MIT
# A minimal PNG decoder (zlib + numpy): 8-bit grey, RGB or RGBA, not interlaced; enough for the
# lossless test photos of Debian's opencv-doc (graf1.png), so that a test can feed the exact
# pixels OpenCV decodes in ness without an image library in Python. Returns H x W x C uint8 in
# the file's channel order (RGB), or raises ValueError naming the file and the problem.
import struct
import zlib

import numpy as np

_CHANNELS = {0: 1, 2: 3, 6: 4}


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else b if pb <= pc else c


def read_png(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat, ihdr = 8, [], None
    while pos + 8 <= len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + n
    if ihdr is None or not idat:
        raise ValueError(f"{path}: no IHDR or IDAT chunk")
    w, h, depth, ctype, _, _, interlace = ihdr
    if depth != 8 or ctype not in _CHANNELS or interlace != 0:
        raise ValueError(f"{path}: bit depth {depth}, colour type {ctype}, interlace {interlace}: "
                         "only 8-bit grey / RGB / RGBA, not interlaced")
    c = _CHANNELS[ctype]
    stride = w * c
    raw = zlib.decompress(b"".join(idat))
    if len(raw) != h * (stride + 1):
        raise ValueError(f"{path}: {len(raw)} bytes of image data for {w} x {h} x {c}")
    rows = np.frombuffer(raw, np.uint8).reshape(h, stride + 1)
    out = np.zeros((h, stride), np.uint8)
    prev = [0] * stride
    for y in range(h):
        ftype, line = rows[y, 0], rows[y, 1:]
        if ftype == 0:
            cur = line.tolist()
        elif ftype == 1:  # Sub: a running sum per channel
            cur = (np.cumsum(line.reshape(w, c).astype(np.int64), axis=0) & 255).reshape(-1).tolist()
        elif ftype == 2:
            cur = ((line.astype(np.int64) + prev) & 255).tolist()
        elif ftype in (3, 4):  # Average, Paeth: depend on the pixel to the left
            cur = line.tolist()
            for x in range(stride):
                a = cur[x - c] if x >= c else 0
                b = prev[x]
                if ftype == 3:
                    cur[x] = (cur[x] + (a + b) // 2) & 255
                else:
                    cur[x] = (cur[x] + _paeth(a, b, prev[x - c] if x >= c else 0)) & 255
        else:
            raise ValueError(f"{path}: row {y} has filter type {ftype}")
        out[y] = cur
        prev = cur
    return out.reshape(h, w, c)
