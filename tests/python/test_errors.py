"""Bad input raises ValueError with the library's message; nothing aborts the interpreter."""

import numpy as np
import pytest

import intercept


@pytest.mark.parametrize("call, match", [
    (lambda: intercept.make_estimator("no-such-estimator"), "no-such-estimator"),
    (lambda: intercept.make_estimator("ekf-drag", kalman={"accel_noise_psd": -1.0}),
     "accel_noise_psd"),
    (lambda: intercept.make_estimator("ekf-drag", kalman={"no_such_field": 1.0}),
     "no_such_field"),
    (lambda: intercept.make_estimator("ekf-drag", colour="red"), "colour"),
    (lambda: intercept.predict([0, 0, 2], [4, 0, 3], dt=-1.0), "--dt"),
    (lambda: intercept.predict([0, 0, 2], [4, 0, 3], integrator="leapfrog"), "--integrator"),
    (lambda: intercept.predict([0, 0], [4, 0, 3]), "3 numbers"),
    (lambda: intercept.predict([0, 0, 2], [4, 0, 3], covariance=np.eye(5)), "covariance"),
    (lambda: intercept.read_track("/nonexistent/track.csv"), "track.csv"),
    (lambda: intercept.segment(np.arange(5.0), np.zeros((4, 3))), "shape"),
    (lambda: intercept.fit({"t": [0.0, 1.0]}), "'p'"),
    (lambda: intercept.fit("/nonexistent/track.csv"), "track.csv"),
    (lambda: intercept.evaluate("/nonexistent.csv", "ekf-drag", horizon=0.1, observe=0.1),
     "nonexistent"),
    (lambda: intercept.compare("throw", "ekf-drag", trials=0), "--trials"),
    (lambda: intercept.compare("nowhere", "ekf-drag", trials=1), "nowhere"),
    (lambda: intercept.detect(np.zeros((10, 5))), r"\(N, 6\)"),
    (lambda: intercept.detect(np.full((10, 6), 300.0)), r"\[0, 255\]"),
])
def test_bad_input_raises_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_bad_arrays_to_an_estimator_raise_value_error():
    est = intercept.make_estimator("ekf-drag")
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        est.update(0.0, [1.0, 2.0])
    with pytest.raises(ValueError, match="number"):
        est.update("noon", [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        est.update(0.0, [1.0, 2.0, 3.0], np.eye(2))
    with pytest.raises(ValueError, match=r"P: expected shape \(4, 3\)"):
        est.update_many(np.arange(4.0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"R: expected shape \(2, 3, 3\)"):
        est.update_many(np.arange(2.0), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="array of numbers"):
        est.update_many(["a", "b"], np.zeros((2, 3)))


def test_non_finite_measurements_are_a_status_not_an_error():
    est = intercept.make_estimator("ekf-drag")
    assert est.update(0.0, [np.nan, 0.0, 1.0]) == "not-finite"
