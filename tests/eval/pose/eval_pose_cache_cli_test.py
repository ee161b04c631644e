# SPDX-License-Identifier: MIT
# `ness eval pose --cache`: a run on the first pairs only (the cache an interrupted run leaves),
# then a run on all pairs loads those images from the cache, extracts only the others and gives
# the same result as a run without cache; a third run extracts nothing. `--tune` writes the
# chosen ratio / threshold with the grids of docs/evaluation.md section 8 and `--params` feeds them to a run (explicit
# --ratio wins); a malformed params file is an error naming it. OpenCV SIFT (no device).
# Usage: python3 eval_pose_cache_cli_test.py NESS_BINARY SCRATCH_DIR
import json
import os
import shutil
import subprocess
import sys

import numpy as np

ness, scratch = sys.argv[1], sys.argv[2]
shutil.rmtree(scratch, ignore_errors=True)
os.makedirs(scratch)
rng = np.random.RandomState(4)
base = rng.uniform(0, 255, (300, 400))
k = np.ones(5) / 5
for axis in (0, 1):  # box blur so that SIFT finds blobs
    base = np.apply_along_axis(lambda v: np.convolve(v, k, mode='same'), axis, base)
names = []
for i in range(5):
    img = np.roll(base, (3 * i, 5 * i), axis=(0, 1))[20:260, 20:340]  # shifted views
    name = 'im%d.pgm' % i
    with open(os.path.join(scratch, name), 'wb') as f:
        f.write(b'P5 320 240 255\n' + np.clip(img, 0, 255).astype(np.uint8).tobytes())
    names.append(name)
K = '300 0 160 0 300 120 0 0 1'
T = '1 0 0 0.1 0 1 0 0 0 0 1 0 0 0 0 1'
with open(os.path.join(scratch, 'pairs.txt'), 'w') as f:
    for a, b in [(0, 1), (1, 2), (2, 3), (3, 4)]:
        f.write('%s %s 0 0 %s %s %s\n' % (names[a], names[b], K, K, T))


def run(out, *extra):
    p = subprocess.run([ness, 'eval', 'pose', '--pairs', os.path.join(scratch, 'pairs.txt'),
                        '--detector', 'sift', '--num-keypoints', '500', '--threads', '2',
                        '--max-iterations', '5000', '--output', os.path.join(scratch, out)]
                       + list(extra), capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit('ness eval pose failed: ' + p.stderr)
    with open(os.path.join(scratch, out)) as f:
        return json.load(f), p.stderr


failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print('FAIL:', what)


cache = os.path.join(scratch, 'cache.h5')
ref, _ = run('ref.json')
part, _ = run('part.json', '--cache', cache, '--limit', '1')  # images 0, 1
check(part['parameters']['images_extracted'] == 2, 'partial run extracts 2 images')
full, err = run('full.json', '--cache', cache)
check(full['parameters']['feature_cache_hits'] == 2, 'rerun loads 2 images from the cache')
check(full['parameters']['images_extracted'] == 3, 'rerun extracts the 3 others')
check('2 of 5 images cached' in err, 'progress names the cache state: ' + err)
again, _ = run('again.json', '--cache', cache)
check(again['parameters']['images_extracted'] == 0, 'third run extracts nothing')
for key in ('r_acc', 't_acc', 'r_maa', 't_maa', 'num_inliers', 'num_matches'):
    for r in (full, again):
        check(r.get(key) == ref.get(key) and key in ref, key + ' equal with and without cache')
wrong = subprocess.run([ness, 'eval', 'pose', '--pairs', os.path.join(scratch, 'pairs.txt'),
                        '--detector', 'orb', '--cache', cache, '--output',
                        os.path.join(scratch, 'x.json')], capture_output=True, text=True)
check(wrong.returncode != 0 and 'cache.h5' in wrong.stderr, 'cache of another method refused')
tuned, err = run('tuned.json', '--cache', cache, '--tune')
check(tuned.get('objective') == 'r_maa+t_maa', 'tune objective is R-mAA + t-mAA')
check(tuned.get('ratio_grid') == [0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99, 1.0], 'F ratio grid')
check(len(tuned.get('threshold_grid', [])) == 13 and tuned['threshold_grid'][0] == 0.5,
      'F threshold grid 0.5..1.7')
check(tuned.get('lowe_ratio') in tuned['ratio_grid'], 'chosen ratio from the grid')
check(tuned.get('inlier_threshold_px') in tuned['threshold_grid'], 'chosen threshold from the grid')
s_r = [a + b for a, b in zip(tuned['ratio_r_maa'], tuned['ratio_t_maa'])]
check(tuned['ratio_grid'][s_r.index(max(s_r))] == tuned['lowe_ratio'], 'ratio is the first argmax')
params = os.path.join(scratch, 'tuned.json')
used, _ = run('used.json', '--cache', cache, '--params', params)
check(used['parameters']['ratio'] == tuned['lowe_ratio'], '--params sets the ratio')
check(used['parameters']['threshold_px'] == tuned['inlier_threshold_px'], '--params sets the threshold')
over, _ = run('over.json', '--cache', cache, '--params', params, '--ratio', '0.5')
check(over['parameters']['ratio'] == 0.5, 'explicit --ratio wins over --params')
with open(os.path.join(scratch, 'bad.json'), 'w') as f:
    f.write('{"lowe_ratio": "high"}')
bad = subprocess.run([ness, 'eval', 'pose', '--pairs', os.path.join(scratch, 'pairs.txt'),
                      '--detector', 'sift', '--params', os.path.join(scratch, 'bad.json'),
                      '--output', os.path.join(scratch, 'y.json')], capture_output=True, text=True)
check(bad.returncode != 0 and 'bad.json' in bad.stderr, 'malformed params named: ' + bad.stderr)
print('eval_pose_cache_cli_test: %d failed checks' % len(failures))
sys.exit(1 if failures else 0)
