"""lobes.Material: every kind of spec, parameters with defaults, equality, pickling, errors."""

import json
import pathlib
import pickle

import numpy as np
import pytest

import lobes


def test_every_kind_of_spec_gives_the_same_material(tmp_path):
    want = lobes.Material({"model": "ward", "alpha_x": 0.05, "alpha_y": 0.3})
    toml = tmp_path / "m.toml"
    toml.write_text('model = "ward"\nalpha_x = 0.05\nalpha_y = 0.3\n')
    specs = [
        '{"model": "ward", "alpha_x": 0.05, "alpha_y": 0.3}',
        'model = "ward"\nalpha_x = 0.05\nalpha_y = 0.3',
        str(toml),
        toml,
        want,
        {"model": "ward", "alpha_x": np.float32(0.05).item(), "alpha_y": np.float64(0.3)},
    ]
    for spec in specs:
        assert lobes.Material(spec) == want, spec


def test_presets_and_model_names():
    assert lobes.Material("brushed_aluminium").model == "ward"
    assert lobes.Material("lambert").params == {"albedo": [0.8, 0.8, 0.8]}
    presets = lobes.presets()
    assert len(presets) >= 20
    for name, p in presets.items():
        m = lobes.Material(name)
        assert m.model == p["model"]
        assert m.to_dict() == p["material"]
        assert p["source"]


def test_params_fill_in_the_defaults_and_round_trip():
    m = lobes.Material({"model": "ward", "diffuse": 0.25})
    assert m.params == {
        "diffuse": [0.25, 0.25, 0.25],
        "specular": [0.3, 0.3, 0.3],
        "alpha_x": 0.1,
        "alpha_y": 0.3,
        "variant": "balanced",
    }
    assert lobes.Material(m.to_dict()) == m
    assert lobes.Material(m.to_json()) == m
    assert repr(m).startswith('lobes.Material({"model":"ward"')
    # The returned dict is a copy: changing it does not change the material.
    p = m.params
    p["alpha_x"] = 1.0
    assert m.params["alpha_x"] == 0.1


def test_equality_and_hash_are_by_value():
    a = lobes.Material({"model": "ward", "diffuse": 0.1})
    b = lobes.Material("ward")
    assert a == b and hash(a) == hash(b)
    assert a != lobes.Material({"model": "ward", "diffuse": 0.2})
    assert a != "ward"
    assert len({a, b}) == 1


def test_every_preset_pickles():
    for name in lobes.presets():
        m = lobes.Material(name)
        assert pickle.loads(pickle.dumps(m)) == m


def test_measured_materials(measured_files):
    m = lobes.Material(measured_files[0])
    assert m.model == "measured"
    assert pathlib.Path(m.params["file"]).is_absolute()
    assert dict(m.info())["format"]
    assert pickle.loads(pickle.dumps(m)) == m
    f = m.eval([0.2, 0.1, 0.97], [-0.3, 0.0, 0.95])
    assert f.shape == (3,) and np.all(f > 0)


def test_bad_materials_raise_material_error_naming_the_field():
    cases = [
        ({"model": "ward", "alpha_x": float("nan")}, "alpha_x", "not a finite number"),
        ({"model": "ward", "alpha_x": -1}, "alpha_x", "allowed 1e-4 to 2"),
        ({"model": "ward", "alpha": 0.1}, "alpha", "unknown key"),
        ({"model": "warde"}, "model", 'did you mean "ward"'),
        ('model = "ward"\nalpha_x = 7', "alpha_x", "inline TOML"),
        ("no_such_thing", "", "not a preset, a model name"),
        ("/nonexistent/m.toml", "", "cannot read"),
    ]
    for spec, field, text in cases:
        with pytest.raises(lobes.MaterialError) as e:
            lobes.Material(spec)
        assert isinstance(e.value, ValueError)
        assert e.value.field == field, str(e.value)
        assert text in str(e.value), str(e.value)
    with pytest.raises(TypeError, match="a material is"):
        lobes.Material(42)
    with pytest.raises(TypeError, match="keys are strings"):
        lobes.Material({1: "ward"})


def test_models_carry_their_parameter_tables():
    models = lobes.models()
    assert list(models)[:3] == ["lambert", "phong", "blinn_phong"]
    ward = {p["name"]: p for p in models["ward"]["params"]}
    assert ward["alpha_x"]["min"] == 1e-4 and ward["alpha_x"]["max"] == 2.0
    assert ward["variant"]["choices"] == ["ward", "duer", "balanced"]
    assert models["banks"]["reciprocal"] is False and models["banks"]["not_reciprocal_because"]
    json.dumps(models)


def test_isotropy_is_decided_numerically():
    assert lobes.Material("lambert").isotropic
    assert not lobes.Material("brushed_aluminium").isotropic
