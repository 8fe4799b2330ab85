// Goldman's "fake fur": a statistical layer of hairs over another material (the skin).
//
// Citation: D. B. Goldman, 1997, "Fake fur rendering", SIGGRAPH 97, section 3 (eqs. 1-7). With T
// the hair tangent and N the surface normal:
// - f_diffuse = Kd sin(T, wi); f_specular = Ks max(0, sin(T,wi) sin(T,wo) - (T.wi)(T.wo))^p;
// - kappa = ((T x wi).(T x wo)) / (|T x wi| |T x wo|),
//   f_dir = (1 + kappa)/2 rho_reflect + (1 - kappa)/2 rho_transmit;
// - f_surface = 1 + rho_surface (smoothstep(cos theta_max, cos theta_min, N.wi) - 1);
// - alpha_f(w) = 1 - exp(-D A_h g(w)), g(w) = sin(w, T) / (w.N), A_h = l (r_base + r_top) / 2;
// - f_hair = f_dir f_surface (f_diffuse + f_specular), and as a BRDF (crates/lobes/src/models/
//   fakefur.rs explains the mapping)
//   f = alpha_f(wo) (1 - s alpha_f(wi)) f_hair / cos_i + (1 - alpha_f(wo)) (1 - alpha_f(wi)) f_skin.
// Mirrors crates/lobes/src/models/fakefur.rs. Needs common.glsl and every other model file before it
// (the skin can be any of them; kajiya_kay.glsl also gives the fibre terms).
//
// The skin. GLSL has neither recursion nor dynamic types, so the skin is a `Skin`: a model id
// (SKIN_LAMBERT ... SKIN_KAJIYA_KAY) and one field per model, of which only the selected one is
// read; the others hold the SKIN_NO_* constants. Fur over fur (the Rust skin may itself be fake
// fur) is flattened: `hair[0]` is the outer hair layer (the Rust `hair`), `hair[1]` the hair of the
// skin when that is fake fur too, and so on, `layer_count` of them (at most FAKEFUR_MAX_LAYERS),
// and `skin` is the innermost material, which is not fake fur.

#ifndef LOBES_FAKEFUR_GLSL
#define LOBES_FAKEFUR_GLSL

// Most nested hair layers a Fakefur holds.
const int FAKEFUR_MAX_LAYERS = 4;

// FAKEFUR_LAYERS: a shader may define it, before this file, as the most hair layers any of its
// materials has (lobes::glsl::material_source and shared_source do). The loops over layers then
// run to it: SwiftShader runs both sides of every branch, so fakefur_pdf's loop, which skips the
// slots past layer_count by a test, paid for every slot's hair mixture (brown_fur's studio view,
// one layer: 1.13x the passes per second with the define, median of 8 alternating runs). The
// written-out slots past it are left out too. Without it, all FAKEFUR_MAX_LAYERS.
#ifndef FAKEFUR_LAYERS
#define FAKEFUR_LAYERS 4
#endif

// Values of Skin.model (macros, so that FAKEFUR_SKIN below can name them in #if).
#define SKIN_LAMBERT 0
#define SKIN_PHONG 1
#define SKIN_BLINN_PHONG 2
#define SKIN_LAFORTUNE 3
#define SKIN_BANKS 4
#define SKIN_WARD 5
#define SKIN_COOK_TORRANCE 6
#define SKIN_ASHIKHMIN_SHIRLEY 7
#define SKIN_KAJIYA_KAY 8

// FAKEFUR_SKIN: a shader for one material may define it, before this file, as its skin's SKIN_*
// value; skin_eval, skin_sample and skin_pdf then compile that model's branch alone. Without it
// they dispatch on Skin.model over all nine, which is correct for any skin but inlines every
// model's sampler into fakefur_sample: seconds more of driver compile time (lobes::glsl::
// material_source defines it).

// The hair layer: everything of the model but the skin (fakefur.rs HairLayer).
struct HairLayer {
    vec3 kd;
    vec3 ks;
    float exponent;
    float rho_reflect;
    float rho_transmit;
    float rho_surface;
    // cos(theta_max) and cos(theta_min): the smoothstep's edges in cosine space.
    float cos_theta_max;
    float cos_theta_min;
    // D A_h: expected hair cross-section per unit area.
    float coverage;
    float hair_shadow;
    // The hair tangent in the local frame.
    vec3 hair_tangent;
};

// The material under the hair: the model `model` selects, held in the field of that model.
struct Skin {
    int model;
    Lambert lambert;
    Phong phong;
    BlinnPhong blinn_phong;
    Lafortune lafortune;
    Banks banks;
    Ward ward;
    CookTorrance cook_torrance;
    AshikhminShirley ashikhmin_shirley;
    KajiyaKay kajiya_kay;
};

struct Fakefur {
    Skin skin;
    HairLayer hair[FAKEFUR_MAX_LAYERS];
    int layer_count;
};

// Fillers for the fields of a Skin that its model does not select, and for unused hair layers.
const Lambert SKIN_NO_LAMBERT = Lambert(vec3(0.0));
const Phong SKIN_NO_PHONG = Phong(vec3(0.0), vec3(0.0), 0.0);
const BlinnPhong SKIN_NO_BLINN_PHONG = BlinnPhong(vec3(0.0), vec3(0.0), 0.0);
const Lafortune SKIN_NO_LAFORTUNE = Lafortune(vec3(0.0),
    LafortuneLobe[LAFORTUNE_MAX_LOBES](LAFORTUNE_LOBE_NONE, LAFORTUNE_LOBE_NONE, LAFORTUNE_LOBE_NONE,
        LAFORTUNE_LOBE_NONE, LAFORTUNE_LOBE_NONE, LAFORTUNE_LOBE_NONE, LAFORTUNE_LOBE_NONE,
        LAFORTUNE_LOBE_NONE),
    0);
const Banks SKIN_NO_BANKS = Banks(vec3(0.0), vec3(0.0), 0.0);
const Ward SKIN_NO_WARD = Ward(vec3(0.0), vec3(0.0), 1.0, 1.0, WARD_VARIANT_BALANCED);
const CookTorrance SKIN_NO_COOK_TORRANCE = CookTorrance(COOK_TORRANCE_GGX, 1.0, 1.0, COOK_TORRANCE_FRESNEL_NONE,
    vec3(0.0), vec3(1.0), vec3(0.0), COOK_TORRANCE_SMITH_SEPARABLE, vec3(0.0));
const AshikhminShirley SKIN_NO_ASHIKHMIN_SHIRLEY = AshikhminShirley(vec3(0.0), vec3(0.0), 0.0, 0.0);
const KajiyaKay SKIN_NO_KAJIYA_KAY = KajiyaKay(vec3(0.0), vec3(0.0), 0.0);
const HairLayer HAIR_LAYER_NONE =
    HairLayer(vec3(0.0), vec3(0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, vec3(1.0, 0.0, 0.0));

// f of the skin's selected model.
vec3 skin_eval(Skin s, vec3 wi, vec3 wo) {
    // Ifs that return rather than a switch: naga's GLSL front end rejects cases that end in return.
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAMBERT
    if (s.model == SKIN_LAMBERT) {
        return lambert_eval(s.lambert, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_PHONG
    if (s.model == SKIN_PHONG) {
        return phong_eval(s.phong, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BLINN_PHONG
    if (s.model == SKIN_BLINN_PHONG) {
        return blinn_phong_eval(s.blinn_phong, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        return lafortune_eval(s.lafortune, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BANKS
    if (s.model == SKIN_BANKS) {
        return banks_eval(s.banks, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_WARD
    if (s.model == SKIN_WARD) {
        return ward_eval(s.ward, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_COOK_TORRANCE
    if (s.model == SKIN_COOK_TORRANCE) {
        return cook_torrance_eval(s.cook_torrance, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_ASHIKHMIN_SHIRLEY
    if (s.model == SKIN_ASHIKHMIN_SHIRLEY) {
        return ashikhmin_shirley_eval(s.ashikhmin_shirley, wi, wo);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_KAJIYA_KAY
    if (s.model == SKIN_KAJIYA_KAY) {
        return kajiya_kay_eval(s.kajiya_kay, wi, wo);
    }
#endif
    // No such model (a Skin other than glsl.rs builds, or FAKEFUR_SKIN naming another one).
    return vec3(0.0);
}

// -D A_h g(w), the exponent of the layer's transmittance along w, given sin(w, T).
float hair_layer_exponent(HairLayer l, vec3 w, float sin_t) {
    return -l.coverage * sin_t / w.z;
}

// 1 - alpha_f(w) = exp(-D A_h g(w)), computed directly (fakefur.rs HairLayer::transmittance):
// 1 - opacity would keep only the digits of a nearly opaque layer that survive rounding.
float hair_layer_transmittance(HairLayer l, vec3 w, float sin_t) {
    return lobes_exp(hair_layer_exponent(l, w, sin_t));
}

// Goldman's opacity alpha_f(w) for a direction above the horizon, given sin(w, T), as
// -expm1(-D A_h g(w)), which keeps a thin layer's digits (fakefur.rs HairLayer::opacity).
float hair_layer_opacity(HairLayer l, vec3 w, float sin_t) {
    return -lobes_exp_m1(hair_layer_exponent(l, w, sin_t));
}

// The hair layer's part of f (xyz) and the weight (1 - alpha_f(wo)) (1 - alpha_f(wi)) of what lies
// under it (w): f = hair + weight f_skin. Zero and zero below either horizon (fakefur.rs
// HairLayer::eval).
vec4 hair_layer_eval(HairLayer l, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec4(0.0);
    }
    KajiyaKayFibreTerms ft = kajiya_kay_fibre_terms(l.hair_tangent, wi, wo);
    float si = ft.sin_i;
    float so = ft.sin_o;
    // kappa from the cross products themselves (wi.wo - (T.wi)(T.wo) cancels near the hair);
    // undefined (0/0) when either direction runs along the hair, where kappa = 0 weighs
    // reflection and transmission equally.
    float denom = si * so;
    float kappa = denom > 0.0 ? clamp(ft.cross_dot / denom, -1.0, 1.0) : 0.0;
    float f_dir = 0.5 * (1.0 + kappa) * l.rho_reflect + 0.5 * (1.0 - kappa) * l.rho_transmit;
    // 1 + rho_surface (smoothstep - 1) without its cancellation (fakefur.rs).
    float lit = lobes_smoothstep(l.cos_theta_max, l.cos_theta_min, wi.z);
    float f_surface = (1.0 - l.rho_surface) + l.rho_surface * lit;
    vec3 f_hair = (l.kd * si + l.ks * lobes_pow_cos(ft.cone, ft.one_minus_cone, l.exponent)) * (f_dir * f_surface);
    float t_i = hair_layer_transmittance(l, wi, si);
    // hair_layer_transmittance and hair_layer_opacity of wo, sharing their exponential.
    float x_o = hair_layer_exponent(l, wo, so);
    float t_o = lobes_exp(x_o);
    float a_o = -lobes_exp_m1_from(x_o, t_o);
    // 1 - s alpha_f(wi) as (1 - s) + s (1 - alpha_f(wi)) (fakefur.rs).
    float unshadowed = (1.0 - l.hair_shadow) + l.hair_shadow * t_i;
    return vec4(f_hair * (a_o * unshadowed / wi.z), t_o * t_i);
}

// A hair layer's (hair, weight) over f of what lies under it; under a completely hiding layer
// (weight 0) f is not used at all, so that its NaN or infinity cannot leak through.
vec3 fakefur_over(vec4 hw, vec3 f) {
    return hw.w > 0.0 ? hw.xyz + f * hw.w : hw.xyz;
}

vec3 fakefur_eval(Fakefur m, vec3 wi, vec3 wo) {
    // From the innermost material outward: each layer gives hair + weight * (what lies under it),
    // skipping what lies under where the hair hides it completely (and below the horizons).
    // Written out per layer slot, innermost first, for the reason lafortune_eval is (constant
    // indices: SwiftShader 12 -> 23 frames/s for the fur presets).
    vec3 f = skin_eval(m.skin, wi, wo);
#if FAKEFUR_LAYERS > 3
    if (m.layer_count > 3) { f = fakefur_over(hair_layer_eval(m.hair[3], wi, wo), f); }
#endif
#if FAKEFUR_LAYERS > 2
    if (m.layer_count > 2) { f = fakefur_over(hair_layer_eval(m.hair[2], wi, wo), f); }
#endif
#if FAKEFUR_LAYERS > 1
    if (m.layer_count > 1) { f = fakefur_over(hair_layer_eval(m.hair[1], wi, wo), f); }
#endif
#if FAKEFUR_LAYERS > 0
    if (m.layer_count > 0) { f = fakefur_over(hair_layer_eval(m.hair[0], wi, wo), f); }
#endif
    return f;
}

// The skin's own sampler and density (each model's <model>_sample and <model>_pdf).
LobesSample skin_sample(Skin s, vec3 wo, vec3 u) {
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAMBERT
    if (s.model == SKIN_LAMBERT) {
        return lambert_sample(s.lambert, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_PHONG
    if (s.model == SKIN_PHONG) {
        return phong_sample(s.phong, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BLINN_PHONG
    if (s.model == SKIN_BLINN_PHONG) {
        return blinn_phong_sample(s.blinn_phong, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        return lafortune_sample(s.lafortune, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BANKS
    if (s.model == SKIN_BANKS) {
        return banks_sample(s.banks, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_WARD
    if (s.model == SKIN_WARD) {
        return ward_sample(s.ward, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_COOK_TORRANCE
    if (s.model == SKIN_COOK_TORRANCE) {
        return cook_torrance_sample(s.cook_torrance, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_ASHIKHMIN_SHIRLEY
    if (s.model == SKIN_ASHIKHMIN_SHIRLEY) {
        return ashikhmin_shirley_sample(s.ashikhmin_shirley, wo, u);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_KAJIYA_KAY
    if (s.model == SKIN_KAJIYA_KAY) {
        return kajiya_kay_sample(s.kajiya_kay, wo, u);
    }
#endif
    // No such model (a Skin other than glsl.rs builds, or FAKEFUR_SKIN naming another one).
    return LOBES_SAMPLE_LOST;
}

float skin_pdf(Skin s, vec3 wo, vec3 wi) {
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAMBERT
    if (s.model == SKIN_LAMBERT) {
        return lambert_pdf(s.lambert, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_PHONG
    if (s.model == SKIN_PHONG) {
        return phong_pdf(s.phong, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BLINN_PHONG
    if (s.model == SKIN_BLINN_PHONG) {
        return blinn_phong_pdf(s.blinn_phong, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        return lafortune_pdf(s.lafortune, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_BANKS
    if (s.model == SKIN_BANKS) {
        return banks_pdf(s.banks, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_WARD
    if (s.model == SKIN_WARD) {
        return ward_pdf(s.ward, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_COOK_TORRANCE
    if (s.model == SKIN_COOK_TORRANCE) {
        return cook_torrance_pdf(s.cook_torrance, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_ASHIKHMIN_SHIRLEY
    if (s.model == SKIN_ASHIKHMIN_SHIRLEY) {
        return ashikhmin_shirley_pdf(s.ashikhmin_shirley, wo, wi);
    }
#endif
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_KAJIYA_KAY
    if (s.model == SKIN_KAJIYA_KAY) {
        return kajiya_kay_pdf(s.kajiya_kay, wo, wi);
    }
#endif
    // No such model (a Skin other than glsl.rs builds, or FAKEFUR_SKIN naming another one).
    return 0.0;
}

// What the skin's sampler and density share for one wo: a Lafortune skin's mixture (the other
// skins' densities cost little to compute again, and go through skin_pdf and skin_sample). Filled
// only for a Lafortune skin.
struct SkinMixture {
    LafortuneMixture lafortune;
};

SkinMixture skin_mixture(Skin s, vec3 wo) {
    SkinMixture sm;
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        sm.lafortune = lafortune_mixture(s.lafortune, wo);
    }
#endif
    return sm;
}

// skin_pdf(s, wo, wi) given the skin's mixture for wo.
float skin_mixture_pdf(Skin s, SkinMixture sm, vec3 wo, vec3 wi) {
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        return lobes_above(wi, wo) ? lafortune_mixture_pdf(sm.lafortune, wi) : 0.0;
    }
#endif
    return skin_pdf(s, wo, wi);
}

// skin_sample(s, wo, u) given the skin's mixture for wo.
LobesSample skin_mixture_sample(Skin s, SkinMixture sm, vec3 wo, vec3 u) {
#if !defined(FAKEFUR_SKIN) || FAKEFUR_SKIN == SKIN_LAFORTUNE
    if (s.model == SKIN_LAFORTUNE) {
        if (wo.z <= LOBES_MIN_COS) {
            return LOBES_SAMPLE_LOST;
        }
        return lafortune_mixture_sample(s.lafortune, sm.lafortune, wo, u);
    }
#endif
    return skin_sample(s, wo, u);
}

// One hair layer's sampling mixture for wo above the horizon (fakefur.rs HairLayer::mixture,
// docs/sampling/fakefur.md): probabilities of [what lies under the layer, the uniform hemisphere,
// the band about the hair's mirror cone] (the under part's share is 1 - alpha_f(wo); the hair's is
// split by the integrals of its diffuse and specular terms), and the band (with exponent 0 the
// specular term is constant and has no band: its share joins the uniform one).
struct HairMixture {
    vec3 probs;
    bool has_band;
    LobesConeBand band;
};

HairMixture hair_layer_mixture(HairLayer l, vec3 wo) {
    vec3 t = l.hair_tangent;
    float to = dot(t, wo);
    float so = sqrt(max(1.0 - to * to, 0.0));
    float a_o = hair_layer_opacity(l, wo, so);
    float a_d = lobes_lum(l.kd) * (LOBES_PI * LOBES_PI / 2.0);
    float a_b = 0.0;
    HairMixture mix;
    mix.has_band = l.exponent != 0.0;
    if (mix.has_band) {
        a_b = lobes_lum(l.ks) * LOBES_PI * so * lobes_cos_power_width(l.exponent);
        mix.band = lobes_cone_band(t, wo, l.exponent, LOBES_AZIMUTH_UNIFORM, vec3(0.0, 0.0, 1.0));
    } else {
        a_d += lobes_lum(l.ks) * 2.0 * LOBES_PI;
        mix.band = lobes_cone_band(t, wo, 1.0, LOBES_AZIMUTH_UNIFORM, vec3(0.0, 0.0, 1.0));
    }
    float hair = a_d + a_b;
    vec3 w = hair > 0.0 ? vec3(1.0 - a_o, a_o * a_d / hair, a_o * a_b / hair) : vec3(1.0 - a_o, 0.0, 0.0);
    // sampling.rs normalise with fallback 1 (the uniform hemisphere).
    w = vec3(w.x > 0.0 && !lobes_is_inf(w.x) ? w.x : 0.0, w.y > 0.0 && !lobes_is_inf(w.y) ? w.y : 0.0,
        w.z > 0.0 && !lobes_is_inf(w.z) ? w.z : 0.0);
    float total = w.x + w.y + w.z;
    mix.probs = total > 0.0 && !lobes_is_inf(total) ? w / total : vec3(0.0, 1.0, 0.0);
    return mix;
}

// Strategy 0, 1 or 2 of probs from u, and u rescaled to [0, 1) within the chosen interval
// (sampling.rs pick: strategies of probability 0 are never chosen).
int fakefur_pick(float u, vec3 probs, out float rescaled) {
    float start = 0.0;
    int last = 0;
    for (int k = 0; k < 3; ++k) {
        float p = probs[k];
        if (!(p > 0.0)) {
            continue;
        }
        last = k;
        if (u < start + p) {
            rescaled = clamp((u - start) / p, 0.0, 1.0 - LOBES_HALF_EPSILON);
            return k;
        }
        start += p;
    }
    // Rounding left u just past the last interval: it belongs to the last live strategy.
    rescaled = 1.0 - LOBES_HALF_EPSILON;
    return last;
}

// The whole sampling mixture for one wo above the horizon: the skin's and each hair layer's
// (filled for the layers there are).
struct FakefurMixture {
    SkinMixture skin;
    HairMixture hair[FAKEFUR_LAYERS];
};

FakefurMixture fakefur_mixture(Fakefur m, vec3 wo) {
    FakefurMixture mix;
    mix.skin = skin_mixture(m.skin, wo);
    for (int j = 0; j < FAKEFUR_LAYERS; ++j) {
        if (j < m.layer_count) {
            mix.hair[j] = hair_layer_mixture(m.hair[j], wo);
        }
    }
    return mix;
}

// The mixture density at wi, both above the horizon: from the skin outward, each layer gives
// p_under pdf_under + p_u / (2 pi) + p_band pdf_band (fakefur.rs FurAt::mixture_pdf, unrolled
// over the flattened layers).
float fakefur_mixture_pdf(Fakefur m, FakefurMixture fm, vec3 wo, vec3 wi) {
    float p = skin_mixture_pdf(m.skin, fm.skin, wo, wi);
    for (int j = FAKEFUR_LAYERS - 1; j >= 0; --j) {
        if (j < m.layer_count) {
            HairMixture mix = fm.hair[j];
            float under = mix.probs.x > 0.0 ? mix.probs.x * p : 0.0;
            float spread = mix.probs.y > 0.0 ? mix.probs.y * lobes_uniform_pdf(wi) : 0.0;
            float band = mix.probs.z > 0.0 && mix.has_band ? mix.probs.z * lobes_cone_band_pdf(mix.band, wi) : 0.0;
            p = under + spread + band;
        }
    }
    return p;
}

float fakefur_pdf(Fakefur m, vec3 wo, vec3 wi) {
    if (!lobes_above(wi, wo)) {
        return 0.0;
    }
    return fakefur_mixture_pdf(m, fakefur_mixture(m, wo), wo, wi);
}

// From the outer layer inward, u.z picks what lies under the layer, the uniform hemisphere or the
// hair's band, and (rescaled) becomes the next pick's number; reaching the skin, its own sampler
// draws (fakefur.rs FurAt::sample, unrolled). A lost skin sample, or a wi below the horizon, is
// lost. For wo above the horizon, given its mixture.
LobesSample fakefur_mixture_sample(Fakefur m, FakefurMixture fm, vec3 wo, vec3 u) {
    vec3 wi = vec3(0.0);
    bool drawn = false;
    float uz = u.z;
    for (int j = 0; j < FAKEFUR_LAYERS; ++j) {
        if (drawn || j >= m.layer_count) {
            break;
        }
        HairMixture mix = fm.hair[j];
        float rescaled;
        int k = fakefur_pick(uz, mix.probs, rescaled);
        if (k == 2 && mix.has_band) {
            wi = lobes_cone_band_sample(mix.band, u.x, u.y);
            drawn = true;
        } else if (k != 0) {
            wi = lobes_uniform_hemisphere(u.x, u.y);
            drawn = true;
        }
        uz = rescaled;
    }
    if (!drawn) {
        LobesSample s = skin_mixture_sample(m.skin, fm.skin, wo, vec3(u.x, u.y, uz));
        if (!s.valid) {
            return LOBES_SAMPLE_LOST;
        }
        wi = s.wi;
    }
    if (!lobes_above(wi, wo)) {
        return LOBES_SAMPLE_LOST;
    }
    return lobes_finish(fakefur_eval(m, wi, wo), wo, wi, fakefur_mixture_pdf(m, fm, wo, wi));
}

LobesSample fakefur_sample(Fakefur m, vec3 wo, vec3 u) {
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    return fakefur_mixture_sample(m, fakefur_mixture(m, wo), wo, u);
}

// fakefur_sample(m, wo, u), and in pdf fakefur_pdf(m, wo, wi) of another direction, from one
// mixture (the sampling contract's fused form, sampling.glsl).
LobesSample fakefur_sample_pdf(Fakefur m, vec3 wo, vec3 u, vec3 wi, out float pdf) {
    FakefurMixture fm = fakefur_mixture(m, wo);
    pdf = lobes_above(wi, wo) ? fakefur_mixture_pdf(m, fm, wo, wi) : 0.0;
    if (wo.z <= LOBES_MIN_COS) {
        return LOBES_SAMPLE_LOST;
    }
    return fakefur_mixture_sample(m, fm, wo, u);
}

#endif
