//! The GLSL shader library (`shaders/*.glsl`) and shaders generated from a material.
//!
//! The library holds one file per model plus `common.glsl` and `sampling.glsl`; each model file
//! declares a `struct <Model>` whose fields mirror the Rust struct's, `vec3 <model>_eval(<Model> m,
//! vec3 wi, vec3 wo)`, f without the cosine in the local frame of [`crate::bsdf`], and its
//! importance sampler `LobesSample <model>_sample(<Model> m, vec3 wo, vec3 u)` with its density
//! `float <model>_pdf(<Model> m, vec3 wo, vec3 wi)`, the schemes of `docs/sampling.md`. The files hold pure
//! functions and constants only, so one source serves every [`Target`] once its
//! [`Target::preamble`] is put in front. `docs/glsl.md` documents the library and what this module
//! generates:
//!
//! - [`library_source`]: the files one model needs, in order; [`material_source`] and
//!   [`shared_source`]: the same for one material or several (fake fur's skin dispatch narrowed to
//!   its skin);
//! - [`uniforms`]: a material's parameters as named uniform values;
//! - [`struct_literal`], [`struct_name`] and [`eval_call`]: a GLSL expression that builds the
//!   material's struct and the call that evaluates it (to bake a material into a shader);
//! - [`fragment_shader`]: a self-contained fragment shader for one material and a point light.
//!
//! Every material the readers accept has a GLSL form except fake fur nested more than
//! [`FAKEFUR_MAX_LAYERS`] deep; [`check`] says so. For a material that fails [`check`] the
//! generated GLSL does not compile (the fragment shader stops at an `#error` with the reason).

use crate::material::Material;
use crate::models::cook_torrance::{CookTorrance, Distribution, Fresnel, Shadowing};
use crate::models::fakefur::HairLayer;
use crate::models::lafortune::{Lafortune, MAX_LOBES};
use crate::models::ward::WardVariant;
use glam::Vec3;
use std::fmt::{self, Write as _};
use std::str::FromStr;

/// `shaders/common.glsl`: constants, the math.rs approximations, Fresnel terms and frames.
pub const COMMON: &str = include_str!("../../../shaders/common.glsl");

/// `shaders/sampling.glsl`: the pieces the models' samplers share (`LobesSample`, cosine
/// hemisphere, cos^n lobes, the fibre band, the microfacet half-vector samplers).
pub const SAMPLING: &str = include_str!("../../../shaders/sampling.glsl");

/// `shaders/environment.glsl`: an environment map's lookup and importance sampler
/// ([`crate::envmap::EnvMap::eval_pdf`] and [`crate::envmap::EnvMap::sample`] to float32
/// rounding) and the power heuristic, for shaders that light with a map. Not part of
/// [`FILES`]: it reads the map through accessors its includer defines (the file's head lists
/// them), after [`COMMON`].
pub const ENVIRONMENT: &str = include_str!("../../../shaders/environment.glsl");

/// The library files every model needs before its own: [`COMMON`], then [`SAMPLING`].
pub const SHARED: [&str; 2] = ["common.glsl", "sampling.glsl"];

/// Every library file, `(file name, source)`: the [`SHARED`] files first, then the models in the
/// order of [`crate::MODELS`] (the order [`library_source`] concatenates them in).
pub const FILES: &[(&str, &str)] = &[
    ("common.glsl", COMMON),
    ("sampling.glsl", SAMPLING),
    ("lambert.glsl", include_str!("../../../shaders/lambert.glsl")),
    ("phong.glsl", include_str!("../../../shaders/phong.glsl")),
    ("blinn_phong.glsl", include_str!("../../../shaders/blinn_phong.glsl")),
    ("lafortune.glsl", include_str!("../../../shaders/lafortune.glsl")),
    ("banks.glsl", include_str!("../../../shaders/banks.glsl")),
    ("ward.glsl", include_str!("../../../shaders/ward.glsl")),
    ("cook_torrance.glsl", include_str!("../../../shaders/cook_torrance.glsl")),
    ("ashikhmin_shirley.glsl", include_str!("../../../shaders/ashikhmin_shirley.glsl")),
    ("kajiya_kay.glsl", include_str!("../../../shaders/kajiya_kay.glsl")),
    ("fakefur.glsl", include_str!("../../../shaders/fakefur.glsl")),
];

/// Most nested fake-fur hair layers the GLSL `Fakefur` struct holds (`FAKEFUR_MAX_LAYERS` in
/// `fakefur.glsl`).
pub const FAKEFUR_MAX_LAYERS: usize = 4;

/// A GLSL dialect: what goes before the library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// OpenGL 3.3 core profile (`#version 330 core`).
    Gl330,
    /// OpenGL 4.5 core profile (`#version 450 core`).
    Gl450,
    /// OpenGL ES 3.00, i.e. WebGL 2 (`#version 300 es`, high precision).
    Gles300,
    /// Vulkan GLSL (`#version 450`, compiled to SPIR-V; uniforms live in a block).
    Vulkan,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 4] = [Target::Gl330, Target::Gl450, Target::Gles300, Target::Vulkan];

    /// The name the CLI's `--target` takes.
    pub fn name(self) -> &'static str {
        match self {
            Target::Gl330 => "gl330",
            Target::Gl450 => "gl450",
            Target::Gles300 => "gles300",
            Target::Vulkan => "vulkan",
        }
    }

    /// What to put before the library: the `#version` line and, for OpenGL ES, default precisions
    /// (ES has no default float precision in fragment shaders; the models need 32-bit floats).
    pub fn preamble(self) -> &'static str {
        match self {
            Target::Gl330 => "#version 330 core\n",
            Target::Gl450 => "#version 450 core\n",
            Target::Gles300 => "#version 300 es\nprecision highp float;\nprecision highp int;\n",
            Target::Vulkan => "#version 450\n",
        }
    }

    /// Whether uniforms may have initialisers (desktop OpenGL only: ES forbids them and Vulkan
    /// keeps uniforms in a block).
    pub fn uniform_initialisers(self) -> bool {
        matches!(self, Target::Gl330 | Target::Gl450)
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Target {
    type Err = String;

    fn from_str(s: &str) -> Result<Target, String> {
        Target::ALL.into_iter().find(|t| t.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Target::ALL.iter().map(|t| t.name()).collect();
            format!("unknown GLSL target {s:?}; targets: {}", names.join(", "))
        })
    }
}

/// One uniform of a material: its name in the shader, its GLSL type (`float`, `vec3` or `int`)
/// and its value (1 or 3 numbers; an `int` holds a whole number).
#[derive(Debug, Clone, PartialEq)]
pub struct Uniform {
    pub name: String,
    pub glsl_type: &'static str,
    pub value: Vec<f32>,
}

/// Why a material has no GLSL form.
#[derive(Debug, Clone, PartialEq)]
pub struct GlslError(pub String);

impl fmt::Display for GlslError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GlslError {}

/// The library for `model` (a name of [`crate::MODELS`]): the [`SHARED`] files, then the files the model
/// needs, then its own file (for `fakefur`: every model, since the skin can be any of them).
/// `None` for an unknown model.
pub fn library_source(model: &str) -> Option<String> {
    let own = format!("{model}.glsl");
    let index = FILES.iter().position(|(name, _)| *name == own && !SHARED.contains(name))?;
    let files: Vec<&str> =
        if model == "fakefur" { FILES.iter().map(|f| f.1).collect() } else { vec![COMMON, SAMPLING, FILES[index].1] };
    Some(files.join("\n"))
}

/// The library for one material: [`library_source`] of its model, and for fake fur a first line
/// `#define FAKEFUR_SKIN <id>` naming its innermost skin's model (the `SKIN_*` value), so that
/// the skin's eval, sample and pdf dispatch compiles that model alone (see `fakefur.glsl`); then
/// [`slot_defines`]. Every shader built for one material starts its library with this.
pub fn material_source(material: &Material) -> String {
    match material {
        Material::Fakefur(_) => shared_source(&[material]),
        _ => slot_defines(&[material]) + &library_source(material.info().name).unwrap_or_default(),
    }
}

/// The library for a shader that holds several materials (a scene): every model's file, with
/// fake fur's skin dispatch narrowed (`#define FAKEFUR_SKIN`) when all the fur among `materials`
/// lies over skins of one model, and [`slot_defines`].
pub fn shared_source(materials: &[&Material]) -> String {
    let library = slot_defines(materials) + &library_source("fakefur").unwrap_or_default();
    let mut skins = materials.iter().filter(|m| matches!(m, Material::Fakefur(_))).map(|m| fur_layers(m).1.info().name);
    let Some(first) = skins.next() else { return library };
    match SKIN_IDS.iter().position(|(name, _)| *name == first) {
        Some(id) if skins.all(|s| s == first) => format!("#define FAKEFUR_SKIN {id}\n{library}"),
        _ => library,
    }
}

/// `#define LAFORTUNE_LOBES <n>`, the most lobes of any Lafortune material among `materials` (or
/// the skin under their fur), and `#define FAKEFUR_LAYERS <n>`, the most hair layers of their fur,
/// each where there is such a material: the loops over lobes and layers run to them, and the
/// written-out slots past them drop out of the shader (`lafortune.glsl` and `fakefur.glsl` say
/// why). The counts are capped at the slots there are:
/// a material with more fails [`check`].
pub fn slot_defines(materials: &[&Material]) -> String {
    let mut s = String::new();
    let lobes = materials
        .iter()
        .filter_map(|m| match fur_layers(m).1 {
            Material::Lafortune(l) => Some(l.lobes.len().min(MAX_LOBES)),
            _ => None,
        })
        .max();
    if let Some(n) = lobes {
        let _ = writeln!(s, "#define LAFORTUNE_LOBES {n}");
    }
    if let Some(n) = materials.iter().map(|m| fur_layers(m).0.len()).filter(|&n| n > 0).max() {
        let _ = writeln!(s, "#define FAKEFUR_LAYERS {}", n.min(FAKEFUR_MAX_LAYERS));
    }
    s
}

/// Whether the generators below can express `material` in GLSL: every value finite, at most
/// [`MAX_LOBES`] Lafortune lobes, fake fur nested at most [`FAKEFUR_MAX_LAYERS`] deep. Materials
/// from the readers pass unless their fur is nested deeper.
pub fn check(material: &Material) -> Result<(), GlslError> {
    let (layers, skin) = fur_layers(material);
    if let Material::Measured(m) = skin {
        return Err(GlslError(format!(
            "measured material ({}): its tables have no GLSL form (an analytic model fitted to it has)",
            m.file.display()
        )));
    }
    if layers.len() > FAKEFUR_MAX_LAYERS {
        return Err(GlslError(format!(
            "fake fur nested {} deep (fur over fur ...); the GLSL library holds at most {FAKEFUR_MAX_LAYERS} \
             hair layers (FAKEFUR_MAX_LAYERS)",
            layers.len()
        )));
    }
    if let Material::Lafortune(l) = skin
        && l.lobes.len() > MAX_LOBES
    {
        return Err(GlslError(format!(
            "Lafortune material with {} lobes; the GLSL library holds at most {MAX_LOBES} (LAFORTUNE_MAX_LOBES)",
            l.lobes.len()
        )));
    }
    if let Some(u) = uniforms(material).into_iter().find(|u| u.value.iter().any(|x| !x.is_finite())) {
        return Err(GlslError(format!("parameter `{}` is not finite: {:?}", u.name, u.value)));
    }
    Ok(())
}

/// The material's parameters as uniforms, named plainly after the Rust struct fields:
/// - simple models: one uniform per field (`diffuse`, `alpha_x`, ...); choices (`variant`,
///   `distribution`, `fresnel`, `shadowing`) are `int`s with the values of the GLSL constants
///   (`WARD_VARIANT_*`, `COOK_TORRANCE_*`);
/// - Lafortune: `diffuse`, then per lobe j = 1, 2, ...: `lobej_cxy` (when Cx = Cy, as in the
///   published fits) or `lobej_cx` and `lobej_cy`, then `lobej_cz` and `lobej_n`, each an RGB
///   `vec3`: the notes' 3 x 3 x (2 + 1) = 27 numbers for three isotropic lobes;
/// - fake fur: the hair layer's fields (`kd`, ..., `coverage`, `hair_tangent`), then the skin's
///   uniforms with the prefix `skin_` (`skin_skin_` for fur over fur, and so on).
pub fn uniforms(material: &Material) -> Vec<Uniform> {
    let mut b = Builder::new(Mode::Uniforms);
    material_expr(&mut b, material);
    b.uniforms.into_iter().map(|(u, _)| u).collect()
}

/// A GLSL expression that constructs the material's struct ([`struct_name`]) with its values, for
/// baking a material into a shader: `const Ward M = <struct_literal>;`. It is a constant
/// expression (literals, constructors and the library's constants only), valid on every target
/// after [`library_source`] of the material's model.
pub fn struct_literal(material: &Material) -> String {
    material_expr(&mut Builder::new(Mode::Literal), material)
}

/// The GLSL struct type of the material's model: `Ward`, `CookTorrance`, ...
pub fn struct_name(material: &Material) -> &'static str {
    match material {
        Material::Lambert(_) => "Lambert",
        Material::Phong(_) => "Phong",
        Material::BlinnPhong(_) => "BlinnPhong",
        Material::Lafortune(_) => "Lafortune",
        Material::Banks(_) => "Banks",
        Material::Ward(_) => "Ward",
        Material::CookTorrance(_) => "CookTorrance",
        Material::AshikhminShirley(_) => "AshikhminShirley",
        Material::KajiyaKay(_) => "KajiyaKay",
        Material::Fakefur(_) => "Fakefur",
        Material::Measured(_) => "Measured",
    }
}

/// The GLSL call that evaluates the material, `<model>_eval(M, wi, wo)`: a `vec3` f for the
/// struct in `M` and the local directions in `wi`, `wo`.
pub fn eval_call(material: &Material) -> String {
    format!("{}_eval(M, wi, wo)", material.info().name)
}

/// The GLSL call that importance-samples the material, `<model>_sample(M, wo, u)`: a `LobesSample`
/// (`wi`, `weight` = f cos_i / pdf, `pdf`, `valid`) for the struct in `M`, the local `wo` and the
/// uniform numbers in `vec3 u`.
pub fn sample_call(material: &Material) -> String {
    format!("{}_sample(M, wo, u)", material.info().name)
}

/// The GLSL call that gives the material's sampling density, `<model>_pdf(M, wo, wi)` (a `float`,
/// 1/sr): what [`crate::bsdf::Bsdf::pdf`] computes on the CPU.
pub fn pdf_call(material: &Material) -> String {
    format!("{}_pdf(M, wo, wi)", material.info().name)
}

/// The GLSL statements of a function body that return `<model>_sample(M, wo, u)` and set `pdf` to
/// `<model>_pdf(M, wo, wi)` of a second direction `wi`: through the model's fused
/// `<model>_sample_pdf`, which does the work its sampler and density share (their mixtures, which
/// depend on `wo` alone) once, where it has one (`shaders/sampling.glsl` states the contract), or
/// through the two calls.
pub fn sample_pdf_body(material: &Material) -> String {
    match material {
        Material::Lafortune(_) | Material::Fakefur(_) => {
            format!("return {}_sample_pdf(M, wo, u, wi, pdf);", material.info().name)
        }
        _ => format!("pdf = {};\n    return {};", pdf_call(material), sample_call(material)),
    }
}

/// The first part of [`fragment_shader`]: the preamble, the comment block, the library, the
/// uniforms, `<Struct> lobes_material()` (the material built from its uniforms) and
/// `vec3 lobes_shade(vec3 position, vec3 normal, vec3 tangent)`: f Li max(0, cos_i) at a
/// world-space point lit by the point light and seen from `camera_position`, the frame from the
/// normal and tangent as `lobes render` builds it (`lobes_shade_in_frame(vec3 position,
/// LobesFrame frame)` takes a frame the caller built instead). For other lighting it also defines
/// the material's functions in the local frame: `vec3 lobes_material_eval(vec3 wi, vec3 wo)` (f),
/// `LobesSample lobes_material_sample(vec3 wo, vec3 u)`, `float lobes_material_pdf(vec3 wo,
/// vec3 wi)` and `LobesSample lobes_material_sample_pdf(vec3 wo, vec3 u, vec3 wi, out float pdf)`
/// (the two at once, [`sample_pdf_body`]). A front end that places its own geometry (the
/// explorer ray-casts its sphere) appends a `main` that calls them.
pub fn fragment_library(material: &Material, target: Target) -> String {
    let mut b = Builder::new(Mode::Uniforms);
    let expr = material_expr(&mut b, material);
    let info = material.info();
    let mut all = b.uniforms;
    for (name, value, note) in SCENE_UNIFORMS {
        all.push((Uniform { name: name.to_string(), glsl_type: "vec3", value: value.to_vec() }, note.to_string()));
    }
    let width = all.iter().map(|(u, _)| u.name.len()).max().unwrap_or(0);

    let mut s = String::from(target.preamble());
    if let Err(e) = check(material) {
        // The shader must not compile: the directive stops it with the reason.
        let _ = writeln!(s, "#error {e}");
    }
    let _ = writeln!(s, "// Fragment shader written by `lobes export-glsl` for target {target}.");
    let _ = writeln!(s, "// Model: {} ({}).", info.name, info.title);
    let _ = writeln!(s, "// {}", info.citation);
    s.push_str("//\n// Uniforms (name, type, value for this material):\n");
    for (u, note) in &all {
        let note = if note.is_empty() { String::new() } else { format!("  ({note})") };
        let _ = writeln!(s, "//   {:width$}  {:5}  {}{note}", u.name, u.glsl_type, value_text(u));
    }
    s.push_str(
        "//\n// Inputs, world space, from the vertex shader: v_position, v_normal (N), v_tangent (T; a\n\
         // tangent parallel to N falls back to a basis built from N). Output frag_color: rgb = f Li\n\
         // max(0, cos_i), Li = light_intensity / |light_position - v_position|^2, alpha = 1.\n\n",
    );
    s.push_str(&material_source(material));
    s.push_str("\n// The material and the scene.\n");
    match target {
        Target::Vulkan => {
            s.push_str("layout(std140, set = 0, binding = 0) uniform LobesUniforms {\n");
            for (u, _) in &all {
                let _ = writeln!(s, "    {} {};", u.glsl_type, u.name);
            }
            s.push_str("};\n");
        }
        _ => {
            for (u, _) in &all {
                if target.uniform_initialisers() {
                    let _ = writeln!(s, "uniform {} {} = {};", u.glsl_type, u.name, value_literal(u));
                } else {
                    let _ = writeln!(s, "uniform {} {};", u.glsl_type, u.name);
                }
            }
        }
    }
    let _ = write!(
        s,
        "\n// The material from its uniforms.\n{name} lobes_material() {{\n    return {expr};\n}}\n\n\
         // The material in the local frame (x tangent, y bitangent, z normal): f, a sample of wi\n\
         // for wo from u in [0, 1)^3, the density of that sampler, and a sample with the density of\n\
         // a second direction wi from one setup.\n\
         vec3 lobes_material_eval(vec3 wi, vec3 wo) {{\n    {name} M = lobes_material();\n    return {call};\n}}\n\n\
         LobesSample lobes_material_sample(vec3 wo, vec3 u) {{\n    {name} M = lobes_material();\n    return {sample};\n}}\n\n\
         float lobes_material_pdf(vec3 wo, vec3 wi) {{\n    {name} M = lobes_material();\n    return {pdf};\n}}\n\n\
         LobesSample lobes_material_sample_pdf(vec3 wo, vec3 u, vec3 wi, out float pdf) {{\n    {name} M = lobes_material();\n    {sample_pdf}\n}}\n\n\
         // f Li max(0, cos_i) at a world-space point with its shading frame, lit by the point light\n\
         // and seen from the camera.\n\
         vec3 lobes_shade_in_frame(vec3 position, LobesFrame frame) {{\n\
         \x20   vec3 to_light = light_position - position;\n\
         \x20   float dist2 = dot(to_light, to_light);\n\
         \x20   vec3 wi = lobes_to_local(frame, to_light * (1.0 / sqrt(dist2)));\n\
         \x20   vec3 wo = lobes_to_local(frame, lobes_normalize(camera_position - position));\n\
         \x20   vec3 f = lobes_material_eval(wi, wo);\n\
         \x20   return f * (light_intensity / dist2) * max(wi.z, 0.0);\n\
         }}\n\n\
         // The same with the frame built from a normal and a tangent as `lobes render` builds it.\n\
         vec3 lobes_shade(vec3 position, vec3 normal, vec3 tangent) {{\n\
         \x20   return lobes_shade_in_frame(position, lobes_frame_from_normal_tangent_or_fallback(normal, tangent));\n\
         }}\n",
        name = struct_name(material),
        call = eval_call(material),
        sample = sample_call(material),
        pdf = pdf_call(material),
        sample_pdf = sample_pdf_body(material)
    );
    s
}

/// [`fragment_library`] with `LOBES_NATIVE_MATH` defined after the preamble: `lobes_pow`,
/// `lobes_exp2` and `lobes_log2` are the driver's `pow`, `exp2` and `log2`, faster than the CPU's
/// polynomials and only as exact as the driver (the explorer's lit view; the exported shader and
/// the GPU renderer keep the exact forms).
pub fn fragment_library_fast(material: &Material, target: Target) -> String {
    let library = fragment_library(material, target);
    let preamble = target.preamble();
    format!("{preamble}#define LOBES_NATIVE_MATH\n{}", &library[preamble.len()..])
}

/// A self-contained fragment shader for `material` on `target`: the library, the material's
/// [`uniforms`], a point light (`light_position`, `light_intensity`) and `camera_position`
/// (world space), the world-space inputs `v_position`, `v_normal` and `v_tangent` from the vertex
/// shader, and `frag_color` = f Li cos_i with Li = light_intensity / distance^2 (linear radiance,
/// alpha 1). A comment block lists every uniform with its value; desktop targets also set the
/// values as initialisers. On Vulkan the uniforms are the members of one std140 block,
/// `LobesUniforms` at set 0, binding 0, in the listed order; inputs and output have locations.
///
/// It is [`fragment_library`] followed by the inputs, the output and a `main` that calls
/// `lobes_shade(v_position, v_normal, v_tangent)`.
pub fn fragment_shader(material: &Material, target: Target) -> String {
    let mut s = fragment_library(material, target);
    // GLSL 3.30 and ES 3.00 take no locations on fragment inputs; the program links them by name.
    let (loc_in, loc_out) = match target {
        Target::Gl330 | Target::Gles300 => (["", "", ""], "layout(location = 0) "),
        Target::Gl450 | Target::Vulkan => {
            (["layout(location = 0) ", "layout(location = 1) ", "layout(location = 2) "], "layout(location = 0) ")
        }
    };
    let _ = write!(
        s,
        "\n{}in vec3 v_position;\n{}in vec3 v_normal;\n{}in vec3 v_tangent;\n{loc_out}out vec4 frag_color;\n\n",
        loc_in[0], loc_in[1], loc_in[2]
    );
    s.push_str("void main() {\n    frag_color = vec4(lobes_shade(v_position, v_normal, v_tangent), 1.0);\n}\n");
    s
}

/// The scene's uniforms with their defaults and meaning.
const SCENE_UNIFORMS: [(&str, [f32; 3], &str); 3] = [
    ("light_position", [2.0, 3.0, 4.0], "point light, world space"),
    ("light_intensity", [10.0, 10.0, 10.0], "radiant intensity per channel, W/sr"),
    ("camera_position", [0.0, 0.0, 5.0], "world space"),
];

/// Whether the builder records uniforms (and refers to them by name) or writes literal values.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Uniforms,
    Literal,
}

/// Builds a struct expression field by field, in one of the two [`Mode`]s.
struct Builder {
    mode: Mode,
    /// The prefix of uniform names (`skin_` inside fake fur).
    prefix: String,
    /// The uniforms so far, each with a note for the comment block.
    uniforms: Vec<(Uniform, String)>,
}

impl Builder {
    fn new(mode: Mode) -> Builder {
        Builder { mode, prefix: String::new(), uniforms: Vec::new() }
    }

    fn leaf(&mut self, name: &str, glsl_type: &'static str, value: Vec<f32>, literal: String, note: String) -> String {
        match self.mode {
            Mode::Literal => literal,
            Mode::Uniforms => {
                let full = format!("{}{name}", self.prefix);
                self.uniforms.push((Uniform { name: full.clone(), glsl_type, value }, note));
                full
            }
        }
    }

    fn float(&mut self, name: &str, x: f32) -> String {
        self.leaf(name, "float", vec![x], float_literal(x), String::new())
    }

    fn vec3(&mut self, name: &str, v: Vec3) -> String {
        self.leaf(name, "vec3", v.to_array().to_vec(), vec3_literal(v), String::new())
    }

    /// A choice: `constants[index]` names the GLSL constant (value `index`) and `words[index]` the
    /// material file's word for it.
    fn choice(&mut self, name: &str, index: usize, constants: &[&str], words: &[&str]) -> String {
        let note = words.iter().enumerate().map(|(k, w)| format!("{k} = {w}")).collect::<Vec<_>>().join(", ");
        self.leaf(name, "int", vec![index as f32], constants[index].to_string(), format!("{}; {note}", words[index]))
    }

    fn note(&mut self, note: &str) {
        if let Some(last) = self.uniforms.last_mut() {
            last.1 = note.to_string();
        }
    }
}

/// The fake-fur hair layers from the outside in, and the innermost material (not fake fur).
fn fur_layers(material: &Material) -> (Vec<&HairLayer>, &Material) {
    let mut layers = Vec::new();
    let mut m = material;
    while let Material::Fakefur(f) = m {
        layers.push(&f.hair);
        m = &f.skin;
    }
    (layers, m)
}

/// The struct expression of any material.
fn material_expr(b: &mut Builder, material: &Material) -> String {
    let Material::Fakefur(_) = material else { return model_expr(b, material) };
    let (layers, skin) = fur_layers(material);
    let mut hair = Vec::new();
    for layer in &layers {
        hair.push(hair_expr(b, layer));
        b.prefix.push_str("skin_");
    }
    // Deeper nesting than the struct holds (see `check`) leaves more layers than the array takes,
    // and the shader does not compile.
    let count = hair.len();
    hair.resize(count.max(FAKEFUR_MAX_LAYERS), "HAIR_LAYER_NONE".to_string());
    let selected = SKIN_IDS.iter().position(|(name, _)| *name == skin.info().name).unwrap_or(0);
    let mut fields = vec![SKIN_IDS[selected].1.to_string()];
    for (k, (name, _)) in SKIN_IDS.iter().enumerate() {
        fields.push(if k == selected { model_expr(b, skin) } else { format!("SKIN_NO_{}", name.to_uppercase()) });
    }
    format!("Fakefur(Skin({}), HairLayer[FAKEFUR_MAX_LAYERS]({}), {count})", fields.join(", "), hair.join(", "))
}

/// The models a `Skin` can hold, in its field order, with their `SKIN_*` ids (whose values are
/// the positions here).
const SKIN_IDS: [(&str, &str); 9] = [
    ("lambert", "SKIN_LAMBERT"),
    ("phong", "SKIN_PHONG"),
    ("blinn_phong", "SKIN_BLINN_PHONG"),
    ("lafortune", "SKIN_LAFORTUNE"),
    ("banks", "SKIN_BANKS"),
    ("ward", "SKIN_WARD"),
    ("cook_torrance", "SKIN_COOK_TORRANCE"),
    ("ashikhmin_shirley", "SKIN_ASHIKHMIN_SHIRLEY"),
    ("kajiya_kay", "SKIN_KAJIYA_KAY"),
];

fn hair_expr(b: &mut Builder, h: &HairLayer) -> String {
    let fields = [
        b.vec3("kd", h.kd),
        b.vec3("ks", h.ks),
        b.float("exponent", h.exponent),
        b.float("rho_reflect", h.rho_reflect),
        b.float("rho_transmit", h.rho_transmit),
        b.float("rho_surface", h.rho_surface),
        {
            let s = b.float("cos_theta_max", h.cos_theta_max);
            b.note("cos(theta_max)");
            s
        },
        {
            let s = b.float("cos_theta_min", h.cos_theta_min);
            b.note("cos(theta_min)");
            s
        },
        {
            let s = b.float("coverage", h.coverage);
            b.note("density * hair_length * (radius_base + radius_top) / 2");
            s
        },
        b.float("hair_shadow", h.hair_shadow),
        {
            let s = b.vec3("hair_tangent", h.hair_tangent);
            b.note("local frame: (cos, 0, sin) of hair_elevation");
            s
        },
    ];
    format!("HairLayer({})", fields.join(", "))
}

/// The struct expression of a material that is not fake fur.
fn model_expr(b: &mut Builder, material: &Material) -> String {
    let fields: Vec<String> = match material {
        Material::Lambert(m) => vec![b.vec3("albedo", m.albedo)],
        Material::Phong(m) => {
            vec![b.vec3("diffuse", m.diffuse), b.vec3("specular", m.specular), b.float("exponent", m.exponent)]
        }
        Material::BlinnPhong(m) => {
            vec![b.vec3("diffuse", m.diffuse), b.vec3("specular", m.specular), b.float("exponent", m.exponent)]
        }
        Material::Lafortune(m) => lafortune_fields(b, m),
        Material::Banks(m) => vec![b.vec3("kd", m.kd), b.vec3("ks", m.ks), b.float("exponent", m.exponent)],
        Material::Ward(m) => {
            let index = match m.variant {
                WardVariant::Ward => 0,
                WardVariant::Duer => 1,
                WardVariant::Balanced => 2,
            };
            vec![
                b.vec3("diffuse", m.diffuse),
                b.vec3("specular", m.specular),
                b.float("alpha_x", m.alpha_x),
                b.float("alpha_y", m.alpha_y),
                b.choice(
                    "variant",
                    index,
                    &["WARD_VARIANT_WARD", "WARD_VARIANT_DUER", "WARD_VARIANT_BALANCED"],
                    &["ward", "duer", "balanced"],
                ),
            ]
        }
        Material::CookTorrance(m) => cook_torrance_fields(b, m),
        Material::AshikhminShirley(m) => {
            vec![b.vec3("rs", m.rs), b.vec3("rd", m.rd), b.float("nu", m.nu), b.float("nv", m.nv)]
        }
        Material::KajiyaKay(m) => vec![b.vec3("kd", m.kd), b.vec3("ks", m.ks), b.float("exponent", m.exponent)],
        Material::Fakefur(_) => return material_expr(b, material),
        // `check` refuses these; the struct name alone makes any shader built anyway fail to compile.
        Material::Measured(_) => Vec::new(),
    };
    format!("{}({})", struct_name(material), fields.join(", "))
}

fn lafortune_fields(b: &mut Builder, m: &Lafortune) -> Vec<String> {
    let diffuse = b.vec3("diffuse", m.diffuse);
    let mut lobes = Vec::new();
    for (j, lobe) in m.lobes.iter().enumerate() {
        let (cx, cy) = if lobe.cx == lobe.cy {
            let c = b.vec3(&format!("lobe{}_cxy", j + 1), lobe.cx);
            (c.clone(), c)
        } else {
            (b.vec3(&format!("lobe{}_cx", j + 1), lobe.cx), b.vec3(&format!("lobe{}_cy", j + 1), lobe.cy))
        };
        let cz = b.vec3(&format!("lobe{}_cz", j + 1), lobe.cz);
        let n = b.vec3(&format!("lobe{}_n", j + 1), lobe.n);
        lobes.push(format!("LafortuneLobe({cx}, {cy}, {cz}, {n})"));
    }
    // More lobes than the struct holds (see `check`) overfill the array: the shader does not compile.
    let count = lobes.len();
    lobes.resize(count.max(MAX_LOBES), "LAFORTUNE_LOBE_NONE".to_string());
    vec![diffuse, format!("LafortuneLobe[LAFORTUNE_MAX_LOBES]({})", lobes.join(", ")), count.to_string()]
}

fn cook_torrance_fields(b: &mut Builder, m: &CookTorrance) -> Vec<String> {
    let distribution = match m.distribution {
        Distribution::Beckmann => 0,
        Distribution::Ggx => 1,
    };
    let fresnel = match m.fresnel {
        Fresnel::None => 0,
        Fresnel::Schlick => 1,
        Fresnel::Conductor => 2,
    };
    let shadowing = match m.shadowing {
        Shadowing::SmithSeparable => 0,
        Shadowing::SmithCorrelated => 1,
        Shadowing::VCavity => 2,
    };
    vec![
        b.choice("distribution", distribution, &["COOK_TORRANCE_BECKMANN", "COOK_TORRANCE_GGX"], &["beckmann", "ggx"]),
        b.float("alpha_x", m.alpha_x),
        b.float("alpha_y", m.alpha_y),
        b.choice(
            "fresnel",
            fresnel,
            &["COOK_TORRANCE_FRESNEL_NONE", "COOK_TORRANCE_FRESNEL_SCHLICK", "COOK_TORRANCE_FRESNEL_CONDUCTOR"],
            &["none", "schlick", "conductor"],
        ),
        {
            let s = b.vec3("f0", m.f0);
            b.note("used when fresnel = schlick");
            s
        },
        {
            let s = b.vec3("eta", m.eta);
            b.note("used when fresnel = conductor");
            s
        },
        {
            let s = b.vec3("k", m.k);
            b.note("used when fresnel = conductor");
            s
        },
        b.choice(
            "shadowing",
            shadowing,
            &["COOK_TORRANCE_SMITH_SEPARABLE", "COOK_TORRANCE_SMITH_CORRELATED", "COOK_TORRANCE_V_CAVITY"],
            &["smith_separable", "smith_correlated", "v_cavity"],
        ),
        b.vec3("diffuse", m.diffuse),
    ]
}

/// A float as a GLSL literal that denotes exactly `x`: the shortest form that round-trips, unless a
/// compiler that parses literals as doubles first could round that form to a neighbouring float,
/// then nine significant digits (which lie well inside x's rounding interval).
pub fn float_literal(x: f32) -> String {
    let short = format!("{x:?}");
    if short.parse::<f64>().map(|v| v as f32) == Ok(x) { short } else { format!("{x:.8e}") }
}

fn vec3_literal(v: Vec3) -> String {
    if v.x == v.y && v.y == v.z {
        format!("vec3({})", float_literal(v.x))
    } else {
        format!("vec3({}, {}, {})", float_literal(v.x), float_literal(v.y), float_literal(v.z))
    }
}

/// A uniform's value as an initialiser.
fn value_literal(u: &Uniform) -> String {
    match u.glsl_type {
        "int" => format!("{}", u.value[0] as i32),
        "vec3" => vec3_literal(Vec3::new(u.value[0], u.value[1], u.value[2])),
        _ => float_literal(u.value[0]),
    }
}

/// A uniform's value as the comment block prints it.
fn value_text(u: &Uniform) -> String {
    match u.glsl_type {
        "int" => format!("{}", u.value[0] as i32),
        _ => u.value.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_literals_denote_the_float() {
        for x in [0.0f32, -0.0, 1.0, 0.1, -1.11854, 1e-8, 3.4028235e38, 1.1754944e-38, 15.8708, 1.0 / 3.0] {
            let s = float_literal(x);
            assert!(s.contains('.') || s.contains('e'), "{s} is not a float literal");
            assert_eq!(s.parse::<f32>().unwrap().to_bits(), x.to_bits(), "{s}");
            assert_eq!((s.parse::<f64>().unwrap() as f32).to_bits(), x.to_bits(), "{s}");
        }
        assert_eq!(float_literal(0.5), "0.5");
    }

    #[test]
    fn targets_parse_by_name() {
        for t in Target::ALL {
            assert_eq!(t.name().parse::<Target>(), Ok(t));
        }
        let e = "gl460".parse::<Target>().unwrap_err();
        assert!(e.contains("gl460") && e.contains("gles300"), "{e}");
    }
}
