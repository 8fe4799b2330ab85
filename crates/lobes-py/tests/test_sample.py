"""Material.sample and .albedo: shapes, the seeds, consistency with eval and pdf, errors."""

import numpy as np
import pytest

import lobes

M = lobes.Material("brushed_aluminium")
WO = np.array([0.3, 0.2, 0.93])


def test_n_samples_for_one_direction():
    wi, weight, pdf = M.sample(WO, n=5000, seed=3)
    assert wi.shape == (5000, 3) and weight.shape == (5000, 3) and pdf.shape == (5000,)
    live = pdf > 0
    assert live.mean() > 0.9
    # Weight = f cos / pdf, and pdf is the density Material.pdf reports.
    f = M.eval(wi[live], WO, cosine=True)
    assert np.allclose(weight[live], f / pdf[live, None], rtol=2e-4)
    assert np.allclose(M.pdf(WO, wi[live]), pdf[live], rtol=2e-4)
    assert np.all(weight[~live] == 0) and np.all(wi[~live] == 0)


def test_the_seed_decides_the_samples():
    a = M.sample(WO, n=100, seed=1)
    b = M.sample(WO, n=100, seed=1)
    c = M.sample(WO, n=100, seed=2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])


def test_given_random_numbers_broadcast_against_wo():
    u = np.random.default_rng(0).random((7, 1, 3))
    wo = np.tile(WO, (4, 1))
    wi, weight, pdf = M.sample(wo, u=u)
    assert wi.shape == (7, 4, 3) and pdf.shape == (7, 4)
    wi1, _, pdf1 = M.sample(WO, u=u[3, 0])
    assert np.array_equal(wi1, wi[3, 2]) and pdf1 == pdf[3, 2]
    wi, _, pdf = M.sample(np.tile(WO, (6, 1)), seed=4)
    assert wi.shape == (6, 3) and pdf.shape == (6,)


def test_bad_sampling_arguments():
    with pytest.raises(ValueError, match="outside"):
        M.sample(WO, u=[0.5, 1.0, 0.2])
    with pytest.raises(ValueError, match="not both"):
        M.sample(WO, n=3, u=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="one direction of shape"):
        M.sample(np.tile(WO, (2, 1)), n=3)
    with pytest.raises(ValueError, match="n = 0"):
        M.sample(WO, n=0)
    with pytest.raises(ValueError, match="zero vector"):
        M.sample([0, 0, 0], n=3)


def test_albedo_of_lambert_is_its_albedo_exactly():
    e, err = lobes.Material({"model": "lambert", "albedo": [0.2, 0.5, 0.9]}).albedo([0, 30, 60], samples=4096)
    assert e.shape == (3, 3) and err.shape == (3, 3)
    assert np.allclose(e, [0.2, 0.5, 0.9], rtol=1e-5) and np.all(err < 1e-6)


def test_albedo_broadcasts_and_checks_its_angles():
    e, err = M.albedo(np.array([[10.0], [50.0]]), [0.0, 45.0, 90.0], samples=2048)
    assert e.shape == (2, 3, 3)
    assert np.all((e > 0) & (e < 1)) and np.all(err > 0)
    with pytest.raises(ValueError, match=r"theta_o\[1\] = 95"):
        M.albedo([10, 95])
    with pytest.raises(ValueError, match="not a finite angle"):
        M.albedo(10, np.nan)
    with pytest.raises(ValueError, match="samples = 0"):
        M.albedo(10, samples=0)
