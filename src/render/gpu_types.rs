//! The Rust twins of the GLSL interface blocks in `shaders/include/interface.glsl`, as
//! `#[repr(C)]` + bytemuck structs. `tests` below reads the compiled SPIR-V and checks every
//! member offset and block size against these structs, so the two sides cannot drift apart.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};

use super::constants::*;

/// One vertex, interleaved: what `lit.vert` reads.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

/// One instance entry of a frame's instance buffer (`instances.rs`), read as per-instance vertex
/// attributes: the object's transform (columns) and the light view it is drawn into.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct InstanceEntry {
    pub model: [[f32; 4]; 4],
    pub view: u32,
}

/// How `Vertex` is read (one interleaved buffer at binding 0) and `InstanceEntry` (the frame's
/// instance buffer at binding 1, one per instance), attributes at the `LOCATION_*` of
/// `constants.rs`.
pub const VERTEX_BINDINGS: [vk::VertexInputBindingDescription; 2] = [
    vk::VertexInputBindingDescription {
        binding: 0,
        stride: std::mem::size_of::<Vertex>() as u32,
        input_rate: vk::VertexInputRate::VERTEX,
    },
    vk::VertexInputBindingDescription {
        binding: INSTANCE_BINDING,
        stride: std::mem::size_of::<InstanceEntry>() as u32,
        input_rate: vk::VertexInputRate::INSTANCE,
    },
];

/// The vertex binding of the instance buffer.
pub const INSTANCE_BINDING: u32 = 1;

const fn attribute(
    location: u32,
    binding: u32,
    format: vk::Format,
    offset: usize,
) -> vk::VertexInputAttributeDescription {
    vk::VertexInputAttributeDescription { location, binding, format, offset: offset as u32 }
}

const POSITION: vk::VertexInputAttributeDescription =
    attribute(LOCATION_POSITION, 0, vk::Format::R32G32B32_SFLOAT, std::mem::offset_of!(Vertex, position));
const NORMAL: vk::VertexInputAttributeDescription =
    attribute(LOCATION_NORMAL, 0, vk::Format::R32G32B32_SFLOAT, std::mem::offset_of!(Vertex, normal));
const UV: vk::VertexInputAttributeDescription =
    attribute(LOCATION_UV, 0, vk::Format::R32G32_SFLOAT, std::mem::offset_of!(Vertex, uv));
/// The transform's column `c`, at location `LOCATION_INSTANCE_MODEL + c`.
const fn model_column(c: u32) -> vk::VertexInputAttributeDescription {
    attribute(
        LOCATION_INSTANCE_MODEL + c,
        INSTANCE_BINDING,
        vk::Format::R32G32B32A32_SFLOAT,
        std::mem::offset_of!(InstanceEntry, model) + 16 * c as usize,
    )
}
const VIEW: vk::VertexInputAttributeDescription = attribute(
    LOCATION_INSTANCE_VIEW,
    INSTANCE_BINDING,
    vk::Format::R32_UINT,
    std::mem::offset_of!(InstanceEntry, view),
);

/// What `lit.vert` reads: the position, the normal and the instance's transform.
pub const LIT_ATTRIBUTES: [vk::VertexInputAttributeDescription; 6] =
    [POSITION, NORMAL, model_column(0), model_column(1), model_column(2), model_column(3)];

/// What `lit_textured.vert` reads: the texture coordinate too.
pub const LIT_TEXTURED_ATTRIBUTES: [vk::VertexInputAttributeDescription; 7] =
    [POSITION, NORMAL, UV, model_column(0), model_column(1), model_column(2), model_column(3)];

/// What `marker.vert` reads: the position and the instance's transform.
pub const MARKER_ATTRIBUTES: [vk::VertexInputAttributeDescription; 5] =
    [POSITION, model_column(0), model_column(1), model_column(2), model_column(3)];

/// What the shadow passes' vertex shaders read: the position, the instance's transform and view.
pub const SHADOW_ATTRIBUTES: [vk::VertexInputAttributeDescription; 6] =
    [POSITION, model_column(0), model_column(1), model_column(2), model_column(3), VIEW];

/// What their cut-out variants read: the texture coordinate too (for the mask).
pub const CUTOUT_ATTRIBUTES: [vk::VertexInputAttributeDescription; 7] =
    [POSITION, UV, model_column(0), model_column(1), model_column(2), model_column(3), VIEW];

/// `FrameData` (std140, set 0 binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    /// xyz: the camera's unit forward vector (a fragment's view depth is along it).
    pub view_forward: [f32; 4],
    /// Tiles along x and y, depth slices, tile side in pixels (`ClusterGrid`).
    pub cluster_grid: [u32; 4],
    /// A fragment's depth slice is floor(log2(depth)·scale + bias).
    pub slice_scale: f32,
    pub slice_bias: f32,
    pub debug_mode: u32,
    pub debug_light: u32,
    /// `SKIP_*` bits.
    pub skips: u32,
    pub shadow_ambient_reduce: f32,
    /// The main pass's samples per pixel (a cut-out's coverage is tested at each).
    pub samples: u32,
    pub _pad: u32,
    /// Each light slot's light (`light_slots.rs`; unused slots name light 0).
    pub slot_lights: [u32; 4],
    /// A copy of each slot's light from the lights buffer: the shadowed lights' code reads its
    /// light from this block, where every lane reads the same values, not from the storage
    /// buffer (on lavapipe a loop over the lanes: `BINDING_SHADOW_VIEWS`).
    pub slot_light_data: [GpuLight; MAX_LIGHT_SLOTS as usize],
}

/// One element of `ClusterData.clusters[]` (std430): a cluster's list of lights in
/// `ClusterLightData` and the ambient of the lights it does not list (`render/clusters.rs`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuCluster {
    /// rgb: Σ R_a·k_a of the lights not in the list (w unused).
    pub ambient_rest: [f32; 4],
    pub first: u32,
    pub count: u32,
    /// The list's first `unshadowed` lights have no shadow layer (the lit shader visits them in
    /// a loop without shadow code).
    pub unshadowed: u32,
    /// Bit j: the list holds light slot j's light (`light_slots.rs`).
    pub slots: u32,
}

impl GpuCluster {
    pub fn new(ambient: Vec3, first: u32, count: u32, unshadowed: u32) -> Self {
        Self { ambient_rest: v4(ambient, 0.0), first, count, unshadowed, slots: 0 }
    }

    pub fn ambient(&self) -> Vec3 {
        Vec3::from_slice(&self.ambient_rest[..3])
    }
}

/// The uniform block of `MAX_SHADOW_VIEWS` views fits 64 KiB (`BINDING_SHADOW_VIEWS`).
const _: () = assert!(MAX_SHADOW_VIEWS as usize * std::mem::size_of::<GpuShadowView>() <= 65536);

/// One element of `ShadowViewData.shadow_views[]` (std140, a uniform block): a light view of one
/// layer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuShadowView {
    pub view_proj: [[f32; 4]; 4],
    /// World size of one texel at distance 1 (perspective), or of one texel (orthographic).
    pub texel_size: f32,
    /// 1: perspective, 0: orthographic.
    pub perspective: u32,
    pub near: f32,
    pub far: f32,
    pub depth_layer: f32,
    /// -1: none.
    pub transparent_layer: f32,
    pub uv_scale: f32,
    /// S11's normal offset in texels.
    pub normal_offset: f32,
    /// World units; directional lights: tan of the angular radius.
    pub light_radius: f32,
    pub resolution: f32,
    pub transmittance_layer: f32,
    /// The nearest depth a transparent caster of this view reaches (reversed Z), 0: none.
    pub transparent_depth: f32,
    /// The box around this view's transparent casters in uv (min x, min y, max x, max y).
    pub transparent_rect: [f32; 4],
    /// A directional light's cascade (`cascades.rs`): the view depths where its hand-over band
    /// starts and where it ends; `f32::MAX` for views that are not cascades.
    pub cascade: [f32; 4],
    /// Transparent receivers (`ShadowLayer::receivers`): object indices, `u32::MAX` for none.
    pub receiver_objects: [u32; 4],
    /// The transmittance layer of each receiver, -1: none.
    pub receiver_layers: [f32; 4],
}

/// `ShadowPush` (push constants of the shadow and transmittance passes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct ShadowPush {
    pub colour: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<ShadowPush>() <= PUSH_CONSTANT_LIMIT);

/// What the main pass needs to know about a light's shadow.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightShadowInfo {
    /// Index of the first view in the shadow view buffer.
    pub first_view: u32,
    /// 0: no shadow; 1: spot or directional; 6: point.
    pub view_count: u32,
    /// FILTER_*.
    pub filter: u32,
    /// PCF kernel side, or Poisson radius in texels.
    pub filter_size: f32,
}

/// One element of `LightData.lights[]` (std430, set 0 binding 1).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuLight {
    pub position: [f32; 4],
    pub direction: [f32; 4],
    pub ambient: [f32; 4],
    pub diffuse: [f32; 4],
    pub specular: [f32; 4],
    pub attenuation: [f32; 3],
    pub range: f32,
    pub cos_outer: f32,
    pub cos_inner: f32,
    pub filter_size: f32,
    /// 1: `range` is the light's explicit range and windows its direct term; 0: computed, no window.
    pub windowed: f32,
    /// `LIGHT_*`.
    pub kind: u32,
    pub first_shadow_view: u32,
    pub shadow_view_count: u32,
    /// `FILTER_*`.
    pub shadow_filter: u32,
}

/// `Push` (push constants): a draw's material (its objects' transforms are in `instances.rs`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct PushConstants {
    pub diffuse: [f32; 4],
    pub specular: [f32; 4],
    pub flags: [u32; 4],
}

/// The guaranteed minimum of maxPushConstantsSize, and lavapipe's exact limit.
pub const PUSH_CONSTANT_LIMIT: usize = 128;
const _: () = assert!(std::mem::size_of::<PushConstants>() <= PUSH_CONSTANT_LIMIT);

pub(super) fn v4(v: Vec3, w: f32) -> [f32; 4] {
    Vec4::from((v, w)).to_array()
}

impl FrameUniforms {
    pub fn new(view_proj: Mat4, eye: Vec3, forward: Vec3, reduce: f32) -> Self {
        Self {
            view_proj: view_proj.to_cols_array_2d(),
            eye: v4(eye, 1.0),
            view_forward: v4(forward, 0.0),
            cluster_grid: [1, 1, 1, 1],
            slice_scale: 0.0,
            slice_bias: 0.0,
            debug_mode: DEBUG_OFF,
            debug_light: 0,
            skips: 0,
            shadow_ambient_reduce: reduce,
            samples: 1,
            _pad: 0,
            slot_lights: [0; 4],
            slot_light_data: [bytemuck::Zeroable::zeroed(); MAX_LIGHT_SLOTS as usize],
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;
    use std::mem::{offset_of, size_of};

    use super::*;

    /// Member offsets of every named struct in a SPIR-V module: struct name -> [(member, offset)].
    /// Only the three instructions needed are decoded: OpName (5), OpMemberName (6) and
    /// OpMemberDecorate (72) with decoration Offset (35).
    fn member_offsets(spirv: &[u8]) -> HashMap<String, Vec<(String, u32)>> {
        let words: Vec<u32> = spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
        let string = |w: &[u32]| -> String {
            let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).take_while(|&b| b != 0).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        };
        let mut names = HashMap::new();
        let mut member_names: HashMap<(u32, u32), String> = HashMap::new();
        let mut offsets: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
        let mut i = 5;
        while i < words.len() {
            let count = (words[i] >> 16) as usize;
            let op = words[i] & 0xffff;
            let ins = &words[i..i + count];
            match op {
                5 => {
                    names.insert(ins[1], string(&ins[2..]));
                }
                6 => {
                    member_names.insert((ins[1], ins[2]), string(&ins[3..]));
                }
                72 if ins[3] == 35 => offsets.entry(ins[1]).or_default().push((ins[2], ins[4])),
                _ => {}
            }
            i += count.max(1);
        }
        offsets
            .into_iter()
            .filter_map(|(id, members)| {
                let name = names.get(&id)?.clone();
                let mut m: Vec<_> = members
                    .into_iter()
                    .map(|(idx, off)| (member_names.get(&(id, idx)).cloned().unwrap_or_default(), off))
                    .collect();
                m.sort_by_key(|x| x.1);
                Some((name, m))
            })
            .collect()
    }

    /// Every descriptor a SPIR-V module declares: name -> (set, binding, kind). The name is the
    /// block's type name for buffers (`FrameData`), the variable's for images (`shadow_map`);
    /// kind is "uniform" (a Block in Uniform storage), "storage" (a BufferBlock, or StorageBuffer
    /// storage) or "image" (UniformConstant). Decoded: OpName (5), OpTypePointer (32),
    /// OpVariable (59), OpDecorate (71) with Block (2), BufferBlock (3), Binding (33) and
    /// DescriptorSet (34).
    fn resources(spirv: &[u8]) -> HashMap<String, (u32, u32, &'static str)> {
        let words: Vec<u32> = spirv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        assert_eq!(words[0], 0x0723_0203, "SPIR-V magic");
        let string = |w: &[u32]| -> String {
            let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).take_while(|&b| b != 0).collect();
            String::from_utf8_lossy(&bytes).into_owned()
        };
        let (mut names, mut pointers, mut variables) = (HashMap::new(), HashMap::new(), Vec::new());
        let (mut sets, mut bindings, mut blocks) = (HashMap::new(), HashMap::new(), HashMap::new());
        let mut i = 5;
        while i < words.len() {
            let count = (words[i] >> 16) as usize;
            let ins = &words[i..i + count];
            match (words[i] & 0xffff, ins.get(2)) {
                (5, _) => drop(names.insert(ins[1], string(&ins[2..]))),
                (32, _) => drop(pointers.insert(ins[1], ins[3])),
                (59, _) => variables.push((ins[1], ins[2], ins[3])),
                (71, Some(34)) => drop(sets.insert(ins[1], ins[3])),
                (71, Some(33)) => drop(bindings.insert(ins[1], ins[3])),
                (71, Some(&d @ (2 | 3))) => drop(blocks.insert(ins[1], d)),
                _ => {}
            }
            i += count.max(1);
        }
        variables
            .into_iter()
            .filter_map(|(pointer, id, storage)| {
                let (set, binding) = (*sets.get(&id)?, *bindings.get(&id)?);
                let pointee = pointers.get(&pointer).copied().unwrap_or_default();
                let (name, kind) = match (storage, blocks.get(&pointee)) {
                    (0, _) => (names.get(&id)?.clone(), "image"),
                    (12, _) | (_, Some(3)) => (names.get(&pointee)?.clone(), "storage"),
                    _ => (names.get(&pointee)?.clone(), "uniform"),
                };
                Some((name, (set, binding, kind)))
            })
            .collect()
    }

    /// Every shader build.rs compiled (variants included), by file name.
    fn compiled_shaders() -> Vec<(String, Vec<u8>)> {
        let mut shaders: Vec<_> = std::fs::read_dir(env!("OUT_DIR"))
            .expect("OUT_DIR")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "spv"))
            .map(|p| {
                let name = p.file_name().unwrap_or_default().to_string_lossy().into_owned();
                (name, std::fs::read(&p).expect("a compiled shader"))
            })
            .collect();
        shaders.sort();
        shaders
    }

    // If this fails, a shader declares a descriptor at a set, binding or type that the Rust side
    // (constants.rs, the descriptor set layouts built from it) does not write there: the draw
    // would read another resource, or validation would fail on the first frame using it. Every
    // compiled shader is checked, and a resource missing from the table fails too, so a new one
    // must be added here with its constants.
    #[test]
    fn every_shader_declares_its_descriptors_where_the_constants_put_them() {
        use crate::render::constants::*;
        let expected: HashMap<&str, (u32, u32, &str)> = [
            ("FrameData", (SET_FRAME, BINDING_FRAME_UBO, "uniform")),
            ("LightData", (SET_FRAME, BINDING_LIGHTS, "storage")),
            ("ClusterData", (SET_FRAME, BINDING_CLUSTERS, "storage")),
            ("ClusterLightData", (SET_FRAME, BINDING_CLUSTER_LIGHTS, "storage")),
            ("diffuse_texture", (SET_MATERIAL, BINDING_DIFFUSE_TEXTURE, "image")),
            ("specular_texture", (SET_MATERIAL, BINDING_SPECULAR_TEXTURE, "image")),
            ("cutout_mask", (SET_MATERIAL, BINDING_CUTOUT_MASK, "image")),
            ("ShadowViewData", (SET_SHADOW, BINDING_SHADOW_VIEWS, "uniform")),
            ("shadow_map", (SET_SHADOW, BINDING_SHADOW_MAP, "image")),
            ("shadow_depth", (SET_SHADOW, BINDING_SHADOW_DEPTH, "image")),
            ("transmittance_map", (SET_SHADOW, BINDING_TRANSMITTANCE, "image")),
            ("shadow_minmax", (SET_SHADOW, BINDING_SHADOW_HIERARCHY, "image")),
            ("depth_layers", (0, HIERARCHY_SOURCE, "image")),
            ("atlas", (0, HIERARCHY_TARGET, "image")),
            ("ShadowPassViews", (SET_SHADOW_PASS, BINDING_SHADOW_PASS_VIEWS, "uniform")),
            ("resolved", (SET_PRESENT, BINDING_PRESENT_IMAGE, "image")),
            ("layer_depth", (SET_PRESENT, BINDING_PRESENT_IMAGE, "image")),
        ]
        .into_iter()
        .collect();
        let shaders = compiled_shaders();
        assert!(shaders.len() >= 14, "{} compiled shaders", shaders.len());
        let mut seen = 0;
        for (file, spirv) in &shaders {
            for (name, got) in resources(spirv) {
                let want = expected.get(name.as_str()).unwrap_or_else(|| panic!("{file}: {name} is not in the table"));
                assert_eq!(got, *want, "{file}: {name} (set, binding, kind)");
                seen += 1;
            }
        }
        assert!(seen >= 40, "only {seen} descriptors found: is the decoder still reading them?");
    }

    // If this fails, a shader's copy of an interface block (they come from one include, but a
    // shader could declare its own) disagrees with its Rust twin: checked in every compiled
    // shader that has the block.
    #[test]
    fn every_shader_copy_of_a_block_matches_its_rust_twin() {
        let twins: [(&str, Vec<(&str, usize)>); 6] = [
            (
                "Push",
                vec![
                    ("diffuse", offset_of!(PushConstants, diffuse)),
                    ("specular", offset_of!(PushConstants, specular)),
                    ("flags", offset_of!(PushConstants, flags)),
                ],
            ),
            (
                "FrameData",
                vec![
                    ("view_proj", offset_of!(FrameUniforms, view_proj)),
                    ("eye", offset_of!(FrameUniforms, eye)),
                    ("view_forward", offset_of!(FrameUniforms, view_forward)),
                    ("cluster_grid", offset_of!(FrameUniforms, cluster_grid)),
                    ("slice_scale", offset_of!(FrameUniforms, slice_scale)),
                    ("slice_bias", offset_of!(FrameUniforms, slice_bias)),
                    ("debug_mode", offset_of!(FrameUniforms, debug_mode)),
                    ("debug_light", offset_of!(FrameUniforms, debug_light)),
                    ("skips", offset_of!(FrameUniforms, skips)),
                    ("shadow_ambient_reduce", offset_of!(FrameUniforms, shadow_ambient_reduce)),
                    ("samples", offset_of!(FrameUniforms, samples)),
                    ("slot_lights", offset_of!(FrameUniforms, slot_lights)),
                    ("slot_light_data", offset_of!(FrameUniforms, slot_light_data)),
                ],
            ),
            (
                "Cluster",
                vec![
                    ("ambient_rest", offset_of!(GpuCluster, ambient_rest)),
                    ("first", offset_of!(GpuCluster, first)),
                    ("count", offset_of!(GpuCluster, count)),
                    ("unshadowed", offset_of!(GpuCluster, unshadowed)),
                    ("slots", offset_of!(GpuCluster, slots)),
                ],
            ),
            (
                "Light",
                vec![
                    ("position", offset_of!(GpuLight, position)),
                    ("direction", offset_of!(GpuLight, direction)),
                    ("ambient", offset_of!(GpuLight, ambient)),
                    ("diffuse", offset_of!(GpuLight, diffuse)),
                    ("specular", offset_of!(GpuLight, specular)),
                    ("attenuation", offset_of!(GpuLight, attenuation)),
                    ("range", offset_of!(GpuLight, range)),
                    ("cos_outer", offset_of!(GpuLight, cos_outer)),
                    ("cos_inner", offset_of!(GpuLight, cos_inner)),
                    ("filter_size", offset_of!(GpuLight, filter_size)),
                    ("windowed", offset_of!(GpuLight, windowed)),
                    ("kind", offset_of!(GpuLight, kind)),
                    ("first_shadow_view", offset_of!(GpuLight, first_shadow_view)),
                    ("shadow_view_count", offset_of!(GpuLight, shadow_view_count)),
                    ("shadow_filter", offset_of!(GpuLight, shadow_filter)),
                ],
            ),
            (
                "ShadowView",
                vec![
                    ("view_proj", offset_of!(GpuShadowView, view_proj)),
                    ("texel_size", offset_of!(GpuShadowView, texel_size)),
                    ("perspective", offset_of!(GpuShadowView, perspective)),
                    ("near", offset_of!(GpuShadowView, near)),
                    ("far", offset_of!(GpuShadowView, far)),
                    ("depth_layer", offset_of!(GpuShadowView, depth_layer)),
                    ("transparent_layer", offset_of!(GpuShadowView, transparent_layer)),
                    ("uv_scale", offset_of!(GpuShadowView, uv_scale)),
                    ("normal_offset", offset_of!(GpuShadowView, normal_offset)),
                    ("light_radius", offset_of!(GpuShadowView, light_radius)),
                    ("resolution", offset_of!(GpuShadowView, resolution)),
                    ("transmittance_layer", offset_of!(GpuShadowView, transmittance_layer)),
                    ("transparent_depth", offset_of!(GpuShadowView, transparent_depth)),
                    ("transparent_rect", offset_of!(GpuShadowView, transparent_rect)),
                    ("cascade", offset_of!(GpuShadowView, cascade)),
                    ("receiver_objects", offset_of!(GpuShadowView, receiver_objects)),
                    ("receiver_layers", offset_of!(GpuShadowView, receiver_layers)),
                ],
            ),
            ("ShadowPush", vec![("colour", offset_of!(ShadowPush, colour))]),
        ];
        let mut found: HashMap<&str, Vec<String>> = HashMap::new();
        for (file, spirv) in compiled_shaders() {
            let blocks = member_offsets(&spirv);
            for (block, members) in &twins {
                let Some(glsl) = blocks.get(*block) else { continue };
                found.entry(block).or_default().push(file.clone());
                let glsl: Vec<(&str, usize)> = glsl.iter().map(|(n, o)| (n.as_str(), *o as usize)).collect();
                assert_eq!(&glsl, members, "{file}: {block} (member, offset)");
            }
        }
        // Blocks that a shader uses must be found in it (an unused block is compiled out).
        let has = |block: &str, file: &str| found.get(block).is_some_and(|f| f.iter().any(|x| x == file));
        for file in ["lit.frag.spv", "lit_shadow.frag.spv", "lit_textured_shadow_transmit.frag.spv"] {
            assert!(has("Push", file) && has("Light", file) && has("Cluster", file), "{file}: {found:?}");
        }
        for file in ["lit_shadow.frag.spv", "shadow.vert.spv", "shadow_layered.vert.spv"] {
            assert!(has("ShadowView", file), "{file}: ShadowView not found");
        }
        // The shadow vertex shaders declare the push block (one include) but read nothing of it.
        assert!(has("ShadowPush", "transmit.frag.spv"), "transmit.frag.spv: ShadowPush not found");
        assert!(has("FrameData", "lit.vert.spv"));
    }

    // If this fails, a Rust interface struct changed size: push constants past the guaranteed
    // 128 bytes, or a storage-buffer element whose std430 stride (a multiple of 16) the array
    // indexing in the shaders would not match.
    #[test]
    fn interface_structs_have_the_sizes_the_shaders_assume() {
        assert_eq!(size_of::<PushConstants>(), 48);
        assert!(size_of::<PushConstants>() <= PUSH_CONSTANT_LIMIT);
        assert_eq!(size_of::<GpuLight>(), 128);
        assert_eq!(size_of::<GpuShadowView>(), 176);
        assert_eq!(size_of::<FrameUniforms>(), 160 + 4 * 128);
        assert_eq!(size_of::<GpuCluster>(), 32);
    }

    // If this fails, the vertex attributes would read garbage.
    #[test]
    fn vertex_is_tightly_packed() {
        assert_eq!(size_of::<Vertex>(), 32);
        assert_eq!(offset_of!(Vertex, normal), 12);
        assert_eq!(offset_of!(Vertex, uv), 24);
    }
}
