"""Python and the CLI give the same numbers: eval bit for bit, samples, albedo, GLSL."""

import json

import numpy as np
import pytest

import lobes
from test_eval import hemisphere


def test_eval_equals_lobes_eval_dirs_bit_for_bit(cli, tmp_path):
    wi, wo = hemisphere(4096, 20), 2.0 * hemisphere(4096, 21)
    pairs = tmp_path / "pairs.npy"
    np.save(pairs, np.hstack([wi, wo]))
    for name in ["brushed_aluminium", "matte_finished_steel", "ward", "kajiya_kay", "fakefur"]:
        for cosine in [False, True]:
            out = tmp_path / "f.npy"
            cli("eval", name, "--dirs", pairs, "-o", out, *(["--cosine"] if cosine else []))
            want = np.load(out)
            got = lobes.Material(name).eval(wi, wo, cosine=cosine)
            assert np.array_equal(got, want), name
    # float32 pairs, as the CLI reads them from a float32 file.
    np.save(pairs, np.hstack([wi, wo]).astype(np.float32))
    out = tmp_path / "f.npy"
    cli("eval", "brushed_aluminium", "--dirs", pairs, "-o", out)
    got = lobes.Material("brushed_aluminium").eval(wi.astype(np.float32), wo.astype(np.float32))
    assert np.array_equal(got, np.load(out).astype(np.float32))


def test_sample_equals_lobes_sample(cli, tmp_path):
    out = tmp_path / "s.npy"
    cli("sample", "brushed_aluminium", "--wo", "0.3,0.2,0.93", "-n", "3000", "--seed", "7", "-o", out)
    rows = np.load(out)
    wo = np.array([0.3, 0.2, 0.93])
    wi, weight, pdf = lobes.Material("brushed_aluminium").sample(wo / np.linalg.norm(wo), n=3000, seed=7)
    assert np.array_equal(np.hstack([wi, weight, pdf[:, None]]), rows)


def test_albedo_equals_lobes_albedo(cli):
    rows = json.loads(cli("albedo", "brushed_aluminium", "--samples", "4096", "--seed", "5", "--json"))
    m = lobes.Material("brushed_aluminium")
    thetas = np.array([r["theta_o"] for r in rows])
    phis = np.array([r["phi_o"] for r in rows])
    e, err = m.albedo(thetas, phis, samples=4096, seed=5)
    assert np.array_equal(e.astype(np.float32), np.array([r["albedo"] for r in rows], dtype=np.float32))
    assert np.array_equal(err.astype(np.float32), np.array([r["stderr"] for r in rows], dtype=np.float32))


def test_glsl_equals_lobes_export_glsl(cli, tmp_path):
    for target in ["gl330", "gl450", "gles300", "vulkan"]:
        out = tmp_path / f"{target}.frag"
        cli("export-glsl", "brushed_aluminium", "--target", target, "-o", out)
        assert lobes.export_glsl("brushed_aluminium", target) == out.read_text()
    with pytest.raises(ValueError, match="unknown GLSL target"):
        lobes.export_glsl("ward", "metal")
