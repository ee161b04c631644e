# SPDX-License-Identifier: MIT
# Threads: several threads each with its own Detector, one Detector shared (its calls are
# serialised by a lock, docs/python.md), and the GIL released while the device works.
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import ness


def test_own_detector_per_thread(photo):
    ref = ness.Detector("shi-tomasi", num_keypoints=300).detect(photo)

    def work(_):
        det = ness.Detector("shi-tomasi", num_keypoints=300)
        return [det.detect(photo) for _ in range(3)]

    with ThreadPoolExecutor(4) as pool:
        for results in pool.map(work, range(4)):
            for d in results:
                np.testing.assert_array_equal(d.keypoints, ref.keypoints)
                np.testing.assert_array_equal(d.scores, ref.scores)


def test_shared_detector(photo):
    det = ness.Detector("harris", num_keypoints=300)
    ref = det.detect(photo)
    grey = np.ascontiguousarray(photo[..., 0])
    ref_grey = det.detect(grey)

    def work(i):
        return det.detect(photo if i % 2 == 0 else grey), i

    with ThreadPoolExecutor(4) as pool:
        for d, i in pool.map(work, range(16)):
            np.testing.assert_array_equal(d.keypoints, (ref if i % 2 == 0 else ref_grey).keypoints)


def test_gil_released_while_detecting(photo):
    det = ness.Detector("ness-st", num_keypoints=500)
    big = np.ascontiguousarray(np.tile(photo, (3, 3, 1)))
    det.detect(big)  # warm-up: kernels built, buffers sized
    ticks = []
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=counter)
    t.start()
    start = time.perf_counter()
    det.detect(big)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # With the GIL held the counter could not run at all during detect().
    assert len(during) >= 3, f"{len(during)} ticks in {end - start:.3f} s"
