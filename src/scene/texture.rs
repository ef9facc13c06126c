//! Texture images (S6). STUB: owned by the texture helper.

#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// RGBA8, sRGB-encoded colour, level 0 first, each level half the size of the one before.
    pub levels: Vec<Vec<u8>>,
}

use std::path::Path;

use glam::{DVec2, DVec3};

use super::InputError;

/// Decode a PNG or JPEG. `file` is only used in error messages.
pub fn decode_texture(_bytes: &[u8], file: &Path) -> Result<TextureImage, InputError> {
    Err(InputError::new(file, "texture loading not implemented yet"))
}

/// Read and decode an image file from disk.
pub fn load_texture(path: &Path) -> Result<TextureImage, InputError> {
    let bytes =
        std::fs::read(path).map_err(|e| InputError::new(path, format!("cannot read: {e}")))?;
    decode_texture(&bytes, path)
}

impl TextureImage {
    /// Bilinear sample of level 0 in linear RGB, repeat wrapping, texel centres at (i + 0.5) / size:
    /// what the GPU's sampler returns at its base level. For the CPU reference.
    pub fn sample_linear(&self, _uv: DVec2) -> DVec3 {
        DVec3::ZERO
    }
}
