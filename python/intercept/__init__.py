"""intercept: estimate, predict and intercept a thrown ball seen by a UAV depth camera.

The Python face of the C++ library and the `intercept` command line: the same
names, the same numbers and the same JSON keys (ARCHITECTURE.md, "The command-line
tool"). Units SI, world frame ENU (z up); NumPy arrays in and out.

    import intercept
    intercept.list()                              # estimator, planner, scenario names
    est = intercept.make_estimator("ekf-drag-magnus")
    est.update_many(t, P)                         # t (N,), P (N, 3) -> N status names
    est.estimate()                                # dict of t, p, v, covariance, drag_k, spin
    intercept.predict(p, v, covariance=C)         # the path, with its covariance tube
    intercept.fit("track.csv")                    # `intercept fit --json`
    intercept.evaluate(["a.csv"], ["ekf-drag"], horizon=0.15, observe=0.2)
    intercept.compare("throw", "ekf-drag", trials=20)
    intercept.dask.compare(client, "throw", "ekf-drag")   # the same table, on a cluster

Errors: ValueError for bad input (the message of the library's intercept::Error,
naming the option or file), RuntimeError for other failures.
"""

import os
import tempfile

import numpy as np

from . import _cli, _core

__all__ = [
    "list", "make_estimator", "predict", "read_track", "segment", "fit", "evaluate",
    "compare", "detect", "Estimator",
]

_builtin_list = list


def list():  # noqa: A001 -- the library's and the CLI's name
    """The names the other calls accept: {"estimators": [...], "planners": [...],
    "scenarios": [...]} (`intercept list --json`; "oracle" is an estimator of
    simulated episodes only, make_estimator does not build it)."""
    doc = _cli.run_json(["list"])
    return {kind: doc[kind] for kind in ("estimators", "planners", "scenarios")}


class Estimator(_core.Estimator):
    """An estimator of the registry (make_estimator). Methods:

    update(t, p, R=None) -> status name ("accepted", "initializing", "reset",
        "outlier", "stale", "not-finite", "numerical-failure"); p (3,) [m], R (3, 3)
        [m^2] (None: the library's default Measurement::R, 1 mm per axis).
    update_many(t, P, R=None) -> list of N status names; t (N,), P (N, 3),
        R (N, 3, 3) or None. The GIL is released while it runs.
    estimate() -> None while initialising, else {"t", "p", "v", "covariance"
        (layout [p, v, k?, w?]), "drag_k" and "spin" where estimated, "track_start"}.
    reset(); name.
    """


def make_estimator(name, **config):
    """The estimator `name` (intercept.list()["estimators"] but "oracle").

    Keywords set fields of the library's EstimatorConfig by family, with the
    library's field names: common={"gap_reset_s", "gate_chi2", "recovery"},
    paper_queue={"queue_size"}, kalman={"accel_noise_psd", "spin_sigma", ...},
    window_fit={...}, smoother={...}; prior="PRIOR.json" (a learned prior,
    `fit(..., prior_out=...)`). Unknown names and invalid values raise ValueError.
    """
    return Estimator(name, **config)


def _vector3(value, what):
    a = np.asarray(value, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{what}: expected 3 numbers, got shape {a.shape}")
    return a


def predict(p, v, spin=None, *, integrator="rk4", dt=0.001, drag="morrison", until="ground",
            covariance=None, drag_k=None, t=0.0):
    """Predicts the flight from position p and velocity v (spin w [rad/s]) with the
    predictor of `intercept predict` (the paper's ball and air; integrator
    paper-euler, rk4 or rk45; drag morrison, cd=V or k=V; until ground,
    plane:NX,NY,NZ,D or horizon:S).

    Returns {"t" (M,), "p" (M, 3), "v" (M, 3), "final": {"t", "p", "v"}, "steps",
    "stop"}; with a covariance also "covariance" (M, 6, 6), the propagated (p, v)
    block per point, and the full final one in "final". The same numbers as
    `intercept predict --path`. drag_k [1/m] replaces the drag model (an estimate's
    k); t is the start time [s]. The covariance's layout is the predictor's: [p, v,
    k (with drag_k), spin (9 or 10 wide)], so an estimate predicts as

        e = est.estimate()
        intercept.predict(e["p"], e["v"], e.get("spin"), drag_k=e.get("drag_k"),
                          t=e["t"], covariance=e["covariance"])
    """
    p = _vector3(p, "predict: p")
    v = _vector3(v, "predict: v")
    spin = None if spin is None else _vector3(spin, "predict: spin")
    if covariance is not None:
        covariance = np.asarray(covariance, dtype=float)
        if covariance.ndim != 2:
            raise ValueError(f"predict: covariance must be a square matrix, got shape "
                             f"{covariance.shape}")
    return _core.predict(p, v, spin, None if drag_k is None else float(drag_k), float(t),
                         str(integrator), float(dt), str(drag), str(until), covariance)


def read_track(path, up="z", *, time_scale=1.0, skip_bad_rows=False):
    """A track file (CSV t,x,y,z[,sx,sy,sz], ARCHITECTURE.md "Track files") as
    {"t" (N,), "p" (N, 3) [m, ENU], "sigma" (N, 3) or None, "source"}; up="y" turns
    the paper's y-up files into ENU."""
    return _core.read_track(os.fspath(path), str(up), float(time_scale), bool(skip_bad_rows))


def _track_arrays(t, p):
    t = np.ascontiguousarray(t, dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    if t.ndim != 1 or p.shape != (t.shape[0], 3):
        raise ValueError(f"expected t of shape (N,) and p of shape (N, 3), got {t.shape} and "
                         f"{p.shape}")
    return t, p


def segment(t, p, *, max_gap=None):
    """The free-flight segments of a track (the library's segment_free_flights:
    impacts, releases and gaps longer than max_gap [s] split it) as a list of
    (start, end) sample index pairs, end exclusive."""
    t, p = _track_arrays(t, p)
    return [tuple(s) for s in _core.segment(t, p, None if max_gap is None else float(max_gap))]


def _track_input_args(up, sigma, time_scale, max_gap, skip_bad_rows):
    args = ["--up", str(up), "--time-scale", _cli.number(time_scale, "time_scale")]
    if sigma is not None:
        args += ["--sigma", _cli.number(sigma, "sigma")]
    if max_gap is not None:
        args += ["--max-gap", _cli.number(max_gap, "max_gap")]
    if skip_bad_rows:
        args.append("--skip-bad-rows")
    return args


def _write_array_track(track, folder):
    """A dict {"t", "p"[, "sigma"]} or an (N, 4) array t, x, y, z as an exact CSV."""
    if isinstance(track, dict):
        if "t" not in track or "p" not in track:
            raise ValueError("fit: a track dict needs 't' and 'p'")
        t, p = _track_arrays(track["t"], track["p"])
        sigma = track.get("sigma")
    else:
        a = np.asarray(track, dtype=float)
        if a.ndim != 2 or a.shape[1] != 4:
            raise ValueError(f"fit: a track array must have shape (N, 4): t, x, y, z; got "
                             f"{a.shape}")
        t, p, sigma = a[:, 0], a[:, 1:], None
    columns = [t[:, None], p]
    header = "t,x,y,z"
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != p.shape:
            raise ValueError(f"fit: sigma must have shape {p.shape}, got {sigma.shape}")
        columns.append(sigma)
        header += ",sx,sy,sz"
    path = os.path.join(folder, "track.csv")
    rows = np.hstack(columns)
    with open(path, "w") as f:
        f.write(header + "\n")
        for row in rows:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return path


def fit(track, model="drag-magnus", prior_out=None, *, up="z", sigma=None, time_scale=1.0,
        max_gap=None, skip_bad_rows=False):
    """`intercept fit --json` of a track file, a list of files ({"files": [...]}), or
    the user's own arrays: a dict {"t" (N,), "p" (N, 3)[, "sigma" (N, 3)]} or an
    (N, 4) array of t, x, y, z (ENU); for arrays "track" is "<array>". Every
    free-flight segment's fit: p0, v0, k, spin, rms_m, covariance, ballistic, ...
    prior_out="PRIOR.json" writes the prior pooled from the ballistic fits."""
    options = _track_input_args(up, sigma, time_scale, max_gap, skip_bad_rows)
    options += ["--model", str(model)]
    if prior_out is not None:
        options += ["--prior-out", os.fspath(prior_out)]
    if isinstance(track, (str, os.PathLike)) or (
            isinstance(track, (_builtin_list, tuple)) and track
            and all(isinstance(x, (str, os.PathLike)) for x in track)):
        return _cli.run_json(["fit", *_cli.paths(track, "fit: track"), *options])
    with tempfile.TemporaryDirectory(prefix="intercept-fit-") as folder:
        path = _write_array_track(track, folder)
        doc = _cli.run_json(["fit", path, *options])
    doc["track"] = "<array>"
    return doc


def evaluate(tracks, estimators, horizon, observe=None, *, online=False, up="z", sigma=0.002,
             time_scale=1.0, prior=None, max_gap=None, skip_bad_rows=False):
    """`intercept evaluate --json`: estimators (a name, a list, or "all") scored on
    recorded tracks (paths): per free-flight segment observe `observe` s, predict
    `horizon` s further, compare with the measured sample nearest that time;
    online=True streams whole tracks and scores every update. Returns the same
    dict with the same numbers as the command (mean_update_us aside: wall clock)."""
    args = ["evaluate", *_cli.paths(tracks, "evaluate: tracks"),
            "--estimator", _cli.names(estimators, "evaluate: estimators"),
            "--horizon", _cli.number(horizon, "horizon")]
    if observe is not None:
        args += ["--observe", _cli.number(observe, "observe")]
    if online:
        args.append("--online")
    if prior is not None:
        args += ["--prior", os.fspath(prior)]
    args += _track_input_args(up, sigma, time_scale, max_gap, skip_bad_rows)
    return _cli.run_json(args)


def _compare_args(scenarios, estimators, planners, trials, seed, shard, world, mode, flights,
                  up, time_scale, prior, jobs, baseline):
    try:
        index, count = (int(x) for x in shard)
    except (TypeError, ValueError):
        raise ValueError(f"shard: expected (index, count), got {shard!r}") from None
    args = ["compare", "--scenarios", _cli.names(scenarios, "scenarios"),
            "--estimators", _cli.names(estimators, "estimators"),
            "--trials", _cli.integer(trials, "trials"), "--seed", _cli.integer(seed, "seed"),
            "--shard", f"{index}/{count}", "--world", str(world), "--mode", str(mode),
            "--up", str(up), "--time-scale", _cli.number(time_scale, "time_scale"),
            "--jobs", _cli.integer(jobs, "jobs")]
    if planners is not None:
        args += ["--planners", _cli.names(planners, "planners")]
    if flights is not None:
        args += ["--flights", *_cli.paths(flights, "flights")]
    if prior is not None:
        args += ["--prior", os.fspath(prior)]
    if not baseline:
        args.append("--no-baseline")
    return args


def compare(scenarios, estimators, planners=None, trials=20, seed=1, shard=(0, 1), *,
            world="real", mode="measurement", flights=None, up="z", time_scale=1.0, prior=None,
            jobs=0, baseline=True):
    """`intercept compare --json`: a campaign over scenarios x estimators x planners x
    trials in the simulator (jobs threads, 0: all cores; the numbers do not depend on
    it). Returns {"campaign": {...}, "rows": [...]} with the command's numbers. With
    shard=(i, n), n > 1, only that shard runs and the result is the command's
    {"campaign", "trials"} summary; intercept.dask.compare runs and merges shards."""
    args = _compare_args(scenarios, estimators, planners, trials, seed, shard, world, mode,
                         flights, up, time_scale, prior, jobs, baseline)
    return _cli.run_json(args)


def _compare_shard(args):
    """One shard's campaign file (`compare --out DIR`, campaign.json) as text."""
    with tempfile.TemporaryDirectory(prefix="intercept-shard-") as folder:
        _cli.run([*args, "--out", folder, "--json"])
        with open(os.path.join(folder, "campaign.json")) as f:
            return f.read()


def _merge(campaign_texts):
    """`intercept merge --json` of the shards' campaign files (texts)."""
    with tempfile.TemporaryDirectory(prefix="intercept-merge-") as folder:
        dirs = []
        for i, text in enumerate(campaign_texts):
            d = os.path.join(folder, f"shard{i}")
            os.mkdir(d)
            with open(os.path.join(d, "campaign.json"), "w") as f:
                f.write(text)
            dirs.append(d)
        return _cli.run_json(["merge", *dirs])


def detect(points, config=None):
    """The ball in one point cloud (camera optical frame): points an (N, 6) array of
    x, y, z [m], r, g, b (0-255), or an organised (H, W, 6) one. Returns the record
    of `intercept detect --json` without "file": found, status, centroid (the
    paper's), center (bias-corrected), points, confidence. config: a detector
    config file (`detect --config`)."""
    return _core.detect(points, None if config is None else os.fspath(config))


from . import dask  # noqa: E402,F401 -- intercept.dask.compare; imports distributed lazily
