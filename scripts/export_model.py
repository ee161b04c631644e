#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Writes the network of a `ness train` checkpoint as a model file: the same safetensors without
# the training state (tensors named "train.*": Adam moments, iteration, RNG). `ness` also loads
# a checkpoint directly; this makes the smaller file that ships in models/.
# Usage: scripts/export_model.py CHECKPOINT.safetensors MODEL.safetensors
import json
import os
import struct
import sys


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: export_model.py CHECKPOINT.safetensors MODEL.safetensors")
    src, dst = sys.argv[1], sys.argv[2]
    with open(src, "rb") as f:
        blob = f.read()
    if len(blob) < 8:
        sys.exit(f"{src}: too short for a safetensors file")
    (n,) = struct.unpack("<Q", blob[:8])
    if 8 + n > len(blob):
        sys.exit(f"{src}: header length {n} exceeds the file")
    header = json.loads(blob[8:8 + n])
    data = blob[8 + n:]
    out_header, chunks, offset = {}, [], 0
    for name, info in header.items():
        if name == "__metadata__" or name.startswith("train."):
            continue
        a, b = info["data_offsets"]
        chunks.append(data[a:b])
        out_header[name] = {"dtype": info["dtype"], "shape": info["shape"],
                            "data_offsets": [offset, offset + (b - a)]}
        offset += b - a
    if not out_header:
        sys.exit(f"{src}: no network tensors")
    text = json.dumps(out_header, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + b"".join(chunks))
    os.replace(tmp, dst)
    print(f"{dst}: {len(out_header)} tensors, {8 + len(text) + offset} bytes")


if __name__ == "__main__":
    main()
