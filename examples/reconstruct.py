#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A COLMAP reconstruction from NeSS-ST keypoints, in Python (examples/README.md).

    pip install .  pycolmap           # from the repository root (docs/python.md)
    python examples/reconstruct.py IMAGES_DIR WORK_DIR

1. ``ness`` extracts NeSS-ST keypoints and RootSIFT descriptors of every image into a COLMAP
   database (one camera per image, SIMPLE_RADIAL from the image size),
2. ``ness match`` matches every pair (mutual nearest neighbours, ratio 0.8) and verifies the
   matches with a fundamental matrix (the database's two-view geometries),
3. pycolmap's incremental mapper reconstructs; the models go to WORK_DIR/sparse/<k>.
"""
import argparse
import os
import subprocess
import sys

import ness
import pycolmap


def ness_cli(*args):
    """Runs the package's `ness` command (python -m ness); stops with its message on failure."""
    p = subprocess.run([sys.executable, "-m", "ness", *map(str, args)])
    if p.returncode != 0:
        sys.exit(f"ness {args[0]} failed (exit status {p.returncode})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("images", help="folder of the images")
    ap.add_argument("work", help="output folder: database.db and sparse/")
    ap.add_argument("--detector", default="ness-st")
    ap.add_argument("--num-keypoints", type=int, default=2048)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    database = os.path.join(args.work, "database.db")
    print("ness", ness.__version__, "on", ness.select_device().name)

    ness_cli("extract", "--detector", args.detector, "--num-keypoints", args.num_keypoints,
             "--descriptor", "rootsift", "--format", "colmap-db", "--output", database,
             "--root", args.images, args.images)
    ness_cli("match", "--database", database, "--exhaustive", "--verify", "fundamental")

    sparse = os.path.join(args.work, "sparse")
    os.makedirs(sparse, exist_ok=True)
    models = pycolmap.incremental_mapping(database_path=database, image_path=args.images,
                                          output_path=sparse)
    if not models:
        sys.exit("pycolmap registered no model")
    best = max(models.values(), key=lambda r: r.num_reg_images())
    print(f"registered {best.num_reg_images()} of {best.num_images()} images, "
          f"{best.num_points3D()} points, mean reprojection error "
          f"{best.compute_mean_reprojection_error():.3f} px; models in {sparse}")


if __name__ == "__main__":
    main()
