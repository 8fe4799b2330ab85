//! Samples files: scattered measurements of f, one per row, as a gonioreflectometer writes them.
//!
//! # Format
//! `.npy` (float32 or float64) or `.csv` (an optional header line, `#` comments), N x 9: `wi` x y
//! z (toward the light), `wo` x y z (toward the viewer), in the local frame of `lobes eval`
//! (z = normal, x = tangent), then f r g b in 1/sr **without** the cosine. Directions are
//! normalised on reading; both must lie above the surface, and f must be finite and
//! non-negative.
//!
//! These files are fitting input first. As a material they evaluate by scattered-data
//! interpolation (lobes' scheme): each pair maps to the point `(wi.x, wi.y, wo.x, wo.y)` of
//! [-1, 1]^4 (each hemisphere's orthographic projection onto its disc, one-to-one over the upper
//! hemisphere), and f is the inverse-square-distance weighted mean of the [`NEIGHBOURS`] nearest
//! samples there (Shepard's method; D. Shepard, 1968, "A two-dimensional interpolation function
//! for irregularly-spaced data", ACM National Conference), found with a k-d tree. It reproduces
//! every sample exactly, is smooth between samples, and far from all of them takes the values of
//! the nearest ones: it cannot know what was not measured.
//!
//! Sampling is cosine-weighted (pdf `cos_i / pi`): the data carries no sampling tables.

use crate::bsdf::{Bsdf, MIN_COS, Sample, above, cosine_hemisphere, cosine_pdf};
use crate::params::MaterialError;
use crate::sampling::finish;
use glam::Vec3;
use kiddo::{KdTree, SquaredEuclidean};
use std::path::Path;

/// Samples averaged per evaluation.
pub const NEIGHBOURS: usize = 8;

/// The most rows read: far beyond any gonioreflectometer's output (a dense 4D scan has a few
/// million), and it bounds the k-d tree's memory.
pub const MAX_ROWS: usize = 50_000_000;

/// Measured samples with their search tree.
pub struct Samples {
    pub wi: Vec<Vec3>,
    pub wo: Vec<Vec3>,
    pub f: Vec<Vec3>,
    tree: KdTree<f32, 4>,
}

impl std::fmt::Debug for Samples {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Samples({} rows)", self.wi.len())
    }
}

/// The interpolation's point of a pair.
fn key(wi: Vec3, wo: Vec3) -> [f32; 4] {
    [wi.x, wi.y, wo.x, wo.y]
}

impl Samples {
    /// Reads a samples file.
    pub fn read(path: &Path) -> Result<Samples, MaterialError> {
        let origin = path.display().to_string();
        let table = crate::table::read_table(path, 9).map_err(|message| MaterialError {
            message: message.strip_prefix(&format!("{origin}: ")).unwrap_or(&message).to_string(),
            origin: origin.clone(),
            field: String::new(),
        })?;
        Samples::from_rows(&table, &origin)
    }

    /// Samples from an N x 9 row-major table; `origin` names it in errors (rows counted from 0,
    /// as numpy indexes them).
    pub fn from_rows(table: &[f64], origin: &str) -> Result<Samples, MaterialError> {
        let err = |field: String, message: String| MaterialError { origin: origin.into(), field, message };
        let n = table.len() / 9;
        if n == 0 {
            return Err(err(String::new(), "holds no samples; expected N x 9 rows (wi xyz, wo xyz, f rgb)".into()));
        }
        if n > MAX_ROWS {
            return Err(err(String::new(), format!("holds {n} samples; at most {MAX_ROWS} are read")));
        }
        let (mut wi, mut wo, mut f) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for (r, row) in table.chunks_exact(9).enumerate() {
            let dir = |cols: &[f64], what: &str| -> Result<Vec3, MaterialError> {
                let field = format!("row {r} {what}");
                if !cols.iter().all(|x| x.is_finite()) {
                    return Err(err(field, format!("{cols:?} is not finite")));
                }
                let len = (cols[0] * cols[0] + cols[1] * cols[1] + cols[2] * cols[2]).sqrt();
                // Shorter than this, f32 cannot normalise the direction reliably.
                if len < 1e-12 {
                    return Err(err(field, format!("{cols:?} is a zero vector; directions need a length")));
                }
                let d = Vec3::new((cols[0] / len) as f32, (cols[1] / len) as f32, (cols[2] / len) as f32);
                if d.z <= MIN_COS {
                    return Err(err(field, format!("{cols:?} is not above the surface (z must be positive)")));
                }
                Ok(d)
            };
            wi.push(dir(&row[0..3], "wi")?);
            wo.push(dir(&row[3..6], "wo")?);
            let c = &row[6..9];
            if !c.iter().all(|x| x.is_finite() && (0.0..=super::MAX_VALUE).contains(x)) {
                return Err(err(
                    format!("row {r} f"),
                    format!("{c:?}; allowed finite values from 0 to {:e} 1/sr", super::MAX_VALUE),
                ));
            }
            f.push(Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32));
        }
        let mut tree = KdTree::with_capacity(n);
        for (k, (a, b)) in wi.iter().zip(&wo).enumerate() {
            tree.add(&key(*a, *b), k as u64);
        }
        Ok(Samples { wi, wo, f, tree })
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.wi.len()
    }

    /// Whether there are no rows (never, for samples that were read).
    pub fn is_empty(&self) -> bool {
        self.wi.is_empty()
    }
}

impl Bsdf for Samples {
    fn eval(&self, wi: Vec3, wo: Vec3) -> Vec3 {
        if !above(wi, wo) {
            return Vec3::ZERO;
        }
        let near = self.tree.nearest_n::<SquaredEuclidean>(&key(wi, wo), NEIGHBOURS);
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0f32);
        for n in &near {
            // At a sample (distance 0) its value alone; the floor is below any distance two
            // distinct f32 points can have, so it only catches exact hits.
            if n.distance <= 1e-30 {
                return self.f[n.item as usize];
            }
            let w = 1.0 / n.distance;
            sum += self.f[n.item as usize] * w;
            weight += w;
        }
        sum / weight
    }

    fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Sample> {
        let wi = cosine_hemisphere(u[0], u[1]);
        finish(self, wo, wi, self.pdf(wo, wi))
    }

    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if !above(wi, wo) { 0.0 } else { cosine_pdf(wi) }
    }
}
