"""lobes.fit: recovers known parameters, reports like lobes fit, fits measured data, errors."""

import tomllib

import numpy as np
import pytest

import lobes


def test_fitting_ward_to_ward_recovers_its_parameters():
    target = lobes.Material({"model": "ward", "diffuse": 0.1, "specular": 0.4, "alpha_x": 0.12, "alpha_y": 0.3})
    fitted, report = lobes.fit(target, "ward", pairs=4096, starts=2, seed=3)
    assert fitted.model == "ward"
    p = fitted.params
    assert abs(p["alpha_x"] - 0.12) < 0.005 and abs(p["alpha_y"] - 0.3) < 0.01
    assert np.allclose(p["specular"], 0.4, rtol=0.03)
    assert report["loss"] < 1e-4 and report["loss"] <= report["start_loss"]
    assert report["pairs"] == 4096 and len(report["starts"]) == 2 and report["seconds"] > 0
    # The albedo term: on by default, matched within a fraction of a percent for a recovered fit.
    assert report["albedo_weight"] == lobes.DEFAULT_ALBEDO_WEIGHT
    assert max(report["albedo_error"]) < 0.005 and report["objective"] <= report["start_objective"]
    toml = tomllib.loads(report["toml"])
    assert lobes.Material(toml) == fitted


def test_fix_lobes_and_progress():
    calls = []
    fitted, report = lobes.fit(
        "matte_finished_steel",
        "lafortune",
        lobes=1,
        pairs=2048,
        starts=1,
        progress=lambda *a: calls.append(a),
    )
    assert len(fitted.params["lobes"]) == 1
    # One start, then its end polished with the albedo term: two runs.
    assert calls and calls[-1][0] == 2 and calls[-1][1] == 2
    ct, _ = lobes.fit("brushed_aluminium", "cook_torrance", fix={"distribution": "beckmann"}, pairs=2048, starts=1)
    assert ct.params["distribution"] == "beckmann"


def test_a_measured_file_fits(measured_files):
    fitted, report = lobes.fit(measured_files[0], "ward", pairs=2048, starts=1, max_iterations=20)
    assert report["isotropic"] and report["loss"] < report["start_loss"]
    assert report["objective"] < report["start_objective"] and len(report["albedo_error"]) == 3
    # Without the term the fit is the loss's alone.
    _, plain = lobes.fit(measured_files[0], "ward", pairs=2048, starts=1, max_iterations=20, albedo_weight=0)
    assert plain["albedo_error"] is None and plain["objective"] == pytest.approx(plain["loss"], rel=1e-9)


def test_bad_fits():
    with pytest.raises(ValueError, match="warde"):
        lobes.fit("ward", "warde", pairs=256, starts=1)
    with pytest.raises(ValueError, match="loss"):
        lobes.fit("ward", "ward", loss="l3", pairs=256, starts=1)
    with pytest.raises(ValueError, match="albedo_weight -1; allowed 0"):
        lobes.fit("ward", "ward", albedo_weight=-1, pairs=256, starts=1)
    with pytest.raises(ValueError, match="alpha_q"):
        lobes.fit("ward", "ward", fix={"alpha_q": 0.1}, pairs=256, starts=1)
    with pytest.raises(lobes.MaterialError):
        lobes.fit({"model": "ward", "alpha_x": 9}, "ward")


def test_an_exception_in_progress_stops_the_fit_and_is_raised():
    calls = []

    def stop(*args):
        calls.append(args)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        lobes.fit("brushed_aluminium", "ward", pairs=2048, starts=8, progress=stop)
    assert len(calls) == 1
