"""update_many releases the GIL: two threads stream 100,000 measurements each through
their own estimator in at most 1.6x the time one thread takes (issue 17 demands this
timed test; 2 cores; ctest runs it alone: RUN_SERIAL)."""

import threading
import time

import numpy as np

import intercept
from conftest import throw_stream

N = 100_000
SIGMA = 0.002


def _stream():
    # A 500-sample throw repeated, 1.5 s apart (each repeat restarts the track).
    t, p = throw_stream(500, sigma=SIGMA)
    reps = N // len(t)
    times = np.concatenate([t + 4.0 * k for k in range(reps)])
    return times, np.tile(p, (reps, 1)), np.tile(np.eye(3) * SIGMA**2, (N, 1, 1))


def test_two_threads_take_at_most_1_6x_one_thread():
    t, p, R = _stream()
    assert len(t) == N

    def timed(threads):
        estimators = [intercept.make_estimator("ekf-drag-magnus") for _ in range(threads)]
        out = [None] * threads

        def run(i):
            out[i] = estimators[i].update_many(t, p, R)

        workers = [threading.Thread(target=run, args=(i,)) for i in range(threads)]
        start = time.perf_counter()
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        elapsed = time.perf_counter() - start
        assert all(len(o) == N for o in out)
        assert out[0].count("accepted") > 0.9 * N
        return elapsed

    timed(1)  # warm up
    # Interleaved, best of 4 each: a change of the machine's load hits both alike.
    ones, twos = [], []
    for _ in range(4):
        ones.append(timed(1))
        twos.append(timed(2))
    one, two = min(ones), min(twos)
    print(f"one thread {one:.3f} s, two threads {two:.3f} s, ratio {two / one:.2f}")
    assert two <= 1.6 * one


def test_python_code_runs_while_update_many_works():
    # Independent of the cores free: while one thread is inside update_many, the main
    # thread keeps executing Python bytecode, all along (with the GIL held it could run
    # only before the call or after it).
    t, p, R = _stream()
    est = intercept.make_estimator("ekf-drag-magnus")
    span = {}

    def run():
        span["start"] = time.perf_counter()
        est.update_many(t, p, R)
        span["end"] = time.perf_counter()

    worker = threading.Thread(target=run)
    stamps = []
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
        for _ in range(200):
            pass
    worker.join()
    start, end = span["start"], span["end"]
    bins = 20
    hit = {int(bins * (s - start) / (end - start)) for s in stamps if start <= s < end}
    print(f"update_many {end - start:.2f} s; the main thread ran in {len(hit)} of {bins} slices")
    assert len(hit) >= bins // 2, sorted(hit)
