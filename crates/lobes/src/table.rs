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

/// Where the data of a `.npy` file starts: after the magic, the version, the header's length
/// (two bytes in version 1, four in versions 2 and 3) and the header. npyz (0.9) reserves the
/// header's declared length before reading it, so a short file declaring a 4 GB header made it
/// allocate 4 GB (found by fuzzing); the length is checked against the file first.
fn npy_data_start(bytes: &[u8]) -> Result<usize, String> {
    if !bytes.starts_with(b"\x93NUMPY") || bytes.len() < 10 {
        return Err("not a .npy file (it does not start with \\x93NUMPY and a version)".into());
    }
    let (len, at) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(format!("format version {v} is not one of 1, 2 and 3")),
    };
    if len > bytes.len() - at {
        return Err(format!("the header claims {len} bytes, but only {} follow", bytes.len() - at));
    }
    // npyz parses the header, a Python literal, with a backtracking parser whose time grows
    // exponentially with the depth of nested brackets: 93 of them took over 10 s (found by
    // fuzzing). A table's header is a dict holding a tuple, two deep; structured dtypes (which
    // are refused later anyway) nest a few more.
    let mut depth = 0usize;
    let mut deepest = 0;
    for &b in &bytes[at..at + len] {
        match b {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        deepest = deepest.max(depth);
    }
    if deepest > MAX_HEADER_DEPTH {
        return Err(format!("the header nests brackets {deepest} deep; allowed at most {MAX_HEADER_DEPTH}"));
    }
    Ok(at + len)
}

/// Deepest bracket nesting accepted in a `.npy` header (see [`npy_data_start`]).
const MAX_HEADER_DEPTH: usize = 8;

fn read_npy(bytes: &[u8], cols: usize) -> Result<Vec<f64>, String> {
    let data_bytes = bytes.len() - npy_data_start(bytes)?;
    let npy = npyz::NpyFile::new(bytes).map_err(|e| e.to_string())?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] != cols as u64 {
        return Err(format!("shape is {shape:?}, expected [N, {cols}]"));
    }
    // The values are read into a vector reserved from the shape: at 4 bytes each (float32, the
    // smaller of the two accepted types) they must fit in the file.
    if shape[0].saturating_mul(cols as u64).saturating_mul(4) > data_bytes as u64 {
        return Err(format!(
            "shape is {shape:?}, but the file holds only {data_bytes} bytes of data ({} values of float32 at most)",
            data_bytes / 4
        ));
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

#[cfg(test)]
mod tests {
    use super::read_npy;

    /// A version-1 `.npy` file of float32 with `shape` and `values`.
    fn npy(shape: &str, values: &[f32]) -> Vec<u8> {
        let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header.as_bytes());
        out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        out
    }

    #[test]
    fn a_small_table_reads() {
        assert_eq!(
            read_npy(&npy("(2, 3)", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]), 3).unwrap(),
            [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        );
    }

    /// Found by fuzzing: a version-3 header claiming 4 GB made npyz reserve 4 GB.
    #[test]
    fn a_header_longer_than_the_file_is_refused() {
        let mut bytes = b"\x93NUMPY\x03\x00".to_vec();
        bytes.extend(0xffff_ff61u32.to_le_bytes());
        bytes.extend(b"{'descr': '<f8', ");
        let e = read_npy(&bytes, 6).unwrap_err();
        assert!(e.contains("the header claims 4294967137 bytes, but only 17 follow"), "{e}");
    }

    /// Found by fuzzing: 93 nested brackets in the header took npyz's parser over 10 s.
    #[test]
    fn a_deeply_nested_header_is_refused() {
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        let header = format!("{}\n", "[".repeat(93));
        bytes.extend((header.len() as u16).to_le_bytes());
        bytes.extend(header.as_bytes());
        let e = read_npy(&bytes, 6).unwrap_err();
        assert!(e.contains("the header nests brackets 93 deep; allowed at most 8"), "{e}");
    }

    /// A shape of 10^12 rows in a file without data would have the values' vector reserved from it.
    #[test]
    fn a_shape_larger_than_the_data_is_refused() {
        let e = read_npy(&npy("(1000000000000, 6)", &[1.0; 6]), 6).unwrap_err();
        assert!(e.contains("the file holds only 24 bytes of data (6 values of float32 at most)"), "{e}");
    }
}
