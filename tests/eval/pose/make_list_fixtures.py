# SPDX-License-Identifier: MIT
# Writes the NumPy / h5py parts of the make_lists_test fixtures, as the datasets store them:
# MegaDepth D2-Net scene_info .npz (object arrays with None, np.savez_compressed; and a numeric,
# np.savez variant), the IMC-PT val pair keys .npy (a '<U' string array), the IMC-PT test pair
# file (deepdish layout: a pickled dict {(id1, id2): [bbox1, bbox2, vis1, vis2, n]} in a
# variable-length uint8 dataset 'data'), and MegaDepth calibration .npz files.
# Usage: python3 make_list_fixtures.py OUT_DIR
import os
import pickle
import sys

import h5py
import numpy as np

out = sys.argv[1]


def path(*parts):
    p = os.path.join(out, *parts)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    return p


def rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


# ---- MegaDepth scene 0015: 8 images, image 3 unposed (None), object arrays, compressed ----
n = 8
image_paths, depth_paths, intrinsics, poses = [], [], [], []
for i in range(n):
    if i == 3:
        image_paths.append(None)
        depth_paths.append(None)
        intrinsics.append(None)
        poses.append(None)
        continue
    image_paths.append('Undistorted_SfM/0015/images/img%02d.jpg' % i)
    depth_paths.append('phoenix/S6/zl548/MegaDepth_v1/0015/dense0/depths/img%02d.h5' % i)
    intrinsics.append(np.array([[500.0 + i, 0, 320], [0, 501.0 + i, 240], [0, 0, 1]]))
    pose = np.eye(4)
    pose[:3, :3] = rot([0.1 * i, 1, 0.2], 0.05 * i)
    pose[:3, 3] = [0.1 * i, -0.2, 1.0 + 0.01 * i]
    poses.append(pose)
overlap = -np.ones((n, n))
rng = np.random.RandomState(3)
for i in range(n):
    for j in range(i + 1, n):
        overlap[i, j] = rng.uniform(0.2, 1.2)
# Boundaries: exactly 0.5 and 1.0 are in, 0.4999 and 1.0001 out; pairs with image 3 are out.
overlap[0, 1], overlap[0, 2], overlap[1, 2], overlap[1, 4] = 0.5, 1.0, 0.4999, 1.0001
overlap[2, 3] = 0.9
obj = lambda items: np.array(items + [None], dtype=object)[:-1]  # noqa: E731 (keep 1-D)
np.savez_compressed(path('megadepth', 'scene_info', '0015.npz'),
                    image_paths=obj(image_paths), depth_paths=obj(depth_paths),
                    intrinsics=obj(intrinsics), poses=obj(poses), overlap_matrix=overlap,
                    scale_ratio_matrix=np.ones((n, n)), angles=np.zeros((n, n)),
                    n_points3D=np.arange(n), points3D_id_to_2D=obj([{1: np.zeros(2)}] * n))
usable = np.array([p is not None for p in image_paths])
ii, jj = np.where((overlap >= 0.5) & (overlap <= 1.0) & usable[:, None] & usable[None, :])
with open(path('megadepth', 'expected_0015.txt'), 'w') as f:
    f.writelines('%s %s\n' % (image_paths[a], image_paths[b]) for a, b in zip(ii, jj) if a != b)

# ---- MegaDepth scene 0022: every image posed -> '<U' strings and (n, 3, 3) floats, stored ----
m = 30
paths = np.array(['Undistorted_SfM/0022/images/p%03d.jpg' % i for i in range(m)])
depths = np.array(['Undistorted_SfM/0022/depths/p%03d.h5' % i for i in range(m)])
K = np.stack([np.array([[600.0, 0, 300], [0, 600.0, 200], [0, 0, 1]])] * m)
P = np.stack([np.eye(4)] * m)
for i in range(m):
    P[i, :3, 3] = [0.01 * i, 0, 0]
ov = np.random.RandomState(5).uniform(0, 1, (m, m))
np.fill_diagonal(ov, 1.0)  # the diagonal is never a pair
np.savez(path('megadepth', 'scene_info', '0022.npz'), image_paths=paths, depth_paths=depths,
         intrinsics=K, poses=P, overlap_matrix=ov)
ii, jj = np.where((ov >= 0.5) & (ov <= 1.0))
with open(path('megadepth', 'expected_0022.txt'), 'w') as f:
    f.writelines('%s %s\n' % (paths[a], paths[b]) for a, b in zip(ii, jj) if a != b)

# ---- IMC-PT val: keys-th-0.1.npy ----
names = ['00%d_%d' % (k, 1000 + k) for k in range(5)]
keys = np.array(['%s-%s' % (names[a], names[b]) for a, b in [(3, 1), (0, 2), (0, 1), (4, 2)]])
np.save(path('imcpt', 'reichstag', 'set_100', 'new-vis-pairs', 'keys-th-0.1.npy'), keys)
np.save(path('imcpt_bad', 'reichstag', 'set_100', 'new-vis-pairs', 'keys-th-0.1.npy'),
        np.array(['0001-0002', 'nodash']))

# ---- IMC-PT test: deepdish-style pickled pair dict ----
pairs = {
    (1, 2): [0.5, 0.6, 0.30, 0.25, 120.0],   # kept
    (1, 3): [0.5, 0.6, 0.10, 0.50, 80.0],    # vis1 == 0.1: not > 0.1, dropped
    (2, 3): np.array([0.4, 0.4, 0.11, 0.12, 50.0]),  # kept (ndarray value)
    (3, 4): [np.float64(0.5), np.float64(0.5), np.float64(0.9), np.float64(0.9), 10],  # 4 not test
    (4, 1): (0.7, 0.7, 0.5, 0.05, 30.0),    # vis2 too small
    (2, 1): [0.5, 0.5, 0.5, 0.5, 99.0],     # kept (both orders exist in the files)
}
for proto in (2, 4):
    with h5py.File(path('imcpt_pickle%d' % proto, 'pairs.h5'), 'w') as f:
        blob = np.frombuffer(pickle.dumps(pairs, protocol=proto), dtype=np.uint8)
        d = f.create_dataset('data', (1,), dtype=h5py.vlen_dtype(np.uint8))
        d[0] = blob
        d.attrs['CLASS'] = np.bytes_('VLARRAY')
        d.attrs['PSEUDOATOM'] = np.bytes_('object')
        f.attrs['DEEPDISH_IO_VERSION'] = 12

# ---- MegaDepth calibration .npz written by NumPy (savez stored and savez_compressed) ----
ext = np.eye(4)
ext[:3, :3] = rot([0, 1, 0], 0.1)
ext[:3, 3] = [0.5, -1, 2]
intr = np.array([[500.0, 0, 320], [0, 503.0, 240], [0, 0, 1]])
np.savez(path('calib', 'stored.npz'), extrinsics=ext, intrinsics=intr)
np.savez_compressed(path('calib', 'deflated.npz'), extrinsics=ext.astype(np.float32),
                    intrinsics=intr)
np.savez(path('calib', 'nointr.npz'), extrinsics=ext)
print('ok')
