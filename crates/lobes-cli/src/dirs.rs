//! Reading direction pairs (`.npy` N x 6 or `.csv` with six columns) and writing N x K results.

use anyhow::{Result, bail};
use glam::Vec3;
use lobes::batch::SoaVec;
use npyz::WriterBuilder;
use std::path::Path;

/// Direction pairs in structure-of-arrays form, normalised.
pub struct Pairs {
    pub wi: SoaVec,
    pub wo: SoaVec,
}

impl Pairs {
    pub fn len(&self) -> usize {
        self.wi.len()
    }
}

/// Reads an N x `cols` table of numbers from `.npy` (float32 or float64) or `.csv`.
pub fn read_table(path: &Path, cols: usize) -> Result<Vec<f64>> {
    lobes::table::read_table(path, cols).map_err(anyhow::Error::msg)
}

/// Turns an N x 6 table into normalised pairs. Zero or non-finite directions are errors naming
/// the row (0-based, as numpy indexes it).
pub fn pairs_from_table(name: &str, t: &[f64]) -> Result<Pairs> {
    let n = t.len() / 6;
    let (mut wi, mut wo) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for r in 0..n {
        let row = &t[6 * r..6 * r + 6];
        wi.push(unit(name, r, "wi", &row[0..3])?);
        wo.push(unit(name, r, "wo", &row[3..6])?);
    }
    Ok(Pairs { wi: SoaVec::from_vecs(&wi), wo: SoaVec::from_vecs(&wo) })
}

/// A direction given as three numbers, normalised ([`lobes::batch::unit_direction`]); zero or
/// non-finite is an error naming the input, row and field.
pub fn unit(name: &str, row: usize, what: &str, v: &[f64]) -> Result<Vec3> {
    lobes::batch::unit_direction([v[0], v[1], v[2]])
        .map_err(|e| anyhow::anyhow!("{name}: row {row}: {what} = {v:?} {e}"))
}

/// Parses "x,y,z".
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == 3 => Ok([v[0], v[1], v[2]]),
        Ok(v) => Err(format!("expected three numbers x,y,z, found {}", v.len())),
        Err(e) => Err(format!("expected three numbers x,y,z: {e}")),
    }
}

/// Writes an N x `cols` table of f64 (row-major) to `.npy` or `.csv`, atomically.
pub fn write_table(path: &Path, cols: usize, header: &[&str], data: &[f64]) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let n = data.len() / cols;
    match ext {
        "npy" => lobes::io::write_atomic(path, |w| {
            let mut npy =
                npyz::WriteOptions::new().default_dtype().shape(&[n as u64, cols as u64]).writer(w).begin_nd()?;
            npy.extend(data.iter().copied())?;
            npy.finish()
        })?,
        "csv" => lobes::io::write_atomic(path, |w| {
            use std::io::Write;
            writeln!(w, "{}", header.join(","))?;
            for row in data.chunks(cols) {
                let cells: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
                writeln!(w, "{}", cells.join(","))?;
            }
            Ok(())
        })?,
        _ => bail!("{}: output must be a .npy or .csv file", path.display()),
    }
    Ok(())
}
