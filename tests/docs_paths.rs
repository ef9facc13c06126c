//! The documentation names files that exist. A newcomer follows docs/ARCHITECTURE.md to a file:
//! if a refactor moved it, this fails, naming the document, the line and the path, instead of
//! the reader finding out. Checked: every `src/...` path, and every `room/....rs` path written
//! without the `src/` prefix (`render/plan.rs`, `vk/frame.rs`), with any `::item` suffix dropped.

use std::path::Path;

/// The top-level folders of `src/` that documents name without the `src/` prefix.
const ROOMS: [&str; 8] = ["bench", "cli", "reference", "render", "scene", "stress", "viewer", "vk"];

/// Candidate paths in one line of text: runs of path characters that start at `src/` or at a
/// room name followed by `/` and, for the prefix-less form, end in `.rs`.
fn paths_in(line: &str) -> Vec<String> {
    let is_path_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-');
    let mut found = Vec::new();
    let chars: Vec<(usize, char)> = line.char_indices().collect();
    let mut i = 0;
    while i < chars.len() {
        let (start, c) = chars[i];
        let boundary = i == 0 || !is_path_char(chars[i - 1].1);
        if !boundary || !is_path_char(c) {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < chars.len() && is_path_char(chars[j].1) {
            j += 1;
        }
        let end = chars.get(j).map_or(line.len(), |&(e, _)| e);
        let token = line[start..end].trim_end_matches(['.', '/', '-']);
        if token.starts_with("src/") {
            found.push(token.to_owned());
        } else if ROOMS.iter().any(|r| token.starts_with(&format!("{r}/"))) && token.ends_with(".rs") {
            found.push(format!("src/{token}"));
        }
        i = j.max(i + 1);
    }
    found
}

// If this fails, a document names a source file that does not exist (it was moved, renamed or
// never written): fix the document, or the path.
#[test]
fn every_source_path_named_in_the_docs_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut documents: Vec<_> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    documents.push(root.join("README.md"));
    documents.sort();
    let (mut checked, mut missing) = (0, Vec::new());
    for doc in &documents {
        let text = std::fs::read_to_string(doc).expect("a readable document");
        for (n, line) in text.lines().enumerate() {
            for path in paths_in(line) {
                checked += 1;
                if !root.join(&path).exists() {
                    missing.push(format!("{}:{}: {path}", doc.strip_prefix(root).unwrap_or(doc).display(), n + 1));
                }
            }
        }
    }
    assert!(checked >= 20, "the docs name source files ({checked} found): is the scan still reading them?");
    assert!(missing.is_empty(), "paths named in the docs that do not exist:\n{}", missing.join("\n"));
}

// If this fails, the scan above stopped recognising a form of path the docs use, so a stale
// path of that form would go unnoticed.
#[test]
fn the_scan_finds_each_form_of_path() {
    assert_eq!(paths_in("see `src/render/shadow/mod.rs`."), ["src/render/shadow/mod.rs"]);
    assert_eq!(
        paths_in("`render/shadow/layers.rs::plan` and vk/frame.rs,"),
        ["src/render/shadow/layers.rs", "src/vk/frame.rs"]
    );
    assert_eq!(paths_in("the room src/stress/ holds"), ["src/stress"]);
    assert_eq!(paths_in("render/ and tests/cli.rs and ../shared/testdata/obj/"), Vec::<String>::new());
    assert_eq!(paths_in("(`src/render/shadow.rs`)"), ["src/render/shadow.rs"]);
}
