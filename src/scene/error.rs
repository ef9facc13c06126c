//! The one error type for everything a user hands us (scene files, OBJ models, images): it names
//! the file, the place in it and the field, so a message alone is enough to fix the input (S23).

use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file at fault (or `<embedded default>/...` for embedded assets).
    pub file: PathBuf,
    /// 1-based line and column, where the format has them.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// The field or element at fault, e.g. `lights[1].attenuation` or `f` (an OBJ face).
    pub field: Option<String>,
    pub message: String,
}

impl InputError {
    pub fn new(file: impl AsRef<Path>, message: impl Into<String>) -> Self {
        Self { file: file.as_ref().to_path_buf(), line: None, column: None, field: None, message: message.into() }
    }

    pub fn at(mut self, line: usize, column: usize) -> Self {
        self.line = Some(line);
        self.column = Some(column);
        self
    }

    pub fn field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }
}

impl fmt::Display for InputError {
    /// `file:line:column: field `name`: message`, leaving out the parts that are unknown.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for InputError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_place_and_field() {
        let e = InputError::new("scenes/a.toml", "must be > 0").at(3, 7).field("lights[0].attenuation");
        assert_eq!(e.to_string(), "scenes/a.toml:3:7: field `lights[0].attenuation`: must be > 0");
        assert_eq!(InputError::new("x.png", "corrupt").to_string(), "x.png: corrupt");
    }
}
