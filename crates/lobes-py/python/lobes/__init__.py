"""lobes: anisotropic reflectance models from numpy.

Every model of the lobes toolkit (Lambert, Phong, Blinn-Phong, Lafortune, Banks, Ward, Cook-Torrance,
Ashikhmin-Shirley, Kajiya-Kay, Goldman's fake fur, measured data) evaluated, sampled, fitted and
rendered over numpy arrays by the same Rust code as the ``lobes`` command line tool.

>>> import lobes, numpy as np
>>> m = lobes.Material("brushed_aluminium")
>>> m.eval(np.array([0.3, 0.1, 0.95]), np.array([-0.2, 0.3, 0.93])).shape
(3,)

Directions are in the local shading frame: z is the normal, x the tangent. See docs/python.md.
"""

from ._lobes import (
    DEFAULT_ALBEDO_SAMPLES,
    DEFAULT_ALBEDO_WEIGHT,
    DEFAULT_FIT_PAIRS,
    Material,
    MaterialError,
    SceneError,
    __version__,
    export_glsl,
    models,
    presets,
)
from . import _lobes

__all__ = [
    "DEFAULT_ALBEDO_SAMPLES",
    "DEFAULT_ALBEDO_WEIGHT",
    "DEFAULT_FIT_PAIRS",
    "Material",
    "MaterialError",
    "SceneError",
    "__version__",
    "export_glsl",
    "fit",
    "models",
    "presets",
    "render",
]


def _tqdm(total, unit, desc):
    """A tqdm bar, or None when tqdm is not installed."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit=unit, desc=desc)


def render(scene, spp=None, seed=None, threads=None, progress=None, sampler=None):
    """Render a scene to a linear RGB image.

    scene: a path to a scene .toml file, TOML text, or a dict of the same tables.
    spp, seed: override the scene's samples per pixel and seed.
    sampler: "sobol" or "independent", overrides the scene's (docs/scene-format.md, Samplers).
    threads: worker threads (default: one per core).
    progress: a callable progress(done_rows, total_rows), called on this thread as rows finish;
        True shows a tqdm bar when tqdm is installed.

    Returns a numpy float32 array of shape (height, width, 3). Ctrl-C stops the render and raises
    KeyboardInterrupt. Errors in the scene raise lobes.SceneError.
    """
    if progress is True:
        bar = _tqdm(None, "rows", "render")
        if bar is None:
            return _lobes.render(scene, spp, seed, threads, None, sampler)

        def update(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()

        try:
            return _lobes.render(scene, spp, seed, threads, update, sampler)
        finally:
            bar.close()
    return _lobes.render(scene, spp, seed, threads, progress or None, sampler)


def fit(
    data,
    model,
    *,
    lobes=None,
    fix=None,
    init=None,
    loss="cbrt",
    seed=1,
    starts=8,
    pairs=DEFAULT_FIT_PAIRS,
    max_iterations=None,
    albedo_weight=DEFAULT_ALBEDO_WEIGHT,
    progress=None,
):
    """Fit a model to measured data or to another material, as ``lobes fit`` does.

    data: a measured file (.bsdf, .binary), a samples file (.npy / .csv, N x 9: wi xyz, wo xyz,
        f rgb), or any material (a Material, preset, dict, ...).
    model: the model to fit ("lafortune", "ward", "cook_torrance", ...).
    lobes: Lafortune's number of lobes (1 to 8, default 3).
    fix: {key: value} held fixed, e.g. {"distribution": "beckmann", "alpha_x": 0.1}.
    init: a material of the fitted model to start from.
    loss: "cbrt" (Fores et al. 2012), "ngan" (Ngan et al. 2005), "log" (Low et al. 2012) or "l2".
    seed, starts, pairs, max_iterations, albedo_weight: as ``lobes fit`` (albedo_weight: the
        weight of the term that matches the data's directional albedo; 0 leaves it out).
    progress: a callable progress(run, runs, iteration, best_objective); True shows a tqdm bar.
        The runs are the starts, then (with the albedo term) the polishing of the best ends.
        An exception it raises stops the fit and is raised from fit; so does Ctrl-C
        (KeyboardInterrupt), with or without a callback.

    Returns (Material, report): report is a dict with the loss, per-channel RMS, the loss of the
    first start, the objective (the loss with the albedo term) and its start, the largest relative
    albedo error per channel (None without the term), each start's outcome, evaluations, seconds, the pairs and how they were drawn,
    and "toml", the FIT.toml text ``lobes fit -o`` writes.
    """
    options = dict(
        lobes=lobes,
        fix=fix,
        init=init,
        loss=loss,
        seed=seed,
        starts=starts,
        pairs=pairs,
        max_iterations=max_iterations,
        albedo_weight=albedo_weight,
    )
    if progress is True:
        bar = _tqdm(None, "iterations", f"fit {model}")
        if bar is not None:

            def update(start, total_starts, iteration, best):
                bar.set_postfix_str(f"run {start}/{total_starts}, objective {best:.5f}")
                bar.update(1)

            try:
                return _lobes.fit(data, model, progress=update, **options)
            finally:
                bar.close()
        progress = None
    return _lobes.fit(data, model, progress=progress or None, **options)
