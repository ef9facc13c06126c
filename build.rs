//! Compiles every GLSL shader under `shaders/` to SPIR-V in OUT_DIR with shaderc, resolving
//! `#include "..."` against `shaders/include/` and injecting the constants of
//! `src/render/constants.rs` as `#define`s. A compile error fails the build with the compiler's
//! file:line message. Variants (one source, several defines) are listed in `VARIANTS`.

use std::path::{Path, PathBuf};

#[path = "src/render/constants.rs"]
#[allow(dead_code)]
mod constants;

/// Extra outputs: (source, output stem, defines).
const VARIANTS: &[(&str, &str, &[&str])] = &[
    ("lit.frag", "lit_textured.frag", &["TEXTURED"]),
    ("lit.vert", "lit_textured.vert", &["TEXTURED"]),
    ("shadow_minmax.comp", "shadow_minmax_depth.comp", &["FROM_DEPTH"]),
    ("lit.frag", "lit_shadow.frag", &["SHADOWS"]),
    ("lit.frag", "lit_textured_shadow.frag", &["TEXTURED", "SHADOWS"]),
    ("lit.frag", "lit_shadow_transmit.frag", &["SHADOWS", "TRANSMITTANCE"]),
    ("lit.frag", "lit_textured_shadow_transmit.frag", &["TEXTURED", "SHADOWS", "TRANSMITTANCE"]),
    // Light slots (src/render/light_slots.rs): only the pipelines for draws of mixed light tiers.
    ("lit.frag", "lit_shadow_slots.frag", &["SHADOWS", "SLOTS"]),
    ("lit.frag", "lit_textured_shadow_slots.frag", &["TEXTURED", "SHADOWS", "SLOTS"]),
    ("lit.frag", "lit_shadow_transmit_slots.frag", &["SHADOWS", "TRANSMITTANCE", "SLOTS"]),
    ("lit.frag", "lit_textured_shadow_transmit_slots.frag", &["TEXTURED", "SHADOWS", "TRANSMITTANCE", "SLOTS"]),
    ("lit.frag", "lit_cutout.frag", &["TEXTURED", "CUTOUT"]),
    ("lit.frag", "lit_cutout_shadow.frag", &["TEXTURED", "CUTOUT", "SHADOWS"]),
    ("lit.frag", "lit_cutout_shadow_transmit.frag", &["TEXTURED", "CUTOUT", "SHADOWS", "TRANSMITTANCE"]),
    ("shadow.vert", "shadow_cutout.vert", &["CUTOUT"]),
    ("shadow_layered.vert", "shadow_layered_cutout.vert", &["CUTOUT"]),
    ("transmit.frag", "transmit_cutout.frag", &["CUTOUT"]),
];

fn kind_of(path: &Path) -> Option<shaderc::ShaderKind> {
    match path.extension()?.to_str()? {
        "vert" => Some(shaderc::ShaderKind::Vertex),
        "frag" => Some(shaderc::ShaderKind::Fragment),
        "comp" => Some(shaderc::ShaderKind::Compute),
        _ => None,
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let shader_dir = root.join("shaders");
    let include_dir = shader_dir.join("include");
    println!("cargo:rerun-if-changed=shaders");
    println!("cargo:rerun-if-changed=src/render/constants.rs");

    let compiler = shaderc::Compiler::new().expect("shaderc compiler initialises");
    let mut jobs: Vec<(PathBuf, String, Vec<&str>)> = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(&shader_dir)
        .expect("shaders/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| kind_of(p).is_some())
        .collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_owned();
        jobs.push((path, name, Vec::new()));
    }
    for (source, stem, defines) in VARIANTS {
        jobs.push((shader_dir.join(source), (*stem).to_owned(), defines.to_vec()));
    }

    let mut failed = false;
    for (path, stem, defines) in jobs {
        let Some(kind) = kind_of(&path) else { continue };
        let source = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
        let mut options = shaderc::CompileOptions::new().expect("shaderc options initialise");
        options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
        // spirv-opt before the driver: lavapipe runs its own passes on the SPIR-V at every
        // vkCreateGraphicsPipelines, and on the unoptimised lit shaders they took most of a
        // renderer's start-up (docs/PERF.md, "Shaders optimised at build time"). Debug info keeps
        // the names the interface tests read (src/render/gpu_types.rs). The optimiser drops inputs
        // a shader never reads, so each vertex shader writes only what its fragment shaders read.
        options.set_optimization_level(shaderc::OptimizationLevel::Performance);
        options.set_generate_debug_info();
        options.set_warnings_as_errors();
        for (name, value) in constants::SHADER_DEFINES {
            options.add_macro_definition(name, Some(&value.to_string()));
        }
        for d in &defines {
            options.add_macro_definition(d, Some("1"));
        }
        let include_dir = include_dir.clone();
        options.set_include_callback(move |requested, _kind, _from, _depth| {
            let full = include_dir.join(requested);
            let content = std::fs::read_to_string(&full).map_err(|e| format!("{}: {e}", full.display()))?;
            Ok(shaderc::ResolvedInclude { resolved_name: full.display().to_string(), content })
        });
        match compiler.compile_into_spirv(&source, kind, &path.display().to_string(), "main", Some(&options)) {
            Ok(artifact) => {
                std::fs::write(out.join(format!("{stem}.spv")), artifact.as_binary_u8())
                    .unwrap_or_else(|e| panic!("write {stem}.spv: {e}"));
            }
            Err(e) => {
                // shaderc's message starts with file:line: for each error.
                eprintln!("{e}");
                println!("cargo:warning=shader {} failed to compile", path.display());
                failed = true;
            }
        }
    }
    if failed {
        panic!("shader compilation failed (messages above, as file:line: error)");
    }
}
