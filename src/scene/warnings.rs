//! What loading noticed but did not refuse (S23's other half): a missing MTL library or texture,
//! a `usemtl` no library defines, MTL keys ashlight does not use, values clamped into range. A
//! warning has the shape of an error (`InputError`: file, line, column, field, message), so it
//! says where to look. Loaders collect them here; the CLI prints them through `log::warn!`, and
//! tests read them. Kinds that can repeat are reported once (`push_once`), and the list is
//! bounded, so a hostile file cannot make warnings cost more than the load.

use std::collections::HashSet;

use super::InputError;

/// Most warnings kept; later ones are only counted.
pub const MAX_WARNINGS: usize = 100;

#[derive(Clone, Debug, Default)]
pub struct Warnings {
    list: Vec<InputError>,
    seen: HashSet<String>,
    /// Warnings past `MAX_WARNINGS`, counted but not kept.
    dropped: usize,
}

impl Warnings {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn push(&mut self, warning: InputError) {
        if self.list.len() < MAX_WARNINGS {
            self.list.push(warning);
        } else {
            self.dropped += 1;
        }
    }

    /// Push `warning` unless one with the same `key` was pushed before.
    pub fn push_once(&mut self, key: impl Into<String>, warning: InputError) {
        if self.seen.insert(key.into()) {
            self.push(warning);
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &InputError> {
        self.list.iter()
    }

    pub fn len(&self) -> usize {
        self.list.len() + self.dropped
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every warning as its `file:line:column: field ...: message` line (for tests and messages).
    pub fn lines(&self) -> Vec<String> {
        let mut lines: Vec<String> = self.list.iter().map(ToString::to_string).collect();
        if self.dropped > 0 {
            lines.push(format!("and {} more warnings", self.dropped));
        }
        lines
    }

    /// Print every warning through `log::warn!` (stderr at the CLI's default level).
    pub fn log(&self) {
        for line in self.lines() {
            log::warn!("{line}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, a key reported once is reported again, or a flood of warnings grows
    // without bound.
    #[test]
    fn once_keys_and_the_bound() {
        let mut w = Warnings::new();
        w.push_once("a", InputError::new("x.mtl", "first"));
        w.push_once("a", InputError::new("x.mtl", "again"));
        assert_eq!(w.lines(), ["x.mtl: first"]);
        for i in 0..MAX_WARNINGS + 5 {
            w.push(InputError::new("y.mtl", format!("{i}")));
        }
        assert_eq!(w.len(), MAX_WARNINGS + 6);
        assert_eq!(w.iter().count(), MAX_WARNINGS);
        assert_eq!(w.lines().last().map(String::as_str), Some("and 6 more warnings"));
    }
}
