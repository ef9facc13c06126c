//! Scene files (TOML) to a validated `Scene`. STUB: owned by the scene-description helper.

use std::path::Path;

use super::{InputError, Scene};

/// Read, parse, validate a scene file and load every model and texture it names.
pub fn load_scene_file(path: &Path) -> Result<Scene, InputError> {
    Err(InputError::new(path, "scene loading not implemented yet"))
}

/// The embedded default scene (the seed report's scene with SPEC S4's values).
pub fn default_scene() -> Result<Scene, InputError> {
    Err(InputError::new("<embedded default>", "scene loading not implemented yet"))
}
