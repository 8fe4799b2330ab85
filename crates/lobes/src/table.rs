//! Tables of numbers from `.npy` (float32 or float64, C or Fortran order) and `.csv` files: the
//! direction pairs of `lobes eval --dirs` and the samples files of measured materials.

use std::path::Path;

/// Reads an N x `cols` table of numbers (row-major) from `.npy` or `.csv`; errors name the file.
pub fn read_table(path: &Path, cols: usize) -> Result<Vec<f64>, String> {
    let name = path.display();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    match ext {
        "npy" => read_npy(&bytes, cols).map_err(|e| format!("{name}: not a valid N x {cols} .npy file: {e}")),
        "csv" => read_csv(&String::from_utf8_lossy(&bytes), cols)
            .map_err(|e| format!("{name}: not a valid {cols}-column CSV file: {e}")),
        _ => Err(format!("{name}: tables must be .npy or .csv files")),
    }
}

fn read_npy(bytes: &[u8], cols: usize) -> Result<Vec<f64>, String> {
    let npy = npyz::NpyFile::new(bytes).map_err(|e| e.to_string())?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != cols as u64 {
        return Err(format!("shape is {shape:?}, expected [N, {cols}]"));
    }
    let fortran = npy.order() == npyz::Order::Fortran;
    let data: Vec<f64> = match npy.try_data::<f64>() {
        Ok(r) => r.collect::<std::io::Result<Vec<f64>>>().map_err(|e| e.to_string())?,
        Err(npy) => match npy.try_data::<f32>() {
            Ok(r) => r.map(|x| x.map(f64::from)).collect::<std::io::Result<Vec<f64>>>().map_err(|e| e.to_string())?,
            Err(npy) => return Err(format!("dtype is {}, expected float32 or float64", npy.dtype().descr())),
        },
    };
    if fortran {
        let n = shape[0] as usize;
        return Ok((0..n * cols).map(|k| data[(k % cols) * n + k / cols]).collect());
    }
    Ok(data)
}

fn read_csv(text: &str, cols: usize) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    for (line_no, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        match parsed {
            Ok(v) if v.len() == cols => out.extend(v),
            Ok(v) => return Err(format!("line {}: {} columns, expected {cols}", line_no + 1, v.len())),
            // A first line of words is a header.
            Err(_) if out.is_empty() && line_no == 0 => continue,
            Err(e) => return Err(format!("line {}: {e} in {line:?}", line_no + 1)),
        }
    }
    Ok(out)
}
