#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# Writes the seed corpora of the fuzz targets (fuzz/corpus/<target>/): small valid inputs of each
# format, so that fuzzing starts past the first checks (docs/reliability.md, section Fuzzing).
# Needs numpy and h5py (Debian python3-numpy, python3-h5py). Inputs that once made a target fail
# are kept next to these as crash-<name> and are not rewritten here, nor are the image seeds
# (corpus/image: 8 x 6 pictures written once by OpenCV's cv::imwrite as PNG, 16-bit PNG, JPEG
# baseline / grey / progressive, BMP, PPM, PGM, TIFF, WebP lossy and lossless).
import io
import json
import os
import pickle
import struct
import sys

import h5py
import numpy as np

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    folder = os.path.join(root, target)
    os.makedirs(folder, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def safetensors(tensors, metadata=None):
    header, blobs, offset = {}, [], 0
    for name, array in tensors.items():
        raw = array.tobytes()
        dtype = {"float32": "F32", "int64": "I64"}[str(array.dtype)]
        header[name] = {"dtype": dtype, "shape": list(array.shape),
                        "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    if metadata:
        header["__metadata__"] = metadata
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    return struct.pack("<Q", len(text)) + text + b"".join(blobs)


def npy(array):
    out = io.BytesIO()
    np.save(out, array, allow_pickle=True)
    return out.getvalue()


def npz(compressed=False, **arrays):
    out = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(out, **arrays)
    return out.getvalue()


def h5(datasets, attributes=None):
    out = io.BytesIO()
    with h5py.File(out, "w") as f:
        for name, value in datasets.items():
            f[name] = value
        for key, value in (attributes or {}).items():
            f.attrs[key] = value
    return out.getvalue()


K = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
E = np.eye(4)
E[:3, 3] = [0.1, 0.2, 0.3]

# safetensors / training checkpoint
w = np.arange(12, dtype=np.float32).reshape(2, 2, 3)
put("safetensors", "two_tensors", safetensors({"w": w, "n": np.array([3], dtype=np.int64)},
                                              {"source": "seed"}))
put("safetensors", "scalar", safetensors({"s": np.array(1.5, dtype=np.float32)}))
meta = {"format": "ness-train-checkpoint", "format_version": "1", "iteration": "3",
        "adam_step": "3", "seed": "7", "rng": "counter-based: seed 7, next_iteration 3",
        "best_metric": "nan", "best_iteration": "-1", "config": "{}"}
put("training_checkpoint", "checkpoint",
    safetensors({"w": w, "train.adam.m.w": w, "train.adam.v.w": w}, meta))

# npy / pickle / npz
put("npy", "f4_2x3", npy(np.arange(6, dtype="<f4").reshape(2, 3)))
put("npy", "i8", npy(np.array([1, -2, 3], dtype="<i8")))
put("npy", "u1_fortran", npy(np.asfortranarray(np.arange(6, dtype="u1").reshape(2, 3))))
put("npy", "unicode", npy(np.array(["ab", "cde"])))
put("npy", "bytes", npy(np.array([b"ab", b"c"])))
put("npy", "object_dict", npy(np.array({"extrinsics": E, "intrinsics": K}, dtype=object)))
put("npy", "object_list", npy(np.array([None, 1.5, "x", np.zeros(2)], dtype=object)))
put("pickle", "array_dict", pickle.dumps({"extrinsics": E, "intrinsics": K}, protocol=2))
put("pickle", "array_dict_p4", pickle.dumps({"a": np.float32(1), "b": np.zeros((2, 2))},
                                            protocol=4))
put("pickle", "pair_dict", pickle.dumps(
    {(1, 2): [np.array([0, 0, 10, 10]), np.array([1, 1, 9, 9]), 0.5, 0.6, 12],
     (3, 4): (1.0, 2.0, 3)}, protocol=2))
put("pickle", "pair_dict_p5", pickle.dumps({(5, 6): np.arange(5.0)}, protocol=5))
put("npz", "stored", npz(extrinsics=E, intrinsics=K))
put("npz", "deflated", npz(True, keypoints=np.zeros((3, 2), "<f4"), scores=np.ones(3, "<f4")))
put("npz_roundtrip", "two_arrays", bytes(range(64)))
put("npz_roundtrip", "empty", b"")

# calibration: first byte picks the reader (0 .npy, 1 .npz, 2 4x4 text, 3 3x3 text)
put("calibration", "megadepth_npy", b"\0" + npy(np.array({"extrinsics": E, "intrinsics": K})))
put("calibration", "megadepth_npz", b"\1" + npz(extrinsics=E, intrinsics=K))
put("calibration", "pose_4x4", "\2" + "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")
put("calibration", "matrix_3x3", "\3" + "500 0 320\n0 500 240\n0 0 1\n")

# pair lists (the fuzzer provides c.h5, c.npz and scene/pose/{0,1}.txt in its folder)
text_line = "a.jpg b.jpg 0 1 " + " ".join(["500 0 320 0 500 240 0 0 1"] * 2) + \
    " 1 0 0 0.1 0 1 0 0 0 0 1 0 0 0 0 1\n"
put("pose_pairs", "text", "# name0 name1 rot0 rot1 K0 K1 T_0to1\n" + text_line)
put("pose_pairs", "imcpt", "scene_name,image1,image2,calib1,calib2\ns,a.jpg,b.jpg,c.h5,c.h5\n")
put("pose_pairs", "megadepth",
    "scene_name,image1,image2,calib1,calib2\ns,a.jpg,b.jpg,c.npz,c.npz\n")
put("pose_pairs", "scannet", "scene_name,image1,image2,calib1,calib2,frame_interval\n"
    "scene,a.jpg,b.jpg,scene/pose/0.txt,scene/pose/1.txt,10\n")
put("homography_pairs", "csv", ",scene_name,image1,image2,h1,h2\n"
    "0,v_x,v_x/1.ppm,v_x/2.ppm,1 0 0 0 1 0 0 0 1,1 0 0 0 1 0 0 0 1\n")
put("homography_pairs", "h_file", "1 0 0.5\n0 1 0\n0 0 1\n")

# image lists (the fuzzer provides a.png and d/b.jpg in its folder)
put("image_list", "list", "# images\na.png\r\nd/b.jpg\n\n  a.png  \n")
put("image_list", "bad", "../x.png\n/abs.png\nd\\b.jpg\n")

# tuned parameters, result JSON
put("tuned_params", "params", '{"lowe_ratio": 0.9, "inlier_threshold_px": 2.5}')
put("eval_result", "result", json.dumps({
    "method": "shi-tomasi+rootsift", "dataset": "hpatches", "protocol": "homography",
    "num_pairs": 2, "num_failures": 0, "parameters": {"k": 2048, "descriptor": "rootsift"},
    "timing": {"total": 1.5}, "versions": {"ness": "0.1.0"},
    "summaries": {"h_maa": {"all": 0.5, "viewpoint": 0.25}, "split_pairs": 3},
    "curves": {"mma": {"thresholds": [1, 2], "all": [0.1, 0.2]}, "h_acc": [0.3, 0.4]}}))

# HDF5 (first byte: even = feature file, odd = calibration): a feature file as ness extract
# writes it, and an IMC-PT calibration file
put("hdf5", "features", b"\0" + h5({"a.jpg/keypoints": np.zeros((2, 2), "<f4"),
                            "a.jpg/scores": np.ones(2, "<f4"),
                            "a.jpg/image_size": np.array([4, 3], "<i8")},
                           {"detector": "shi-tomasi", "num_keypoints": "2048",
                            "ness_settings": "detector,num_keypoints"}))
put("hdf5", "calibration", b"\1" + h5({"R": np.eye(3), "T": np.zeros(3), "K": K}))
