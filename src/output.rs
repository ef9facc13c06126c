//! Writing rendered images (S17): PNG (sRGB, 8 bit) and OpenEXR (linear float), chosen by the
//! file's extension, always atomically: the image is encoded in memory, written to a hidden
//! temporary file beside the target and renamed onto it, so a failed run never leaves a partial
//! or clobbered output (S23). Also reads those files back as linear RGBA for `compare` and tests.
//!
//! The sRGB transfer functions live in `crate::scene::texture`, shared with texture decoding.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{ExtendedColorType, ImageEncoder, ImageError, ImageFormat, ImageReader, Limits};

use crate::scene::texture::{linear_to_srgb_byte, srgb_to_linear};

/// Largest width or height `read_image_linear` accepts, so a hostile header cannot make it
/// allocate without bound.
pub const MAX_READ_SIZE: u32 = 16384;

/// Most pixels `read_image_linear` accepts: 8192² as RGBA f32 is 1 GiB.
const MAX_READ_PIXELS: u64 = 8192 * 8192;

/// The supported output formats, as the message for an unknown extension lists them.
const SUPPORTED: &str = ".png (sRGB, 8 bit) and .exr (linear float)";

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{}: unsupported image extension {ext:?}; supported: {SUPPORTED}", .path.display())]
    UnsupportedExtension { path: PathBuf, ext: String },
    #[error(
        "{}: pixel buffer holds {len} floats, but a {width}×{height} RGBA image needs {expected}",
        .path.display()
    )]
    BufferSize { path: PathBuf, width: u32, height: u32, len: usize, expected: u64 },
    #[error("{}: image size {width}×{height} is not allowed: {reason}", .path.display())]
    Size { path: PathBuf, width: u32, height: u32, reason: &'static str },
    #[error("{}: cannot encode {format}: {source}", .path.display())]
    Encode { path: PathBuf, format: &'static str, source: ImageError },
    #[error("{}: {format} images cannot be read back; supported: {SUPPORTED}", .path.display())]
    UnsupportedContent { path: PathBuf, format: String },
    #[error("{}: cannot decode image: {source}", .path.display())]
    Decode { path: PathBuf, source: ImageError },
    #[error("{}: {action}: {source}", .path.display())]
    Io { path: PathBuf, action: &'static str, source: std::io::Error },
}

/// What `write_image` produces, from the target's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// sRGB-encoded 8-bit RGB, or RGBA where some pixel is not opaque.
    Png,
    /// Linear 32-bit float RGBA.
    Exr,
}

impl OutputFormat {
    /// The format a path's extension asks for (case-insensitive), so callers can reject a bad
    /// output name before spending time rendering.
    pub fn from_path(path: &Path) -> Result<Self, OutputError> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        match ext.as_str() {
            "png" => Ok(Self::Png),
            "exr" => Ok(Self::Exr),
            _ => Err(OutputError::UnsupportedExtension { path: path.to_path_buf(), ext }),
        }
    }
}

/// Write linear RGBA pixels (row-major, top row first) to `path`, as PNG or EXR by extension.
/// PNG clamps to [0, 1] and writes NaN as 0 (callers check for NaN themselves, S20).
pub fn write_image(path: &Path, width: u32, height: u32, rgba_linear: &[f32]) -> Result<(), OutputError> {
    let format = OutputFormat::from_path(path)?;
    let bytes = encode_image(format, width, height, rgba_linear).map_err(|e| e.at(path))?;
    write_atomically(path, &bytes)
}

/// Encode linear RGBA pixels as a complete PNG or EXR file in memory. Errors name `<memory>`.
pub fn encode_image(
    format: OutputFormat,
    width: u32,
    height: u32,
    rgba_linear: &[f32],
) -> Result<Vec<u8>, OutputError> {
    check_buffer(width, height, rgba_linear)?;
    match format {
        OutputFormat::Png => encode_png_bytes(width, height, rgba_linear),
        OutputFormat::Exr => encode_exr_bytes(width, height, rgba_linear),
    }
}

/// PNG file bytes: sRGB-encoded 8 bit, RGB when every pixel is opaque, else RGBA (alpha linear).
pub fn encode_png_bytes(width: u32, height: u32, rgba_linear: &[f32]) -> Result<Vec<u8>, OutputError> {
    check_buffer(width, height, rgba_linear)?;
    let rgba8 = linear_to_srgb8(rgba_linear);
    let opaque = rgba8.chunks_exact(4).all(|p| p[3] == 255);
    let (pixels, colour) = if opaque {
        let rgb: Vec<u8> = rgba8.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        (rgb, ExtendedColorType::Rgb8)
    } else {
        (rgba8, ExtendedColorType::Rgba8)
    };
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&pixels, width, height, colour)
        .map_err(|source| OutputError::Encode { path: memory(), format: "PNG", source })?;
    Ok(out)
}

/// OpenEXR file bytes: linear float RGBA, values as given.
pub fn encode_exr_bytes(width: u32, height: u32, rgba_linear: &[f32]) -> Result<Vec<u8>, OutputError> {
    check_buffer(width, height, rgba_linear)?;
    let bytes: Vec<u8> = rgba_linear.iter().flat_map(|v| v.to_ne_bytes()).collect();
    let mut out = Cursor::new(Vec::new());
    image::codecs::openexr::OpenExrEncoder::new(&mut out)
        .write_image(&bytes, width, height, ExtendedColorType::Rgba32F)
        .map_err(|source| OutputError::Encode { path: memory(), format: "OpenEXR", source })?;
    Ok(out.into_inner())
}

/// Linear RGBA floats to sRGB-encoded RGBA8: colour through the sRGB curve, alpha linearly;
/// clamped to [0, 1], rounded to nearest, NaN as 0.
pub fn linear_to_srgb8(rgba_linear: &[f32]) -> Vec<u8> {
    rgba_linear
        .chunks_exact(4)
        .flat_map(|p| {
            let alpha = if p[3].is_nan() { 0 } else { (p[3].clamp(0.0, 1.0) * 255.0).round() as u8 };
            [linear_to_srgb_byte(p[0]), linear_to_srgb_byte(p[1]), linear_to_srgb_byte(p[2]), alpha]
        })
        .collect()
}

/// Read a PNG (decoding sRGB to linear; alpha as stored) or an OpenEXR file as linear RGBA f32,
/// returning width, height and the pixels row-major, top row first.
pub fn read_image_linear(path: &Path) -> Result<(u32, u32, Vec<f32>), OutputError> {
    let bytes = std::fs::read(path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        action: "cannot read",
        source,
    })?;
    let decode = |source| OutputError::Decode { path: path.to_path_buf(), source };
    let format = image::guess_format(&bytes).map_err(decode)?;
    if !matches!(format, ImageFormat::Png | ImageFormat::OpenExr) {
        return Err(OutputError::UnsupportedContent { path: path.to_path_buf(), format: format!("{format:?}") });
    }
    let reader = || {
        let mut reader = ImageReader::with_format(Cursor::new(bytes.as_slice()), format);
        let mut limits = Limits::default();
        limits.max_image_width = Some(MAX_READ_SIZE);
        limits.max_image_height = Some(MAX_READ_SIZE);
        limits.max_alloc = Some(MAX_READ_PIXELS * 16);
        reader.limits(limits);
        reader
    };
    // Header first: check the claimed size before any pixel buffer exists.
    let (width, height) = reader().into_dimensions().map_err(decode)?;
    if width == 0 || height == 0 {
        return Err(OutputError::Size { path: path.to_path_buf(), width, height, reason: "the image is empty" });
    }
    if u64::from(width) * u64::from(height) > MAX_READ_PIXELS {
        return Err(OutputError::Size {
            path: path.to_path_buf(),
            width,
            height,
            reason: "more than 8192×8192 pixels",
        });
    }
    let image = reader().decode().map_err(decode)?;
    let (width, height) = (image.width(), image.height());
    let pixels = match format {
        ImageFormat::Png => image
            .into_rgba8()
            .into_raw()
            .chunks_exact(4)
            .flat_map(|p| {
                [
                    srgb_to_linear(f32::from(p[0]) / 255.0),
                    srgb_to_linear(f32::from(p[1]) / 255.0),
                    srgb_to_linear(f32::from(p[2]) / 255.0),
                    f32::from(p[3]) / 255.0,
                ]
            })
            .collect(),
        _ => image.into_rgba32f().into_raw(),
    };
    Ok((width, height, pixels))
}

/// Write `bytes` to a hidden temporary file beside `path`, then rename it onto `path`. The
/// rename is atomic on one file system, so readers see the old file or the whole new one.
/// No fsync: a crash may lose the new image, but never leaves a torn one under the target name.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |action, source| OutputError::Io { path: path.to_path_buf(), action, source };
    let Some(name) = path.file_name() else {
        return Err(io("not a file name", std::io::Error::from(std::io::ErrorKind::InvalidInput)));
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let temp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = std::fs::write(&temp, bytes)
        .map_err(|e| io("cannot write temporary file", e))
        .and_then(|()| std::fs::rename(&temp, path).map_err(|e| io("cannot replace target", e)));
    if result.is_err() {
        // Best effort: the file may not exist (the create failed), and the original error is
        // the one worth reporting.
        let _ = std::fs::remove_file(&temp);
    }
    result
}

fn check_buffer(width: u32, height: u32, rgba_linear: &[f32]) -> Result<(), OutputError> {
    if width == 0 || height == 0 {
        return Err(OutputError::Size { path: memory(), width, height, reason: "the image is empty" });
    }
    let expected = u64::from(width) * u64::from(height) * 4;
    if rgba_linear.len() as u64 != expected {
        return Err(OutputError::BufferSize { path: memory(), width, height, len: rgba_linear.len(), expected });
    }
    Ok(())
}

fn memory() -> PathBuf {
    PathBuf::from("<memory>")
}

impl OutputError {
    /// Re-attribute an in-memory encoding error to the file being written.
    fn at(mut self, target: &Path) -> Self {
        match &mut self {
            Self::UnsupportedExtension { path, .. }
            | Self::UnsupportedContent { path, .. }
            | Self::BufferSize { path, .. }
            | Self::Size { path, .. }
            | Self::Encode { path, .. }
            | Self::Decode { path, .. }
            | Self::Io { path, .. } => *path = target.to_path_buf(),
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh empty directory under the system temp dir, unique to this test.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ashlight-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    /// A 7×5 gradient covering [0, 1] in every channel, with one out-of-range and one NaN value.
    fn gradient(alpha: bool) -> Vec<f32> {
        let mut px: Vec<f32> = (0..7 * 5)
            .flat_map(|i| {
                let t = i as f32 / 34.0;
                [t, 1.0 - t, (t * 3.0).fract(), if alpha { t } else { 1.0 }]
            })
            .collect();
        px[0] = 3.0;
        px[1] = -0.5;
        px[6] = f32::NAN;
        px
    }

    #[test]
    fn png_round_trips_within_half_a_step() {
        // Failing means PNG output is not sRGB-encoded once (e.g. written linear, or encoded
        // twice), or read_image_linear does not decode it back.
        let dir = scratch("png");
        for alpha in [false, true] {
            let path = dir.join(format!("a{alpha}.png"));
            let px = gradient(alpha);
            write_image(&path, 7, 5, &px).unwrap();
            let (w, h, back) = read_image_linear(&path).unwrap();
            assert_eq!((w, h, back.len()), (7, 5, px.len()));
            for (i, (&want, &got)) in px.iter().zip(&back).enumerate() {
                let want = if want.is_nan() { 0.0 } else { want.clamp(0.0, 1.0) };
                if i % 4 == 3 {
                    assert!((want - got).abs() <= 0.5 / 255.0 + 1e-6, "alpha {i}");
                } else {
                    let (want, got) =
                        (crate::scene::texture::linear_to_srgb(want), crate::scene::texture::linear_to_srgb(got));
                    assert!((want - got).abs() <= 0.5 / 255.0 + 1e-6, "channel {i}");
                }
            }
        }
        assert_eq!(entries(&dir), ["afalse.png", "atrue.png"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn opaque_png_is_rgb_and_translucent_png_is_rgba() {
        // Failing means opaque renders carry a useless alpha channel, or transparency is lost.
        let decoded = |px: &[f32]| {
            let bytes = encode_png_bytes(7, 5, px).unwrap();
            image::load_from_memory(&bytes).unwrap().color()
        };
        assert_eq!(decoded(&gradient(false)), image::ColorType::Rgb8);
        assert_eq!(decoded(&gradient(true)), image::ColorType::Rgba8);
    }

    #[test]
    fn exr_round_trips_exactly() {
        // Failing means EXR output loses precision (e.g. written as half or clamped) or is not linear.
        let dir = scratch("exr");
        let path = dir.join("a.EXR");
        let mut px = gradient(true);
        px[6] = 12.5;
        px[9] = 1e-8;
        write_image(&path, 7, 5, &px).unwrap();
        let (w, h, back) = read_image_linear(&path).unwrap();
        assert_eq!((w, h), (7, 5));
        assert_eq!(back, px);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn unknown_extension_fails_and_writes_nothing() {
        // Failing means a typo in an output name silently writes some other format, or leaves a file.
        let dir = scratch("ext");
        for name in ["out.jpg", "out"] {
            let e = write_image(&dir.join(name), 7, 5, &gradient(false)).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(name) && msg.contains(".png") && msg.contains(".exr"), "{msg}");
        }
        assert!(entries(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn missing_directory_fails_without_leftovers() {
        // Failing means the error hides the path, or a temporary file is left somewhere.
        let dir = scratch("nodir");
        let path = dir.join("missing").join("out.png");
        let e = write_image(&path, 7, 5, &gradient(false)).unwrap_err();
        assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
        assert!(entries(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn failed_write_keeps_the_existing_target() {
        // Failing means a failed render destroys the previous good image (S23).
        let dir = scratch("keep");
        let path = dir.join("out.png");
        std::fs::write(&path, b"previous image").unwrap();
        // A wrong buffer size fails before any file is touched.
        let e = write_image(&path, 7, 5, &[0.0; 12]).unwrap_err();
        assert!(matches!(e, OutputError::BufferSize { .. }), "{e}");
        assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
        // An I/O failure mid-write: the temporary name is taken by a directory.
        let blocker = dir.join(format!(".out.png.tmp-{}", std::process::id()));
        std::fs::create_dir(&blocker).unwrap();
        let e = write_image(&path, 7, 5, &gradient(false)).unwrap_err();
        assert!(matches!(e, OutputError::Io { .. }), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"previous image");
        std::fs::remove_dir(&blocker).unwrap();
        // The rename fails when the target is a directory; the temporary file must go.
        let target_dir = dir.join("sub.exr");
        std::fs::create_dir(&target_dir).unwrap();
        assert!(write_image(&target_dir, 7, 5, &gradient(false)).is_err());
        assert_eq!(entries(&dir), ["out.png", "sub.exr"]);
        // And a successful write replaces the target whole.
        write_image(&path, 7, 5, &gradient(false)).unwrap();
        assert_eq!(read_image_linear(&path).unwrap().0, 7);
        assert_eq!(entries(&dir), ["out.png", "sub.exr"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn zero_size_is_rejected() {
        // Failing means an empty image reaches the encoder (which may panic or write junk).
        assert!(matches!(encode_image(OutputFormat::Png, 0, 5, &[]), Err(OutputError::Size { .. })));
    }

    #[test]
    fn reading_bad_files_names_them() {
        // Failing means compare panics or gives an anonymous error on a corrupt input.
        let dir = scratch("bad");
        let path = dir.join("bad.png");
        let good = encode_png_bytes(7, 5, &gradient(false)).unwrap();
        std::fs::write(&path, &good[..good.len() / 2]).unwrap();
        let e = read_image_linear(&path).unwrap_err();
        assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
        std::fs::write(&path, b"definitely not an image").unwrap();
        assert!(read_image_linear(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
