//! Texture images (S6): decoding PNG and JPEG files into sRGB-encoded RGBA8 with a full mip
//! chain, the sRGB transfer functions every part of ashlight shares, and the CPU reference's
//! bilinear sampler (which must match what a Vulkan `R8G8B8A8_SRGB` sampler returns at level 0).
//!
//! Hostile files: the size a header claims is checked before anything is decoded, so a file that
//! says it is 100000×100000 is rejected without allocating; the decoder also runs under
//! `image::Limits` as a second guard. Every failure is an `InputError` naming the file.

#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// RGBA8, sRGB-encoded colour, level 0 first, each level half the size of the one before.
    pub levels: Vec<Vec<u8>>,
}

use std::io::Cursor;
use std::path::Path;

use glam::{DVec2, DVec3};
use image::{ImageError, ImageFormat, ImageReader, Limits};

use super::InputError;

/// Largest accepted width and height (S23). 8192² RGBA8 plus its mips is about 358 MB.
pub const MAX_TEXTURE_SIZE: u32 = 8192;

/// Decoder allocation cap: the largest accepted image as RGBA with 16-bit channels (what a
/// 16-bit PNG decodes to before conversion to 8 bit).
const MAX_DECODE_ALLOC: u64 = MAX_TEXTURE_SIZE as u64 * MAX_TEXTURE_SIZE as u64 * 8;

/// sRGB electro-optical transfer function (IEC 61966-2-1): encoded value in [0, 1] to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Inverse of [`srgb_to_linear`] (IEC 61966-2-1): linear value in [0, 1] to sRGB-encoded.
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// Linear value of every sRGB byte: mip filtering and sampling decode millions of texels, and a
/// table also guarantees both use bit-identical values.
fn srgb_byte_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

/// Encode a linear value as an sRGB byte: clamp to [0, 1], round to nearest; NaN becomes 0.
pub fn linear_to_srgb_byte(c: f32) -> u8 {
    // `max`/`min` return the non-NaN operand, so NaN must be caught first.
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    (linear_to_srgb(c) * 255.0).round() as u8
}

/// Decode a PNG or JPEG. `file` is only used in error messages.
pub fn decode_texture(bytes: &[u8], file: &Path) -> Result<TextureImage, InputError> {
    let format = image::guess_format(bytes).map_err(|_| {
        InputError::new(file, "unknown image format: not a PNG or JPEG file (textures must be PNG or JPEG)")
    })?;
    if !matches!(format, ImageFormat::Png | ImageFormat::Jpeg) {
        return Err(InputError::new(
            file,
            format!("{format:?} images are not supported as textures (use PNG or JPEG)"),
        ));
    }

    let (width, height) = header_dimensions(bytes, format, file)?;
    check_size(width, height, file)?;

    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIZE);
    limits.max_image_height = Some(MAX_TEXTURE_SIZE);
    limits.max_alloc = Some(MAX_DECODE_ALLOC);
    reader.limits(limits);
    let image = reader.decode().map_err(|e| decode_error(file, format, &e))?;

    let rgba = image.into_rgba8();
    let (width, height) = rgba.dimensions();
    check_size(width, height, file)?;
    let level0 = rgba.into_raw();
    if level0.len() as u64 != u64::from(width) * u64::from(height) * 4 {
        return Err(InputError::new(
            file,
            format!("decoder returned {} bytes for a {width}×{height} image", level0.len()),
        ));
    }

    let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(TextureImage { name, width, height, levels: mip_chain(level0, width, height) })
}

/// Read and decode an image file from disk.
pub fn load_texture(path: &Path) -> Result<TextureImage, InputError> {
    let bytes = std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    decode_texture(&bytes, path)
}

/// The size the file's header claims, read without decoding any pixel data.
///
/// PNG is parsed by hand: `image`'s PNG decoder reads on to the first data chunk before it
/// reports dimensions, so a bare header claiming a huge size would fail as "truncated" instead
/// of saying what is wrong with it. JPEG headers go through the decoder, which only parses markers.
fn header_dimensions(bytes: &[u8], format: ImageFormat, file: &Path) -> Result<(u32, u32), InputError> {
    match format {
        ImageFormat::Png => png_header_dimensions(bytes)
            .ok_or_else(|| InputError::new(file, "corrupt PNG: missing or truncated IHDR header")),
        _ => ImageReader::with_format(Cursor::new(bytes), format)
            .into_dimensions()
            .map_err(|e| decode_error(file, format, &e)),
    }
}

/// Width and height from a PNG's signature and leading IHDR chunk (PNG spec §5.2, §11.2.2).
fn png_header_dimensions(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    let be32 = |at: usize| -> Option<u32> {
        let b: [u8; 4] = bytes.get(at..at + 4)?.try_into().ok()?;
        Some(u32::from_be_bytes(b))
    };
    if bytes.get(..8)? != SIGNATURE || be32(8)? != 13 || bytes.get(12..16)? != b"IHDR" {
        return None;
    }
    Some((be32(16)?, be32(20)?))
}

fn check_size(width: u32, height: u32, file: &Path) -> Result<(), InputError> {
    if width == 0 || height == 0 || width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
        return Err(InputError::new(
            file,
            format!(
                "image is {width}×{height}; textures must be between 1×1 and \
                 {MAX_TEXTURE_SIZE}×{MAX_TEXTURE_SIZE}"
            ),
        ));
    }
    Ok(())
}

fn decode_error(file: &Path, format: ImageFormat, e: &ImageError) -> InputError {
    let what = match format {
        ImageFormat::Png => "PNG",
        ImageFormat::Jpeg => "JPEG",
        _ => "image",
    };
    let message = match e {
        ImageError::Decoding(_) => format!("corrupt or truncated {what} data: {e}"),
        // A reader over a byte slice only fails at its end.
        ImageError::IoError(_) => format!("truncated {what} data: {e}"),
        ImageError::Limits(_) => format!("{what} exceeds the decoder's memory limit: {e}"),
        ImageError::Unsupported(_) => format!("unsupported {what} variant: {e}"),
        _ => format!("cannot decode {what}: {e}"),
    };
    InputError::new(file, message)
}

/// Size of mip level `level` of a `width`×`height` image: each axis halves, never below 1.
pub fn mip_size(width: u32, height: u32, level: u32) -> (u32, u32) {
    let shrink = |s: u32| s.checked_shr(level).unwrap_or(0).max(1);
    (shrink(width), shrink(height))
}

/// Number of levels in a full chain down to 1×1.
pub fn mip_level_count(width: u32, height: u32) -> u32 {
    32 - width.max(height).max(1).leading_zeros()
}

/// The full mip chain from an RGBA8 sRGB level 0. Each level is a 2×2 box filter of the one
/// before, computed on linear colour (averaging sRGB bytes would darken every edge between
/// light and dark); alpha is already linear. On odd sizes the last row/column of the source is
/// dropped and a 1-texel axis is reused for both taps (coordinates clamp).
pub fn mip_chain(level0: Vec<u8>, width: u32, height: u32) -> Vec<Vec<u8>> {
    let lut = srgb_byte_table();
    let count = mip_level_count(width, height);
    let mut levels = Vec::with_capacity(count as usize);
    levels.push(level0);
    for level in 1..count {
        let (sw, sh) = mip_size(width, height, level - 1);
        let (dw, dh) = mip_size(width, height, level);
        let (sw, sh, dw, dh) = (sw as usize, sh as usize, dw as usize, dh as usize);
        let Some(src) = levels.last() else { break };
        if src.len() != sw * sh * 4 {
            break;
        }
        let mut dst = vec![0u8; dw * dh * 4];
        for (y, row) in dst.chunks_exact_mut(dw * 4).enumerate() {
            let ys = [(2 * y).min(sh - 1), (2 * y + 1).min(sh - 1)];
            for (x, out) in row.chunks_exact_mut(4).enumerate() {
                let xs = [(2 * x).min(sw - 1), (2 * x + 1).min(sw - 1)];
                let mut sum = [0f32; 4];
                for &sy in &ys {
                    for &sx in &xs {
                        let t = &src[(sy * sw + sx) * 4..][..4];
                        for c in 0..3 {
                            sum[c] += lut[usize::from(t[c])];
                        }
                        sum[3] += f32::from(t[3]) / 255.0;
                    }
                }
                for c in 0..3 {
                    out[c] = linear_to_srgb_byte(sum[c] * 0.25);
                }
                out[3] = (sum[3] * 0.25 * 255.0).round().clamp(0.0, 255.0) as u8;
            }
        }
        levels.push(dst);
    }
    levels
}

impl TextureImage {
    /// Bilinear sample of level 0 in linear RGB, repeat wrapping, texel centres at (i + 0.5) / size:
    /// what the GPU's sampler returns at its base level. For the CPU reference.
    ///
    /// v = 0 is the first (top) row of the image, as in Vulkan. Each texel is decoded from sRGB
    /// before interpolation, as an `_SRGB` format sampler does. Non-finite coordinates sample at 0.
    pub fn sample_linear(&self, uv: DVec2) -> DVec3 {
        self.sample_level(uv, 0)
    }
}

/// Sub-samples of a footprint filter at most along its shorter and its longer edge: past these
/// the sub-samples read a coarser level instead of more texels. The longer edge takes more, so
/// a footprint stretched along one axis (a surface seen at a grazing angle) is not blurred
/// across the other, as a GPU's anisotropic filtering keeps it.
const FOOTPRINT_SAMPLES: (f64, f64) = (8.0, 32.0);

/// Filtering over a footprint, for the CPU reference's camera samples.
impl TextureImage {
    /// The mean of the texture (linear RGB) over the parallelogram centred at `uv` with edge
    /// vectors `du` and `dv` (texture coordinates): what a camera pixel integrates, the box
    /// filter that a GPU's trilinear and anisotropic filtering approximate. Bilinear
    /// sub-samples on a regular grid over it, one per texel of each edge up to
    /// `FOOTPRINT_SAMPLES`; where their spacing is then wider than a texel, each reads the mip
    /// levels of that spacing (linear between the two nearest), so no texel is skipped. A
    /// footprint under a texel is one bilinear sample of level 0.
    pub fn sample_footprint(&self, uv: DVec2, du: DVec2, dv: DVec2) -> DVec3 {
        let size = DVec2::new(f64::from(self.width), f64::from(self.height));
        let (lu, lv) = ((du * size).length(), (dv * size).length());
        if !(lu.is_finite() && lv.is_finite()) || lu.max(lv) <= 1.0 {
            return self.sample_linear(uv);
        }
        let (short, long) = FOOTPRINT_SAMPLES;
        // The longer edge takes the long cap (u on a tie, so a square footprint has one).
        let cap = |l: f64, longer: bool| l.ceil().clamp(1.0, if longer { long } else { short });
        let (nu, nv) = (cap(lu, lu >= lv), cap(lv, lv > lu));
        let spacing = (lu / nu).max(lv / nv);
        let last = self.levels.len().saturating_sub(1) as f64;
        let level = spacing.log2().clamp(0.0, last);
        let (l0, frac) = (level.floor(), level - level.floor());
        let mut sum = DVec3::ZERO;
        for j in 0..nv as usize {
            for i in 0..nu as usize {
                let p = uv + du * ((i as f64 + 0.5) / nu - 0.5) + dv * ((j as f64 + 0.5) / nv - 0.5);
                let a = self.sample_level(p, l0 as usize);
                sum += if frac > 0.0 { a.lerp(self.sample_level(p, l0 as usize + 1), frac) } else { a };
            }
        }
        sum / (nu * nv)
    }

    /// Bilinear sample of mip level `level` (as `sample_linear` of level 0); black past the chain.
    fn sample_level(&self, uv: DVec2, level: usize) -> DVec3 {
        let (w, h) = mip_size(self.width, self.height, level as u32);
        let (w, h) = (w as usize, h as usize);
        let Some(texels) = self.levels.get(level).filter(|l| w > 0 && h > 0 && l.len() >= w * h * 4) else {
            return DVec3::ZERO;
        };
        let (x0, x1, fx) = wrap_axis(uv.x, w);
        let (y0, y1, fy) = wrap_axis(uv.y, h);
        let lut = srgb_byte_table();
        let texel = |x: usize, y: usize| {
            let t = &texels[(y * w + x) * 4..][..3];
            DVec3::new(
                f64::from(lut[usize::from(t[0])]),
                f64::from(lut[usize::from(t[1])]),
                f64::from(lut[usize::from(t[2])]),
            )
        };
        let top = texel(x0, y0) * (1.0 - fx) + texel(x1, y0) * fx;
        let bottom = texel(x0, y1) * (1.0 - fx) + texel(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Cut-out masks (alpha testing): one linear channel of a texture, the alpha where the image has
/// any texel that is not opaque, else the first channel (a grey `map_d` image has no alpha).
impl TextureImage {
    /// Whether some texel of level 0 has alpha below 255.
    pub fn has_alpha(&self) -> bool {
        self.levels.first().is_some_and(|l| l.chunks_exact(4).any(|t| t[3] < 255))
    }

    /// The RGBA channel a cut-out mask reads: 3 (alpha) or 0 (red, taken as stored, not decoded
    /// from sRGB: a mask is a coverage, not a colour).
    pub fn mask_channel(&self) -> usize {
        if self.has_alpha() { 3 } else { 0 }
    }

    /// The mask as one 8-bit linear channel (`R8_UNORM` texels) of level 0: a mask is read at
    /// its base level only (`shaders/include/cutout.glsl` says why), so it has no mip chain.
    pub fn mask_texels(&self) -> Vec<u8> {
        let c = self.mask_channel();
        self.levels.first().map_or_else(Vec::new, |l| l.chunks_exact(4).map(|t| t[c]).collect())
    }

    /// Bilinear sample of channel `c` (`mask_channel`, found once by the caller: it reads every
    /// texel) at level 0 in [0, 1], repeat wrapping: what the GPU's sampler returns from the
    /// `R8_UNORM` mask at its base level. For the CPU reference.
    pub fn sample_mask(&self, uv: DVec2, c: usize) -> f64 {
        let (w, h) = (self.width as usize, self.height as usize);
        let Some(level0) = self.levels.first().filter(|l| w > 0 && h > 0 && l.len() >= w * h * 4) else {
            return 1.0;
        };
        let c = c.min(3);
        let (x0, x1, fx) = wrap_axis(uv.x, w);
        let (y0, y1, fy) = wrap_axis(uv.y, h);
        let texel = |x: usize, y: usize| f64::from(level0[(y * w + x) * 4 + c]) / 255.0;
        let top = texel(x0, y0) * (1.0 - fx) + texel(x1, y0) * fx;
        let bottom = texel(x0, y1) * (1.0 - fx) + texel(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// The two texels bilinear filtering reads along one axis of `size` texels, and the weight of
/// the second, with repeat wrapping.
fn wrap_axis(t: f64, size: usize) -> (usize, usize, f64) {
    let t = if t.is_finite() { t - t.floor() } else { 0.0 };
    let x = t * size as f64 - 0.5;
    let base = x.floor();
    let frac = x - base;
    // `base` lies in [-1, size - 1], so these conversions cannot overflow.
    let i0 = (base as i64).rem_euclid(size as i64) as usize;
    let i1 = (base as i64 + 1).rem_euclid(size as i64) as usize;
    (i0, i1, frac)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `side`² texture whose texel (x, y) is white where `white(x, y)`, else black.
    fn pattern(side: u32, white: impl Fn(u32, u32) -> bool) -> TextureImage {
        let rgba: Vec<u8> = (0..side * side)
            .flat_map(|i| {
                let v = if white(i % side, i / side) { 255 } else { 0 };
                [v, v, v, 255]
            })
            .collect();
        TextureImage { name: "pattern".into(), width: side, height: side, levels: mip_chain(rgba, side, side) }
    }

    // If this fails, the reference's texture filter does not integrate the footprint: a checker
    // of one-texel squares seen over 16 × 16 texels must average to linear 0.5 (a base-level
    // sample reads 0 or 1), stripes along u over a footprint long in u and short in v average to
    // 0.5 while stripes along v keep their value (no blur across the short axis), and a footprint
    // under a texel is the bilinear sample itself.
    #[test]
    fn footprint_filter_averages_what_the_footprint_covers() {
        let side = 64u32;
        let texel = 1.0 / f64::from(side);
        let centre = DVec2::splat(20.5 * texel);
        let checker = pattern(side, |x, y| (x + y) % 2 == 0);
        let base = checker.sample_linear(centre);
        assert!(base.x == 0.0 || base.x == 1.0, "{base}");
        for k in [2.0, 5.0, 16.0, 40.0] {
            let m = checker.sample_footprint(centre, DVec2::new(k * texel, 0.0), DVec2::new(0.0, k * texel));
            assert!((m.x - 0.5).abs() < 0.06, "{k} texels: {m}");
        }
        let across_u = pattern(side, |x, _| x % 2 == 0);
        let along_u = pattern(side, |_, y| y % 2 == 0);
        let (du, dv) = (DVec2::new(24.0 * texel, 0.0), DVec2::new(0.0, 0.5 * texel));
        let m = across_u.sample_footprint(centre, du, dv);
        assert!((m.x - 0.5).abs() < 0.06, "stripes across the long axis: {m}");
        let m = along_u.sample_footprint(centre, du, dv);
        assert!((m.x - along_u.sample_linear(centre).x).abs() < 0.15, "stripes along the long axis: {m}");
        let small = checker.sample_footprint(centre, DVec2::new(0.5 * texel, 0.0), DVec2::new(0.0, 0.5 * texel));
        assert_eq!(small, base);
        assert_eq!(checker.sample_footprint(centre, DVec2::splat(f64::NAN), DVec2::ZERO), base);
    }

    fn png_bytes(width: u32, height: u32, rgba: &[u8]) -> Vec<u8> {
        use image::ImageEncoder;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(rgba, width, height, image::ExtendedColorType::Rgba8)
            .unwrap();
        out
    }

    fn crc32(data: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &b in data {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
            }
        }
        !crc
    }

    /// A PNG signature and a valid IHDR chunk (correct CRC) for an RGBA8 image of the given size,
    /// followed by IEND and no image data.
    fn png_header_only(width: u32, height: u32) -> Vec<u8> {
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&width.to_be_bytes());
        ihdr.extend_from_slice(&height.to_be_bytes());
        ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        out.extend_from_slice(&13u32.to_be_bytes());
        out.extend_from_slice(&ihdr);
        out.extend_from_slice(&crc32(&ihdr).to_be_bytes());
        out.extend_from_slice(&0u32.to_be_bytes());
        out.extend_from_slice(b"IEND");
        out.extend_from_slice(&crc32(b"IEND").to_be_bytes());
        out
    }

    fn texture_from(width: u32, height: u32, rgba: Vec<u8>) -> TextureImage {
        TextureImage { name: "t".into(), width, height, levels: mip_chain(rgba, width, height) }
    }

    #[test]
    fn crc32_matches_the_png_reference_value() {
        // If this failed, the crafted headers below would be rejected for a bad CRC rather than
        // for their size, and the size test would prove nothing.
        assert_eq!(crc32(b"IEND"), 0xae42_6082);
    }

    #[test]
    fn png_round_trips_exact_bytes() {
        // Failing means decoding altered texel bytes (e.g. a colour conversion or row flip).
        let rgba: Vec<u8> = (0..3 * 2 * 4).map(|i| (i * 11 % 256) as u8).collect();
        let tex = decode_texture(&png_bytes(3, 2, &rgba), Path::new("a.png")).unwrap();
        assert_eq!((tex.width, tex.height), (3, 2));
        assert_eq!(tex.levels[0], rgba);
        assert_eq!(tex.name, "a");
    }

    #[test]
    fn jpeg_decodes() {
        // Failing means JPEG support is missing or decodes to the wrong size or colours.
        use image::ImageEncoder;
        let rgb: Vec<u8> = [200u8, 100, 50].repeat(16 * 8);
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .write_image(&rgb, 16, 8, image::ExtendedColorType::Rgb8)
            .unwrap();
        let tex = decode_texture(&jpeg, Path::new("b.jpg")).unwrap();
        assert_eq!((tex.width, tex.height), (16, 8));
        assert_eq!(tex.levels.len(), 5);
        for t in tex.levels[0].chunks_exact(4) {
            for (got, want) in t.iter().zip([200u8, 100, 50, 255]) {
                assert!(got.abs_diff(want) <= 3, "texel {t:?}");
            }
        }
    }

    #[test]
    fn huge_header_is_rejected_naming_the_size() {
        // Failing means a hostile header reaches the decoder (which would try to allocate
        // 40 GB) or the message does not say what is wrong.
        let bytes = png_header_only(100_000, 100_000);
        let e = decode_texture(&bytes, Path::new("huge.png")).unwrap_err();
        assert_eq!(e.file, Path::new("huge.png"));
        assert!(e.message.contains("100000×100000"), "{e}");
        assert!(e.message.contains("8192×8192"), "{e}");
        let e = decode_texture(&png_header_only(8193, 1), Path::new("wide.png")).unwrap_err();
        assert!(e.message.contains("8193×1"), "{e}");
    }

    #[test]
    fn zero_size_header_is_rejected() {
        // Failing means an empty image would reach the GPU upload (a zero-extent image is invalid).
        let e = decode_texture(&png_header_only(0, 16), Path::new("z.png")).unwrap_err();
        assert!(e.message.contains("0×16"), "{e}");
    }

    #[test]
    fn truncated_and_random_data_give_input_errors() {
        // Failing means corrupt files panic or produce an error that does not name the file.
        let good = png_bytes(8, 8, &[7u8; 8 * 8 * 4]);
        for cut in [4, 20, 40, good.len() - 13] {
            let e = decode_texture(&good[..cut], Path::new("cut.png")).unwrap_err();
            assert_eq!(e.file, Path::new("cut.png"));
            assert!(e.to_string().starts_with("cut.png: "), "{e}");
        }
        let mut state = 0x1234_5678u32;
        let noise: Vec<u8> = (0..1000)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                state as u8
            })
            .collect();
        let e = decode_texture(&noise, Path::new("noise.bin")).unwrap_err();
        assert!(e.to_string().starts_with("noise.bin: unknown image format"), "{e}");
        // Valid signature, garbage after it: the decoder itself must fail gracefully.
        let mut fake = b"\x89PNG\r\n\x1a\n".to_vec();
        fake.extend_from_slice(&noise);
        let e = decode_texture(&fake, Path::new("fake.png")).unwrap_err();
        assert!(e.message.contains("PNG"), "{e}");
    }

    #[test]
    fn missing_file_names_the_path() {
        // Failing means an I/O error loses the path the user gave.
        let e = load_texture(Path::new("/nonexistent/dir/t.png")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/dir/t.png: cannot read"), "{e}");
    }

    #[test]
    fn mip_chain_sizes_for_5x3() {
        // Failing means the chain does not end at 1×1 or a level has the wrong byte count.
        let tex = texture_from(5, 3, vec![255; 5 * 3 * 4]);
        let sizes: Vec<_> = tex.levels.iter().map(Vec::len).collect();
        assert_eq!(sizes, vec![5 * 3 * 4, 2 * 4, 4]);
        assert_eq!(mip_size(5, 3, 1), (2, 1));
        assert_eq!(mip_size(5, 3, 2), (1, 1));
        assert_eq!(mip_level_count(5, 3), 3);
        assert_eq!(mip_level_count(1, 1), 1);
        assert_eq!(mip_level_count(8192, 1), 14);
        // A constant image stays constant through every level.
        assert!(tex.levels.iter().flatten().all(|&b| b == 255));
    }

    #[test]
    fn mip_filtering_is_in_linear_space() {
        // A black/white checkerboard averages to linear 0.5 = sRGB 188. Getting 128 would mean
        // the sRGB bytes were averaged directly, darkening every minified texture.
        let rgba: Vec<u8> = (0..16)
            .flat_map(|i| {
                let v = if (i % 4 + i / 4) % 2 == 0 { 255 } else { 0 };
                [v, v, v, if v == 255 { 255 } else { 0 }]
            })
            .collect();
        let tex = texture_from(4, 4, rgba);
        assert_eq!(tex.levels.len(), 3);
        for level in &tex.levels[1..] {
            for t in level.chunks_exact(4) {
                assert_eq!(t, [188, 188, 188, 128], "alpha is filtered linearly");
            }
        }
    }

    #[test]
    fn sample_at_centres_between_texels_and_across_the_wrap() {
        // Failing means the CPU reference samples textures differently from the GPU sampler
        // (wrong texel centre, interpolating sRGB instead of linear, or clamping not repeating).
        let rgba = vec![255, 0, 0, 255, 0, 0, 255, 255, 0, 255, 0, 255, 255, 255, 255, 255];
        let tex = texture_from(2, 2, rgba);
        let red = DVec3::X;
        let blue = DVec3::Z;
        assert_eq!(tex.sample_linear(DVec2::new(0.25, 0.25)), red);
        assert_eq!(tex.sample_linear(DVec2::new(0.75, 0.25)), blue);
        assert_eq!(tex.sample_linear(DVec2::new(0.25, 0.75)), DVec3::Y);
        assert_eq!(tex.sample_linear(DVec2::new(0.75, 0.75)), DVec3::ONE);
        assert_eq!(tex.sample_linear(DVec2::new(1.25, -0.75)), red);
        // Halfway between red and blue: the linear mean, 0.5 each (not sRGB 0.5 decoded).
        let mid = tex.sample_linear(DVec2::new(0.5, 0.25));
        assert!((mid - DVec3::new(0.5, 0.0, 0.5)).abs().max_element() < 1e-12, "{mid}");
        // u = 0 and u = 1 lie between the last and first columns.
        for u in [0.0, 1.0] {
            let edge = tex.sample_linear(DVec2::new(u, 0.25));
            assert!((edge - DVec3::new(0.5, 0.0, 0.5)).abs().max_element() < 1e-12, "{edge}");
        }
        // A grey texel (sRGB 128) interpolated with black gives half its linear value.
        let grey = texture_from(2, 1, vec![128, 128, 128, 255, 0, 0, 0, 255]);
        let half = grey.sample_linear(DVec2::new(0.5, 0.5)).x;
        assert!((half - 0.5 * f64::from(srgb_to_linear(128.0 / 255.0))).abs() < 1e-7);
        assert_eq!(tex.sample_linear(DVec2::new(f64::NAN, 0.25)), tex.sample_linear(DVec2::new(0.0, 0.25)));
    }

    #[test]
    fn generated_assets_decode() {
        // Failing means the committed textures (made by examples/gen_textures.rs) are missing,
        // the wrong size, or the greyscale mask does not expand to grey RGBA.
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures");
        let diffuse = load_texture(&dir.join("painted_diffuse.png")).unwrap();
        let mask = load_texture(&dir.join("specular_mask.png")).unwrap();
        for tex in [&diffuse, &mask] {
            assert_eq!((tex.width, tex.height, tex.levels.len()), (512, 512, 10));
            assert_eq!(tex.levels[9].len(), 4);
        }
        assert!(mask.levels[0].chunks_exact(4).all(|t| t[0] == t[1] && t[1] == t[2] && t[3] == 255));
        // The mask has both dark (matte) and bright (shiny) areas.
        assert!(mask.levels[0].chunks_exact(4).any(|t| t[0] < 40));
        assert!(mask.levels[0].chunks_exact(4).any(|t| t[0] > 220));
    }

    #[test]
    fn srgb_round_trips_all_bytes() {
        // Failing means the transfer functions are not inverse (or not the IEC piecewise
        // formulas), so textures or output pixels would shift.
        for b in 0..=255u8 {
            let linear = srgb_to_linear(f32::from(b) / 255.0);
            assert_eq!(linear_to_srgb_byte(linear), b);
        }
        assert!((srgb_to_linear(0.5) - 0.214_041_14).abs() < 1e-6);
        assert!((linear_to_srgb(0.5) - 0.735_356_9).abs() < 1e-6);
        assert_eq!(srgb_to_linear(0.04045), 0.04045 / 12.92);
        assert_eq!(linear_to_srgb_byte(f32::NAN), 0);
        assert_eq!(linear_to_srgb_byte(7.0), 255);
        assert_eq!(linear_to_srgb_byte(-1.0), 0);
    }
}
