# SPDX-License-Identifier: MIT
# Independent reader for the tests: loads ness outputs with h5py / numpy and prints them as
# JSON {image: {array: {"dtype", "shape", "data" (flat)}}}. Usage: dump_features.py h5|npz|npy PATH
import json
import sys

import numpy as np


def encode(a):
    a = np.asarray(a)
    return {"dtype": a.dtype.str, "shape": list(a.shape),
            "data": [float(x) for x in a.reshape(-1)]}


def main():
    kind, path = sys.argv[1], sys.argv[2]
    out = {}
    if kind == "h5":
        import h5py
        with h5py.File(path, "r") as f:
            names = []
            f.visititems(lambda n, o: names.append(n.rsplit("/", 1)[0])
                         if isinstance(o, h5py.Dataset) and n.endswith("/keypoints") else None)
            for name in names:
                out[name] = {k: encode(v[()]) for k, v in f[name].items()}
            out["__attrs__"] = {k: (v.decode() if isinstance(v, bytes) else str(v))
                                for k, v in f.attrs.items()}
    elif kind == "npz":
        with np.load(path) as z:
            out["npz"] = {k: encode(z[k]) for k in z.files}
    elif kind == "npy":
        out["npy"] = {"map": encode(np.load(path))}
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
