"""lobes.render: scenes from files, text and dicts; threads; progress; Ctrl-C; errors."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import lobes
from conftest import REPO

SCENE = {
    "film": {"width": 40, "height": 30},
    "render": {"spp": 4, "integrator": "direct"},
    "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 30},
    "lights": [{"type": "point", "position": [2, 3, 4], "intensity": [20, 20, 20]}],
    "shapes": [{"type": "sphere", "radius": 1, "material": "brushed_aluminium"}],
}
TEXT = """
[film]
width = 40
height = 30
[render]
spp = 4
integrator = "direct"
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 30
[[lights]]
type = "point"
position = [2, 3, 4]
intensity = [20, 20, 20]
[[shapes]]
type = "sphere"
radius = 1
material = "brushed_aluminium"
"""


def test_a_dict_and_toml_text_render_the_same_image(tmp_path):
    img = lobes.render(SCENE)
    assert img.shape == (30, 40, 3) and img.dtype == np.float32
    assert img.max() > 0 and np.all(np.isfinite(img))
    assert np.array_equal(lobes.render(TEXT), img)
    path = tmp_path / "scene.toml"
    path.write_text(TEXT)
    assert np.array_equal(lobes.render(path), img)
    assert np.array_equal(lobes.render(str(path)), img)


def test_seed_spp_and_threads():
    a = lobes.render(SCENE, seed=3, threads=1)
    assert np.array_equal(lobes.render(SCENE, seed=3, threads=2), a)
    assert not np.array_equal(lobes.render(SCENE, seed=4), a)
    more = lobes.render(SCENE, spp=64)
    assert abs(more.mean() - a.mean()) < 0.05 * a.mean()


def test_the_sampler_overrides_the_scenes():
    a = lobes.render(SCENE, seed=3, sampler="independent")
    as_set = {**SCENE, "render": {**SCENE["render"], "sampler": "independent"}}
    assert np.array_equal(lobes.render(as_set, seed=3), a)
    sobol = lobes.render(SCENE, seed=3)
    assert np.array_equal(lobes.render(as_set, seed=3, sampler="sobol"), sobol)
    assert not np.array_equal(sobol, a)
    assert abs(sobol.mean() - a.mean()) < 0.05 * a.mean()
    with pytest.raises(ValueError, match="sampler = \"halton\": allowed sobol, independent"):
        lobes.render(SCENE, sampler="halton")


def test_progress_reaches_every_row():
    calls = []
    lobes.render(SCENE, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (30, 30)
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))
    assert lobes.render(SCENE, progress=True).shape == (30, 40, 3)


def test_a_shipped_scene_renders(tmp_path):
    img = lobes.render(REPO / "scenes" / "bench-sphere.toml", spp=1)
    assert img.shape == (512, 512, 3)


def test_ctrl_c_stops_the_render():
    big = dict(SCENE, film={"width": 400, "height": 300}, render={"spp": 4096, "integrator": "direct"})
    # Python's own handler, which raises KeyboardInterrupt: a process started in the background
    # (`cmd &` in a script) inherits SIGINT ignored, and Python then installs none.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    t = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            lobes.render(big)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - t < 30


def test_bad_scenes_raise_scene_error():
    with pytest.raises(lobes.SceneError, match="width"):
        lobes.render(dict(SCENE, film={"width": -4, "height": 30}))
    with pytest.raises(lobes.SceneError, match="cannot read"):
        lobes.render("/nonexistent/scene.toml")
    with pytest.raises(ValueError, match="spp = 0"):
        lobes.render(SCENE, spp=0)
    with pytest.raises(ValueError, match="threads = 0"):
        lobes.render(SCENE, threads=0)
    with pytest.raises(TypeError, match="callable"):
        lobes.render(SCENE, progress=3)
    with pytest.raises(TypeError, match="a scene is"):
        lobes.render(42)
