//! Writes the default scene's smooth primitives as OBJ files under `assets/models/` (sphere,
//! cone, cylinder), through `primitives::build` and `mesh::write_obj`. The output is
//! deterministic, so regenerating leaves the committed files unchanged.
//!
//! Run: `cargo run --example gen_models` (optionally with an output folder as argument).

use std::path::PathBuf;

use ashlight::scene::mesh::write_obj;
use ashlight::scene::primitives::{Primitive, build};

fn main() -> anyhow::Result<()> {
    let dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/models")));
    std::fs::create_dir_all(&dir)?;
    for (file, primitive) in [
        ("sphere.obj", Primitive::Sphere { segments: 48, rings: 24 }),
        ("cone.obj", Primitive::Cone { segments: 48 }),
        ("cylinder.obj", Primitive::Cylinder { segments: 48 }),
    ] {
        let mesh = build(primitive);
        let path = dir.join(file);
        std::fs::write(&path, write_obj(&mesh))?;
        println!("{}: {} vertices, {} triangles", path.display(), mesh.positions.len(), mesh.indices.len() / 3);
    }
    Ok(())
}
