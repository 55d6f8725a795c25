"""Fixtures of the Python package's tests (run by ctest: tests/python/CMakeLists.txt).

Environment (set by ctest): PYTHONPATH=build/python, INTERCEPT_BIN (the CLI the
results are compared with), INTERCEPT_BUILD_DIR and CMAKE_COMMAND (the staged
install), INTERCEPT_SHARED_DIR (recorded tracks; tests that need them skip).
"""

import json
import os
import subprocess

import numpy as np
import pytest

import intercept


def cli_json(*args):
    """`intercept ARGS... --json` of the executable, parsed."""
    out = subprocess.run([os.environ["INTERCEPT_BIN"], *map(str, args), "--json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def throw_stream(n, rate_hz=200.0, sigma=0.002, seed=1, p0=(0.0, 0.0, 1.5),
                 v0=(4.0, 1.0, 5.0), spin=(0.0, 30.0, 0.0)):
    """n noisy samples (t, P) of a predicted throw (intercept.predict, 0.1 ms rk4)."""
    path = intercept.predict(p0, v0, spin, dt=1e-4, until=f"horizon:{(n - 1) / rate_hz!r}")
    t = np.arange(n) / rate_hz
    idx = np.clip(np.searchsorted(path["t"], t - 1e-9), 0, len(path["t"]) - 1)
    rng = np.random.default_rng(seed)
    return t, path["p"][idx] + rng.normal(0.0, sigma, (n, 3))


def write_track(path, t, p):
    with open(path, "w") as f:
        f.write("t,x,y,z\n")
        for ti, pi in zip(t, p):
            f.write(f"{ti!r},{pi[0]!r},{pi[1]!r},{pi[2]!r}\n")
    return str(path)


@pytest.fixture(scope="session")
def two_throws(tmp_path_factory):
    """A track file of two throws (0.5 s each at 200 Hz) 0.5 s apart: two segments."""
    t1, p1 = throw_stream(100, seed=1)
    t2, p2 = throw_stream(100, seed=2, v0=(3.0, -1.0, 4.5), spin=(0.0, 0.0, 0.0))
    t = np.concatenate([t1, t2 + 1.0])
    p = np.vstack([p1, p2])
    return write_track(tmp_path_factory.mktemp("tracks") / "two_throws.csv", t, p)


@pytest.fixture(scope="session")
def recorded_tracks():
    shared = os.environ.get("INTERCEPT_SHARED_DIR", "")
    folder = os.path.join(shared, "data", "tracks", "pam-o80")
    if not shared or not os.path.isdir(folder):
        pytest.skip(f"recorded tracks absent ({folder}); set INTERCEPT_SHARED_DIR")
    return sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".csv"))
