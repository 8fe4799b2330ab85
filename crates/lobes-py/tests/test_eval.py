"""Material.eval and .pdf: shapes, broadcasting, dtypes, errors, the GIL, threads."""

import pickle
import threading

import numpy as np
import pytest

import lobes

M = lobes.Material("brushed_aluminium")


def hemisphere(n, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2]) + 0.05
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_shapes_broadcast_like_numpy():
    wi, wo = hemisphere(20, 1), hemisphere(5, 2)
    assert M.eval(wi[0], wo[0]).shape == (3,)
    assert M.eval(wi, wo[0]).shape == (20, 3)
    grid = M.eval(wi[:, None, :], wo[None, :, :])
    assert grid.shape == (20, 5, 3)
    assert np.array_equal(grid[7, 3], M.eval(wi[7], wo[3]))
    assert M.eval(np.zeros((0, 3)), wo[0]).shape == (0, 3)
    assert M.pdf(wo[0], wi).shape == (20,)
    assert M.pdf(wo[None, :, :], wi[:, None, :]).shape == (20, 5)


def test_the_result_has_the_inputs_precision():
    wi, wo = hemisphere(10, 3), hemisphere(10, 4)
    assert M.eval(wi.astype(np.float32), wo.astype(np.float32)).dtype == np.float32
    assert M.eval(wi, wo.astype(np.float32)).dtype == np.float64
    assert M.eval(wi.tolist(), wo.tolist()).dtype == np.float64
    assert M.eval([0, 0, 1], [0, 1, 1]).dtype == np.float64
    f32 = M.eval(wi.astype(np.float32), wo.astype(np.float32))
    f64 = M.eval(wi.astype(np.float32).astype(np.float64), wo.astype(np.float32).astype(np.float64))
    assert np.array_equal(f32, f64.astype(np.float32))


def test_directions_need_not_be_unit_and_cosine_multiplies_by_cos_theta_i():
    wi, wo = hemisphere(50, 5), hemisphere(50, 6)
    assert np.allclose(M.eval(3.0 * wi, 0.5 * wo), M.eval(wi, wo), rtol=1e-6)
    assert np.allclose(M.eval(wi, wo, cosine=True), M.eval(wi, wo) * wi[:, 2:3], rtol=1e-6)
    below = wi * np.array([1, 1, -1])
    assert np.all(M.eval(below, wo) == 0)


def test_lambert_is_albedo_over_pi():
    f = lobes.Material({"model": "lambert", "albedo": [0.2, 0.5, 0.9]}).eval(hemisphere(8, 7), hemisphere(8, 8))
    assert np.allclose(f, np.array([0.2, 0.5, 0.9]) / np.pi, rtol=1e-6)


def test_bad_directions_name_the_argument_and_index():
    wo = hemisphere(6, 9).reshape(2, 3, 3)
    wi = wo.copy()
    wi[1, 2] = 0
    with pytest.raises(ValueError, match=r"wi\[1, 2\] = \[0.0, 0.0, 0.0\] is a zero vector"):
        M.eval(wi, wo)
    wo[0, 1, 2] = np.nan
    with pytest.raises(ValueError, match=r"wo\[0, 1\] = .* is not finite"):
        M.eval(np.ones((2, 3, 3)), wo)
    with pytest.raises(ValueError, match=r"wi has shape \(4, 2\); its last axis must have length 3"):
        M.eval(np.ones((4, 2)), [0, 0, 1])
    with pytest.raises(ValueError, match=r"wi of shape \(4, 3\) and wo of shape \(5, 3\) do not broadcast"):
        M.eval(np.ones((4, 3)), np.ones((5, 3)))
    with pytest.raises(TypeError, match="dtype complex128"):
        M.eval(np.ones(3, dtype=complex), [0, 0, 1])
    with pytest.raises(TypeError):
        M.eval(["a", "b", "c"], [0, 0, 1])
    with pytest.raises(ValueError, match="zero vector"):
        M.pdf([0, 0, 1], [0, 0, 0])


def test_the_gil_is_released_while_evaluating():
    """A second Python thread keeps running while a long evaluation is in flight."""
    wi, wo = hemisphere(1 << 21, 10), hemisphere(1 << 21, 11)
    counts = []
    running = threading.Event()
    done = threading.Event()

    def count():
        n = 0
        running.set()
        while not done.is_set():
            n += 1
        counts.append(n)

    t = threading.Thread(target=count)
    t.start()
    running.wait()
    for _ in range(3):
        M.eval(wi, wo)
    done.set()
    t.join()
    # With the GIL held through each evaluation, the counter would advance only between calls.
    assert counts[0] > 1000, counts


def test_threads_share_a_material():
    wi, wo = hemisphere(1 << 14, 12), hemisphere(1 << 14, 13)
    want = M.eval(wi, wo)
    results = [None] * 4

    def work(k):
        results[k] = M.eval(wi, wo)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert np.array_equal(r, want)


def test_out_receives_the_result():
    wi, wo = hemisphere(100, 14).astype(np.float32), hemisphere(100, 15).astype(np.float32)
    out = np.empty((100, 3), np.float32)
    r = M.eval(wi, wo, out=out)
    assert r is out and np.array_equal(out, M.eval(wi, wo))
    grid = np.empty((100, 1, 3))
    M.eval(wi[:, None, :].astype(np.float64), wo[0], out=grid)
    assert np.array_equal(grid[:, 0], M.eval(wi.astype(np.float64), wo[0].astype(np.float64)))
    with pytest.raises(TypeError, match="out must be a writeable C-contiguous float32 array of shape"):
        M.eval(wi, wo, out=np.empty((100, 3)))
    with pytest.raises(ValueError, match=r"found shape \(99, 3\)"):
        M.eval(wi, wo, out=np.empty((99, 3), np.float32))
    with pytest.raises(ValueError, match="out must be"):
        M.eval(wi, wo, out=np.empty((3, 100), np.float32).T)


def test_a_freed_result_lends_its_memory_to_the_next_one_of_a_like_size():
    # Results of 1 MiB or more are backed by buffers that a freed result hands on (lobes-py's
    # pool.rs); each new result still holds exactly its own values.
    n = 1 << 19
    wi, wo = hemisphere(n, 16).astype(np.float32), hemisphere(n, 17).astype(np.float32)
    first = M.eval(wi, wo)
    address, want = first.ctypes.data, first.copy()
    assert first.flags.writeable and first.flags.c_contiguous and first.flags.owndata is False
    del first
    again = M.eval(wi, wo)
    assert again.ctypes.data == address and np.array_equal(again, want)
    other = M.eval(wo, wi)
    assert other.ctypes.data != address, "a live result's memory is not lent out"
    assert np.array_equal(again, want), "writing a second result left the first alone"
    del again
    small = M.eval(wi[: n // 4], wo[: n // 4])
    assert small.ctypes.data != address, "a result a quarter the size takes a buffer of its own"
    assert np.array_equal(small, want[: n // 4])
    f64 = M.eval(wi.astype(np.float64), wo.astype(np.float64))
    assert np.array_equal(f64.astype(np.float32), want)
    pickled = pickle.loads(pickle.dumps(f64))
    del f64
    assert np.array_equal(pickled.astype(np.float32), want)
