//! Atomic output: every file lobes writes goes to a temporary file beside its destination and is
//! renamed into place once complete, so an interrupted run never leaves a truncated result.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The temporary name used while `path` is being written (same folder, so the rename is atomic).
pub fn temp_path(path: &Path) -> PathBuf {
    temp_path_of(path, std::process::id())
}

/// The temporary name process `pid` writes `path` under: `.NAME.PID.tmp` beside it, so that two
/// processes writing one destination never share a temporary file. A process killed while
/// writing (SIGKILL, power loss) leaves its temporary file there, and the destination as it was.
pub fn temp_path_of(path: &Path, pid: u32) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{pid}.tmp"))
}

/// Writes through `write` into a temporary file, then renames it to `path`. On any error the
/// temporary file is removed and the destination is untouched. Errors name the path.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut io::BufWriter<fs::File>) -> io::Result<()>) -> io::Result<()> {
    let tmp = temp_path(path);
    let named = |e: io::Error, what: &str| io::Error::new(e.kind(), format!("{what} {}: {e}", path.display()));
    let result = (|| {
        let mut w = io::BufWriter::new(fs::File::create(&tmp).map_err(|e| named(e, "cannot create"))?);
        write(&mut w).map_err(|e| named(e, "cannot write"))?;
        w.flush().map_err(|e| named(e, "cannot write"))?;
        w.into_inner()
            .map_err(|e| named(e.into_error(), "cannot write"))?
            .sync_all()
            .map_err(|e| named(e, "cannot write"))?;
        fs::rename(&tmp, path).map_err(|e| named(e, "cannot rename the finished file onto"))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// [`write_atomic`] for a byte buffer.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Runs an image decoder call, turning its error, or a panic inside it, into a message: decoders
/// of untrusted files are not all panic-free.
pub fn guarded<T>(f: impl FnOnce() -> image::ImageResult<T>) -> Result<T, String> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown cause".into());
            Err(format!("the decoder failed: {what}"))
        }
    }
}

/// The most an OpenEXR block may expand when decompressed: deflate (ZIP) reaches about 1032 to 1,
/// the most of any EXR compression; RLE, PIZ, PXR24 and B44 reach less.
const EXR_MAX_EXPANSION: usize = 1032;

/// Refuses an OpenEXR file whose headers describe blocks larger than the file could hold, before
/// the decoder sees it. The `exr` crate (1.74) reserves each block's buffer from the size the
/// block claims, up to the largest block the header allows: a 588-byte file declaring tiles of
/// 2^31 bytes made it reserve gigabytes (found by fuzzing). A real file's largest block,
/// decompressed, is at most [`EXR_MAX_EXPANSION`] times the file's size; the 16 MiB beside that
/// admits small files with tiles larger than the image, which pad to the full tile.
pub fn check_exr_blocks(bytes: &[u8]) -> Result<(), String> {
    // The header is read unvalidated (the decoder validates it after this), so its sizes can be
    // anything: their product is taken in u128, and a panic in the reader is the file's error.
    let meta = std::panic::catch_unwind(|| exr::meta::MetaData::read_from_buffered(bytes, false))
        .map_err(|_| "cannot read the OpenEXR header: the reader failed".to_string())?
        .map_err(|e| format!("cannot read the OpenEXR header: {e}"))?;
    let limit = bytes.len().saturating_mul(EXR_MAX_EXPANSION).saturating_add(16 << 20);
    for (i, header) in meta.headers.iter().enumerate() {
        let pixels = match header.blocks {
            exr::meta::BlockDescription::Tiles(t) => t.tile_size.0 as u128 * t.tile_size.1 as u128,
            exr::meta::BlockDescription::ScanLines => {
                header.compression.scan_lines_per_block() as u128 * header.layer_size.0 as u128
            }
        };
        let block = pixels * header.channels.bytes_per_pixel as u128;
        if block > limit as u128 {
            return Err(format!(
                "OpenEXR header {i} describes blocks of up to {block} bytes, which a file of {} bytes cannot \
                 hold (allowed up to {limit} bytes: {EXR_MAX_EXPANSION} times the file size plus 16 MiB)",
                bytes.len()
            ));
        }
    }
    Ok(())
}

/// Decodes `bytes`, an image in `format` whose header said it is `w` x `h`, with the decoder
/// limited to `max_w` x `max_h` and `max_alloc` bytes (so a lying header cannot make it allocate
/// more), through [`guarded`]; an image of another size than the header's is an error too. An
/// OpenEXR file's blocks are checked against its size first ([`check_exr_blocks`]), which the
/// allocation limit does not cover.
pub fn decode_checked(
    bytes: &[u8],
    format: image::ImageFormat,
    (w, h): (u32, u32),
    (max_w, max_h): (u32, u32),
    max_alloc: u64,
) -> Result<image::DynamicImage, String> {
    if format == image::ImageFormat::OpenExr {
        check_exr_blocks(bytes)?;
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max_w);
    limits.max_image_height = Some(max_h);
    limits.max_alloc = Some(max_alloc);
    reader.limits(limits);
    let img = guarded(|| reader.decode())?;
    if (img.width(), img.height()) != (w, h) {
        return Err(format!(
            "the header says {w} x {h} texels but the decoder produced {} x {}",
            img.width(),
            img.height()
        ));
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_atomically() {
        let dir = std::env::temp_dir().join(format!("lobes-io-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("out.txt");
        write_bytes_atomic(&p, b"first").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first");
        // A failing writer leaves the old file and no temporary behind.
        let err = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("interrupted"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("out.txt"), "{err}");
        assert_eq!(fs::read(&p).unwrap(), b"first");
        assert!(!temp_path(&p).exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_folder_is_an_error_naming_the_path() {
        let p = Path::new("/nonexistent-lobes-dir/x.npy");
        let err = write_bytes_atomic(p, b"x").unwrap_err();
        assert!(err.to_string().contains("/nonexistent-lobes-dir/x.npy"), "{err}");
    }
}
