# SPDX-License-Identifier: MIT
# A minimal reader of hloc's matches and features layout for the tests, written from hloc's
# documented conventions: the pair key names_to_pair(name0, name1) (each name's '/' replaced by
# '-', joined by '/'), per pair `matches0` (index into image 1's keypoints, -1 unmatched) and
# `matching_scores0`; features per image name (a '/' nests groups) with `keypoints` N x 2 and
# `descriptors` D x N. Reading a pair looks it up as given, then reversed, as hloc's
# get_matches does.
import h5py
import numpy as np


def names_to_pair(name0, name1, separator="/"):
    return separator.join((name0.replace("/", "-"), name1.replace("/", "-")))


def pair_groups(path):
    """{key: (matches0, matching_scores0)} for every group holding `matches0`."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.endswith("/matches0"):
                g = f[name.rsplit("/", 1)[0]]
                out[g.name[1:]] = (g["matches0"][()], g["matching_scores0"][()])
        f.visititems(visit)
    return out


def layout_problems(path):
    """What in `path` departs from hloc's matches layout ([] when nothing)."""
    problems = []
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            depth = name.count("/") + 1
            if isinstance(obj, h5py.Group) and depth == 2:
                if set(obj.keys()) != {"matches0", "matching_scores0"}:
                    problems.append(f"{name}: datasets {sorted(obj.keys())}")
                    return
                m, s = obj["matches0"], obj["matching_scores0"]
                if m.dtype != np.int32 or m.ndim != 1:
                    problems.append(f"{name}/matches0: {m.dtype} {m.shape}")
                if s.dtype not in (np.float16, np.float32) or s.shape != m.shape:
                    problems.append(f"{name}/matching_scores0: {s.dtype} {s.shape}")
            elif isinstance(obj, h5py.Dataset) and depth != 3:
                problems.append(f"{name}: a dataset outside a pair group")
            elif isinstance(obj, h5py.Group) and depth > 2:
                problems.append(f"{name}: nested deeper than name0/name1")
        f.visititems(visit)
    return problems


def get_matches(path, name0, name1):
    """(K x 2 index pairs into name0's and name1's keypoints, K scores), as hloc returns them."""
    with h5py.File(path, "r") as f:
        pair, reverse = names_to_pair(name0, name1), False
        if pair not in f:
            pair, reverse = names_to_pair(name1, name0), True
        matches = f[pair]["matches0"][()]
        scores = f[pair]["matching_scores0"][()]
    idx = np.where(matches != -1)[0]
    matches = np.stack([idx, matches[idx]], -1)
    if reverse:
        matches = np.flip(matches, -1)
    return matches, scores[idx]


def get_features(path, name):
    """(keypoints N x 2, descriptors N x D) of image `name`."""
    with h5py.File(path, "r") as f:
        g = f[name]
        return g["keypoints"][()], g["descriptors"][()].T
