//! Turning a byte span of a scene file into what a person reads: a 1-based line and column, and
//! the dotted path of the key or value at that place (`lights[1].attenuation`). Used for every
//! scene error, whether serde or our own validation found it (S23).

use std::ops::Range;

use toml_edit::{ImDocument, Item, Table, Value};

/// Byte offsets of line starts, so many places can be located without rescanning the text.
pub(super) struct LineIndex<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    pub(super) fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.bytes().enumerate().filter(|&(_, b)| b == b'\n').map(|(i, _)| i + 1));
        Self { text, starts }
    }

    /// 1-based (line, column) of a byte offset; the column counts characters, not bytes, so it
    /// matches what an editor shows. Offsets past the end (or inside a character) are clamped.
    pub(super) fn line_column(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        // `starts[0] == 0`, so the partition point is at least 1.
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let start = self.starts.get(line - 1).copied().unwrap_or(0);
        let column =
            self.text.get(start..).unwrap_or("").char_indices().take_while(|&(i, _)| start + i < offset).count() + 1;
        (line, column)
    }
}

/// The dotted path of the narrowest key or value whose span holds `span`, or `None` where the
/// text does not parse (a syntax error has no field) or nothing holds it.
pub(super) fn field_at(text: &str, span: &Range<usize>) -> Option<String> {
    let doc = ImDocument::parse(text).ok()?;
    let mut best = Best { target: span.clone(), len: usize::MAX, path: None };
    walk_table(doc.as_table(), "", &mut best);
    best.path
}

struct Best {
    target: Range<usize>,
    len: usize,
    path: Option<String>,
}

impl Best {
    /// Later (deeper) candidates win ties: `[[lights]]` and `lights[0]` share a span.
    fn offer(&mut self, span: Option<Range<usize>>, path: &str) {
        if let Some(s) = span
            && s.start <= self.target.start
            && self.target.end <= s.end
            && s.end - s.start <= self.len
        {
            self.len = s.end - s.start;
            self.path = Some(path.to_owned());
        }
    }
}

fn child(parent: &str, key: &str) -> String {
    let bare = !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    let key = if bare { key.to_owned() } else { format!("{key:?}") };
    if parent.is_empty() { key } else { format!("{parent}.{key}") }
}

fn walk_table(table: &Table, path: &str, best: &mut Best) {
    for (name, item) in table.iter() {
        let here = child(path, name);
        if let Some(key) = table.key(name) {
            best.offer(key.span(), &here);
        }
        walk_item(item, &here, best);
    }
}

fn walk_item(item: &Item, path: &str, best: &mut Best) {
    best.offer(item.span(), path);
    match item {
        Item::None => {}
        Item::Value(v) => walk_value_children(v, path, best),
        Item::Table(t) => walk_table(t, path, best),
        Item::ArrayOfTables(a) => {
            for (i, t) in a.iter().enumerate() {
                let here = format!("{path}[{i}]");
                best.offer(t.span(), &here);
                walk_table(t, &here, best);
            }
        }
    }
}

fn walk_value_children(value: &Value, path: &str, best: &mut Best) {
    match value {
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                let here = format!("{path}[{i}]");
                best.offer(v.span(), &here);
                walk_value_children(v, &here, best);
            }
        }
        Value::InlineTable(t) => {
            for (name, v) in t.iter() {
                let here = child(path, name);
                if let Some(key) = t.key(name) {
                    best.offer(key.span(), &here);
                }
                best.offer(v.span(), &here);
                walk_value_children(v, &here, best);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lines and columns are 1-based and count characters: an off-by-one or a byte count would
    /// send users to the wrong place.
    #[test]
    fn line_and_column_are_one_based_characters() {
        let text = "a = 1\nbé = 2\n";
        let index = LineIndex::new(text);
        assert_eq!(index.line_column(0), (1, 1));
        assert_eq!(index.line_column(4), (1, 5));
        assert_eq!(index.line_column(6), (2, 1));
        // `=` is byte 4 of line 2 but its 4th character, since `é` takes two bytes.
        assert_eq!(index.line_column(6 + 4), (2, 4));
        assert_eq!(index.line_column(10_000), (3, 1));
    }

    /// The narrowest holder names the field: a wrong pick would blame `lights` for an error in
    /// one coefficient, or miss keys written with dots.
    #[test]
    fn field_names_the_narrowest_key_or_value() {
        let text = "camera.fov = 1\n[[lights]]\ntype = 'point'\n[[lights]]\nattenuation = [1, 2, 3]\n\"odd key\" = 1\n";
        let at = |needle: &str| {
            let start = text.find(needle).unwrap_or(0);
            field_at(text, &(start..start + needle.len()))
        };
        assert_eq!(at("fov").as_deref(), Some("camera.fov"));
        assert_eq!(at("'point'").as_deref(), Some("lights[0].type"));
        assert_eq!(at("[1, 2, 3]").as_deref(), Some("lights[1].attenuation"));
        assert_eq!(at("3").as_deref(), Some("lights[1].attenuation[2]"));
        assert_eq!(at("\"odd key\"").as_deref(), Some("lights[1].\"odd key\""));
        assert_eq!(field_at("[camera\n", &(0..1)), None);
    }
}
