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
    assert calls and calls[-1][0] == 1 and calls[-1][1] == 1
    ct, _ = lobes.fit("brushed_aluminium", "cook_torrance", fix={"distribution": "beckmann"}, pairs=2048, starts=1)
    assert ct.params["distribution"] == "beckmann"


def test_a_measured_file_fits(measured_files):
    fitted, report = lobes.fit(measured_files[0], "ward", pairs=2048, starts=1, max_iterations=20)
    assert report["isotropic"] and report["loss"] < report["start_loss"]


def test_bad_fits():
    with pytest.raises(ValueError, match="warde"):
        lobes.fit("ward", "warde", pairs=256, starts=1)
    with pytest.raises(ValueError, match="loss"):
        lobes.fit("ward", "ward", loss="l3", pairs=256, starts=1)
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
