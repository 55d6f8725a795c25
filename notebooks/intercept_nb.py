"""Shared helpers for the intercept notebooks: where things are, running the
`intercept` command, saving figures.

Environment variables (all optional; the defaults suit a checkout with the
library built in build/):
  INTERCEPT_BIN         the `intercept` executable   (default: ../build/bin/intercept)
  INTERCEPT_SHARED_DIR  the shared/ folder with data (default: ../../shared)
  INTERCEPT_FIGURE_DIR  where figures are saved      (default: ../build/notebooks/figures)
  INTERCEPT_WORK_DIR    scratch for command outputs  (default: ../build/notebooks/work)
  INTERCEPT_PYTHON_DIR  the built Python package     (default: ../build/python; not used when
                        `import intercept` already works, e.g. installed or on PYTHONPATH)
Relative defaults are relative to this folder (notebooks/).
"""

import importlib.util
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib.pyplot as plt

HERE = Path(__file__).resolve().parent


def _path(variable, default):
    value = os.environ.get(variable)
    return Path(value).resolve() if value else (HERE / default).resolve()


BIN = _path("INTERCEPT_BIN", "../build/bin/intercept")
SHARED = _path("INTERCEPT_SHARED_DIR", "../../shared")
FIGURES = _path("INTERCEPT_FIGURE_DIR", "../build/notebooks/figures")
WORK = _path("INTERCEPT_WORK_DIR", "../build/notebooks/work")
TRACKS = SHARED / "data" / "tracks" / "pam-o80"
PYTHON_DIR = _path("INTERCEPT_PYTHON_DIR", "../build/python")

# `import intercept` in the notebooks: the build tree's package unless one is importable already.
if importlib.util.find_spec("intercept") is None:
    sys.path.insert(0, str(PYTHON_DIR))

# The estimators in the order the project's tables show them, with fixed colours.
ESTIMATOR_COLORS = {
    "paper-queue": "#7f7f7f",
    "ekf-ballistic": "#bcbd22",
    "ekf-drag": "#1f77b4",
    "ekf-drag-k": "#d62728",
    "ekf-drag-magnus": "#e377c2",
    "ukf-drag": "#17becf",
    "ceres-drag": "#2ca02c",
    "ceres-drag-magnus": "#9467bd",
    "smoother": "#ff7f0e",
    "smoother-magnus": "#8c564b",
    "oracle": "#000000",
}
# Estimators added later than this table get a fixed colour from their name.
FALLBACK_COLORS = ["#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94"]


def color(estimator):
    if estimator in ESTIMATOR_COLORS:
        return ESTIMATOR_COLORS[estimator]
    return FALLBACK_COLORS[sum(map(ord, str(estimator))) % len(FALLBACK_COLORS)]


def setup():
    """Checks the executable, creates the output folders, sets a readable plot style."""
    if not BIN.is_file():
        raise FileNotFoundError(
            f"intercept executable not found at {BIN}: build it (scripts/build.sh) "
            "or set INTERCEPT_BIN"
        )
    FIGURES.mkdir(parents=True, exist_ok=True)
    WORK.mkdir(parents=True, exist_ok=True)
    plt.rcParams.update(
        {
            "figure.dpi": 100,
            "savefig.dpi": 110,
            "figure.figsize": (9, 5),
            "axes.grid": True,
            "grid.alpha": 0.3,
            "axes.titlesize": 12,
            "axes.labelsize": 11,
            "legend.fontsize": 9,
        }
    )
    print(f"intercept: {BIN}\nfigures:   {FIGURES}\nwork:      {WORK}")


def run(*args, parse_json=True):
    """Runs `intercept ARGS...`; returns the parsed JSON document (or stdout).
    A non-zero exit raises RuntimeError with the command's stderr."""
    command = [str(BIN)] + [str(a) for a in args]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(
            f"{' '.join(command)} exited {done.returncode}:\n{done.stderr.strip()}"
        )
    return json.loads(done.stdout) if parse_json else done.stdout


def run_many(arg_lists, jobs=None):
    """Runs `intercept` once per argument list, `jobs` at a time (default: up to 2, the
    development machine's cores); returns the parsed JSON documents in order."""
    jobs = jobs or max(1, min(2, os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda args: run(*args), arg_lists))


def save(fig, name):
    """Saves `fig` as FIGURES/name.png and returns the path."""
    path = FIGURES / f"{name}.png"
    fig.savefig(path, bbox_inches="tight")
    return path
