//! Writing rendered images. STUB until the texture helper's branch lands.
use std::path::Path;

pub fn check_output_path(_path: &Path) -> anyhow::Result<()> {
    Ok(())
}

pub fn write_image(_path: &Path, _w: u32, _h: u32, _rgba: &[f32]) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
