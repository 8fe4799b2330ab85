// The torus for the GPU renderer, in double precision (crates/lobes-render/src/geometry/torus.rs):
// the ray is clipped to the bounding sphere and slab, the quartic g(t) = (|p|^2 + R^2 - r^2)^2 -
// 4 R^2 (p_x^2 + p_y^2) is expanded about the clipped entry point, and its first root is isolated
// between the critical points of g (the roots of g', themselves isolated between the roots of
// g'') and refined by safeguarded Newton-bisection. Included only in shaders of scenes with a
// torus, which need an adapter with 64-bit floats (wgpu's SHADER_F64).
//
// Polynomials of degree up to 4 are (c0, c1, c2, c3) in a dvec4 and c4 in a double.

double torus_poly(dvec4 c, double c4, double x) {
    return (((c4 * x + c.w) * x + c.z) * x + c.y) * x + c.x;
}

// The root of f in [a, b] when f(a) and f(b) differ in sign (torus.rs bracketed_root); `found`
// is false without a sign change.
double torus_bracketed_root(dvec4 f, double f4, dvec4 df, double df4, double a, double b, double tol,
                            out bool found) {
    found = true;
    double fa = torus_poly(f, f4, a);
    double fb = torus_poly(f, f4, b);
    if (fa == 0.0) {
        return a;
    }
    if (fb == 0.0) {
        return b;
    }
    if ((fa < 0.0) == (fb < 0.0)) {
        found = false;
        return a;
    }
    bool neg_at_a = fa < 0.0;
    double x = 0.5 * (a + b);
    // Bisection alone halves the bracket per step, so 200 steps exhaust f64 for any bracket.
    for (int k = 0; k < 200; ++k) {
        double fx = torus_poly(f, f4, x);
        if (fx == 0.0) {
            return x;
        }
        if ((fx < 0.0) == neg_at_a) {
            a = x;
        } else {
            b = x;
        }
        double newton = x - fx / torus_poly(df, df4, x);
        double next = (newton > a && newton < b) ? newton : 0.5 * (a + b);
        if (abs(next - x) <= tol || b - a <= tol) {
            return next;
        }
        x = next;
    }
    return x;
}

// The nearest t in (0, t_max) of the object-space ray o + t d, or -1 (torus.rs hit_t).
float torus_t(float major, float minor, vec3 of, vec3 df, float t_max) {
    dvec3 o = dvec3(of);
    dvec3 d = dvec3(df);
    double big_r = double(major);
    double r = double(minor);
    // Clip to the bounding sphere, widened by one part in 10^9 so that its own rounding cannot
    // clip a hit on the outer equator, and to the slab |z| <= r, widened alike.
    double rb = (big_r + r) * (1.0 + double(1e-9));
    double a = dot(d, d);
    double b = -dot(o, d);
    dvec3 l = o + d * (b / a);
    double disc = a * (rb * rb - dot(l, l));
    if (!(disc >= 0.0)) {
        return -1.0;
    }
    double c = dot(o, o) - rb * rb;
    double q = b + (b >= 0.0 ? 1.0 : -1.0) * sqrt(disc);
    double t0 = q == 0.0 ? 0.0 : c / q;
    double t1 = q == 0.0 ? 0.0 : q / a;
    double lo = min(t0, t1);
    double hi = max(t0, t1);
    double rz = r * (1.0 + double(1e-9));
    if (d.z != 0.0) {
        double z0 = (-rz - o.z) / d.z;
        double z1 = (rz - o.z) / d.z;
        lo = max(lo, min(z0, z1));
        hi = min(hi, max(z0, z1));
    } else if (abs(o.z) > rz) {
        return -1.0;
    }
    lo = max(lo, 0.0);
    hi = min(hi, double(t_max));
    if (!(lo < hi)) {
        return -1.0;
    }
    // g(lo + s) as a polynomial in s, coefficients from the shifted origin.
    dvec3 p = o + d * lo;
    double bb = 2.0 * dot(p, d);
    double cc = dot(p, p) + big_r * big_r - r * r;
    double dd = d.x * d.x + d.y * d.y;
    double e = 2.0 * (p.x * d.x + p.y * d.y);
    double f = p.x * p.x + p.y * p.y;
    double k = 4.0 * big_r * big_r;
    dvec4 g = dvec4(cc * cc - k * f, 2.0 * bb * cc - k * e, bb * bb + 2.0 * a * cc - k * dd, 2.0 * a * bb);
    double g4 = a * a;
    dvec4 d1 = dvec4(g.y, 2.0 * g.z, 3.0 * g.w, 4.0 * g4);
    dvec4 d2 = dvec4(d1.y, 2.0 * d1.z, 3.0 * d1.w, 0.0);
    // Roots are refined to this fraction of the torus's size (f64 resolves about 1e-16).
    double tol = double(1e-13) * (big_r + r);
    double span = hi - lo;
    // Roots of g'' (a quadratic, by the non-cancelling formula) split (0, span) into pieces on
    // which g' is monotone.
    double breaks[4];
    int nb = 1;
    breaks[0] = 0.0;
    double x0 = -1.0;
    double x1 = -1.0;
    bool has0 = false;
    bool has1 = false;
    if (d2.z == 0.0) {
        if (d2.y != 0.0) {
            x0 = -d2.x / d2.y;
            has0 = true;
        }
    } else {
        double qd = d2.y * d2.y - 4.0 * d2.z * d2.x;
        if (qd >= 0.0) {
            double qq = -0.5 * (d2.y + (d2.y >= 0.0 ? 1.0 : -1.0) * sqrt(qd));
            if (qq == 0.0) {
                x0 = 0.0;
                has0 = true;
            } else {
                double ra = qq / d2.z;
                double rc = d2.x / qq;
                x0 = min(ra, rc);
                x1 = max(ra, rc);
                has0 = true;
                has1 = true;
            }
        }
    }
    if (has0 && x0 > 0.0 && x0 < span) {
        breaks[nb] = x0;
        nb += 1;
    }
    if (has1 && x1 > 0.0 && x1 < span) {
        breaks[nb] = x1;
        nb += 1;
    }
    breaks[nb] = span;
    nb += 1;
    // Critical points of g: the roots of g' on those pieces.
    double pieces[5];
    int np = 1;
    pieces[0] = 0.0;
    for (int i = 0; i + 1 < nb; ++i) {
        bool found;
        double x = torus_bracketed_root(d1, 0.0, d2, 0.0, breaks[i], breaks[i + 1], tol, found);
        if (found && x > pieces[np - 1] && x < span) {
            pieces[np] = x;
            np += 1;
        }
    }
    pieces[np] = span;
    np += 1;
    for (int i = 0; i + 1 < np; ++i) {
        double pa = pieces[i];
        double pb = pieces[i + 1];
        double ga = torus_poly(g, g4, pa);
        double gb = torus_poly(g, g4, pb);
        double s = -1.0;
        if (gb == 0.0) {
            // A root exactly at a piece boundary (a tangency, or the interval's end).
            s = pb;
        } else if (ga != 0.0 && (ga < 0.0) != (gb < 0.0)) {
            bool found;
            s = torus_bracketed_root(g, g4, d1, 0.0, pa, pb, tol, found);
        }
        if (s >= 0.0) {
            float t = float(lo + s);
            return (t > 0.0 && t < t_max) ? t : -1.0;
        }
    }
    return -1.0;
}

// The surface data of the hit at t (torus.rs local_hit): the point is put on the torus by
// projection onto the tube around the nearest ring point (in double precision, without the
// GPU's approximate trigonometry), the normal is the direction from that ring point.
// Returns the point; n, uv and dpdu through `out`.
vec3 torus_local(float major, float minor, vec3 of, vec3 df, float t, out vec3 n, out vec2 uv, out vec3 dpdu) {
    dvec3 p = dvec3(of) + dvec3(df) * double(t);
    double big_r = double(major);
    double r = double(minor);
    double rho = sqrt(p.x * p.x + p.y * p.y);
    // On the axis (never on the surface of a ring torus) the ring direction is taken as +x.
    dvec2 ring_dir = rho > 0.0 ? dvec2(p.x, p.y) / rho : dvec2(1.0, 0.0);
    dvec3 centre = dvec3(ring_dir * big_r, 0.0);
    dvec3 off = p - centre;
    dvec3 nd = off / sqrt(dot(off, off));
    dvec3 on = centre + nd * r;
    n = vec3(nd);
    float phi = atan(float(ring_dir.y), float(ring_dir.x));
    phi = phi < 0.0 ? phi + 2.0 * LOBES_PI : phi;
    float radial = float(dot(dvec2(nd.x, nd.y), ring_dir));
    float psi = atan(float(nd.z), radial);
    psi = psi < 0.0 ? psi + 2.0 * LOBES_PI : psi;
    uv = vec2(phi / (2.0 * LOBES_PI), psi / (2.0 * LOBES_PI));
    double ring = sqrt(on.x * on.x + on.y * on.y);
    dpdu = vec3(dvec3(-ring_dir.y, ring_dir.x, 0.0) * (2.0 * double(LOBES_PI) * ring));
    return vec3(on);
}
