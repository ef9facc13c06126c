//! The default scene and every file it names, compiled into the binary, so `ashlight` renders
//! something sensible when moved away from the repository. `EmbeddedFiles` serves those bytes
//! under the made-up root `<embedded default>`, which is also what messages name.

use std::io;
use std::path::Path;

use super::description::{FileSource, normalise_path};

/// The folder embedded files appear to live in.
pub const EMBEDDED_ROOT: &str = "<embedded default>";

/// How the embedded default scene is named in messages; its folder is where its relative paths
/// (`../models/sphere.obj`) start.
pub const DEFAULT_SCENE_SOURCE: &str = "<embedded default>/scenes/default.toml";

pub const DEFAULT_SCENE_TOML: &str = include_str!("../../assets/scenes/default.toml");

/// Paths relative to `assets/`, as the default scene reaches them from `scenes/`.
const DEFAULT_FILES: &[(&str, &[u8])] = &[
    ("scenes/default.toml", DEFAULT_SCENE_TOML.as_bytes()),
    ("models/sphere.obj", include_bytes!("../../assets/models/sphere.obj")),
    ("models/cone.obj", include_bytes!("../../assets/models/cone.obj")),
    ("models/cylinder.obj", include_bytes!("../../assets/models/cylinder.obj")),
    ("textures/painted_diffuse.png", include_bytes!("../../assets/textures/painted_diffuse.png")),
    ("textures/specular_mask.png", include_bytes!("../../assets/textures/specular_mask.png")),
];

/// A read-only set of in-memory files under one root folder.
#[derive(Clone, Copy, Debug)]
pub struct EmbeddedFiles {
    root: &'static str,
    files: &'static [(&'static str, &'static [u8])],
}

impl EmbeddedFiles {
    /// `files` are (path relative to `root`, contents).
    pub const fn new(root: &'static str, files: &'static [(&'static str, &'static [u8])]) -> Self {
        Self { root, files }
    }

    /// The default scene's files under `EMBEDDED_ROOT`.
    pub const fn default_assets() -> Self {
        Self::new(EMBEDDED_ROOT, DEFAULT_FILES)
    }

    /// (relative path, contents) of every file.
    pub fn files(&self) -> &'static [(&'static str, &'static [u8])] {
        self.files
    }
}

impl FileSource for EmbeddedFiles {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        let path = normalise_path(path);
        let found = path
            .strip_prefix(self.root)
            .ok()
            .and_then(|relative| self.files.iter().find(|(name, _)| Path::new(name) == relative));
        match found {
            Some((_, bytes)) => Ok(bytes.to_vec()),
            None => Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("not among the files embedded under `{}`", self.root),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scene reaches its models as `../models/x.obj` from `scenes/`: if lookup did
    /// not resolve `..` (or compared strings), the moved binary could not load its own scene.
    #[test]
    fn embedded_lookup_resolves_relative_paths() {
        let files = EmbeddedFiles::default_assets();
        let via_scene = Path::new(DEFAULT_SCENE_SOURCE).parent().map(|p| p.join("../models/sphere.obj"));
        assert!(via_scene.is_some_and(|p| files.read(&p).is_ok()));
        assert!(files.read(Path::new("<embedded default>/models/cone.obj")).is_ok());
        let missing = files.read(Path::new("<embedded default>/models/teapot.obj"));
        assert_eq!(missing.map_err(|e| e.kind()).err(), Some(io::ErrorKind::NotFound));
        // Files outside the root are not served even when the tail matches.
        assert!(files.read(Path::new("/elsewhere/models/sphere.obj")).is_err());
    }

    /// Every embedded file is listed once, so a typo in the table would show as a duplicate or
    /// a missing name here.
    #[test]
    fn default_table_lists_each_named_file() {
        let names: Vec<&str> = EmbeddedFiles::default_assets().files().iter().map(|(n, _)| *n).collect();
        for want in [
            "models/sphere.obj",
            "models/cone.obj",
            "models/cylinder.obj",
            "textures/painted_diffuse.png",
            "textures/specular_mask.png",
        ] {
            assert_eq!(names.iter().filter(|n| **n == want).count(), 1, "{want}");
        }
    }
}
