//! Mitsuba tensor files (`.bsdf` of the RGL material database): a list of named, typed, shaped
//! arrays.
//!
//! Format (as read by Mitsuba's `TensorFile` and the database's reference loader, `powitacq_rgb.inl`
//! in rgl-epfl/brdf-loader; Dupuy & Jakob 2018), all little-endian: the 12-byte magic
//! `tensor_file\0`, a version (two bytes, 1 and 0), a `u32` field count, then per field a `u16`
//! name length, the name, a `u16` rank, a `u8` type code (1 `u8`, 2 `i8`, 3 `u16`, 4 `i16`, 5
//! `u32`, 6 `i32`, 7 `u64`, 8 `i64`, 9 `f16`, 10 `f32`, 11 `f64`), a `u64` offset of the data from
//! the start of the file, and `rank` `u64` extents. The data of each field lies at its offset.
//!
//! Written by hand: no crate reads this format, and it is small. Every size in the header is
//! checked against the file's length before anything is allocated, so a header that claims
//! gigabytes is an error, not an allocation.

use crate::params::MaterialError;

/// The magic bytes every tensor file starts with.
pub const MAGIC: &[u8; 12] = b"tensor_file\0";

/// A field's element type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F16,
    F32,
    F64,
}

impl Dtype {
    fn from_code(code: u8) -> Option<Dtype> {
        use Dtype::*;
        [U8, I8, U16, I16, U32, I32, U64, I64, F16, F32, F64].get(usize::from(code).checked_sub(1)?).copied()
    }

    /// The type code in the file.
    pub fn code(self) -> u8 {
        self as u8 + 1
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        use Dtype::*;
        match self {
            U8 | I8 => 1,
            U16 | I16 | F16 => 2,
            U32 | I32 | F32 => 4,
            U64 | I64 | F64 => 8,
        }
    }

    fn name(self) -> &'static str {
        use Dtype::*;
        match self {
            U8 => "uint8",
            I8 => "int8",
            U16 => "uint16",
            I16 => "int16",
            U32 => "uint32",
            I32 => "int32",
            U64 => "uint64",
            I64 => "int64",
            F16 => "float16",
            F32 => "float32",
            F64 => "float64",
        }
    }
}

/// One field: its type, its extents and where its bytes are.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
    /// Where the data starts in the file, and its length in bytes.
    pub offset: usize,
    pub len: usize,
}

/// A tensor file read into memory.
#[derive(Debug)]
pub struct TensorFile {
    origin: String,
    bytes: Vec<u8>,
    pub fields: Vec<Field>,
}

/// Reads little-endian numbers from the header, with errors that say what was being read.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    origin: &'a str,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8], MaterialError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| MaterialError {
            origin: self.origin.into(),
            field: String::new(),
            message: format!("truncated tensor file: it ends at byte {} while reading {what}", self.bytes.len()),
        })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u16(&mut self, what: &str) -> Result<u16, MaterialError> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().expect("two bytes")))
    }

    fn u32(&mut self, what: &str) -> Result<u32, MaterialError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("four bytes")))
    }

    fn u64(&mut self, what: &str) -> Result<u64, MaterialError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("eight bytes")))
    }
}

impl TensorFile {
    /// Parses a tensor file held in `bytes`; `origin` names it in errors.
    pub fn parse(bytes: Vec<u8>, origin: &str) -> Result<TensorFile, MaterialError> {
        let err = |message: String| MaterialError { origin: origin.into(), field: String::new(), message };
        let mut c = Cursor { bytes: &bytes, pos: 0, origin };
        let magic = c.take(MAGIC.len(), "the magic bytes")?;
        if magic != MAGIC {
            return Err(err(format!(
                "not a tensor file: it starts with {:?}, expected \"tensor_file\\0\"",
                String::from_utf8_lossy(magic)
            )));
        }
        let version = c.take(2, "the version")?;
        if version != [1, 0] {
            return Err(err(format!("tensor file version {}.{}; only 1.0 is known", version[0], version[1])));
        }
        let count = c.u32("the field count")? as usize;
        // Each field's header takes at least 13 bytes: a count beyond what the file can hold is
        // corrupt, and checking it first bounds the list below.
        if count > bytes.len() / 13 {
            return Err(err(format!("the header claims {count} fields, more than a {}-byte file holds", bytes.len())));
        }
        let mut fields: Vec<Field> = Vec::with_capacity(count);
        for k in 0..count {
            let what = format!("field {k}'s header");
            let name_len = c.u16(&what)? as usize;
            let name = String::from_utf8_lossy(c.take(name_len, &what)?).into_owned();
            let field_err = |message: String| MaterialError { origin: origin.into(), field: name.clone(), message };
            let rank = c.u16(&what)? as usize;
            let code = c.take(1, &what)?[0];
            let dtype = Dtype::from_code(code).ok_or_else(|| field_err(format!("unknown type code {code}")))?;
            let offset = c.u64(&what)?;
            let mut shape = Vec::with_capacity(rank.min(16));
            let mut elements: u64 = 1;
            for _ in 0..rank {
                let extent = c.u64(&what)?;
                elements = elements.saturating_mul(extent);
                shape.push(usize::try_from(extent).unwrap_or(usize::MAX));
            }
            let len = elements.saturating_mul(dtype.size() as u64);
            let end = offset.saturating_add(len);
            if end > bytes.len() as u64 {
                return Err(field_err(format!(
                    "shape {shape:?} of {} at byte {offset} needs {len} bytes, past the end of the {}-byte file \
                     (truncated or corrupt)",
                    dtype.name(),
                    bytes.len()
                )));
            }
            if fields.iter().any(|f| f.name == name) {
                return Err(field_err("appears twice".into()));
            }
            fields.push(Field { name, dtype, shape, offset: offset as usize, len: len as usize });
        }
        Ok(TensorFile { origin: origin.into(), bytes, fields })
    }

    /// Where the file came from (as given to [`TensorFile::parse`]).
    pub fn origin(&self) -> &str {
        &self.origin
    }

    fn err(&self, field: &str, message: String) -> MaterialError {
        MaterialError { origin: self.origin.clone(), field: field.into(), message }
    }

    /// The field called `name`, of type `dtype` and rank `rank`.
    pub fn field(&self, name: &str, dtype: Dtype, rank: usize) -> Result<&Field, MaterialError> {
        let f = self.fields.iter().find(|f| f.name == name).ok_or_else(|| {
            let names: Vec<&str> = self.fields.iter().map(|f| f.name.as_str()).collect();
            self.err(name, format!("missing from the file (its fields: {})", names.join(", ")))
        })?;
        if f.dtype != dtype || f.shape.len() != rank {
            return Err(self.err(
                name,
                format!("is {} of shape {:?}; expected {} of rank {rank}", f.dtype.name(), f.shape, dtype.name()),
            ));
        }
        Ok(f)
    }

    /// Whether the file has a field called `name`.
    pub fn has(&self, name: &str) -> bool {
        self.fields.iter().any(|f| f.name == name)
    }

    /// The bytes of a field.
    pub fn bytes(&self, f: &Field) -> &[u8] {
        &self.bytes[f.offset..f.offset + f.len]
    }

    /// A `float32` field's values with its shape, each finite (and non-negative when
    /// `non_negative`), else an error naming the field and the first bad element.
    pub fn f32s(&self, name: &str, rank: usize, non_negative: bool) -> Result<(Vec<usize>, Vec<f32>), MaterialError> {
        let f = self.field(name, Dtype::F32, rank)?;
        let values: Vec<f32> =
            self.bytes(f).chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().expect("four bytes"))).collect();
        if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| !x.is_finite() || (non_negative && **x < 0.0)) {
            let allowed = if non_negative { "finite, non-negative values" } else { "finite values" };
            return Err(self.err(name, format!("element {i} is {x}; allowed {allowed}")));
        }
        Ok((f.shape.clone(), values))
    }
}

/// Encodes fields as a tensor file (version 1.0), each as (name, type, shape, little-endian
/// bytes): for tests and tools that write small synthetic materials.
pub fn encode(fields: &[(&str, Dtype, &[usize], &[u8])]) -> Vec<u8> {
    let header_len: usize =
        MAGIC.len() + 2 + 4 + fields.iter().map(|(n, _, s, _)| 2 + n.len() + 2 + 1 + 8 + 8 * s.len()).sum::<usize>();
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(fields.len() as u32).to_le_bytes());
    let mut offset = header_len;
    for (name, dtype, shape, data) in fields {
        out.extend_from_slice(&(name.len() as u16).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&(shape.len() as u16).to_le_bytes());
        out.push(dtype.code());
        out.extend_from_slice(&(offset as u64).to_le_bytes());
        for &e in *shape {
            out.extend_from_slice(&(e as u64).to_le_bytes());
        }
        offset += data.len();
    }
    for (_, _, _, data) in fields {
        out.extend_from_slice(data);
    }
    out
}

/// `f32` values as little-endian bytes, for [`encode`].
pub fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|x| x.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_file() -> Vec<u8> {
        encode(&[("description", Dtype::U8, &[5], b"hello"), ("theta_i", Dtype::F32, &[2], &f32_bytes(&[0.0, 1.5]))])
    }

    #[test]
    fn round_trip() {
        let t = TensorFile::parse(sample_file(), "t.bsdf").unwrap();
        assert_eq!(t.fields.len(), 2);
        assert_eq!(t.bytes(t.field("description", Dtype::U8, 1).unwrap()), b"hello");
        assert_eq!(t.f32s("theta_i", 1, true).unwrap(), (vec![2], vec![0.0, 1.5]));
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let t = TensorFile::parse(sample_file(), "t.bsdf").unwrap();
        let e = t.field("theta_i", Dtype::F32, 2).unwrap_err().to_string();
        assert_eq!(e, "t.bsdf: field `theta_i`: is float32 of shape [2]; expected float32 of rank 2");
        let e = t.field("phi_i", Dtype::F32, 1).unwrap_err().to_string();
        assert!(e.contains("field `phi_i`: missing from the file (its fields: description, theta_i)"), "{e}");
        let mut bad = sample_file();
        bad[0] = b'x';
        let e = TensorFile::parse(bad, "t.bsdf").unwrap_err().to_string();
        assert!(e.starts_with("t.bsdf: not a tensor file"), "{e}");
        let whole = sample_file();
        for cut in [0, 5, 13, 17, 30, whole.len() - 1] {
            let e = TensorFile::parse(whole[..cut].to_vec(), "t.bsdf").unwrap_err().to_string();
            assert!(e.contains("truncated") || e.contains("past the end"), "cut at {cut}: {e}");
        }
        let nan = encode(&[("x", Dtype::F32, &[2], &f32_bytes(&[1.0, f32::NAN]))]);
        let e = TensorFile::parse(nan, "n.bsdf").unwrap().f32s("x", 1, false).unwrap_err().to_string();
        assert_eq!(e, "n.bsdf: field `x`: element 1 is NaN; allowed finite values");
    }

    #[test]
    fn a_header_that_claims_gigabytes_is_refused_before_allocating() {
        let mut b = encode(&[("x", Dtype::F64, &[4], &[0; 32])]);
        // The first extent sits after magic, version, count, name length, name, rank, type, offset.
        let at = 12 + 2 + 4 + 2 + 1 + 2 + 1 + 8;
        b[at..at + 8].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let e = TensorFile::parse(b, "big.bsdf").unwrap_err().to_string();
        assert!(e.contains("field `x`") && e.contains("past the end"), "{e}");
        let mut b = encode(&[]);
        b[14..18].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = TensorFile::parse(b, "many.bsdf").unwrap_err().to_string();
        assert!(e.contains("claims 4294967295 fields"), "{e}");
    }
}
