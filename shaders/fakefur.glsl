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

// Values of Skin.model.
const int SKIN_LAMBERT = 0;
const int SKIN_PHONG = 1;
const int SKIN_BLINN_PHONG = 2;
const int SKIN_LAFORTUNE = 3;
const int SKIN_BANKS = 4;
const int SKIN_WARD = 5;
const int SKIN_COOK_TORRANCE = 6;
const int SKIN_ASHIKHMIN_SHIRLEY = 7;
const int SKIN_KAJIYA_KAY = 8;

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
    // An if chain rather than a switch: naga's GLSL front end rejects cases that end in return.
    if (s.model == SKIN_LAMBERT) {
        return lambert_eval(s.lambert, wi, wo);
    } else if (s.model == SKIN_PHONG) {
        return phong_eval(s.phong, wi, wo);
    } else if (s.model == SKIN_BLINN_PHONG) {
        return blinn_phong_eval(s.blinn_phong, wi, wo);
    } else if (s.model == SKIN_LAFORTUNE) {
        return lafortune_eval(s.lafortune, wi, wo);
    } else if (s.model == SKIN_BANKS) {
        return banks_eval(s.banks, wi, wo);
    } else if (s.model == SKIN_WARD) {
        return ward_eval(s.ward, wi, wo);
    } else if (s.model == SKIN_COOK_TORRANCE) {
        return cook_torrance_eval(s.cook_torrance, wi, wo);
    } else if (s.model == SKIN_ASHIKHMIN_SHIRLEY) {
        return ashikhmin_shirley_eval(s.ashikhmin_shirley, wi, wo);
    }
    return kajiya_kay_eval(s.kajiya_kay, wi, wo);
}

// 1 - alpha_f(w) = exp(-D A_h g(w)), computed directly (fakefur.rs HairLayer::transmittance):
// 1 - opacity would keep only the digits of a nearly opaque layer that survive rounding.
float hair_layer_transmittance(HairLayer l, vec3 w, float sin_t) {
    return lobes_exp(-l.coverage * sin_t / w.z);
}

// Goldman's opacity alpha_f(w) for a direction above the horizon, given sin(w, T)
// (fakefur.rs HairLayer::opacity).
float hair_layer_opacity(HairLayer l, vec3 w, float sin_t) {
    return 1.0 - hair_layer_transmittance(l, w, sin_t);
}

// The hair layer's part of f (xyz) and the weight (1 - alpha_f(wo)) (1 - alpha_f(wi)) of what lies
// under it (w): f = hair + weight f_skin. Zero and zero below either horizon (fakefur.rs
// HairLayer::eval).
vec4 hair_layer_eval(HairLayer l, vec3 wi, vec3 wo) {
    if (!lobes_above(wi, wo)) {
        return vec4(0.0);
    }
    vec3 ft = kajiya_kay_fibre_terms(l.hair_tangent, wi, wo);
    float si = ft.x;
    float so = ft.y;
    float cone = ft.z;
    vec3 t = l.hair_tangent;
    // (T x wi).(T x wo) = wi.wo - (T.wi)(T.wo) for unit T; undefined (0/0) when either direction
    // runs along the hair, where kappa = 0 weighs reflection and transmission equally.
    float denom = si * so;
    float kappa = denom > 0.0 ? clamp((dot(wi, wo) - dot(t, wi) * dot(t, wo)) / denom, -1.0, 1.0) : 0.0;
    float f_dir = 0.5 * (1.0 + kappa) * l.rho_reflect + 0.5 * (1.0 - kappa) * l.rho_transmit;
    float f_surface = 1.0 + l.rho_surface * (lobes_smoothstep(l.cos_theta_max, l.cos_theta_min, wi.z) - 1.0);
    vec3 f_hair = (l.kd * si + l.ks * lobes_pow(max(cone, 0.0), l.exponent)) * (f_dir * f_surface);
    float t_i = hair_layer_transmittance(l, wi, si);
    float t_o = hair_layer_transmittance(l, wo, so);
    float a_i = 1.0 - t_i;
    float a_o = 1.0 - t_o;
    return vec4(f_hair * (a_o * (1.0 - l.hair_shadow * a_i) / wi.z), t_o * t_i);
}

vec3 fakefur_eval(Fakefur m, vec3 wi, vec3 wo) {
    // From the innermost material outward: each layer gives hair + weight * (what lies under it),
    // skipping what lies under where the hair hides it completely (and below the horizons).
    vec3 f = skin_eval(m.skin, wi, wo);
    for (int j = FAKEFUR_MAX_LAYERS - 1; j >= 0; --j) {
        if (j < m.layer_count) {
            vec4 hw = hair_layer_eval(m.hair[j], wi, wo);
            f = hw.w > 0.0 ? hw.xyz + f * hw.w : hw.xyz;
        }
    }
    return f;
}

#endif
