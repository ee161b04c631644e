# SPDX-License-Identifier: MIT
# Runs pydegensac.findFundamentalMatrix (the authors' estimator, docs/evaluation.md section 5.2: Sampson error,
# conf 0.9999, 200000 iterations, degeneracy check on) on every scene written by
# degensac_compare_tool, storing F (row-major) and the inlier mask beside it.
import glob
import sys

import numpy as np
import pydegensac

directory, threshold = sys.argv[1], float(sys.argv[2])
files = sorted(glob.glob(directory + "/scene*_matches.txt"))
if not files:
    sys.exit("no scenes in " + directory)
for path in files:
    m = np.loadtxt(path)
    F, mask = pydegensac.findFundamentalMatrix(m[:, :2], m[:, 2:], px_th=threshold, conf=0.9999,
                                               max_iters=200000)
    F = np.asarray(F, dtype=np.float64).reshape(3, 3)
    mask = np.asarray(mask, dtype=bool).reshape(-1)
    with open(path.replace("_matches", "_pydegensac"), "w") as out:
        out.write(" ".join(repr(float(v)) for v in F.ravel()) + "\n")
        out.write(" ".join("1" if v else "0" for v in mask) + "\n")
print("pydegensac", getattr(pydegensac, "__version__", "?"), "on", len(files), "scenes")
