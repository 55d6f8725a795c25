"""Every function of the package, and the equality with the command line's JSON."""

import os

import numpy as np
import pytest

import intercept
from conftest import cli_json, throw_stream, write_track


def test_list_gives_the_cli_names():
    names = intercept.list()
    doc = cli_json("list")
    assert names == {k: doc[k] for k in ("estimators", "planners", "scenarios")}
    assert "ekf-drag-magnus" in names["estimators"]
    assert "cat-mouse" in names["planners"] and "throw" in names["scenarios"]


def test_an_estimator_streams_measurements_and_gives_its_estimate():
    est = intercept.make_estimator("ekf-drag-magnus")
    assert est.name == "ekf-drag-magnus"
    assert est.estimate() is None
    t, p = throw_stream(100)
    statuses = est.update_many(t, p, np.tile(np.eye(3) * 0.002**2, (100, 1, 1)))
    assert len(statuses) == 100 and statuses[0] == "initializing"
    assert statuses.count("accepted") > 90
    e = est.estimate()
    assert e["t"] == t[-1]
    assert e["p"].shape == (3,) and e["v"].shape == (3,)
    assert e["covariance"].shape == (10, 10)
    assert np.allclose(e["covariance"], e["covariance"].T)
    assert abs(e["p"] - p[-1]).max() < 0.02
    assert "drag_k" in e and e["spin"].shape == (3,)
    est.reset()
    assert est.estimate() is None


def test_update_many_is_update_in_a_loop():
    t, p = throw_stream(80)
    R = np.tile(np.eye(3) * 0.002**2, (80, 1, 1))
    one, many = intercept.make_estimator("ekf-drag"), intercept.make_estimator("ekf-drag")
    statuses = [one.update(ti, pi, Ri) for ti, pi, Ri in zip(t, p, R)]
    assert many.update_many(t, p, R) == statuses
    a, b = one.estimate(), many.estimate()
    assert np.array_equal(a["p"], b["p"]) and np.array_equal(a["covariance"], b["covariance"])
    assert "drag_k" not in a and "spin" not in a


def test_an_outlier_and_a_stale_sample_are_named():
    est = intercept.make_estimator("ekf-drag")
    t, p = throw_stream(40)
    est.update_many(t[:30], p[:30])
    assert est.update(t[30], p[30] + [0.0, 0.0, 1.0]) == "outlier"
    assert est.update(t[10], p[10]) == "stale"


def test_estimator_config_by_family():
    t, p = throw_stream(60)
    default = intercept.make_estimator("ekf-drag")
    tuned = intercept.make_estimator("ekf-drag", kalman={"accel_noise_psd": 5.0},
                                     common={"gate_chi2": 30.0})
    default.update_many(t, p)
    tuned.update_many(t, p)
    assert not np.array_equal(default.estimate()["covariance"], tuned.estimate()["covariance"])


def test_predict_gives_the_cli_numbers():
    out = intercept.predict([0, 0, 2], [4, 0, 3], [0, 0, 20], integrator="rk4", dt=0.002)
    doc = cli_json("predict", "--position", "0,0,2", "--velocity", "4,0,3", "--spin", "0,0,20",
                   "--dt", "0.002", "--path")
    assert out["final"]["t"] == doc["final"]["t"]
    assert out["final"]["p"].tolist() == doc["final"]["p"]
    assert out["final"]["v"].tolist() == doc["final"]["v"]
    assert out["steps"] == doc["steps"] and out["stop"] == doc["stop"]
    path = np.array(doc["path"])
    assert np.array_equal(out["t"], path[:, 0]) and np.array_equal(out["p"], path[:, 1:])
    assert out["v"].shape == out["p"].shape and "covariance" not in out


def test_predict_propagates_a_covariance_tube():
    C = np.diag([1e-4] * 3 + [1e-2] * 3)
    out = intercept.predict([0, 0, 2], [4, 0, 3], covariance=C, until="horizon:0.5")
    cov = out["covariance"]
    assert cov.shape == (len(out["t"]), 6, 6)
    assert np.allclose(cov[0], C)
    assert np.trace(cov[-1][:3, :3]) > 10 * np.trace(C[:3, :3])
    assert out["final"]["covariance"].shape == (6, 6)


def test_read_track_and_segment(two_throws):
    track = intercept.read_track(two_throws)
    assert track["t"].shape == (200,) and track["p"].shape == (200, 3)
    assert track["sigma"] is None and track["source"] == two_throws
    segments = intercept.segment(track["t"], track["p"])
    assert len(segments) == 2
    (a0, a1), (b0, b1) = segments
    assert 0 <= a0 < a1 <= 100 <= b0 < b1 <= 200
    assert a1 - a0 > 80 and b1 - b0 > 80


def test_fit_of_a_file_is_the_cli_fit(two_throws):
    out = intercept.fit(two_throws)
    assert out == cli_json("fit", two_throws, "--model", "drag-magnus")
    assert len(out["segments"]) == 2 and all(s["ballistic"] for s in out["segments"])
    both = intercept.fit([two_throws, two_throws], model="drag")
    assert both == cli_json("fit", two_throws, two_throws, "--model", "drag")


def test_fit_of_arrays_is_the_fit_of_the_same_file(two_throws, tmp_path):
    track = intercept.read_track(two_throws)
    from_dict = intercept.fit({"t": track["t"], "p": track["p"]})
    from_array = intercept.fit(np.column_stack([track["t"], track["p"]]))
    from_file = intercept.fit(two_throws)
    assert from_dict["track"] == "<array>"
    from_file["track"] = "<array>"
    assert from_dict == from_file == from_array
    prior = tmp_path / "prior.json"
    intercept.fit([two_throws], prior_out=prior)
    assert prior.exists()


def _without_timing(doc):
    for row in doc["results"]:
        row.pop("mean_update_us")
    return doc


@pytest.mark.parametrize("online", [False, True])
def test_evaluate_gives_the_cli_numbers(two_throws, online):
    estimators = ["ekf-drag", "ceres-drag"]
    out = intercept.evaluate(two_throws, estimators, horizon=0.1, observe=0.2, online=online)
    args = [two_throws, "--estimator", "ekf-drag,ceres-drag", "--horizon", "0.1",
            "--observe", "0.2"] + (["--online"] if online else [])
    doc = cli_json("evaluate", *args)
    assert _without_timing(out) == _without_timing(doc)
    assert [r["estimator"] for r in out["results"]] == estimators


def test_evaluate_on_recorded_tracks_gives_the_cli_numbers(recorded_tracks):
    files = recorded_tracks[:3]
    out = intercept.evaluate(files, "ekf-drag-magnus", horizon=0.15, observe=0.2)
    doc = cli_json("evaluate", *files, "--estimator", "ekf-drag-magnus", "--horizon", "0.15",
                   "--observe", "0.2")
    assert _without_timing(out) == _without_timing(doc)
    assert out["results"][0]["segments"] > 0


def test_compare_gives_the_cli_table():
    out = intercept.compare("throw", ["ekf-drag", "paper-queue"], trials=3, seed=7, jobs=2)
    doc = cli_json("compare", "--scenarios", "throw", "--estimators", "ekf-drag,paper-queue",
                   "--trials", "3", "--seed", "7")
    assert out == doc
    assert len(out["rows"]) == 3  # two estimators and the hover baseline
    shard = intercept.compare("throw", "ekf-drag", trials=3, shard=(1, 2), baseline=False)
    assert shard["trials"] == 1 or shard["trials"] == 2


def _ball_cloud():
    """A 40 mm orange ball's front half 1 m ahead in front of a grey wall (camera frame)."""
    rng = np.random.default_rng(3)
    n = 400
    u = rng.uniform(0, 2 * np.pi, n)
    c = rng.uniform(0, 1, n)  # cos of the angle from the camera axis
    s = np.sqrt(1 - c**2)
    ball = np.column_stack([0.02 * s * np.cos(u), 0.02 * s * np.sin(u), 1.0 - 0.02 * c])
    wall = np.column_stack([rng.uniform(-0.3, 0.3, 600), rng.uniform(-0.3, 0.3, 600),
                            np.full(600, 1.5)])
    colours = np.vstack([np.tile([255, 130, 20], (n, 1)), np.tile([120, 120, 120], (600, 1))])
    return np.hstack([np.vstack([ball, wall]).astype(np.float32).astype(float), colours])


def test_detect_gives_the_cli_record(tmp_path):
    points = _ball_cloud()
    out = intercept.detect(points)
    assert out["found"] and abs(out["center"][2] - 1.0) < 0.01
    pcd = tmp_path / "ball.pcd"
    with open(pcd, "w") as f:
        f.write("VERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
                f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\n"
                "DATA ascii\n")
        for x, y, z, r, g, b in points:
            rgba = (255 << 24) | (int(r) << 16) | (int(g) << 8) | int(b)
            f.write(f"{float(x)!r} {float(y)!r} {float(z)!r} {rgba}\n")
    doc = cli_json("detect", pcd)["detections"][0]
    assert doc.pop("file") == str(pcd)
    assert out == doc
    organised = intercept.detect(points[:1000].reshape(20, 50, 6))
    assert set(organised) == set(out)


def test_an_estimate_predicts_with_its_covariance():
    est = intercept.make_estimator("ekf-drag-magnus")
    t, p = throw_stream(60)
    est.update_many(t, p)
    e = est.estimate()
    out = intercept.predict(e["p"], e["v"], e["spin"], drag_k=e["drag_k"], t=e["t"],
                            covariance=e["covariance"], until="horizon:0.2")
    assert out["t"][0] == e["t"] and abs(out["final"]["t"] - (e["t"] + 0.2)) < 1e-9
    assert out["covariance"].shape[1:] == (6, 6)
    assert out["final"]["covariance"].shape == (10, 10)
    assert np.array_equal(out["covariance"][0], e["covariance"][:6, :6])
    with pytest.raises(ValueError, match="10x10"):
        intercept.predict(e["p"], e["v"], e["spin"], covariance=e["covariance"])


def test_a_learned_prior_gives_the_cli_numbers(two_throws, tmp_path):
    prior = tmp_path / "prior.json"
    intercept.fit([two_throws, two_throws], model="drag-magnus", prior_out=prior)
    out = intercept.evaluate(two_throws, "ekf-drag-magnus", horizon=0.1, observe=0.2, prior=prior)
    doc = cli_json("evaluate", two_throws, "--estimator", "ekf-drag-magnus", "--horizon", "0.1",
                   "--observe", "0.2", "--prior", prior)
    assert _without_timing(out) == _without_timing(doc)
    est = intercept.make_estimator("ekf-drag-magnus", prior=str(prior))
    t, p = throw_stream(50)
    est.update_many(t, p)
    assert est.estimate() is not None
    table = intercept.compare("throw", "ekf-drag-magnus", trials=2, prior=prior)
    assert table == cli_json("compare", "--scenarios", "throw", "--estimators", "ekf-drag-magnus",
                             "--trials", "2", "--prior", prior)
