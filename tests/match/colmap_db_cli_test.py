# SPDX-License-Identifier: MIT
# End to end through a COLMAP database (docs/matching.md, section "COLMAP database"): a small
# scene of `ness make-benchmark sfm` extracted with `ness extract --format colmap-db`, matched
# with `ness match --database ... --exhaustive --verify fundamental`, then Debian's COLMAP 3.8
# (`colmap mapper`, headless, CPU) registers every view and `colmap model_converter` gives a
# model with a sane number of points. Also the tables read with Python's sqlite3 (pair_id,
# blob sizes, cameras), --pairs by image name, --resume adding only new images (and skipping
# matched pairs), a second run without --resume replacing the database, and clear errors for
# bad --camera-params / --camera-model.
# Usage: colmap_db_cli_test.py NESS_BINARY SOURCE_DIR SCRATCH_DIR (tests/cli/cli_harness.py).
import glob
import os
import shutil
import sqlite3
import struct
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "cli"))
from cli_harness import ENV, SCRATCH, SRC, check, error_of, fresh, run_ness, \
    run_tests  # noqa: E402

PHOTOS = os.path.join(SRC, "data", "debian", "root", "usr", "share", "doc", "opencv-doc",
                      "examples", "data")
SCENE = os.path.join(SCRATCH, "bench", "scene_001")
IMAGES = os.path.join(SCENE, "images")
EXTRACT = ["extract", "--progress", "none", "--detector", "shi-tomasi", "-k", "1024",
           "--descriptor", "rootsift", "--root", IMAGES]
MAX_ID = 2147483647


def setup():
    """SCENE: 6 views at 400 x 300 (focal 325) of the sideways track, as the sfm eval tests."""
    photos = fresh("photos")
    for f in ("graf1.png", "baboon.jpg", "fruits.jpg", "building.jpg"):
        shutil.copy(os.path.join(PHOTOS, f), photos)
    run_ness(["make-benchmark", "sfm", "--photos", photos, "--output",
              os.path.join(SCRATCH, "bench"), "--scenes", "2", "--views", "6", "--width", "400",
              "--height", "300", "--focal", "325"], timeout=None)


def image_names():
    return sorted(os.path.relpath(p, IMAGES) for p in glob.glob(os.path.join(IMAGES, "*"))
                  if os.path.isfile(p))


def reference_pinhole():
    """The scene's reference camera as 'fx,fy,cx,cy' (cameras.txt: one PINHOLE camera)."""
    path = sorted(glob.glob(os.path.join(SCENE, "**", "cameras.txt"), recursive=True))[0]
    for line in open(path):
        if line.strip() and not line.startswith("#"):
            f = line.split()
            check(f[1] == "PINHOLE", f"reference camera model {f[1]}")
            return ",".join(f[4:8])
    return ""


def colmap(argv):
    p = subprocess.run(["colmap", *argv], capture_output=True, text=True, env=ENV, timeout=900)
    check(p.returncode == 0, f"colmap {argv[0]}: exit {p.returncode}\n{p.stdout[-3000:]}\n"
          f"{p.stderr[-3000:]}")
    return p


def rows(db, sql):
    with sqlite3.connect(db) as c:
        return c.execute(sql).fetchall()


def test_colmap_reconstructs_from_the_database():
    db = os.path.join(fresh("recon"), "database.db")
    names = image_names()
    check(len(names) == 6, f"scene images: {names}")
    run_ness([*EXTRACT, "--format", "colmap-db", "--output", db, "--camera-model", "PINHOLE",
              "--camera-params", reference_pinhole(), "--single-camera", IMAGES], timeout=None)
    check(not [f for f in os.listdir(os.path.dirname(db)) if ".tmp." in f or f.endswith(".lock")],
          "no temporary or lock file left beside the database")
    check(len(rows(db, "SELECT * FROM cameras")) == 1, "--single-camera: one camera")
    p = run_ness(["match", "--progress", "none", "--database", db, "--exhaustive", "--verify",
                  "fundamental"], timeout=None)
    check("matched 15 of 15 pairs" in p.stdout, p.stdout)
    ids = dict(rows(db, "SELECT name, image_id FROM images"))
    matches = rows(db, "SELECT pair_id, rows, cols, length(data) FROM matches")
    check(len(matches) == 15, f"15 pairs in matches: {len(matches)}")
    valid = {a * MAX_ID + b for a in ids.values() for b in ids.values() if a < b}
    for pair_id, n, cols, size in matches:
        check(pair_id in valid, f"pair_id {pair_id} is image_id1 * {MAX_ID} + image_id2, id1 < id2")
        check(cols == 2 and size == n * 8, f"matches blob: {n} x {cols} in {size} bytes")
    geo = rows(db, "SELECT pair_id, rows, config, length(F), length(E), length(H), data "
                   "FROM two_view_geometries")
    check(len(geo) == 15, f"15 two-view geometries: {len(geo)}")
    for pair_id, n, config, lf, le, lh, data in geo:
        check(lf == le == lh == 72, f"F, E, H are 3 x 3 float64: {lf} {le} {lh}")
        check(config in (1, 3), f"config {config}: DEGENERATE or UNCALIBRATED")
        if n:
            inliers = np.frombuffer(data, dtype=np.uint32).reshape(n, 2)
            a, b = pair_id // MAX_ID, pair_id % MAX_ID
            na = rows(db, f"SELECT rows FROM keypoints WHERE image_id = {a}")[0][0]
            nb = rows(db, f"SELECT rows FROM keypoints WHERE image_id = {b}")[0][0]
            check(inliers[:, 0].max() < na and inliers[:, 1].max() < nb,
                  "inlier indices lie within the two images' keypoints (columns in id order)")
    check(sum(1 for g in geo if g[2] == 3 and g[1] >= 15) >= 5,
          "at least 5 pairs have >= 15 inliers (COLMAP's minimum)")
    sparse = fresh("recon/sparse")
    colmap(["mapper", "--database_path", db, "--image_path", IMAGES, "--output_path", sparse,
            "--Mapper.num_threads", "2", "--Mapper.ba_refine_focal_length", "0",
            "--Mapper.ba_refine_principal_point", "0", "--Mapper.ba_refine_extra_params", "0"])
    models = sorted(os.listdir(sparse))
    check(models[:1] == ["0"], f"a model: {models}")
    if not models:
        return
    txt = fresh("recon/txt")
    colmap(["model_converter", "--input_path", os.path.join(sparse, models[0]), "--output_path",
            txt, "--output_type", "TXT"])
    lines = [l for l in open(os.path.join(txt, "images.txt")) if not l.startswith("#")]
    registered = sorted(l.split()[-1] for l in lines[0::2] if l.strip())
    check(registered == names, f"every view registers: {registered}")
    points = [l for l in open(os.path.join(txt, "points3D.txt")) if not l.startswith("#")]
    check(len(points) > 100, f"{len(points)} points (> 100)")
    errors = [float(l.split()[7]) for l in points]
    check(np.median(errors) < 1.0, f"median reprojection error {np.median(errors):.3f} px < 1")


def test_default_cameras_and_blobs():
    db = os.path.join(fresh("default"), "database.db")
    run_ness([*EXTRACT, "--format", "colmap-db", "--output", db, IMAGES], timeout=None)
    cams = rows(db, "SELECT model, width, height, params, prior_focal_length FROM cameras")
    check(len(cams) == 6, f"one camera per image: {len(cams)}")
    model, w, h, params, prior = cams[0]
    check((model, w, h, prior) == (2, 400, 300, 0), f"SIMPLE_RADIAL 400 x 300: {cams[0][:3]}")
    check(struct.unpack("4d", params) == (480.0, 200.0, 150.0, 0.0),
          f"focal 1.2 * 400, centre, k = 0: {struct.unpack('4d', params)}")
    for n, cols, size in rows(db, "SELECT rows, cols, length(data) FROM keypoints"):
        check(cols == 6 and size == n * 24 and n > 100, f"keypoints {n} x {cols}, {size} bytes")
    for n, cols, size in rows(db, "SELECT rows, cols, length(data) FROM descriptors"):
        check(cols == 128 and size == n * 128, f"descriptors {n} x {cols}, {size} bytes")
    data = rows(db, "SELECT data FROM keypoints LIMIT 1")[0][0]
    kp = np.frombuffer(data, dtype=np.float32).reshape(-1, 6)
    check(np.all(kp[:, 0] > 0) and np.all(kp[:, 0] < 400) and np.all(kp[:, 1] < 300),
          "keypoints inside the image")
    check(np.all(kp[:, 3] == 0) and np.all(kp[:, 4] == 0) and np.all(kp[:, 2] == kp[:, 5]),
          "upright affine shape scale * identity")
    settings = dict(rows(db, "SELECT key, value FROM ness_settings"))
    check(settings.get("detector") == "shi-tomasi" and settings.get("camera_model") ==
          "SIMPLE_RADIAL", f"ness_settings: {settings}")
    # COLMAP ignores the extra tables (test_colmap_reconstructs_from_the_database maps one).
    with sqlite3.connect(db) as c:
        tables = {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    check({"cameras", "images", "keypoints", "descriptors", "matches", "two_view_geometries",
           "ness_settings"} <= tables, f"tables: {tables}")


def test_resume_adds_only_new_images():
    d = fresh("resume")
    db = os.path.join(d, "database.db")
    names = image_names()
    first = [os.path.join(IMAGES, n) for n in names[:3]]
    run_ness([*EXTRACT, "--format", "colmap-db", "--output", db, *first], timeout=None)
    before = rows(db, "SELECT image_id, name FROM images ORDER BY image_id")
    kp_before = rows(db, "SELECT image_id, data FROM keypoints ORDER BY image_id")
    check(len(before) == 3, f"3 images first: {before}")
    p = run_ness([*EXTRACT, "--format", "colmap-db", "--output", db, "--resume", IMAGES],
                 timeout=None)
    check("extracted 3 of 6 images" in p.stdout and "3 skipped" in p.stdout, p.stdout)
    after = rows(db, "SELECT image_id, name FROM images ORDER BY image_id")
    check(after[:3] == before and sorted(n for _, n in after) == names,
          f"the first images keep their ids, the others are added: {after}")
    check(rows(db, "SELECT image_id, data FROM keypoints ORDER BY image_id")[:3] == kp_before,
          "the first images' keypoints are unchanged")
    # Other settings are refused with --resume, and the database stays as it was.
    p = run_ness([*EXTRACT[:5], "-k", "500", *EXTRACT[7:], "--format", "colmap-db", "--output",
                  db, "--resume", IMAGES], expect=1)
    check("num_keypoints" in error_of(p), error_of(p))
    check(rows(db, "SELECT image_id, name FROM images ORDER BY image_id") == after,
          "a refused resume leaves the database unchanged")
    # Resuming matches: a second `ness match --resume` skips every pair.
    run_ness(["match", "--progress", "none", "--database", db, "--sequential", "1"])
    p = run_ness(["match", "--progress", "none", "--database", db, "--sequential", "1",
                  "--resume"])
    check("matched 0 of 5 pairs" in p.stdout and "5 skipped" in p.stdout, p.stdout)
    p = run_ness(["match", "--progress", "none", "--database", db, "--sequential", "1",
                  "--resume", "--ratio", "0.7"], expect=1)
    check("ratio" in error_of(p), error_of(p))
    # --pairs names images as the database does; without --resume the old matches go.
    pairs = os.path.join(d, "pairs.txt")
    with open(pairs, "w") as f:
        f.write(f"# two pairs, one reversed\n{names[5]} {names[0]}\n{names[1]} {names[2]}\n")
    p = run_ness(["match", "--progress", "none", "--database", db, "--pairs", pairs])
    check("matched 2 of 2 pairs" in p.stdout, p.stdout)
    ids = dict(rows(db, "SELECT name, image_id FROM images"))
    got = sorted(r[0] for r in rows(db, "SELECT pair_id FROM matches"))
    want = sorted(min(ids[a], ids[b]) * MAX_ID + max(ids[a], ids[b])
                  for a, b in ((names[5], names[0]), (names[1], names[2])))
    check(got == want, f"--pairs: pair ids {got} != {want}")
    with open(pairs, "a") as f:
        f.write("nowhere.png view_000.png\n")
    p = run_ness(["match", "--progress", "none", "--database", db, "--pairs", pairs], expect=1)
    check("pairs.txt:4: image 'nowhere.png'" in error_of(p), error_of(p))
    check(sorted(r[0] for r in rows(db, "SELECT pair_id FROM matches")) == want,
          "a refused match leaves the database unchanged")
    # Without --resume the database is replaced: only this run's images.
    run_ness([*EXTRACT, "--format", "colmap-db", "--output", db, first[0]], timeout=None)
    check([n for _, n in rows(db, "SELECT image_id, name FROM images")] == [names[0]],
          "a run without --resume replaces the database")
    check(rows(db, "SELECT count(*) FROM matches") == [(0,)], "... matches included")


def test_bad_camera_options():
    db = os.path.join(fresh("bad"), "database.db")
    one = os.path.join(IMAGES, image_names()[0])
    for params, model, needle in (("1,2,3", "", "SIMPLE_RADIAL takes 4"),
                                  ("1,2,3,4,5", "OPENCV", "OPENCV takes 8"),
                                  ("300,x,150", "SIMPLE_PINHOLE", "'x' is not a finite number"),
                                  ("300,200,150", "FISHEYE", "SIMPLE_PINHOLE, PINHOLE")):
        argv = [*EXTRACT, "--format", "colmap-db", "--output", db, "--camera-params", params]
        if model:
            argv += ["--camera-model", model]
        p = run_ness([*argv, one], expect=1)
        check(needle in error_of(p), f"{params} {model}: {error_of(p)}")
    p = run_ness([*EXTRACT, "--format", "hdf5", "--output", db + ".h5", "--single-camera", one],
                 expect=1)
    check("colmap-db only" in error_of(p), error_of(p))
    check(not os.path.exists(db), "no database after refused options")
    p = run_ness(["match", "--database", os.path.join(SCRATCH, "missing.db"), "--exhaustive"],
                 expect=1)
    check("no such database" in error_of(p), error_of(p))
    p = run_ness(["match", "--database", db, "--features", "x.h5", "--exhaustive"], expect=1)
    check("--database" in error_of(p), error_of(p))
    notdb = os.path.join(SCRATCH, "bad", "not.db")
    with open(notdb, "w") as f:
        f.write("not a database\n" * 100)
    p = run_ness(["match", "--database", notdb, "--exhaustive"], expect=1)
    check("not.db" in error_of(p), error_of(p))


setup()
run_tests("colmap_db_cli_test", [test_bad_camera_options, test_default_cameras_and_blobs,
                                 test_resume_adds_only_new_images,
                                 test_colmap_reconstructs_from_the_database])
