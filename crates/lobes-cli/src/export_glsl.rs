//! `lobes export-glsl`: a self-contained fragment shader for one material (see docs/glsl.md).

use anyhow::{Context, Result};
use lobes::Material;
use lobes::glsl::{self, Target};
use std::path::PathBuf;

/// The command's arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Preset name, .toml/.json file, or inline JSON.
    pub material: String,
    /// Output fragment shader (GLSL source), written atomically.
    #[arg(short, long)]
    pub output: PathBuf,
    /// GLSL dialect: OpenGL 3.3 core, OpenGL 4.5 core, OpenGL ES 3.00 (WebGL 2) or Vulkan GLSL.
    #[arg(long, default_value = "gl330")]
    pub target: TargetArg,
}

/// [`Target`] as a command-line value, so that `--help` and errors list the names.
#[derive(Clone, Copy)]
pub struct TargetArg(pub Target);

impl clap::ValueEnum for TargetArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[TargetArg(Target::Gl330), TargetArg(Target::Gl450), TargetArg(Target::Gles300), TargetArg(Target::Vulkan)]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.0.name()))
    }
}

/// Reads the material, checks that it has a GLSL form and writes its fragment shader.
pub fn run(args: &Args) -> Result<()> {
    let m = Material::from_source(&args.material)?;
    glsl::check(&m).with_context(|| format!("material {:?} cannot be exported to GLSL", args.material))?;
    let source = glsl::fragment_shader(&m, args.target.0);
    lobes::io::write_bytes_atomic(&args.output, source.as_bytes()).context("writing the fragment shader")
}
