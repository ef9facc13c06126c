//! In-tree fuzzing of everything a user's file reaches (S23), with proptest (cargo-fuzz needs a
//! nightly compiler): the scene parser and loader, the OBJ loader, the MTL parser (alone and
//! through a scene whose model uses the library) and the texture decoder, fed mutations of real
//! inputs and random input built from each format's vocabulary.
//!
//! Every case runs on its own thread (8 MiB of stack, as a main thread has) under a time limit,
//! and a counting global allocator records the largest single allocation it makes. A case fails
//! when the code under test panics, does not answer within the limit, allocates more than
//! `MAX_ALLOCATION` at once, returns an error that does not name its file (or, for scene and OBJ
//! text, its line and column), or returns a value that breaks its type's promises (non-finite
//! numbers, normals that are not unit length, indices out of range, wrong buffer sizes).
//!
//! Case counts: each target runs `ASHLIGHT_FUZZ_CASES` cases when set, else a default sized so
//! the whole file stays under about a minute in release on two cores (fewer in debug builds).
//! `ASHLIGHT_FUZZ_SEED` (a number) fixes the random seed; otherwise it is drawn from the clock
//! and printed, so a failure can be replayed. docs/RELIABILITY.md records the long runs and what
//! they found; each finding is kept below as a named regression test with its input inline.
//!
//! The OBJ targets read ../shared/testdata/obj, the MTL mutations ../shared/testdata/mtl (env
//! ASHLIGHT_TESTDATA), and skip with a message when it is absent.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use ashlight::scene::description::{
    FileSource, load_scene_str, load_scene_str_reporting, normalise_path, parse_scene_str,
};
use ashlight::scene::mesh::mtl::{MAX_MTL_SHININESS, MtlLibrary, parse_mtl};
use ashlight::scene::mesh::{Mesh, parse_obj};
use ashlight::scene::texture::{MAX_TEXTURE_SIZE, decode_texture, mip_level_count, mip_size};
use ashlight::scene::{ColourSource, InputError, LightKind, Scene, Warnings};

// ---------------------------------------------------------------------------------------------
// Harness: allocation tracking, time limits, case counts, seeds

/// Largest single allocation any case may make. The biggest the code is designed to make from
/// hostile input is the texture decoder's cap (8192² RGBA with 16-bit channels, 512 MiB).
const MAX_ALLOCATION: usize = 520 << 20;

/// The system allocator, recording per thread the largest size asked for.
struct Counting;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = LARGEST.try_with(|l| {
        if size > l.get() {
            l.set(size);
        }
    });
}

// SAFETY: every call is forwarded unchanged to `System`; the bookkeeping touches only a
// const-initialised thread-local `Cell`, which never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract, passed on as is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: as above. Forwarded (not alloc + memset) so big zeroed buffers stay lazy.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// How long one case may take before it counts as a hang. Generous: the slowest cases take
/// milliseconds in release (docs/RELIABILITY.md), and a loaded CI machine may be slow.
fn time_limit() -> Duration {
    Duration::from_secs(if cfg!(debug_assertions) { 60 } else { 10 })
}

/// Runs `f` on a fresh thread and returns its value, or a failure naming `what` if it panics,
/// takes longer than `time_limit()` (the thread is then left behind) or allocates too much.
fn guarded<R: Send + 'static>(what: &str, f: impl FnOnce() -> R + Send + 'static) -> Result<R, TestCaseError> {
    guarded_measured(what, f).map(|(value, _)| value)
}

/// `guarded`, also returning the largest single allocation `f` made (bytes): what a test asserts
/// to show that work stayed bounded, where a wall-clock limit would only measure the machine.
fn guarded_measured<R: Send + 'static>(
    what: &str,
    f: impl FnOnce() -> R + Send + 'static,
) -> Result<(R, usize), TestCaseError> {
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            LARGEST.with(|l| l.set(0));
            let value = f();
            let largest = LARGEST.with(Cell::get);
            let _ = tx.send((value, largest));
        })
        .map_err(|e| TestCaseError::fail(format!("cannot start a thread: {e}")))?;
    match rx.recv_timeout(time_limit()) {
        Ok((value, largest)) => {
            let _ = handle.join();
            if largest > MAX_ALLOCATION {
                return Err(TestCaseError::fail(format!("{what}: one allocation of {largest} bytes")));
            }
            Ok((value, largest))
        }
        Err(mpsc::RecvTimeoutError::Timeout) => {
            Err(TestCaseError::fail(format!("{what}: no answer within {:?} (a hang?)", time_limit())))
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            let message = match handle.join() {
                Err(payload) => payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(no message)".to_owned()),
                Ok(()) => "(the thread ended without an answer)".to_owned(),
            };
            Err(TestCaseError::fail(format!("{what} panicked: {message}")))
        }
    }
}

/// Cases per target: ASHLIGHT_FUZZ_CASES, else `release` (a tenth of it in debug builds).
fn cases(release: u32) -> u32 {
    let default = if cfg!(debug_assertions) { (release / 10).max(20) } else { release };
    std::env::var("ASHLIGHT_FUZZ_CASES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(default)
}

/// A runner with a seed from ASHLIGHT_FUZZ_SEED or the clock, printed with the target's name.
fn runner(target: &str, release_cases: u32) -> TestRunner {
    let seed: u64 = std::env::var("ASHLIGHT_FUZZ_SEED").ok().and_then(|v| v.trim().parse().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_nanos() as u64)
    });
    let cases = cases(release_cases);
    eprintln!("{target}: {cases} cases, ASHLIGHT_FUZZ_SEED={seed}");
    let mut bytes = [0u8; 32];
    for (i, chunk) in bytes.chunks_exact_mut(8).enumerate() {
        chunk.copy_from_slice(&seed.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(i as u64).to_le_bytes());
    }
    let config = Config { cases, failure_persistence: None, max_shrink_iters: 4096, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

/// Counts what a target's cases returned, for the summary line docs/RELIABILITY.md quotes.
#[derive(Default)]
struct Tally {
    ok: u64,
    err: u64,
    slowest: Duration,
    total: Duration,
}

impl Tally {
    fn add(tally: &Mutex<Self>, ok: bool, elapsed: Duration) {
        if let Ok(mut t) = tally.lock() {
            if ok {
                t.ok += 1;
            } else {
                t.err += 1;
            }
            t.slowest = t.slowest.max(elapsed);
            t.total += elapsed;
        }
    }

    fn report(tally: &Mutex<Self>, target: &str, started: Instant) {
        if let Ok(t) = tally.lock() {
            eprintln!(
                "{target}: {} runs ({} Ok, {} Err, shrinking included), slowest {:.1} ms, {:.1} s in all",
                t.ok + t.err,
                t.ok,
                t.err,
                t.slowest.as_secs_f64() * 1e3,
                started.elapsed().as_secs_f64()
            );
        }
    }
}

/// A case slower than this is printed.
const SLOW: Duration = Duration::from_millis(250);

/// Runs `strategy` through `check` and panics with the minimal failing input, if any.
fn fuzz<S: Strategy>(
    target: &str,
    release_cases: u32,
    strategy: S,
    check: impl Fn(S::Value) -> Result<bool, TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let started = Instant::now();
    let tally = Mutex::new(Tally::default());
    // ASHLIGHT_FUZZ_SECONDS: keep starting fresh runs (new seeds) until that much time has passed.
    let seconds: Option<f64> = std::env::var("ASHLIGHT_FUZZ_SECONDS").ok().and_then(|v| v.trim().parse().ok());
    loop {
        fuzz_once(target, release_cases, &strategy, &check, &tally, started);
        if seconds.is_none_or(|s| started.elapsed().as_secs_f64() >= s) {
            break;
        }
    }
}

/// One proptest run of `fuzz`; panics on a failure.
fn fuzz_once<S: Strategy>(
    target: &str,
    release_cases: u32,
    strategy: &S,
    check: &impl Fn(S::Value) -> Result<bool, TestCaseError>,
    tally: &Mutex<Tally>,
    started: Instant,
) where
    S::Value: std::fmt::Debug,
{
    let result = runner(target, release_cases).run(strategy, |value| {
        let t = Instant::now();
        let shown = format!("{value:?}");
        let ok = check(value)?;
        let elapsed = t.elapsed();
        // Slow cases are worth a look (and a line in docs/RELIABILITY.md) long before they hang.
        if elapsed > SLOW {
            eprintln!("{target}: slow case, {:.0} ms: {shown:.300}", elapsed.as_secs_f64() * 1e3);
        }
        Tally::add(tally, ok, elapsed);
        Ok(())
    });
    Tally::report(tally, target, started);
    if let Err(e) = result {
        panic!("{target}: {e}");
    }
}

fn require(condition: bool, message: impl FnOnce() -> String) -> Result<(), TestCaseError> {
    if condition { Ok(()) } else { Err(TestCaseError::fail(message())) }
}

// ---------------------------------------------------------------------------------------------
// Mutations of text and bytes

/// Values swapped in for a token: every special number TOML and OBJ can spell, values at and
/// past each limit, wrong types, odd paths. Entries starting with `@` are built by `expand`
/// (they are big; keeping them symbolic keeps failing inputs readable).
const SUBSTITUTES: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "NaN",
    "1e39",
    "-1e39",
    "3.5e38",
    "1e308",
    "1e309",
    "1e7",
    "1.0000001e7",
    "10000001",
    "-1e7",
    "-0",
    "-0.0",
    "+0",
    "0",
    "0.0",
    "1e-45",
    "1e-38",
    "4.9e-324",
    "1e-7",
    "1e-6",
    "9.9e-7",
    "1e6",
    "1e6.1",
    "180",
    "179.999",
    "90",
    "89.999",
    "360",
    "-1",
    "-1.5",
    "2",
    "1.5",
    "0.5",
    "16",
    "15",
    "8192",
    "8193",
    "64",
    "65",
    "1024",
    "1025",
    "3",
    "2",
    "4096",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "0x7fffffff",
    "0xffffffffffffffff",
    "0o777",
    "0b101",
    "1_000",
    "1__0",
    "01",
    "1.",
    ".5",
    "1e",
    "e5",
    "_1",
    "\"\"",
    "\"/\"",
    "\".\"",
    "\"..\"",
    "\"../../../../../../../../etc/passwd\"",
    "\"/dev/zero\"",
    "\"a\\u0000b\"",
    "\"\\uD800\"",
    "\"cube\"",
    "\"sphere\"",
    "\"cone\"",
    "\"cylinder\"",
    "\"plane\"",
    "\"tetrahedron\"",
    "\"point\"",
    "\"spot\"",
    "\"directional\"",
    "\"phong\"",
    "\"blinn-phong\"",
    "\"hard\"",
    "\"pcf3\"",
    "\"pcss\"",
    "\"half\"",
    "\"default\"",
    "\"glass\"",
    "\"painted\"",
    "\"../models/cone.obj\"",
    "\"../textures/specular_mask.png\"",
    "\"../models/sphere.obj\"",
    "'literal'",
    "'''multi\nline'''",
    "\"\"\"\n\"\"\"",
    "[]",
    "[[]]",
    "[1, 2]",
    "[1, 2, 3, 4]",
    "[nan, nan, nan]",
    "[0, 0, 0]",
    "[0, 0, -0]",
    "[1e7, 1e7, 1e7]",
    "[-1e7, 1e7, -1e7]",
    "[1e-45, 1e-45, 1e-45]",
    "[1, \"a\", 3]",
    "[1, 2, [3]]",
    "{}",
    "{ a = 1 }",
    "{ slope = 1 }",
    "{ red = \"glass\" }",
    "true",
    "false",
    "1979-05-27T07:32:00Z",
    "07:32:00",
    "1979-05-27",
    "@deep-arrays",
    "@deep-tables",
    "@unbalanced",
    "@huge-array",
    "@long-string",
    "@many-keys",
];

/// The big substitutes.
fn expand(token: &str) -> String {
    match token {
        "@deep-arrays" => format!("{}1{}", "[".repeat(2000), "]".repeat(2000)),
        "@deep-tables" => format!("{}{}", "{ a = ".repeat(2000), "}".repeat(2000)),
        "@unbalanced" => "[".repeat(100_000),
        "@huge-array" => huge_array(20_000),
        "@long-string" => format!("\"{}\"", "x".repeat(20_000)),
        "@many-keys" => many_keys(2_000),
        other => other.to_owned(),
    }
}

/// `[1, 1, ..., 1]` with `n` + 1 elements.
fn huge_array(n: usize) -> String {
    format!("[{}1]", "1, ".repeat(n))
}

/// An inline table with `n` keys.
fn many_keys(n: usize) -> String {
    format!("{{ {} }}", (0..n).map(|i| format!("k{i} = {i}")).collect::<Vec<_>>().join(", "))
}

/// Lines inserted whole: every table header, every key with a value from `SUBSTITUTES`, and
/// headers that clash with the shipped scenes' (a table defined twice, an array of tables
/// turned into a table).
const INSERTED_HEADERS: &[&str] = &[
    "[scene]",
    "[scene.shadows]",
    "[scene.shadows.bias]",
    "[camera]",
    "[[lights]]",
    "[[materials]]",
    "[[objects]]",
    "[lights]",
    "[objects]",
    "[[camera]]",
    "[[scene]]",
    "[a.b.c]",
    "[lights.0]",
    "[[lights.shadow_bias]]",
    "[]",
    "[[]]",
    "[",
    "]]",
    "=",
    "# comment",
    "",
];

const KEYS: &[&str] = &[
    "type",
    "name",
    "position",
    "direction",
    "colour",
    "ambient",
    "diffuse",
    "specular",
    "ambient_strength",
    "diffuse_strength",
    "specular_strength",
    "attenuation",
    "inner_deg",
    "outer_deg",
    "cast_shadows",
    "marker",
    "shadow_filter",
    "shadow_bias",
    "shadow_resolution",
    "radius",
    "shininess",
    "alpha",
    "model",
    "crease_angle_deg",
    "primitive",
    "segments",
    "rings",
    "rotation_deg",
    "scale",
    "material",
    "materials",
    "shading",
    "background",
    "markers",
    "shadows",
    "reduce",
    "filter",
    "resolution",
    "bias",
    "slope",
    "constant",
    "normal_offset",
    "target",
    "up",
    "fov_y_deg",
    "near",
    "lights",
    "objects",
    "materials",
    "camera",
    "scene",
    "\"quoted key\"",
    "a.b",
    "unknown",
];

/// One edit to a text or byte string. Positions are taken modulo the length when applied, so
/// any `usize` is valid and shrinking stays meaningful.
#[derive(Clone, Debug)]
enum Edit {
    FlipBit { at: usize, bit: u8 },
    SetByte { at: usize, byte: u8 },
    DeleteLine { at: usize },
    DuplicateLine { at: usize },
    SwapLines { a: usize, b: usize },
    ReplaceToken { at: usize, with: usize },
    InsertLine { at: usize, line: InsertedLine },
    Truncate { at: usize },
}

#[derive(Clone, Debug)]
enum InsertedLine {
    Header(usize),
    Pair { key: usize, value: usize },
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Edit::FlipBit { at, bit }),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::SetByte { at, byte }),
        1 => any::<usize>().prop_map(|at| Edit::DeleteLine { at }),
        1 => any::<usize>().prop_map(|at| Edit::DuplicateLine { at }),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines { a, b }),
        3 => (any::<usize>(), 0..SUBSTITUTES.len()).prop_map(|(at, with)| Edit::ReplaceToken { at, with }),
        1 => (any::<usize>(), 0..INSERTED_HEADERS.len()).prop_map(|(at, h)| Edit::InsertLine { at, line: InsertedLine::Header(h) }),
        1 => (any::<usize>(), 0..KEYS.len(), 0..SUBSTITUTES.len())
            .prop_map(|(at, key, value)| Edit::InsertLine { at, line: InsertedLine::Pair { key, value } }),
        1 => any::<usize>().prop_map(|at| Edit::Truncate { at }),
    ]
}

/// Byte ranges of the tokens `ReplaceToken` may hit: quoted strings and runs of characters
/// that make up numbers, words and keys.
fn tokens(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        if c == b'"' {
            let start = i;
            i += 1;
            while i < text.len() && text[i] != b'"' && text[i] != b'\n' {
                i += 1;
            }
            spans.push((start, (i + 1).min(text.len())));
            i += 1;
        } else if c.is_ascii_alphanumeric() || b"+-._".contains(&c) {
            let start = i;
            while i < text.len() && (text[i].is_ascii_alphanumeric() || b"+-._".contains(&text[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Applies `edits` in order. Line edits work on `\n`-separated lines.
fn apply(base: &[u8], edits: &[Edit], substitutes: &[&str]) -> Vec<u8> {
    let mut bytes = base.to_vec();
    for e in edits {
        let lines = |b: &[u8]| -> Vec<Vec<u8>> { b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect() };
        match e {
            Edit::FlipBit { at, bit } if !bytes.is_empty() => {
                let n = bytes.len();
                bytes[at % n] ^= 1 << bit;
            }
            Edit::SetByte { at, byte } if !bytes.is_empty() => {
                let n = bytes.len();
                bytes[at % n] = *byte;
            }
            Edit::DeleteLine { at } => {
                let mut l = lines(&bytes);
                let n = l.len();
                l.remove(at % n);
                bytes = l.join(&b'\n');
            }
            Edit::DuplicateLine { at } => {
                let mut l = lines(&bytes);
                let i = at % l.len();
                let copy = l[i].clone();
                l.insert(i, copy);
                bytes = l.join(&b'\n');
            }
            Edit::SwapLines { a, b } => {
                let mut l = lines(&bytes);
                let n = l.len();
                l.swap(a % n, b % n);
                bytes = l.join(&b'\n');
            }
            Edit::ReplaceToken { at, with } => {
                let spans = tokens(&bytes);
                if !spans.is_empty() {
                    let (s, t) = spans[at % spans.len()];
                    let replacement = expand(substitutes[with % substitutes.len()]);
                    bytes.splice(s..t, replacement.into_bytes());
                }
            }
            Edit::InsertLine { at, line } => {
                let text = match line {
                    InsertedLine::Header(h) => INSERTED_HEADERS[h % INSERTED_HEADERS.len()].to_owned(),
                    InsertedLine::Pair { key, value } => {
                        format!("{} = {}", KEYS[key % KEYS.len()], expand(substitutes[value % substitutes.len()]))
                    }
                };
                let mut l = lines(&bytes);
                let i = at % (l.len() + 1);
                l.insert(i, text.into_bytes());
                bytes = l.join(&b'\n');
            }
            Edit::Truncate { at } => {
                let n = bytes.len() + 1;
                bytes.truncate(at % n);
            }
            _ => {}
        }
    }
    bytes
}

// ---------------------------------------------------------------------------------------------
// (a) Scene files

/// Where fuzzed scenes pretend to live: relative paths in them resolve under this root, and
/// `MemFiles` serves the assets there.
const ROOT: &str = "/fuzz";

/// The shipped scenes and tests/data/all-keys.toml (every key), as (path under ROOT, text).
const SCENES: &[(&str, &str)] = &[
    ("assets/scenes/default.toml", include_str!("../assets/scenes/default.toml")),
    ("assets/scenes/directional.toml", include_str!("../assets/scenes/directional.toml")),
    ("assets/scenes/many-lights.toml", include_str!("../assets/scenes/many-lights.toml")),
    ("assets/scenes/spot.toml", include_str!("../assets/scenes/spot.toml")),
    ("tests/data/all-keys.toml", include_str!("data/all-keys.toml")),
];

/// Models and textures for fuzzed scenes, in memory. Every model name the scenes use serves
/// the small cone and every texture a tiny PNG: the loaders are fuzzed on their own below, and
/// small assets keep scene cases fast.
struct MemFiles(HashMap<PathBuf, Vec<u8>>);

impl MemFiles {
    fn new() -> Self {
        let cone = include_bytes!("../assets/models/cone.obj").to_vec();
        let texture = png_bytes(&image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(8, 4, |x, y| {
            image::Rgb([(x * 32) as u8, (y * 64) as u8, 7])
        })));
        let mut files = HashMap::new();
        for model in ["sphere", "cone", "cylinder"] {
            files.insert(PathBuf::from(format!("{ROOT}/assets/models/{model}.obj")), cone.clone());
        }
        for tex in ["painted_diffuse", "specular_mask"] {
            files.insert(PathBuf::from(format!("{ROOT}/assets/textures/{tex}.png")), texture.clone());
        }
        Self(files)
    }
}

impl FileSource for MemFiles {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        self.0.get(&normalise_path(path)).cloned().ok_or_else(|| io::Error::from(io::ErrorKind::NotFound))
    }
}

/// What a scene error must look like: it names a file under ROOT (the scene, or a model or
/// texture it names) first, and an error in the scene text itself has a line and column inside
/// the text.
fn check_scene_error(e: &InputError, scene: &Path, text: &str) -> Result<(), TestCaseError> {
    let shown = e.to_string();
    require(e.file.starts_with(ROOT), || format!("error names a file outside {ROOT}: {shown}"))?;
    require(shown.starts_with(&e.file.display().to_string()), || {
        format!("error does not start with its file: {shown}")
    })?;
    require(!e.message.trim().is_empty(), || format!("empty message: {shown}"))?;
    if e.file == scene && !e.message.starts_with("refused") {
        let (Some(line), Some(column)) = (e.line, e.column) else {
            return Err(TestCaseError::fail(format!("scene error without line:column: {shown}")));
        };
        let lines = text.split('\n').count();
        require(line >= 1 && line <= lines && column >= 1, || {
            format!("place {line}:{column} outside the text ({lines} lines): {shown}")
        })?;
    }
    Ok(())
}

/// What a loaded scene promises the renderer: finite numbers everywhere (S20), indices in range.
fn check_scene(scene: &Scene) -> Result<(), TestCaseError> {
    let c = &scene.camera;
    require(c.view_projection(1.0).is_finite() && c.near > 0.0 && c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0, || {
        format!("bad camera {c:?}")
    })?;
    for l in &scene.lights {
        let finite = l.ambient.is_finite()
            && l.diffuse.is_finite()
            && l.specular.is_finite()
            && [l.k_ambient, l.k_diffuse, l.k_specular].iter().all(|k| k.is_finite() && *k >= 0.0)
            && l.attenuation.iter().all(|a| a.is_finite() && *a >= 0.0)
            && l.attenuation.iter().any(|a| *a > 0.0);
        let kind = match l.kind {
            LightKind::Directional { direction } => direction.is_normalized(),
            LightKind::Point { position } => position.is_finite(),
            LightKind::Spot { position, direction, inner_deg, outer_deg } => {
                position.is_finite()
                    && direction.is_normalized()
                    && 0.0 <= inner_deg
                    && inner_deg < outer_deg
                    && outer_deg < 90.0
            }
        };
        require(finite && kind, || format!("bad light {l:?}"))?;
    }
    for m in &scene.materials {
        let texture_ok = |s: &ColourSource| match s {
            ColourSource::Constant(c) => c.is_finite() && c.min_element() >= 0.0,
            ColourSource::Texture(i) => *i < scene.textures.len(),
        };
        require(
            texture_ok(&m.diffuse)
                && texture_ok(&m.specular)
                && m.shininess.is_finite()
                && (0.0..=1.0).contains(&m.alpha),
            || format!("bad material {m:?}"),
        )?;
    }
    for o in &scene.objects {
        require(o.transform.is_finite() && o.mesh < scene.meshes.len() && o.material < scene.materials.len(), || {
            format!("bad object {o:?}")
        })?;
    }
    for m in &scene.meshes {
        check_mesh(m)?;
    }
    require(scene.background.is_finite(), || "non-finite background".to_owned())
}

/// Parses `text` as the scene at `path` (under ROOT), then loads it; checks both results.
fn check_scene_text(path: &str, text: String, files: &Arc<MemFiles>) -> Result<bool, TestCaseError> {
    let files = Arc::clone(files);
    let path = PathBuf::from(format!("{ROOT}/{path}"));
    let outcome = guarded("scene", {
        let (path, text) = (path.clone(), text.clone());
        move || {
            let parsed = parse_scene_str(&text, &path).map(|_| ());
            let loaded = load_scene_str(&text, &path, files.as_ref());
            (parsed, loaded)
        }
    })?;
    let (parsed, loaded) = outcome;
    if let Err(e) = &parsed {
        check_scene_error(e, &path, &text)?;
    }
    match &loaded {
        Err(e) => check_scene_error(e, &path, &text)?,
        Ok(scene) => {
            require(parsed.is_ok(), || format!("parse failed but load succeeded: {parsed:?}"))?;
            check_scene(scene)?;
        }
    }
    Ok(loaded.is_ok())
}

#[test]
fn fuzz_scene_mutations() {
    // Failing means some edit of a real scene makes the parser or loader panic, hang, allocate
    // without bound, give an error without file:line:column, or accept a scene that breaks S20.
    let files = Arc::new(MemFiles::new());
    let strategy = (0..SCENES.len(), prop::collection::vec(edit(), 1..6));
    fuzz("scene mutations", 5000, strategy, |(scene, edits)| {
        let (path, text) = SCENES[scene];
        let bytes = apply(text.as_bytes(), &edits, SUBSTITUTES);
        // Parsing takes `&str`: invalid UTF-8 is load_scene_file's to refuse (tested in tests/cli.rs).
        let text = String::from_utf8_lossy(&bytes).into_owned();
        check_scene_text(path, text, &files)
    });
}

/// A TOML-ish value from the scene vocabulary, nested a little.
fn toml_value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        3 => (0..SUBSTITUTES.len()).prop_map(|i| expand(SUBSTITUTES[i])),
        1 => any::<f64>().prop_map(|v| format!("{v:?}")),
        1 => any::<i64>().prop_map(|v| v.to_string()),
        1 => "[ -~]{0,12}".prop_map(|s| format!("{s:?}")),
    ];
    leaf.prop_recursive(4, 24, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec((0..KEYS.len(), inner), 0..4).prop_map(|v| {
                let pairs: Vec<String> = v.into_iter().map(|(k, v)| format!("{} = {v}", KEYS[k])).collect();
                format!("{{ {} }}", pairs.join(", "))
            }),
        ]
    })
}

/// One line of a random scene.
fn toml_line() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => (0..INSERTED_HEADERS.len()).prop_map(|h| INSERTED_HEADERS[h].to_owned()),
        6 => ((0..KEYS.len()), toml_value()).prop_map(|(k, v)| format!("{} = {v}", KEYS[k])),
        1 => "[ -~]{0,30}",
        1 => any::<String>(),
    ]
}

#[test]
fn fuzz_scene_random_text() {
    // Failing means TOML-like text built from the scene vocabulary can make the parser or loader
    // panic, hang, or fail without naming the place.
    let files = Arc::new(MemFiles::new());
    fuzz("scene random text", 3000, prop::collection::vec(toml_line(), 0..40), |lines| {
        check_scene_text("assets/scenes/random.toml", lines.join("\n"), &files)
    });
}

// ---------------------------------------------------------------------------------------------
// (b) OBJ models

/// Seeds for OBJ mutation: woody and suzanne whole, the first 16 KiB of every other corpus
/// model (cut at a line end), and the shipped cone.
fn obj_seeds(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut seeds = vec![("cone.obj".to_owned(), include_bytes!("../assets/models/cone.obj").to_vec())];
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.extension().is_some_and(|e| e == "obj")).collect()
        })
        .unwrap_or_default();
    names.sort();
    for path in names {
        let Ok(bytes) = std::fs::read(&path) else { continue };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name == "woody.obj" || name == "suzanne.obj" {
            seeds.push((name, bytes));
        } else {
            let cut = bytes.iter().take(16 << 10).rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            seeds.push((format!("{name} (first {cut} bytes)"), bytes[..cut].to_vec()));
        }
    }
    seeds
}

const OBJ_SUBSTITUTES: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "NaN",
    "1e39",
    "-1e39",
    "3.4e38",
    "-3.4e38",
    "1e308",
    "-0",
    "0",
    "0.0",
    "1e-45",
    "-1e-45",
    "1e-38",
    "1",
    "-1",
    "2",
    "-2",
    "-999999",
    "999999",
    "1000000000000",
    "-1000000000000",
    "18446744073709551616",
    "4294967295",
    "4294967296",
    "-4294967296",
    "2147483648",
    "-2147483648",
    "1/2/3",
    "1//1",
    "1/1",
    "-1/-1/-1",
    "0/0/0",
    "//",
    "/",
    "///",
    "1/",
    "/1",
    "x",
    "",
    "1.2.3",
    "1e",
    "0x10",
    "+1",
    "--1",
    "1,5",
];

/// Mesh invariants every consumer relies on.
fn check_mesh(m: &Mesh) -> Result<(), TestCaseError> {
    let n = m.positions.len();
    require(!m.indices.is_empty() && m.indices.len().is_multiple_of(3), || format!("{} indices", m.indices.len()))?;
    require(m.normals.len() == n && m.uvs.len() == n, || {
        format!("{n} positions, {} normals, {} uvs", m.normals.len(), m.uvs.len())
    })?;
    if let Some(i) = m.indices.iter().find(|&&i| i as usize >= n) {
        return Err(TestCaseError::fail(format!("index {i} >= {n} vertices")));
    }
    if let Some(p) = m.positions.iter().find(|p| !p.is_finite()) {
        return Err(TestCaseError::fail(format!("non-finite position {p}")));
    }
    if let Some(v) = m.normals.iter().find(|v| !v.is_finite() || (v.length() - 1.0).abs() > 1e-3) {
        return Err(TestCaseError::fail(format!("normal {v} is not unit length")));
    }
    if let Some(uv) = m.uvs.iter().find(|uv| !uv.is_finite()) {
        return Err(TestCaseError::fail(format!("non-finite uv {uv}")));
    }
    Ok(())
}

/// Parses `bytes` as an OBJ file named `name`; checks the error or the mesh.
fn check_obj(name: &str, bytes: Vec<u8>) -> Result<bool, TestCaseError> {
    let path = PathBuf::from(format!("{ROOT}/models/{name}"));
    let result = guarded("OBJ", {
        let path = path.clone();
        let bytes = bytes.clone();
        move || parse_obj(&bytes, &path, 60.0)
    })?;
    match result {
        Ok(mesh) => check_mesh(&mesh).map(|()| true),
        Err(e) => check_file_error(&e, &path, &bytes).map(|()| false),
    }
}

/// What an error in a text file (OBJ, MTL) must look like: it names `path` first, and its line
/// and column, where it has them, lie inside `bytes`.
fn check_file_error(e: &InputError, path: &Path, bytes: &[u8]) -> Result<(), TestCaseError> {
    let shown = e.to_string();
    require(e.file == path && shown.starts_with(&path.display().to_string()), || {
        format!("error names another file: {shown}")
    })?;
    if let (Some(line), Some(column)) = (e.line, e.column) {
        let lines = bytes.split(|&b| b == b'\n').count();
        require(line >= 1 && line <= lines && column >= 1, || {
            format!("place {line}:{column} outside the file ({lines} lines): {shown}")
        })?;
    }
    Ok(())
}

#[test]
fn fuzz_obj_mutations() {
    // Failing means an edit of a real model makes the OBJ loader panic, hang, allocate without
    // bound, or return a mesh with NaN positions, non-unit normals or indices out of range.
    let Some(dir) = ashlight::testing::corpus("obj") else { return };
    let seeds = obj_seeds(&dir);
    let strategy = (0..seeds.len(), prop::collection::vec(edit(), 1..6));
    fuzz("OBJ mutations", 2000, strategy, |(seed, edits)| {
        let (name, bytes) = &seeds[seed];
        check_obj(name, apply(bytes, &edits, OBJ_SUBSTITUTES))
    });
}

/// A number as an OBJ file might spell it, hostile ones included.
fn obj_number() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (-10.0f32..10.0).prop_map(|v| v.to_string()),
        1 => (0..OBJ_SUBSTITUTES.len()).prop_map(|i| OBJ_SUBSTITUTES[i].to_owned()),
        1 => any::<f32>().prop_map(|v| v.to_string()),
    ]
}

/// A face corner index: small (mostly valid) positive and negative, zero, and huge.
fn obj_index() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (1i64..12).prop_map(|i| i.to_string()),
        2 => (-12i64..0).prop_map(|i| i.to_string()),
        1 => Just("0".to_owned()),
        1 => any::<i64>().prop_map(|i| i.to_string()),
        1 => Just("1000000000000".to_owned()),
        1 => Just("-4294967296".to_owned()),
    ]
}

fn obj_corner() -> impl Strategy<Value = String> {
    (obj_index(), prop::option::of(obj_index()), prop::option::of(obj_index()), 0..4u8).prop_map(|(v, t, n, form)| {
        match (form, t, n) {
            (1, Some(t), _) => format!("{v}/{t}"),
            (2, _, Some(n)) => format!("{v}//{n}"),
            (3, Some(t), Some(n)) => format!("{v}/{t}/{n}"),
            _ => v,
        }
    })
}

/// A well-formed line: in range for a file that starts with `OBJ_PRELUDE`, so whole meshes
/// get through to triangulation, normals and welding.
fn clean_obj_line() -> impl Strategy<Value = String> {
    let coordinate = || (-10.0f32..10.0).prop_map(|v| v.to_string());
    let index = || prop_oneof![3 => 1i64..=8, 1 => -8i64..=-1];
    prop_oneof![
        3 => [coordinate(), coordinate(), coordinate()].prop_map(|v| format!("v {}", v.join(" "))),
        1 => [0.0f32..1.0, 0.0f32..1.0].prop_map(|[u, v]| format!("vt {u} {v}")),
        1 => [coordinate(), coordinate(), coordinate()].prop_map(|v| format!("vn {}", v.join(" "))),
        6 => (prop::collection::vec((index(), index(), index()), 3..7), 0..4u8).prop_map(|(corners, form)| {
            let corners: Vec<String> = corners
                .into_iter()
                .map(|(v, t, n)| match form {
                    1 => format!("{v}/{t}"),
                    2 => format!("{v}//{n}"),
                    3 => format!("{v}/{t}/{n}"),
                    _ => v.to_string(),
                })
                .collect();
            format!("f {}", corners.join(" "))
        }),
        1 => prop_oneof![Just("s 1"), Just("s off"), Just("s 2"), Just("o part"), Just("g a")].prop_map(str::to_owned),
    ]
}

/// Eight vertices, texture coordinates and normals, so clean faces have something to index.
const OBJ_PRELUDE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
    vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0\nvt 0 0.5\nvt 0.5 0.5\nvt 1 0.5\n\
    vn 0 0 1\nvn 0 1 0\nvn 1 0 0\nvn 0 0 -1\nvn 0 -1 0\nvn -1 0 0\nvn 0.6 0.8 0\nvn 0 0.6 0.8\n";

/// A line of any kind, with hostile numbers and indices.
fn obj_line() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::collection::vec(obj_number(), 2..5).prop_map(|v| format!("v {}", v.join(" "))),
        2 => prop::collection::vec(obj_number(), 1..4).prop_map(|v| format!("vt {}", v.join(" "))),
        2 => prop::collection::vec(obj_number(), 2..4).prop_map(|v| format!("vn {}", v.join(" "))),
        6 => prop::collection::vec(obj_corner(), 0..9).prop_map(|v| format!("f {}", v.join(" "))),
        1 => prop_oneof![Just("s 1"), Just("s off"), Just("s 0"), Just("s 2"), Just("s x"), Just("s")].prop_map(str::to_owned),
        1 => prop_oneof![Just("o part"), Just("g a b"), Just("o"), Just("usemtl m"), Just("mtllib x.mtl"), Just("l 1 2"), Just("p 1"), Just("#")]
            .prop_map(str::to_owned),
        1 => "[ -~]{0,20}",
    ]
}

#[test]
fn fuzz_obj_line_soup() {
    // Failing means random v/vt/vn/f/s/o/g lines make the OBJ loader panic or return a mesh
    // that breaks its invariants.
    // Mostly clean lines after the prelude (each hostile line has a 1 in 13 chance), so about
    // half the cases are whole meshes; and some cases of pure soup with no prelude.
    let line = prop_oneof![12 => clean_obj_line(), 1 => obj_line()];
    let strategy = (any::<bool>(), prop::collection::vec(line, 0..40), prop::collection::vec(obj_line(), 0..4));
    fuzz("OBJ line soup", 5000, strategy, |(prelude, lines, soup)| {
        let mut text = if prelude { OBJ_PRELUDE.to_owned() } else { String::new() };
        text.push_str(&lines.join("\n"));
        if !prelude {
            text.push('\n');
            text.push_str(&soup.join("\n"));
        }
        check_obj("soup.obj", text.into_bytes())
    });
}

// ---------------------------------------------------------------------------------------------
// (b2) MTL libraries

/// Seeds for MTL mutation: the corpus's libraries, and one with every form ashlight reads,
/// reports or refuses (names with spaces, grey and spectral colours, `d -halo`, `Tr`, texture
/// options, unused and unknown keys).
fn mtl_seeds(dir: Option<&Path>) -> Vec<(String, Vec<u8>)> {
    let every = "# every form\nnewmtl white\nKa 0 0 0\nKd 1 1 1\nKs 0.5\nNs 32\nd 1\nillum 2\n\n\
                 newmtl red\nKd 0.9 0.1 0.1\nKs spectral red.rfl 1\nTr 0.25\nd -halo 0.5\nNi 1.5\nfoo bar\n\
                 newmtl a b\nmap_Kd -s 1 1 1 -o 0 0 -clamp on tex.png\nmap_Ks spec map.png\nmap_Bump -bm 1 n.png\n\
                 newmtl room\nmap_Kd viking_room.png\n";
    let mut seeds = vec![("every-form.mtl".to_owned(), every.as_bytes().to_vec())];
    for name in ["cornell-box/cornell_box.mtl", "viking-room/viking_room.mtl"] {
        if let Some(bytes) = dir.and_then(|d| std::fs::read(d.join(name)).ok()) {
            seeds.push((name.to_owned(), bytes));
        }
    }
    seeds
}

const MTL_SUBSTITUTES: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "3.4e38",
    "-0",
    "0",
    "1",
    "-1",
    "0.5",
    "1.5",
    "1000",
    "1001",
    "-5",
    "1e-45",
    "x",
    "",
    "1,5",
    "0x10",
    "-s",
    "-o",
    "-t",
    "-mm",
    "-clamp",
    "-blendu",
    "-zoom",
    "on",
    "-halo",
    "spectral",
    "xyz",
    "newmtl",
    "Kd",
    "map_Kd",
    "Tr",
    "d",
    "mtllib",
    "#",
    "\\",
    "../../up.png",
    "/abs/x.png",
    "a b.png",
    "tex.png",
    "white",
    "room",
];

/// Library invariants every consumer relies on: colours finite and ≥ 0, shininess and alpha in
/// their clamped ranges, names and texture paths non-empty, names unique.
fn check_library(lib: &MtlLibrary) -> Result<(), TestCaseError> {
    let mut names = std::collections::HashSet::new();
    for m in lib.materials() {
        let colour_ok = |c: Option<glam::Vec3>| c.is_none_or(|c| c.is_finite() && c.min_element() >= 0.0);
        let ok = !m.name.trim().is_empty()
            && names.insert(m.name.clone())
            && lib.get(&m.name) == Some(m)
            && colour_ok(m.diffuse)
            && colour_ok(m.specular)
            && m.shininess.is_none_or(|s| (0.0..=MAX_MTL_SHININESS).contains(&s))
            && m.alpha.is_none_or(|a| (0.0..=1.0).contains(&a))
            && [&m.diffuse_map, &m.specular_map].iter().all(|t| t.as_ref().is_none_or(|t| !t.path.is_empty()));
        require(ok, || format!("bad material {m:?}"))?;
    }
    Ok(())
}

/// A model whose faces use the seeds' material names, so a fuzzed library is also loaded
/// through a scene: converted materials, textures resolved beside the library.
const MTL_MODEL: &str = "mtllib fuzz.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                         f 1 2 3\nusemtl white\nf 1/1 2/2 3/3\nusemtl red\nf 1 3 4\nusemtl a b\nf 1/1 2/2 4/3\n\
                         usemtl room\nf 2 3 4\n";

/// Parses `bytes` as the MTL library `name`, then loads a scene whose model uses it; checks the
/// error (the library's, at a place inside it) or the library and the scene.
fn check_mtl(name: &str, bytes: Vec<u8>) -> Result<bool, TestCaseError> {
    let path = PathBuf::from(format!("{ROOT}/models/fuzz.mtl"));
    let mut files = MemFiles::new();
    let texture = files.0.get(&PathBuf::from(format!("{ROOT}/assets/textures/specular_mask.png"))).cloned();
    files.0.insert(PathBuf::from(format!("{ROOT}/models/m.obj")), MTL_MODEL.as_bytes().to_vec());
    files.0.insert(path.clone(), bytes.clone());
    for t in ["tex.png", "viking_room.png"] {
        files.0.insert(PathBuf::from(format!("{ROOT}/models/{t}")), texture.clone().unwrap_or_default());
    }
    let (parsed, loaded) = guarded("MTL", {
        let (path, bytes) = (path.clone(), bytes.clone());
        move || {
            let parsed = parse_mtl(&bytes, &path, &mut Warnings::new());
            let scene = "[[objects]]\nmodel = \"models/m.obj\"\n";
            let loaded = load_scene_str_reporting(scene, Path::new(&format!("{ROOT}/s.toml")), &files);
            (parsed, loaded.map(|(scene, _)| scene))
        }
    })?;
    match (&parsed, &loaded) {
        (Ok(lib), Ok(scene)) => {
            check_library(lib)?;
            check_scene(scene)?;
            Ok(true)
        }
        (Err(e), Err(same)) => {
            require(e == same, || format!("{name}: the scene's error is not the library's: {same} / {e}"))?;
            check_file_error(e, &path, &bytes).map(|()| false)
        }
        _ => Err(TestCaseError::fail(format!("{name}: parsing and loading disagree: {parsed:?} / {loaded:?}"))),
    }
}

#[test]
fn fuzz_mtl_mutations() {
    // Failing means an edit of a real or every-form library makes the MTL parser (or the scene
    // loader using it) panic, hang, accept a value outside its range, or report an error
    // without the library's own line and column.
    let corpus = ashlight::testing::corpus("mtl");
    let seeds = mtl_seeds(corpus.as_deref());
    let strategy = (0..seeds.len(), prop::collection::vec(edit(), 1..6));
    fuzz("MTL mutations", 8000, strategy, |(seed, edits)| {
        let (name, bytes) = &seeds[seed];
        check_mtl(name, apply(bytes, &edits, MTL_SUBSTITUTES))
    });
}

/// An MTL statement from the format's vocabulary (and some that are not), with hostile values.
fn mtl_line() -> impl Strategy<Value = String> {
    const KEYS: &[&str] = &[
        "newmtl", "Kd", "Ks", "Ka", "Ns", "d", "Tr", "map_Kd", "map_Ks", "map_kd", "illum", "Ni", "Ke", "map_Bump",
        "map_d", "bump", "foo", "mtllib",
    ];
    let value = prop_oneof![
        3 => obj_number(),
        2 => prop::sample::select(MTL_SUBSTITUTES).prop_map(str::to_owned),
    ];
    (prop::sample::select(KEYS), prop::collection::vec(value, 0..6)).prop_map(|(k, v)| format!("{k} {}", v.join(" ")))
}

#[test]
fn fuzz_mtl_line_soup() {
    // Failing means random MTL statements make the parser or the scene loader panic, hang or
    // break a library's invariants.
    let line = prop_oneof![8 => mtl_line(), 1 => "[ -~]{0,20}"];
    fuzz("MTL line soup", 10000, prop::collection::vec(line, 0..40), |lines| {
        check_mtl("soup.mtl", lines.join("\n").into_bytes())
    });
}

// ---------------------------------------------------------------------------------------------
// (c) Textures

fn png_bytes(img: &image::DynamicImage) -> Vec<u8> {
    let mut out = io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).expect("PNG encodes");
    out.into_inner()
}

fn jpeg_bytes(img: &image::DynamicImage) -> Vec<u8> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80).encode_image(img).expect("JPEG encodes");
    out
}

/// Small images of each colour type the decoders handle, as PNG and JPEG.
fn texture_seeds() -> Vec<(&'static str, Vec<u8>)> {
    let rgb =
        image::RgbImage::from_fn(16, 12, |x, y| image::Rgb([(x * 15) as u8, (y * 20) as u8, ((x ^ y) * 9) as u8]));
    let rgba =
        image::RgbaImage::from_fn(7, 5, |x, y| image::Rgba([(x * 30) as u8, (y * 50) as u8, 90, (x * y * 7) as u8]));
    let gray = image::GrayImage::from_fn(9, 9, |x, y| image::Luma([((x + y) * 14) as u8]));
    let gray_alpha = image::GrayAlphaImage::from_fn(4, 6, |x, y| image::LumaA([(x * 60) as u8, (y * 40) as u8]));
    let rgb16 = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(5, 3, |x, y| {
        image::Rgb([(x * 9000) as u16, (y * 20000) as u16, 65535])
    });
    let rgb = image::DynamicImage::ImageRgb8(rgb);
    let gray = image::DynamicImage::ImageLuma8(gray);
    vec![
        ("rgb.png", png_bytes(&rgb)),
        ("rgba.png", png_bytes(&image::DynamicImage::ImageRgba8(rgba))),
        ("gray.png", png_bytes(&gray)),
        ("gray-alpha.png", png_bytes(&image::DynamicImage::ImageLumaA8(gray_alpha))),
        ("rgb16.png", png_bytes(&image::DynamicImage::ImageRgb16(rgb16))),
        ("rgb.jpg", jpeg_bytes(&rgb)),
        ("gray.jpg", jpeg_bytes(&gray)),
    ]
}

/// CRC-32 (ISO-HDLC, as PNG chunks use).
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// Rewrites every PNG chunk's CRC so a mutation gets past the checksum to the code behind it.
fn fix_png_crcs(bytes: &mut [u8]) {
    let mut at = 8;
    while at + 12 <= bytes.len() {
        let len = u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as usize;
        let Some(end) = (at + 8).checked_add(len).filter(|&e| e + 4 <= bytes.len()) else { break };
        let crc = crc32(&bytes[at + 4..end]);
        bytes[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
}

/// Edits for image bytes: the text edits plus big-endian u32 overwrites (chunk lengths, PNG
/// width/height) with hostile values, inserted and deleted runs.
#[derive(Clone, Debug)]
enum ByteEdit {
    Text(Edit),
    SetU32 { at: usize, value: u32 },
    SetU16 { at: usize, value: u16 },
    Insert { at: usize, bytes: Vec<u8> },
    Delete { at: usize, len: usize },
}

fn hostile_u32() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(0),
        Just(1),
        Just(8192),
        Just(8193),
        Just(65535),
        Just(100_000),
        Just(0x7fff_ffff),
        Just(0x8000_0000),
        Just(u32::MAX),
        any::<u32>()
    ]
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        4 => edit().prop_map(ByteEdit::Text),
        // PNG keeps width and height at 16..24; JPEG's SOF holds 16-bit sizes near the start.
        2 => (prop_oneof![Just(16usize), Just(20), Just(8), Just(33), any::<usize>()], hostile_u32()).prop_map(|(at, value)| ByteEdit::SetU32 { at, value }),
        1 => (any::<usize>(), prop_oneof![Just(0u16), Just(1), Just(8193), Just(u16::MAX), any::<u16>()]).prop_map(|(at, value)| ByteEdit::SetU16 { at, value }),
        1 => (any::<usize>(), prop::collection::vec(any::<u8>(), 1..32)).prop_map(|(at, bytes)| ByteEdit::Insert { at, bytes }),
        1 => (any::<usize>(), 1usize..64).prop_map(|(at, len)| ByteEdit::Delete { at, len }),
    ]
}

fn apply_bytes(base: &[u8], edits: &[ByteEdit]) -> Vec<u8> {
    let mut bytes = base.to_vec();
    for e in edits {
        let n = bytes.len();
        match e {
            ByteEdit::Text(t) => bytes = apply(&bytes, std::slice::from_ref(t), OBJ_SUBSTITUTES),
            ByteEdit::SetU32 { at, value } if n >= 4 => {
                let at = at % (n - 3);
                bytes[at..at + 4].copy_from_slice(&value.to_be_bytes());
            }
            ByteEdit::SetU16 { at, value } if n >= 2 => {
                let at = at % (n - 1);
                bytes[at..at + 2].copy_from_slice(&value.to_be_bytes());
            }
            ByteEdit::Insert { at, bytes: extra } => {
                let at = at % (n + 1);
                bytes.splice(at..at, extra.iter().copied());
            }
            ByteEdit::Delete { at, len } if n > 0 => {
                let at = at % n;
                bytes.drain(at..(at + len).min(n));
            }
            _ => {}
        }
    }
    bytes
}

/// Decodes `bytes` as the texture `name`; checks the error or the image.
fn check_texture(name: &str, bytes: Vec<u8>) -> Result<bool, TestCaseError> {
    let path = PathBuf::from(format!("{ROOT}/textures/{name}"));
    let result = guarded("texture", {
        let path = path.clone();
        move || decode_texture(&bytes, &path)
    })?;
    match result {
        Ok(t) => {
            let (w, h) = (t.width, t.height);
            require((1..=MAX_TEXTURE_SIZE).contains(&w) && (1..=MAX_TEXTURE_SIZE).contains(&h), || {
                format!("size {w}×{h}")
            })?;
            require(t.levels.len() == mip_level_count(w, h) as usize, || {
                format!("{} levels for {w}×{h}", t.levels.len())
            })?;
            for (i, level) in t.levels.iter().enumerate() {
                let (lw, lh) = mip_size(w, h, i as u32);
                require(level.len() == lw as usize * lh as usize * 4, || {
                    format!("level {i}: {} bytes for {lw}×{lh}", level.len())
                })?;
            }
            Ok(true)
        }
        Err(e) => {
            let shown = e.to_string();
            require(e.file == path && shown.starts_with(&path.display().to_string()), || {
                format!("error names another file: {shown}")
            })?;
            Ok(false)
        }
    }
}

#[test]
fn fuzz_texture_mutations() {
    // Failing means a damaged PNG or JPEG makes the decoder panic, hang, allocate more than the
    // texture size limit allows, or return an image whose buffers do not match its size.
    let seeds = texture_seeds();
    let strategy = (0..seeds.len(), prop::collection::vec(byte_edit(), 1..5), any::<bool>());
    fuzz("texture mutations", 8000, strategy, |(seed, edits, fix_crcs)| {
        let (name, base) = &seeds[seed];
        let mut bytes = apply_bytes(base, &edits);
        if fix_crcs && name.ends_with(".png") {
            fix_png_crcs(&mut bytes);
        }
        check_texture(name, bytes)
    });
}

// ---------------------------------------------------------------------------------------------
// Named regressions and hostile inputs, each inline

#[test]
fn png_claiming_100000_squared_is_refused_without_allocating() {
    // Failing means a tiny file claiming 100000×100000 pixels gets a buffer (40 GB) or panics.
    for (w, h) in [(100_000u32, 100_000u32), (8193, 1), (1, u32::MAX), (0x7fff_ffff, 0x7fff_ffff)] {
        let mut png = png_bytes(&image::DynamicImage::ImageRgb8(image::RgbImage::new(2, 2)));
        png[16..20].copy_from_slice(&w.to_be_bytes());
        png[20..24].copy_from_slice(&h.to_be_bytes());
        fix_png_crcs(&mut png);
        let path = format!("{w}x{h}.png");
        let e = guarded("texture", move || decode_texture(&png, Path::new(&path)))
            .unwrap_or_else(|e| panic!("{w}×{h}: {e}"))
            .expect_err("refused");
        assert!(e.to_string().starts_with(&format!("{w}x{h}.png: ")), "{e}");
        assert!(e.message.contains(&w.to_string()), "{e}");
    }
}

#[test]
fn jpeg_claiming_65535_squared_is_refused_without_allocating() {
    // Failing means a JPEG whose frame header claims 65535×65535 is decoded into a 12 GiB buffer.
    let mut jpeg = jpeg_bytes(&image::DynamicImage::ImageRgb8(image::RgbImage::new(8, 8)));
    let sof = jpeg.windows(2).position(|w| w == [0xff, 0xc0]).expect("a baseline SOF0 marker");
    // SOF0: marker, length (2), precision (1), height (2), width (2).
    jpeg[sof + 5..sof + 9].copy_from_slice(&[0xff, 0xff, 0xff, 0xff]);
    let e = guarded("texture", move || decode_texture(&jpeg, Path::new("big.jpg")))
        .unwrap_or_else(|e| panic!("{e}"))
        .expect_err("refused");
    assert!(e.to_string().starts_with("big.jpg: "), "{e}");
}

#[test]
fn scene_with_deep_nesting_is_an_error_not_a_stack_overflow() {
    // Failing means 2000 nested arrays or inline tables overflow the stack (an abort, which no
    // test harness can catch) instead of giving a located error.
    for value in ["@deep-arrays", "@deep-tables", "@unbalanced"] {
        let text = format!("[camera]\nposition = {}\n", expand(value));
        let path = PathBuf::from(format!("{ROOT}/deep.toml"));
        let e = guarded("scene", {
            let path = path.clone();
            move || parse_scene_str(&text, &path).map(|_| ())
        })
        .unwrap_or_else(|e| panic!("{value}: {e}"))
        .expect_err("refused");
        assert!(e.to_string().starts_with("/fuzz/deep.toml:2:"), "{value}: {e}");
    }
}

#[test]
fn scene_with_huge_values_is_an_error() {
    // Failing means a 200 000-element vector, a 200 kB string or 20 000 inline keys are
    // accepted where a vector, colour or name belongs, or that refusing one costs memory out of
    // proportion to the text: no single allocation over 128 bytes per byte of input (measured:
    // 77, the parsed TOML array of 200 000 values of ~230 bytes each, grown by doubling, printed
    // below), where a table quadratic in the input would be thousands of times more.
    let long_string = format!("\"{}\"", "x".repeat(200_000));
    for value in [huge_array(200_000), many_keys(20_000), long_string] {
        let text = format!("[camera]\nposition = {value}\n");
        let bound = 128 * text.len();
        let value = format!("{value:.40}");
        let (result, largest) =
            guarded_measured("scene", move || parse_scene_str(&text, Path::new("/fuzz/huge.toml")).map(|_| ()))
                .unwrap_or_else(|e| panic!("{value}: {e}"));
        let e = result.expect_err("refused");
        assert!(e.to_string().starts_with("/fuzz/huge.toml:2:"), "{value}: {e}");
        eprintln!(
            "{value}: largest allocation {largest} bytes, {:.0} per byte of input",
            largest as f64 / bound as f64 * 128.0
        );
        assert!(largest <= bound, "{value}: one allocation of {largest} bytes (bound {bound})");
    }
}

#[test]
fn obj_with_hostile_indices_is_an_error() {
    // Failing means a face index that is zero, before the first vertex, or 10^12 is accepted,
    // wraps around, or makes the loader allocate.
    for face in [
        "f 1 2 0",
        "f 1 2 -4",
        "f 1 2 1000000000000",
        "f 1 2 -1000000000000",
        "f 1 2 18446744073709551616",
        "f 1/9 2 3",
        "f 1//9 2 3",
    ] {
        let obj = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{face}\n");
        let e = guarded("OBJ", move || parse_obj(obj.as_bytes(), Path::new("m.obj"), 60.0))
            .unwrap_or_else(|e| panic!("{face}: {e}"))
            .expect_err("refused");
        assert!(e.to_string().starts_with("m.obj:4:"), "{face}: {e}");
    }
}

#[test]
fn obj_with_degenerate_geometry_keeps_unit_normals() {
    // Failing means zero-area triangles, repeated corners, or vertices at ±3.4e38 (whose cross
    // products overflow) give NaN or zero normals that would reach the shader as NaN (S20).
    for obj in [
        "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 1\nf 1 2 3\n",
        "v -3.4e38 -3.4e38 0\nv 3.4e38 -3.4e38 0\nv 0 3.4e38 0\nf 1 2 3\n",
        "v 1e-45 0 0\nv 0 1e-45 0\nv 0 0 1e-45\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1e38 1e38 1e38\nf 1//1 2//1 3//1\n",
    ] {
        let text = obj.to_owned();
        match guarded("OBJ", move || parse_obj(text.as_bytes(), Path::new("d.obj"), 60.0))
            .unwrap_or_else(|e| panic!("{obj:?}: {e}"))
        {
            Ok(mesh) => check_mesh(&mesh).unwrap_or_else(|e| panic!("{obj:?}: {e}")),
            Err(e) => assert!(e.to_string().starts_with("d.obj"), "{obj:?}: {e}"),
        }
    }
}

#[test]
fn many_distinct_spheres_are_refused_before_they_are_built() {
    // Failing means a 1.3 kB scene of twenty spheres with different `rings` builds 20 million
    // vertices (over a gigabyte; a thousand of them would exhaust any machine) instead of
    // being refused at the object that goes over the budget. Found by this harness's slow-case
    // report; fixed by MAX_PRIMITIVE_VERTICES in validate.rs.
    let text: String = (0..20)
        .map(|i| format!("[[objects]]\nprimitive = \"sphere\"\nsegments = 1024\nrings = {}\n", 1024 - i))
        .collect();
    let files = Arc::new(MemFiles::new());
    let (result, largest) = guarded_measured("scene", move || {
        load_scene_str(&text, Path::new("/fuzz/spheres.toml"), files.as_ref()).map(|_| ())
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let e = result.expect_err("refused");
    assert!(
        e.to_string()
            .starts_with("/fuzz/spheres.toml:66:13: field `objects[16].primitive`: the scene's distinct primitives"),
        "{e}"
    );
    // Refused before anything was built: one 1024 × 1023 sphere's vertices alone are 1M × 32
    // bytes, and no allocation came near a hundredth of that.
    eprintln!("twenty distinct spheres: largest allocation before the refusal {largest} bytes");
    assert!(largest < 320 << 10, "one allocation of {largest} bytes: a sphere was built before the refusal");
    // Equal parameters share one mesh, so the same number of identical spheres is fine.
    let same: String =
        (0..20).map(|_| "[[objects]]\nprimitive = \"sphere\"\nsegments = 1024\nrings = 1024\n").collect();
    assert!(parse_scene_str(&same, Path::new("/fuzz/same.toml")).is_ok());
}

#[test]
fn primitive_vertex_bound_covers_what_build_makes() {
    // Failing means the budget undercounts some primitive, so the limit does not bound memory.
    use ashlight::scene::description::primitive_vertex_bound;
    use ashlight::scene::primitives::{Primitive, build};
    let mut shapes = vec![Primitive::Plane, Primitive::Cube, Primitive::Tetrahedron];
    for s in [3u32, 4, 17, 1024] {
        shapes.push(Primitive::Cone { segments: s });
        shapes.push(Primitive::Cylinder { segments: s });
        for r in [2u32, 3, 1024] {
            shapes.push(Primitive::Sphere { segments: s, rings: r });
        }
    }
    for p in shapes {
        let built = build(p).positions.len() as u64;
        let bound = primitive_vertex_bound(p);
        assert!(built <= bound, "{p:?}: built {built} vertices, bound {bound}");
        assert!(bound <= 2 * built + 64, "{p:?}: bound {bound} is far above {built}");
    }
}

#[test]
fn camera_fov_too_small_for_f32_is_refused() {
    // Failing means `fov_y_deg = 1e-45` (positive, so it passed "> 0") reaches the camera: it is
    // 0 radians in f32, 1/tan(0) is infinite, and every pixel would be NaN (S20). Found by
    // fuzz_scene_mutations (all-keys.toml with `45.0` replaced by `1e-45`); fixed by
    // MIN_FOV_Y_DEG in validate.rs.
    for fov in ["1e-45", "1e-30", "1e-7", "0.001"] {
        let text = format!("[camera]\nfov_y_deg = {fov}\n");
        let e = parse_scene_str(&text, Path::new("/fuzz/fov.toml")).expect_err("refused");
        assert!(e.to_string().starts_with("/fuzz/fov.toml:2:13: field `camera.fov_y_deg`: "), "{fov}: {e}");
    }
    // The smallest accepted angle and the widest, with the smallest near plane, stay finite.
    for (fov, near) in [("0.01", "1e-45"), ("179.999", "1e-45"), ("0.01", "1e7"), ("45", "1e-38")] {
        let text = format!("[camera]\nfov_y_deg = {fov}\nnear = {near}\n");
        let d = parse_scene_str(&text, Path::new("/fuzz/fov.toml")).unwrap_or_else(|e| panic!("{fov}, {near}: {e}"));
        for aspect in [1.0 / 16384.0, 1.0, 16384.0] {
            assert!(d.camera.view_projection(aspect).is_finite(), "fov {fov}, near {near}, aspect {aspect}");
        }
    }
}
