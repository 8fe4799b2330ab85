#!/usr/bin/env python3
"""Independent float64 reference values for measured RGL material-database BRDFs.

Implements the evaluation and the sampling density of the adaptive parameterization of
J. Dupuy and W. Jakob, "An Adaptive Parameterization for Efficient Material Acquisition and
Rendering", ACM TOG 37(6), 2018 (SIGGRAPH Asia), for the database's RGB `.bsdf` tensor files,
following the mathematics of the reference loader (`powitacq_rgb.inl`, rgl-epfl/brdf-loader) but
written independently of it and of the Rust code in lobes.

The model. A file tabulates, per measured viewing direction (theta_i, phi_i):
  - `ndf` and `sigma`: tables over u(theta, phi) = (sqrt(2 theta / pi), (phi + pi) / (2 pi));
  - `vndf`: a density over u_m, the half vector's u, whose inverse CDF (marginal over the rows,
    conditional over the columns) maps u_m to a point s of the unit square;
  - `luminance`: a density over s, and `rgb`: the reflectance over s.
Every table is bilinear on its grid, and linear over the measured directions' (phi_i, theta_i)
between its slices (each slice of `vndf` and `luminance` first normalized to integrate to 1). Then
    f cos(theta_l) = max(rgb(s), 0) * ndf(u_m) / (4 sigma(u_v))
    pdf            = vndf(u_m) * luminance(s) / (|d omega_m / d u_m| * 4 (v . m)),
with v the viewing direction, l the light direction and m the half vector. For isotropic files (one
or two phi_i slices) the half vector's azimuth is taken relative to the viewer's.

The first line is the BRDF times the cosine of the light direction: powitacq_rgb.h documents its
eval as "f_r * cos" (and its sample weight as f_r cos / pdf), Mitsuba 3's `measured` plugin returns
the same value from eval (whose result includes the cosine), and pbrt-v4's MeasuredBxDF divides it
by the sampled direction's cosine to get f. (In the microfacet picture, ndf / (4 sigma(v)) is
D G1(v) / (4 cos(theta_v)) and rgb holds F G1(l): f cos(theta_l) with one cosine left.)

Conventions. powitacq's eval(wi, wo) and pdf(wi, wo) parameterize the tables by their wi and sample
their wo. lobes has wi toward the light and wo toward the viewer, and samples wi given wo, so
    lobes f(wi, wo)   = powitacq eval(wi = wo, wo = wi) / wi.z   (the BRDF, without the cosine),
    lobes pdf(wi, wo) = powitacq pdf(wi = wo, wo = wi)           (solid-angle density of wi given wo).
Mitsuba 3's `measured` plugin uses powitacq's orientation (its si.wi is the viewer), returns
lobes f(wi, wo) * wi.z, and applies the ndf / (4 sigma) factor only when the file's `jacobian` flag
is set, while powitacq (and this script) always do; all files here set it. Mitsuba does not clamp
negative rgb values.

Usage (from anywhere; defaults are relative to the repository root):
    python3 scripts/rgl-reference-table.py [--data-dir ../shared/data/measured]
        [--out crates/lobes/tests/data/rgl-reference.csv] [--pairs 64]
    python3 scripts/rgl-reference-table.py --check    (self-test; writes nothing)
Needs only NumPy. Deterministic: the direction pairs of each file come from a generator seeded with
the CRC-32 of the file's name.
"""

import argparse
import functools
import os
import struct
import sys
import zlib

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_DATA = os.path.join(ROOT, "..", "shared", "data", "measured")
DEFAULT_OUT = os.path.join(ROOT, "crates", "lobes", "tests", "data", "rgl-reference.csv")

# Tensor-file dtype codes -> NumPy little-endian dtypes.
DTYPES = {1: "u1", 2: "i1", 3: "<u2", 4: "<i2", 5: "<u4", 6: "<i4", 7: "<u8", 8: "<i8",
          9: "<f2", 10: "<f4", 11: "<f8"}

# Smallest z of a table direction. Keeps both directions away from the horizon, where f32 inputs
# lose precision and the data end (the last slice, theta_i = 90 degrees, has half its vndf rows all
# zero, so that the inverse CDF there is 0 / 0).
ZMIN = 0.02


def read_tensor_file(path):
    """The fields of a Mitsuba tensor file, as read-only NumPy arrays keyed by name."""
    with open(path, "rb") as fh:
        buf = fh.read()
    if buf[:12] != b"tensor_file\0" or buf[12:14] != b"\x01\x00":
        raise ValueError(f"{path}: not a version 1.0 tensor file")
    (count,) = struct.unpack_from("<I", buf, 14)
    pos = 18
    fields = {}
    for _ in range(count):
        (name_len,) = struct.unpack_from("<H", buf, pos)
        pos += 2
        name = buf[pos:pos + name_len].decode()
        pos += name_len
        ndim, dtype, offset = struct.unpack_from("<HBQ", buf, pos)
        pos += 11
        shape = struct.unpack_from(f"<{ndim}Q", buf, pos)
        pos += 8 * ndim
        size = int(np.prod(shape, dtype=np.int64))
        fields[name] = np.frombuffer(buf, DTYPES[dtype], size, offset).reshape(shape)
    return fields


def param_corners(nodes, params):
    """Corners of the parameter cell holding each query, for multilinear interpolation of slices.

    nodes: per parameter axis, the increasing node values; params: per axis, the query values.
    Returns [(index tuple, weight)]. Queries beyond the end nodes take the end slice (the weight is
    clamped to [0, 1], no extrapolation), as in the reference; an axis with a single node
    contributes that slice with weight 1.
    """
    corners = [((), 1.0)]
    for values, x in zip(nodes, params):
        if values.size == 1:
            only = np.zeros(np.shape(x), dtype=np.intp)
            corners = [(idx + (only,), w) for idx, w in corners]
            continue
        i = np.clip(np.searchsorted(values, x, side="right") - 1, 0, values.size - 2)
        t = np.clip((x - values[i]) / (values[i + 1] - values[i]), 0.0, 1.0)
        corners = [(idx + (j,), w * wj) for idx, w in corners for j, wj in ((i, 1.0 - t), (i + 1, t))]
    return corners


def gather(table, corners, *index):
    """table[slice, *index] interpolated over the parameter slices; the channel axis stays last."""
    return sum(np.asarray(w)[..., None] * table[idx + index] for idx, w in corners)


def cell(u, n):
    """Grid cell of u in [0, 1] on n nodes: its lower node and the fraction of the way across it."""
    x = u * (n - 1)
    # u = 1 falls in the last cell, at fraction 1 (the upper node itself).
    i = np.minimum(x.astype(np.intp), n - 2)
    return i, x - i


class Table:
    """A bilinear table on [0, 1]^2, linear over parameter slices.

    data has shape (slice axes...) + (rows, columns, channels): u[:, 0] runs along the columns,
    u[:, 1] along the rows; the first column and row sit at u = 0, the last at u = 1.
    """

    def __init__(self, data, nodes=()):
        self.data = np.asarray(data, dtype=np.float64)
        self.nodes = nodes

    def eval(self, u, params=()):
        rows, cols = self.data.shape[-3:-1]
        corners = param_corners(self.nodes, params)
        ix, fx = cell(u[:, 0], cols)
        iy, fy = cell(u[:, 1], rows)
        fx, fy = fx[:, None], fy[:, None]

        def at(dy, dx):
            return gather(self.data, corners, iy + dy, ix + dx)

        return (1 - fy) * ((1 - fx) * at(0, 0) + fx * at(0, 1)) + fy * ((1 - fx) * at(1, 0) + fx * at(1, 1))


class Warp(Table):
    """A bilinear probability density on [0, 1]^2 per slice, and its inverse-CDF map (invert).

    Each slice is normalized to integrate to 1 before slices are interpolated, so interpolation
    mixes normalized densities, and the mixed CDFs (interpolated the same way) are their CDFs.
    """

    def __init__(self, data, nodes):
        d = np.asarray(data, dtype=np.float64)[..., None]
        rows, cols = d.shape[-3:-1]
        # Row-wise integrals from u_x = 0 to each column (trapezoids are exact for a linear function).
        cond = np.zeros_like(d)
        cond[..., 1:, :] = np.cumsum(0.5 / (cols - 1) * (d[..., :-1, :] + d[..., 1:, :]), axis=-2)
        row_total = cond[..., -1, :]
        marg = np.zeros_like(row_total)
        marg[..., 1:, :] = np.cumsum(0.5 / (rows - 1) * (row_total[..., :-1, :] + row_total[..., 1:, :]), axis=-2)
        total = marg[..., -1, :]
        super().__init__(d / total[..., None, None, :], nodes)
        self.cond = cond / total[..., None, None, :]
        self.marg = marg / total[..., None, :]

    def invert(self, u, params):
        """Map points u to s = (conditional CDF of u_x given u_y, marginal CDF of u_y), with the density at u."""
        rows, cols = self.data.shape[-3:-1]
        corners = param_corners(self.nodes, params)
        ix, fx = cell(u[:, 0], cols)
        iy, fy = cell(u[:, 1], rows)

        def density(dy, dx):
            return gather(self.data, corners, iy + dy, ix + dx)[:, 0]

        def cdf_x(dy, col):
            return gather(self.cond, corners, iy + dy, col)[:, 0]

        # Density along the cell's left and right edges at height u_y, and at u itself.
        c0 = (1 - fy) * density(0, 0) + fy * density(1, 0)
        c1 = (1 - fy) * density(0, 1) + fy * density(1, 1)
        pdf = (1 - fx) * c0 + fx * c1
        # At u_y the row density is the mix of the cell's two grid rows, so its integral is too.
        r0, r1 = cdf_x(0, cols - 1), cdf_x(1, cols - 1)
        partial = (1 - fy) * cdf_x(0, ix) + fy * cdf_x(1, ix) + fx * (c0 + 0.5 * fx * (c1 - c0)) / (cols - 1)
        sx = partial / ((1 - fy) * r0 + fy * r1)
        sy = gather(self.marg, corners, iy)[:, 0] + fy * (r0 + 0.5 * fy * (r1 - r0)) / (rows - 1)
        return np.stack([sx, sy], axis=-1), pdf


def spherical(w):
    """Polar angle and azimuth of directions (atan2 form: exact near the pole, any length)."""
    return np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2]), np.arctan2(w[:, 1], w[:, 0])


def to_u(theta, phi):
    """The tables' coordinates of a direction: (sqrt(theta / (pi / 2)), (phi + pi) / (2 pi))."""
    return np.stack([np.sqrt(theta * (2 / np.pi)), (phi + np.pi) / (2 * np.pi)], axis=-1)


class RGLMaterial:
    """One isotropic RGB `.bsdf` file; eval and pdf take (N, 3) arrays wi (light) and wo (viewer)."""

    def __init__(self, path):
        t = read_tensor_file(path)
        phi_i = t["phi_i"].astype(np.float64)
        theta_i = t["theta_i"].astype(np.float64)
        if phi_i.size > 2:
            raise ValueError(f"{path}: anisotropic files are not supported")
        nodes = (phi_i, theta_i)
        self.description = bytes(t["description"]).decode()
        self.ndf = Table(t["ndf"][..., None])
        self.sigma = Table(t["sigma"][..., None])
        self.vndf = Warp(t["vndf"], nodes)
        self.luminance = Warp(t["luminance"], nodes)
        self.rgb = Table(np.moveaxis(t["rgb"], 2, -1), nodes)

    @staticmethod
    def _above(wi, wo):
        return (wi[:, 2] > 0) & (wo[:, 2] > 0)

    def _coords(self, wi, wo):
        """u of the viewer, u_m of the half vector, s, the vndf density, and the slice parameters."""
        h = wi + wo
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        theta_v, phi_v = spherical(wo)
        theta_m, phi_m = spherical(h)
        u_m = to_u(theta_m, phi_m - phi_v)
        # phi_m - phi_v spans (-2 pi, 2 pi); wrap its u into [0, 1), i.e. the azimuth into [-pi, pi).
        u_m[:, 1] -= np.floor(u_m[:, 1])
        # The tables are parameterized by the viewer (powitacq's wi), in the order (phi_i, theta_i).
        params = (phi_v, theta_v)
        s, vndf_pdf = self.vndf.invert(u_m, params)
        return to_u(theta_v, phi_v), u_m, s, vndf_pdf, params, h, theta_m

    def eval(self, wi, wo):
        """BRDF (RGB, without the cosine); 0 when either direction is at or below the horizon."""
        out = np.zeros((len(wi), 3))
        ok = self._above(wi, wo)
        wi, wo = wi[ok], wo[ok]
        u_v, u_m, s, _, params, _, _ = self._coords(wi, wo)
        # Out-of-gamut spectra give slightly negative rgb; the reference clamps each channel at 0.
        rgb = np.maximum(self.rgb.eval(s, params), 0.0)
        f_cos = rgb * self.ndf.eval(u_m) / (4 * self.sigma.eval(u_v))
        out[ok] = f_cos / wi[:, 2:3]
        return out

    def pdf(self, wi, wo):
        """Solid-angle density of sampling wi given wo; 0 when either is at or below the horizon."""
        out = np.zeros(len(wi))
        ok = self._above(wi, wo)
        wi, wo = wi[ok], wo[ok]
        _, u_m, s, vndf_pdf, params, h, theta_m = self._coords(wi, wo)
        lum_pdf = self.luminance.eval(s, params)[:, 0]
        # d omega_m = 2 pi^2 u_m.x sin(theta_m) du dv (theta = pi/2 u^2, phi = 2 pi v - pi). The reference
        # floors it at 1e-6 so that m = n exactly stays finite; the floor acts only for theta_m < 2e-5.
        jac = np.maximum(2 * np.pi ** 2 * u_m[:, 0] * np.sin(theta_m), 1e-6)
        # Reflection about m: d omega_wi = 4 (wo . m) d omega_m.
        out[ok] = vndf_pdf * lum_pdf / (jac * 4 * np.sum(wo * h, axis=1))
        return out


# --- direction pairs -------------------------------------------------------------------------


def unit_dirs(theta, phi):
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)


def uniform_dirs(rng, n):
    """Uniform in solid angle over the cap z > ZMIN."""
    return unit_dirs(np.arccos(rng.uniform(ZMIN, 1.0, n)), rng.uniform(0, 2 * np.pi, n))


def grazing_dirs(rng, n):
    """Polar angle uniform in [70, 85] degrees."""
    return unit_dirs(np.radians(rng.uniform(70, 85, n)), rng.uniform(0, 2 * np.pi, n))


def normal_dirs(rng, n):
    return np.tile([0.0, 0.0, 1.0], (n, 1))


def near_mirror(rng, wo):
    """The mirror of wo about the normal, turned by 1 to 6 degrees in a random direction."""
    r = wo * [-1.0, -1.0, 1.0]
    a = rng.normal(size=r.shape)
    t = a - np.sum(a * r, axis=1, keepdims=True) * r
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    d = np.radians(rng.uniform(1, 6, len(r)))[:, None]
    return np.cos(d) * r + np.sin(d) * t


def uniform_light(rng, wo):
    return uniform_dirs(rng, len(wo))


# (name, share out of 16, viewer directions, light directions given the viewer's)
CATEGORIES = (
    ("uniform", 4, uniform_dirs, uniform_light),
    ("near-specular", 4, uniform_dirs, near_mirror),
    ("grazing", 2, grazing_dirs, uniform_light),
    ("grazing near-specular", 2, grazing_dirs, near_mirror),
    ("normal", 2, normal_dirs, uniform_light),
    ("normal near-specular", 2, normal_dirs, near_mirror),
)


def category_counts(n):
    counts = [n * share // 16 for _, share, _, _ in CATEGORIES]
    counts[0] += n - sum(counts)
    return counts


def draw_pairs(name, n):
    """n rows (wi xyz, wo xyz) as float32 values, both z > ZMIN, in CATEGORIES' order."""
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    blocks = []
    for (_, _, view, light), count in zip(CATEGORIES, category_counts(n)):
        got = np.zeros((0, 6), dtype=np.float32)
        while len(got) < count:
            wo = view(rng, count)
            pair = np.concatenate([light(rng, wo), wo], axis=1).astype(np.float32)
            got = np.concatenate([got, pair[(pair[:, 2] > ZMIN) & (pair[:, 5] > ZMIN)]])
        blocks.append(got[:count])
    return np.concatenate(blocks)


def write_table(data_dir, out, pairs, command):
    names = sorted(f for f in os.listdir(data_dir) if f.endswith(".bsdf"))
    blocks = "; ".join(f"{c} {name}" for (name, _, _, _), c in zip(CATEGORIES, category_counts(pairs)))
    lines = [
        "# RGL material database BRDFs (Dupuy & Jakob 2018), float64 reference values from",
        f"# scripts/rgl-reference-table.py, made with: {command}",
        "# wi toward the light, wo toward the viewer, local frame (z = normal), float32 values: parse as f32.",
        "# f = BRDF without the cosine (RGB); pdf = solid-angle density of sampling wi given wo.",
        f"# Rows per file, in blocks: {blocks}.",
        "# grazing: viewer 70 to 85 degrees from the normal; normal: viewer exactly (0, 0, 1), whose azimuth",
        "# is atan2(+0, +0) = 0 (the data are not rotationally symmetric there, so f jumps at the pole);",
        "# near-specular: light 1 to 6 degrees from the viewer's mirror direction.",
        "file,wix,wiy,wiz,wox,woy,woz,f_r,f_g,f_b,pdf",
    ]
    for name in names:
        mat = RGLMaterial(os.path.join(data_dir, name))
        d = draw_pairs(name, pairs).astype(np.float64)
        f = mat.eval(d[:, :3], d[:, 3:])
        pdf = mat.pdf(d[:, :3], d[:, 3:])
        for row, fr, p in zip(d, f, pdf):
            lines.append(",".join([name] + ["%.9g" % x for x in (*row, *fr, p)]))
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {out}: {len(names)} files x {pairs} pairs = {len(names) * pairs} rows")


# --- self-test -------------------------------------------------------------------------------


def hats(x, nodes):
    """Values at x of the piecewise-linear hat functions on the given nodes (clamped beyond the ends)."""
    return np.array([np.interp(x, nodes, e) for e in np.eye(len(nodes))])


@functools.lru_cache(maxsize=None)
def grid_hats(x, n):
    return hats(x, np.linspace(0, 1, n))


def check_interpolation(path, mat, rng, n=100):
    """Largest error of the interpolants (rgb, vndf density, ndf, sigma) at random points, relative to
    each table's largest value, against the file's raw values expanded in hat functions over
    (phi_i, theta_i, rows, columns); each vndf slice divided by its own trapezoid-rule integral."""
    t = read_tensor_file(path)

    def integral(grid):
        rows, cols = grid.shape
        wy, wx = np.full(rows, 1.0 / (rows - 1)), np.full(cols, 1.0 / (cols - 1))
        wy[[0, -1]] *= 0.5
        wx[[0, -1]] *= 0.5
        return wy @ grid.astype(np.float64) @ wx

    worst = 0.0
    for _ in range(n):
        u = rng.uniform(0, 1, (1, 2))
        theta = rng.uniform(0, np.pi / 2)
        params = (np.zeros(1), np.full(1, theta))
        w = np.outer(hats(0.0, t["phi_i"]), hats(theta, t["theta_i"]))

        def expand(grid):
            rows, cols = grid.shape
            return grid_hats(u[0, 1], rows) @ grid.astype(np.float64) @ grid_hats(u[0, 0], cols)

        def mix(field, per_slice):
            return np.tensordot(w, np.array([[per_slice(g) for g in row] for row in field]), axes=2)

        cases = (
            (mat.rgb.eval(u, params)[0], mix(t["rgb"], lambda g: [expand(c) for c in g]), t["rgb"]),
            (mat.vndf.eval(u, params)[0, 0], mix(t["vndf"], lambda g: expand(g) / integral(g)), mat.vndf.data),
            (mat.ndf.eval(u)[0, 0], expand(t["ndf"]), t["ndf"]),
            (mat.sigma.eval(u)[0, 0], expand(t["sigma"]), t["sigma"]),
        )
        for got, expect, table in cases:
            worst = max(worst, np.abs(got - expect).max() / np.abs(table).max())
    return worst


def check_invert(warp, rng, n=2000, eps=1e-6):
    """For random u and theta: the largest |det(d s / d u) - density(u)| (central differences) and
    |invert's density - eval's|, relative to the largest density met, and whether s stays in [0, 1]^2."""
    # Keep u +- eps inside the square.
    u = rng.uniform(eps, 1 - eps, (n, 2))
    params = (np.zeros(n), rng.uniform(0, np.radians(85), n))
    s, pdf = warp.invert(u, params)
    jac = []
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = eps
        jac.append((warp.invert(u + step, params)[0] - warp.invert(u - step, params)[0]) / (2 * eps))
    det = jac[0][:, 0] * jac[1][:, 1] - jac[1][:, 0] * jac[0][:, 1]
    scale = pdf.max()
    # Rounding in the cumulative sums may leave s a few ulps above 1.
    in_square = bool(np.all((s >= 0) & (s <= 1 + 1e-12)))
    return (np.abs(det - pdf).max() / scale, np.abs(pdf - warp.eval(u, params)[:, 0]).max() / scale, in_square)


def check_integral(mat, theta_deg, rng, n=512):
    """For a viewer at theta_deg: the integral of the pdf over the light hemisphere, the sampling
    mass whose reflected direction lies above the horizon (the two must agree), and the directional
    albedo (integral of f cos(theta_light), RGB).

    The integrals over the light direction use polar coordinates (alpha, beta) about the viewer's
    mirror direction, alpha = pi t^2, on a jittered n x n grid in (t, beta): a uniform grid over the
    hemisphere resolves neither the narrow lobes of the glossy films nor the pdf's 1 / theta_m rise
    at m = n. The mass uses the midpoint rule on u_m (n x n points) and involves no solid-angle
    Jacobian, so its agreement with the integral checks that Jacobian.
    """
    theta_v, phi_v = np.radians(theta_deg), 0.3
    wo = np.tile(unit_dirs(theta_v, phi_v), (n * n, 1))
    mirror, t1, t2 = (unit_dirs(theta_v, phi_v + np.pi), unit_dirs(theta_v + np.pi / 2, phi_v + np.pi),
                      np.array([-np.sin(phi_v + np.pi), np.cos(phi_v + np.pi), 0.0]))
    i, j = np.divmod(np.arange(n * n), n)
    t = (i + rng.uniform(0, 1, n * n)) / n
    beta = 2 * np.pi * (j + rng.uniform(0, 1, n * n)) / n
    alpha = np.pi * t ** 2
    wi = (np.cos(alpha)[:, None] * mirror
          + np.sin(alpha)[:, None] * (np.cos(beta)[:, None] * t1 + np.sin(beta)[:, None] * t2))
    # d omega = sin(alpha) d alpha d beta = sin(alpha) (2 pi t dt) (2 pi d(beta / 2 pi)).
    weight = np.sin(alpha) * 2 * np.pi * t * 2 * np.pi
    integral = np.mean(mat.pdf(wi, wo) * weight)
    albedo = np.mean(mat.eval(wi, wo) * (wi[:, 2] * weight)[:, None], axis=0)

    u = np.stack([(j + 0.5) / n, (i + 0.5) / n], axis=-1)
    h = unit_dirs(np.pi / 2 * u[:, 0] ** 2, 2 * np.pi * u[:, 1] - np.pi + phi_v)
    reflected_z = 2 * np.sum(wo * h, axis=1) * h[:, 2] - wo[:, 2]
    params = (np.zeros(n * n), np.full(n * n, theta_v))
    s, vndf_pdf = mat.vndf.invert(u, params)
    mass = np.mean(vndf_pdf * mat.luminance.eval(s, params)[:, 0] * (reflected_z > 0))
    return integral, mass, albedo


def self_test(data_dir):
    """Run the checks on every file and print their figures. Pass marks: 1e-12 for identities that
    hold up to rounding, 1e-5 for the central differences' truncation error, 2e-3 for the two
    quadratures of the same mass (they agree to about 1e-4 on these files)."""
    rng = np.random.default_rng(20180101)
    ok = True
    for name in sorted(f for f in os.listdir(data_dir) if f.endswith(".bsdf")):
        path = os.path.join(data_dir, name)
        mat = RGLMaterial(path)
        interp = check_interpolation(path, mat, rng)
        inv = [check_invert(w, rng) for w in (mat.vndf, mat.luminance)]
        print(f"{name} ({mat.description})")
        print(f"  interpolants vs hat-function expansion: max rel err {interp:.1e}")
        for label, (det_err, eval_err, in_square) in zip(("vndf", "luminance"), inv):
            print(f"  {label} invert: |det ds/du - pdf| {det_err:.1e}, |invert pdf - eval| {eval_err:.1e}, "
                  f"s in unit square: {in_square}")
            ok &= det_err < 1e-5 and eval_err < 1e-12 and in_square
        ok &= interp < 1e-12
        for theta in (0, 45, 80):
            integral, mass, albedo = check_integral(mat, theta, rng)
            print(f"  wo at {theta:2d} deg: pdf integral {integral:.4f}, mass above horizon {mass:.4f}, "
                  f"albedo {' '.join('%.4f' % a for a in albedo)}")
            ok &= abs(integral - mass) < 2e-3
    print("self-test", "passed" if ok else "FAILED")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-dir", default=DEFAULT_DATA, help="folder of the .bsdf files")
    ap.add_argument("--out", default=DEFAULT_OUT, help="CSV to write")
    ap.add_argument("--pairs", type=int, default=64, help="direction pairs per file")
    ap.add_argument("--check", action="store_true", help="run the self-test instead of writing the table")
    args = ap.parse_args()
    if args.check:
        sys.exit(0 if self_test(args.data_dir) else 1)
    command = " ".join(["python3", "scripts/rgl-reference-table.py"] + sys.argv[1:])
    write_table(args.data_dir, args.out, args.pairs, command)


if __name__ == "__main__":
    main()
