#!/usr/bin/env python3
"""Independent float64 reference values for every lobes model.

Writes crates/lobes/tests/data/known_values.json, read by crates/lobes/tests/known_values.rs.

Every model below is written from docs/reference-formulas.md (shared/docs/reference-formulas.md)
and from the BRDF mappings documented in the model files' doc comments (Banks, Kajiya-Kay and
fakefur), NOT from the Rust code. Where the formulas give a choice of form, this file deliberately
uses a different one from the obvious Cartesian shortcut (angles theta/phi for D and Lambda, complex
arithmetic for the conductor Fresnel, explicit projections and cross products for Banks, Kajiya-Kay
and fakefur), so that an algebra slip in either implementation shows up.

Precision: lobes reads every parameter and direction as f32. So that the comparison measures only
the f32 *arithmetic* in lobes, this script rounds every parameter and every direction component to
f32 first, computes in float64 with those rounded values, and stores the rounded directions exactly
(an f32 value printed as a float64 round-trips exactly). The directions are therefore unit length only
to about 1e-7, exactly as lobes sees them.

The file is a JSON list of cases, each {"name", "material" (an inline JSON material, or a preset name),
"wi", "wo",
"f" (RGB, float64), "tol" (relative tolerance; see `tolerance`)}. The test also accepts an absolute
error of 1e-6 (tiny values), and expects exactly 0 below either horizon.

Banks: the reference formulas define R' = 2 (L.N') N' - L and then state V.R' in closed form; the two
disagree (see banks_vector_form). This table uses the closed form, which is what the formulas state
as the result and what lobes documents.

Usage: python3 scripts/known-values.py   (needs numpy; deterministic, no random numbers)
"""

import json
import math
import os

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "crates", "lobes", "tests", "data", "known_values.json")
FITS = os.path.join(ROOT, "crates", "lobes", "presets", "lafortune-fits.json")

PI = math.pi


def f32(x):
    """x rounded to float32, as a Python float (float64)."""
    return float(np.float32(x))


def rgb(v, default=None):
    """An RGB parameter as lobes reads it: a number means [x, x, x]; each component rounded to f32."""
    if v is None:
        v = default
    if isinstance(v, (int, float)):
        v = [v, v, v]
    return np.array([f32(c) for c in v], dtype=np.float64)


def num(m, key, default):
    return f32(m.get(key, default))


def smoothstep(a, b, x):
    # reference formulas: 0 for x < a, 1 for x > b, else 3t^2 - 2t^3 with t = (x - a)/(b - a)
    if x < a:
        return 0.0
    if x > b:
        return 1.0
    t = (x - a) / (b - a)
    return 3 * t * t - 2 * t ** 3


def powc(x, n):
    """max(0, x)^n with 0^0 = 1."""
    x = max(0.0, x)
    if n == 0:
        return 1.0
    return x ** n


# ---------------------------------------------------------------- models (reference formulas)

def lambert(m, wi, wo):
    return rgb(m.get("albedo"), 0.8) / PI


def phong(m, wi, wo):
    rd, rs, n = rgb(m.get("diffuse"), 0.2), rgb(m.get("specular"), 0.5), num(m, "exponent", 50.0)
    r = np.array([-wi[0], -wi[1], wi[2]])  # mirror of wi about the normal
    return rd / PI + rs * (n + 2) / (2 * PI) * powc(float(r @ wo), n)


def blinn_phong(m, wi, wo):
    rd, rs, n = rgb(m.get("diffuse"), 0.2), rgb(m.get("specular"), 0.5), num(m, "exponent", 100.0)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    return rd / PI + rs * (n + 8) / (8 * PI) * powc(h[2], n)


def lafortune(m, wi, wo):
    f = rgb(m.get("diffuse"), 0.0) / PI
    for lobe in m["lobes"]:
        if "cxy" in lobe:
            cx = cy = rgb(lobe["cxy"])
        else:
            cx, cy = rgb(lobe["cx"]), rgb(lobe["cy"])
        cz, n = rgb(lobe["cz"]), rgb(lobe["n"])
        for c in range(3):
            base = cx[c] * wi[0] * wo[0] + cy[c] * wi[1] * wo[1] + cz[c] * wi[2] * wo[2]
            f[c] += powc(base, n[c])
    return f


def banks(m, wi, wo):
    kd, ks, n = rgb(m.get("kd"), 0.3), rgb(m.get("ks"), 0.5), num(m, "exponent", 40.0)
    T = np.array([1.0, 0.0, 0.0])
    L, V = wi, wo
    # L.N' with N' = L projected onto the plane perpendicular to T, normalized: the projection's length
    ln = float(np.linalg.norm(L - (L @ T) * T))
    # V.R' as the reference formulas give it in closed form: sin(T,L) sin(T,V) - (L.T)(V.T)
    # (see banks_vector_form for the literal R' = 2 (L.N') N' - L, which differs; reported)
    vr = ln * float(np.linalg.norm(V - (V @ T) * T)) - float(L @ T) * float(V @ T)
    return kd * ln + ks * powc(vr, n)


def banks_vector_form(m, wi, wo):
    """Banks with the literal vector definition R' = 2 (L.N') N' - L, N' = normalize(L - (L.T) T).
    Then V.R' = sin(T,L) (V.N') - (L.T)(V.T), which equals the closed form above only when V's
    projection onto the plane perpendicular to T is parallel to L's. Not used for the table (the
    reference formulas' final closed form is what lobes implements); kept to document the difference."""
    kd, ks, n = rgb(m.get("kd"), 0.3), rgb(m.get("ks"), 0.5), num(m, "exponent", 40.0)
    T = np.array([1.0, 0.0, 0.0])
    p = wi - (wi @ T) * T
    Np = p / np.linalg.norm(p)
    ln = float(wi @ Np)
    R = 2 * ln * Np - wi
    return kd * ln + ks * powc(float(wo @ R), n)


def ward(m, wi, wo):
    rd, rs = rgb(m.get("diffuse"), 0.1), rgb(m.get("specular"), 0.3)
    ax, ay = num(m, "alpha_x", 0.1), num(m, "alpha_y", 0.3)
    variant = m.get("variant", "balanced")
    h = wi + wo  # unnormalized
    e = math.exp(-((h[0] / ax) ** 2 + (h[1] / ay) ** 2) / h[2] ** 2)
    ci, co = wi[2], wo[2]
    if variant == "ward":
        lobe = e / (4 * PI * ax * ay * math.sqrt(ci * co))
    elif variant == "duer":
        lobe = e / (4 * PI * ax * ay * ci * co)
    else:
        lobe = float(h @ h) / (PI * ax * ay * h[2] ** 4) * e
    return rd / PI + rs * lobe


def _angles(w):
    """theta and phi of a direction (phi = 0 when w is along the normal)."""
    r = math.hypot(w[0], w[1])
    return math.atan2(r, w[2]), math.atan2(w[1], w[0])


def ct_D(dist, ax, ay, h):
    th, ph = _angles(h)
    t2 = math.tan(th) ** 2
    q = math.cos(ph) ** 2 / ax ** 2 + math.sin(ph) ** 2 / ay ** 2
    c4 = math.cos(th) ** 4
    if dist == "beckmann":
        return math.exp(-t2 * q) / (PI * ax * ay * c4)
    return 1.0 / (PI * ax * ay * c4 * (1 + t2 * q) ** 2)


def ct_G1(dist, ax, ay, w):
    """Smith G1 = 1 / (1 + Lambda) for direction w."""
    th, ph = _angles(w)
    alpha = math.sqrt(math.cos(ph) ** 2 * ax ** 2 + math.sin(ph) ** 2 * ay ** 2)
    tan = math.tan(th)
    if dist == "ggx":
        lam = (-1 + math.sqrt(1 + alpha ** 2 * tan ** 2)) / 2
        return 1 / (1 + lam)
    # Walter et al. 2007 rational fit, written as G1 directly
    if tan == 0:
        return 1.0
    a = 1 / (alpha * tan)
    if a >= 1.6:
        return 1.0
    return (3.535 * a + 2.181 * a * a) / (1 + 2.276 * a + 2.577 * a * a)


def ct_lambda(dist, ax, ay, w):
    return 1 / ct_G1(dist, ax, ay, w) - 1


def fresnel_conductor_complex(c, eta, k):
    """Unpolarised Fresnel reflectance at incidence cosine c of a conductor n = eta + i k (from air)."""
    n = complex(eta, k)
    s2 = 1 - c * c
    ct = np.sqrt(complex(1 - s2 / (n * n)))  # cosine of the (complex) refraction angle
    rs = (c - n * ct) / (c + n * ct)
    rp = (n * c - ct) / (n * c + ct)
    return (abs(rs) ** 2 + abs(rp) ** 2) / 2


def cook_torrance(m, wi, wo):
    dist = m.get("distribution", "ggx")
    ax, ay = num(m, "alpha_x", 0.1), num(m, "alpha_y", 0.3)
    fres = m.get("fresnel", "none")
    shad = m.get("shadowing", "smith_separable")
    h = (wi + wo) / np.linalg.norm(wi + wo)
    D = ct_D(dist, ax, ay, h)
    if shad == "smith_separable":
        G = ct_G1(dist, ax, ay, wi) * ct_G1(dist, ax, ay, wo)
    elif shad == "smith_correlated":
        G = 1 / (1 + ct_lambda(dist, ax, ay, wi) + ct_lambda(dist, ax, ay, wo))
    else:  # v_cavity: min(1, 2 (n.h)(n.wo)/(wo.h), 2 (n.h)(n.wi)/(wo.h))
        oh = float(wo @ h)
        G = min(1.0, 2 * h[2] * wo[2] / oh, 2 * h[2] * wi[2] / oh)
    c = float(wo @ h)
    if fres == "none":
        F = np.ones(3)
    elif fres == "schlick":
        f0 = rgb(m.get("f0"), [0.95, 0.64, 0.54])
        F = f0 + (1 - f0) * (1 - c) ** 5
    else:
        eta = rgb(m.get("eta"), [1.66, 0.88, 0.52])
        k = rgb(m.get("k"), [9.22, 6.27, 4.84])
        F = np.array([fresnel_conductor_complex(c, eta[i], k[i]) for i in range(3)])
    f = F * D * G / (4 * wi[2] * wo[2])
    if "diffuse" in m:
        f = f + rgb(m["diffuse"]) / PI
    return f


def ashikhmin_shirley(m, wi, wo):
    Rs, Rd = rgb(m.get("rs"), 0.05), rgb(m.get("rd"), 0.5)
    nu, nv = num(m, "nu", 100.0), num(m, "nv", 10.0)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    _, ph = _angles(h)
    e = nu * math.cos(ph) ** 2 + nv * math.sin(ph) ** 2
    kh = float(wi @ h)
    assert abs(kh - float(wo @ h)) < 1e-6
    F = Rs + (1 - Rs) * (1 - kh) ** 5
    spec = math.sqrt((nu + 1) * (nv + 1)) / (8 * PI) * powc(h[2], e) / (kh * max(wi[2], wo[2])) * F
    diff = 28 * Rd / (23 * PI) * (1 - Rs) * (1 - (1 - wi[2] / 2) ** 5) * (1 - (1 - wo[2] / 2) ** 5)
    return spec + diff


def _sin_to(t, w):
    return float(np.linalg.norm(np.cross(t, w)))


def kajiya_kay(m, wi, wo):
    kd, ks, p = rgb(m.get("kd"), 0.3), rgb(m.get("ks"), 0.4), num(m, "exponent", 30.0)
    T = np.array([1.0, 0.0, 0.0])
    si, so = _sin_to(T, wi), _sin_to(T, wo)
    cone = si * so - float(T @ wi) * float(T @ wo)
    return kd * si + ks * powc(cone, p)


def fakefur(m, wi, wo):
    skin = m.get("skin", "skin")
    kd = rgb(m.get("kd"), [0.35, 0.22, 0.12])
    ks = rgb(m.get("ks"), [0.25, 0.22, 0.2])
    p = num(m, "exponent", 20.0)
    r_ref, r_tr = num(m, "rho_reflect", 1.0), num(m, "rho_transmit", 0.4)
    r_surf = num(m, "rho_surface", 0.7)
    th_min, th_max = num(m, "theta_min", 20.0), num(m, "theta_max", 85.0)
    D = num(m, "density", 200.0)
    l = num(m, "hair_length", 1.0)
    rb, rt = num(m, "radius_base", 0.01), num(m, "radius_top", 0.005)
    s = num(m, "hair_shadow", 0.5)
    e = math.radians(num(m, "hair_elevation", 0.0))
    T = np.array([math.cos(e), 0.0, math.sin(e)])
    N = np.array([0.0, 0.0, 1.0])
    A_h = l * (rb + rt) / 2

    si, so = _sin_to(T, wi), _sin_to(T, wo)
    f_diffuse = kd * si
    f_specular = ks * powc(si * so - float(T @ wi) * float(T @ wo), p)
    ci, co = np.cross(T, wi), np.cross(T, wo)
    den = float(np.linalg.norm(ci) * np.linalg.norm(co))
    kappa = float(ci @ co) / den if den > 1e-12 else 0.0  # 0 when a direction runs along the hair
    f_dir = (1 + kappa) / 2 * r_ref + (1 - kappa) / 2 * r_tr
    f_surface = 1 + r_surf * (smoothstep(math.cos(math.radians(th_max)), math.cos(math.radians(th_min)), float(N @ wi)) - 1)
    f_hair = f_dir * f_surface * (f_diffuse + f_specular)

    def alpha_f(w):
        g = _sin_to(T, w) / float(w @ N)
        return 1 - math.exp(-D * A_h * g)

    a_i, a_o = alpha_f(wi), alpha_f(wo)
    f_skin = evaluate(skin, wi, wo)
    # documented mapping: divide Goldman's radiance by K_L cos_i; f_skin carries its own cos_i
    return a_o * (1 - s * a_i) * f_hair / wi[2] + (1 - a_o) * (1 - a_i) * f_skin


MODELS = {
    "lambert": lambert,
    "phong": phong,
    "blinn_phong": blinn_phong,
    "lafortune": lafortune,
    "banks": banks,
    "ward": ward,
    "cook_torrance": cook_torrance,
    "ashikhmin_shirley": ashikhmin_shirley,
    "kajiya_kay": kajiya_kay,
    "fakefur": fakefur,
}


def preset(name):
    """The published Lafortune fits (the only presets this script uses by name)."""
    fits = json.load(open(FITS))["materials"]
    fit = fits[name]
    return {"model": "lafortune", "diffuse": fit["diffuse"],
            "lobes": [{"cxy": l["cxy"], "cz": l["cz"], "n": l["n"]} for l in fit["lobes"]]}


def evaluate(material, wi, wo):
    if isinstance(material, str):
        material = preset(material)
    if wi[2] <= 0 or wo[2] <= 0:
        return np.zeros(3)
    return np.asarray(MODELS[material["model"]](material, wi, wo), dtype=np.float64)


def max_exponent(material):
    if isinstance(material, str):
        material = preset(material)
    ns = []
    for key in ("exponent", "nu", "nv"):
        if key in material:
            ns.append(material[key])
    for lobe in material.get("lobes", []):
        ns.extend(lobe["n"] if isinstance(lobe["n"], list) else [lobe["n"]])
    if isinstance(material.get("skin"), (dict, str)):
        ns.append(max_exponent(material["skin"]))
    return max(ns, default=0.0)


# ---------------------------------------------------------------- directions

def d(theta_deg, phi_deg):
    """A unit direction at polar angle theta from the normal and azimuth phi from the tangent,
    normalized in float64 and then rounded to f32 component-wise (what lobes will read)."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    v = np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])
    v /= np.linalg.norm(v)
    return np.array([f32(c) for c in v])


Z = np.array([0.0, 0.0, 1.0])
PAIRS = {
    "normal": (Z, Z),
    "mirror30_T": (d(30, 0), d(30, 180)),
    "mirror45_B": (d(45, 90), d(45, 270)),
    "mirror45_T": (d(45, 0), d(45, 180)),
    "mirror60_az35": (d(60, 35), d(60, 215)),
    "near_mirror_aniso": (d(40, 30), d(42, 205)),
    "offspec_az": (d(35, 120), d(50, 290)),
    "generic": (d(20, 75), d(65, 140)),
    "retro50": (d(50, 60), d(50, 60)),
    "grazing_i": (d(87, 10), d(30, 200)),
    "grazing_o": (d(25, 160), d(86, 330)),
    "grazing_both": (d(85, 0), d(86, 178)),
    "very_grazing": (d(89.5, 100), d(89, 250)),
    "light_at_normal": (Z, d(50, 45)),
    "view_at_normal": (d(50, 225), Z),
    "below_i": (d(100, 0), d(30, 180)),
    "below_o": (d(30, 0), d(95, 180)),
}

# The pairs each material is evaluated at, in addition to the two below-horizon pairs (added to the
# first material of each model, expecting exactly 0). Chosen so that each model gets normal incidence, an oblique mirror pair, anisotropic
# azimuths and near-grazing directions.
ALL = ["normal", "mirror30_T", "mirror45_B", "mirror60_az35", "near_mirror_aniso", "offspec_az",
       "generic", "grazing_i", "grazing_both", "very_grazing"]
LOBE = ["normal", "mirror30_T", "mirror45_B", "mirror60_az35", "near_mirror_aniso", "offspec_az",
        "grazing_i", "grazing_both", "very_grazing"]
FEW = ["normal", "mirror60_az35", "near_mirror_aniso", "grazing_o", "light_at_normal"]
FUR = ["normal", "mirror30_T", "mirror45_B", "near_mirror_aniso", "offspec_az", "generic",
       "grazing_i", "grazing_o", "light_at_normal", "view_at_normal", "retro50", "very_grazing"]

# (material, pairs); a material string is a preset name (built with Material::from_source).
MATERIALS = [
    ({"model": "lambert", "albedo": 0.8}, FEW),
    ({"model": "lambert", "albedo": [0.2, 0.5, 0.9]}, ["normal", "generic", "grazing_both"]),
    ({"model": "phong", "diffuse": [0.5, 0.08, 0.06], "specular": 0.3, "exponent": 60.0}, ALL),
    ({"model": "phong", "diffuse": 0.1, "specular": [0.4, 0.5, 0.6], "exponent": 1.0}, FEW),
    ({"model": "phong", "diffuse": 0.0, "specular": 0.9, "exponent": 2000.0}, ["normal", "mirror60_az35", "grazing_both"]),
    ({"model": "blinn_phong", "diffuse": [0.08, 0.4, 0.1], "specular": 0.3, "exponent": 200.0}, ALL),
    ({"model": "blinn_phong", "diffuse": 0.25, "specular": 0.6, "exponent": 3.5}, FEW),
    ({"model": "blinn_phong", "diffuse": 0.0, "specular": 0.5, "exponent": 5000.0}, ["mirror30_T", "near_mirror_aniso"]),
    ({"model": "lafortune", "diffuse": 0.2,
      "lobes": [{"cxy": -0.95, "cz": 0.9, "n": 12.0}]}, FEW),
    ({"model": "lafortune", "diffuse": [0.1, 0.2, 0.3],
      "lobes": [{"cx": [-1.2, -1.1, -1.0], "cy": [-0.7, -0.8, -0.9], "cz": [1.0, 0.95, 0.9], "n": [20.0, 15.0, 8.0]},
                {"cx": 0.8, "cy": 0.6, "cz": 0.5, "n": 3.0}]}, ALL + ["retro50"]),
    ("matte_finished_steel", LOBE),
    (preset("clay"), FEW),
    ({"model": "banks", "kd": [0.15, 0.15, 0.17], "ks": [0.6, 0.6, 0.62], "exponent": 60.0}, ALL),
    ({"model": "banks", "kd": 0.0, "ks": 1.5, "exponent": 7.0}, FEW),
    ({"model": "ward", "variant": "ward", "diffuse": [0.06, 0.05, 0.02], "specular": [0.45, 0.36, 0.15],
      "alpha_x": 0.06, "alpha_y": 0.16}, LOBE),
    ({"model": "ward", "variant": "duer", "diffuse": 0.1, "specular": 0.3, "alpha_x": 0.3, "alpha_y": 0.1}, LOBE),
    ({"model": "ward", "variant": "balanced", "diffuse": 0.05, "specular": [0.55, 0.56, 0.57],
      "alpha_x": 0.04, "alpha_y": 0.22}, LOBE),
    ({"model": "ward", "diffuse": 0.0, "specular": 0.8, "alpha_x": 0.5, "alpha_y": 0.35}, FEW),
    ({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.05, "alpha_y": 0.3,
      "fresnel": "none", "shadowing": "smith_separable"}, LOBE),
    ({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.25, "alpha_y": 0.06,
      "fresnel": "schlick", "f0": [0.35, 0.42, 0.7], "shadowing": "smith_correlated",
      "diffuse": [0.02, 0.02, 0.05]}, LOBE),
    ({"model": "cook_torrance", "distribution": "ggx", "alpha_x": 0.4, "alpha_y": 0.15,
      "fresnel": "conductor", "eta": [0.2, 0.9, 1.5], "k": [3.9, 2.5, 1.8], "shadowing": "v_cavity"}, LOBE),
    ({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.5, "alpha_y": 0.2,
      "fresnel": "none", "shadowing": "smith_correlated"}, LOBE),
    ({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.12, "alpha_y": 0.3,
      "fresnel": "schlick", "f0": 0.04, "shadowing": "v_cavity", "diffuse": 0.3}, LOBE),
    ({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.08, "alpha_y": 0.35,
      "fresnel": "conductor", "eta": [0.17, 0.43, 1.46], "k": [3.6, 2.4, 1.9],
      "shadowing": "smith_separable"}, LOBE),
    # Beckmann's rational Lambda just inside its a < 1.6 cutoff at mirror45_T (a = 1/(0.635 tan 45) = 1.575)
    ({"model": "cook_torrance", "distribution": "beckmann", "alpha_x": 0.635, "alpha_y": 0.2,
      "fresnel": "none", "shadowing": "smith_separable"}, ["mirror45_T", "near_mirror_aniso", "generic", "grazing_i"]),
    ({"model": "ashikhmin_shirley", "rs": 0.08, "rd": [0.55, 0.12, 0.2], "nu": 6.0, "nv": 180.0}, ALL),
    ({"model": "ashikhmin_shirley", "rs": [0.9, 0.9, 0.92], "rd": 0.0, "nu": 1000.0, "nv": 10.0}, LOBE),
    ({"model": "ashikhmin_shirley", "rs": 0.3, "rd": 0.4, "nu": 2.0, "nv": 2.0}, FEW),
    ({"model": "kajiya_kay", "kd": [0.35, 0.05, 0.1], "ks": [0.5, 0.45, 0.45], "exponent": 80.0}, ALL),
    ({"model": "kajiya_kay", "kd": 0.0, "ks": 2.0, "exponent": 3.0}, FEW),
    # density 0: the hair is invisible and f is the skin exactly
    ({"model": "fakefur", "skin": {"model": "lambert", "albedo": 0.5}, "density": 0.0, "hair_elevation": 0.0},
     ["normal", "generic", "grazing_i", "grazing_both"]),
    # density > 0, hair along T, inline Ward skin
    ({"model": "fakefur", "skin": {"model": "ward", "variant": "duer", "diffuse": 0.3, "specular": 0.2,
                                   "alpha_x": 0.2, "alpha_y": 0.3},
      "kd": [0.3, 0.17, 0.08], "ks": [0.2, 0.18, 0.16], "exponent": 25.0, "rho_reflect": 1.0,
      "rho_transmit": 0.35, "rho_surface": 0.7, "theta_min": 25.0, "theta_max": 85.0, "density": 200.0,
      "hair_length": 1.0, "radius_base": 0.01, "radius_top": 0.004, "hair_shadow": 0.5,
      "hair_elevation": 0.0}, FUR),
    # density > 0, hair tilted 30 degrees toward N, skin = the published Lafortune clay fit by name
    ({"model": "fakefur", "skin": "clay", "kd": [0.6, 0.6, 0.58], "ks": [0.3, 0.3, 0.3], "exponent": 40.0,
      "rho_reflect": 0.9, "rho_transmit": 0.6, "rho_surface": 0.5, "theta_min": 30.0, "theta_max": 80.0,
      "density": 60.0, "hair_length": 0.8, "radius_base": 0.008, "radius_top": 0.003, "hair_shadow": 0.5,
      "hair_elevation": 30.0}, FUR),
    # defaults for the rest (skin = the "skin" fit), steep hair, other shadowing s
    ({"model": "fakefur", "density": 35.0, "hair_elevation": 70.0, "hair_shadow": 0.8}, FEW + ["view_at_normal"]),
]


def tolerance(n):
    """Relative tolerance for a material whose largest exponent is n.

    lobes computes the lobe's base (a cosine such as h.z or r.wo, near 1 at the peak) in f32, good to
    about 1-2 ulp (6e-8 to 1.2e-7 relative); x^n multiplies that relative error by n. So 2e-5 holds
    up to n of a few hundred; from n = 500 on the tolerance is max(1e-4, 1.2e-7 n).
    """
    return 2e-5 if n < 500 else max(1e-4, 1.2e-7 * n)


def main():
    cases = []
    seen = set()
    for mat, pairs in MATERIALS:
        tol = tolerance(max_exponent(mat))
        label = mat if isinstance(mat, str) else mat["model"]
        # the two below-horizon pairs (expecting exactly 0) for the first material of each model
        below = [] if label in seen else ["below_i", "below_o"]
        seen.add(label)
        for p in pairs + below:
            wi, wo = PAIRS[p]
            f = evaluate(mat, wi, wo)
            assert np.all(np.isfinite(f)) and np.all(f >= 0), (mat, p, f)
            cases.append({
                "name": f"{label}#{len(cases)}:{p}",
                "material": mat,
                "wi": [float(x) for x in wi],
                "wo": [float(x) for x in wo],
                "f": [float(x) for x in f],
                "tol": tol,
            })
    with open(OUT, "w") as fh:
        # one case per line: readable diffs when a value changes
        fh.write("[\n" + ",\n".join(json.dumps(c) for c in cases) + "\n]\n")
    print(f"wrote {len(cases)} cases to {os.path.relpath(OUT, ROOT)}")


if __name__ == "__main__":
    main()
