"""The examples of docs/python.md's scale-out section, on a two-worker Dask LocalCluster."""

import numpy as np
from dask import distributed

import lobes


def fit_one(path, model):
    fitted, report = lobes.fit(path, model, pairs=2048, starts=1, max_iterations=15)
    return str(path), model, report["loss"], fitted


def render_with_seed(seed, scene):
    return lobes.render(scene, seed=seed)


def test_fits_and_renders_across_a_local_cluster(measured_files):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            jobs = [(p, m) for p in measured_files[:2] for m in ["ward", "phong"]]
            futures = client.map(fit_one, *zip(*jobs))
            results = client.gather(futures)
            assert len(results) == 4
            for path, model, loss, fitted in results:
                assert fitted.model == model and np.isfinite(loss)
            # Materials travel to the workers and back by pickle.
            scene = {
                "film": {"width": 16, "height": 12},
                "render": {"spp": 2, "integrator": "direct"},
                "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 30},
                "lights": [{"type": "point", "position": [2, 3, 4], "intensity": [20, 20, 20]}],
                "shapes": [{"type": "sphere", "radius": 1, "material": r[3].to_dict()} for r in results[:1]],
            }
            images = client.gather(client.map(render_with_seed, [1, 2], scene=scene))
            assert images[0].shape == (12, 16, 3)
            assert np.array_equal(images[0], lobes.render(scene, seed=1))
