#!/usr/bin/python3
"""The Python package's cost per estimator update against the C++ benchmark.

Streams 10,000 measurements through `ekf-drag-magnus` with update_many (and, for the
per-call overhead, with update in a Python loop) the way BM_Update/<estimator>
(tools/bench/bench_filters.cpp) feeds its estimator: a 401-sample throw at 200 Hz
(p0 (0, 0, 1.5) m, v0 (4, 1, 3) m/s, Morrison drag, 2 mm noise), the first 20
samples fed untimed after each reset, the other 381 timed. Prints the C++ time per
update and the Python ones, each the best of the repetitions, as CPU time of the
measuring thread (steadier than wall clock on a shared machine) and wall clock, and
their ratios. Timing only: nothing is asserted.

    PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python.py [--build build]
"""

import argparse
import json
import os
import subprocess
import sys
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--build", default=os.path.join(root, "build"))
    parser.add_argument("--estimator", default="ekf-drag-magnus")
    parser.add_argument("--measurements", type=int, default=10_000)
    parser.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    sys.path.insert(0, os.path.join(args.build, "python"))
    import numpy as np

    import intercept

    # The benchmark's stream (numpy's noise instead of std::mt19937: the same distribution).
    rate, warm, samples, sigma = 200.0, 20, 401, 0.002
    path = intercept.predict([0.0, 0.0, 1.5], [4.0, 1.0, 3.0], dt=1e-4,
                             until=f"horizon:{(samples - 1) / rate!r}")
    t = np.arange(samples) / rate
    idx = np.clip(np.searchsorted(path["t"], t - 1e-9), 0, len(path["t"]) - 1)
    p = path["p"][idx] + np.random.default_rng(1).normal(0.0, sigma, (samples, 3))
    R = np.tile(np.eye(3) * sigma**2, (samples, 1, 1))

    est = intercept.make_estimator(args.estimator)

    def run(batch):
        timed = 0
        cpu = wall = 0.0
        while timed < args.measurements:
            est.reset()
            est.update_many(t[:warm], p[:warm], R[:warm])
            n = min(samples - warm, args.measurements - timed)
            tt, pp, rr = t[warm:warm + n], p[warm:warm + n], R[warm:warm + n]
            start_cpu, start_wall = time.thread_time(), time.perf_counter()
            if batch:
                est.update_many(tt, pp, rr)
            else:
                for i in range(n):
                    est.update(tt[i], pp[i], rr[i])
            cpu += time.thread_time() - start_cpu
            wall += time.perf_counter() - start_wall
            timed += n
        return cpu / timed * 1e9, wall / timed * 1e9

    run(True)  # warm caches
    many = [run(True) for _ in range(args.repetitions)]
    one = [run(False) for _ in range(args.repetitions)]
    many_cpu, many_wall = min(m[0] for m in many), min(m[1] for m in many)
    one_cpu, one_wall = min(m[0] for m in one), min(m[1] for m in one)

    bench = os.path.join(args.build, "bin", "intercept_bench")
    out = subprocess.run([bench, f"--benchmark_filter=^BM_Update/{args.estimator}$",
                          "--benchmark_format=json", f"--benchmark_repetitions={args.repetitions}"],
                         check=True, capture_output=True, text=True).stdout
    runs = [b for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
    unit = {"ns": 1.0, "us": 1e3, "ms": 1e6}[runs[0]["time_unit"]]
    cpp_cpu = min(b["cpu_time"] for b in runs) * unit
    cpp_wall = min(b["real_time"] for b in runs) * unit

    print(f"{args.estimator}: {args.measurements} measurements, best of {args.repetitions} "
          f"[ns/update, CPU time | wall clock]")
    print(f"  C++ BM_Update                {cpp_cpu:9.1f} | {cpp_wall:9.1f}")
    print(f"  Python update_many           {many_cpu:9.1f} | {many_wall:9.1f}   ratio "
          f"{many_cpu / cpp_cpu:.2f} | {many_wall / cpp_wall:.2f}")
    print(f"  Python update, one per call  {one_cpu:9.1f} | {one_wall:9.1f}   ratio "
          f"{one_cpu / cpp_cpu:.2f} | {one_wall / cpp_wall:.2f}   overhead per call "
          f"{one_cpu - many_cpu:.0f} | {one_wall - many_wall:.0f} (against update_many)")


if __name__ == "__main__":
    main()
