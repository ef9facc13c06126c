//! The Rust twins of the GLSL interface blocks in `shaders/include/interface.glsl`, as
//! `#[repr(C)]` + bytemuck structs. `tests` below reads the compiled SPIR-V and checks every
//! member offset and block size against these structs, so the two sides cannot drift apart.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};

use super::constants::*;
use crate::scene::{Light, LightKind};

/// One vertex, interleaved: what `lit.vert` reads.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

/// `FrameData` (std140, set 0 binding 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub counts: [u32; 4],
    pub shading: [f32; 4],
}

/// One element of `ShadowViewData.shadow_views[]` (std430): a light view of one layer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuShadowView {
    pub view_proj: [[f32; 4]; 4],
    pub params: [f32; 4],
    pub layers: [f32; 4],
    pub extra: [f32; 4],
}

/// `ShadowPush` (push constants of the shadow and transmittance passes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct ShadowPush {
    pub model: [[f32; 4]; 4],
    pub colour: [f32; 4],
    pub view: [u32; 4],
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
    pub attenuation: [f32; 4],
    pub cone: [f32; 4],
    pub info: [u32; 4],
}

/// `Push` (push constants): a draw's transform and material.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct PushConstants {
    pub model: [[f32; 4]; 4],
    pub diffuse: [f32; 4],
    pub specular: [f32; 4],
    pub flags: [u32; 4],
}

/// The guaranteed minimum of maxPushConstantsSize, and lavapipe's exact limit.
pub const PUSH_CONSTANT_LIMIT: usize = 128;
const _: () = assert!(std::mem::size_of::<PushConstants>() <= PUSH_CONSTANT_LIMIT);

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    Vec4::from((v, w)).to_array()
}

impl FrameUniforms {
    pub fn new(view_proj: Mat4, eye: Vec3, light_count: u32, reduce: f32) -> Self {
        Self {
            view_proj: view_proj.to_cols_array_2d(),
            eye: v4(eye, 1.0),
            counts: [light_count, 0, 0, 0],
            shading: [reduce, 0.0, 0.0, 0.0],
        }
    }
}

impl GpuLight {
    /// Colours and strengths are kept apart: light through a transparent object changes the colour
    /// before the strength applies (S9).
    pub fn from_light(light: &Light, shadow: LightShadowInfo) -> Self {
        let [a, b, c] = light.attenuation;
        let (position, direction, kind, cone) = match light.kind {
            LightKind::Directional { direction } => (Vec3::ZERO, direction, LIGHT_DIRECTIONAL, [0.0; 4]),
            LightKind::Point { position } => (position, Vec3::ZERO, LIGHT_POINT, [0.0; 4]),
            LightKind::Spot { position, direction, inner_deg, outer_deg } => (
                position,
                direction,
                LIGHT_SPOT,
                [outer_deg.to_radians().cos(), inner_deg.to_radians().cos(), 0.0, 0.0],
            ),
        };
        let mut cone = cone;
        cone[2] = shadow.filter as f32;
        cone[3] = shadow.filter_size;
        Self {
            position: v4(position, 1.0),
            direction: v4(direction, 0.0),
            ambient: v4(light.ambient, light.k_ambient),
            diffuse: v4(light.diffuse, light.k_diffuse),
            specular: v4(light.specular, light.k_specular),
            attenuation: [a, b, c, super::light_views::light_range(light)],
            cone,
            info: [kind, shadow.first_view, shadow.view_count, 0],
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

    const LIT_FRAG: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lit.frag.spv"));
    const LIT_VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lit.vert.spv"));

    // If this fails, the GLSL `Push` block and `PushConstants` disagree: draws would read the
    // wrong material or transform.
    #[test]
    fn push_constants_match_glsl() {
        let blocks = member_offsets(LIT_FRAG);
        let push = &blocks["Push"];
        let expected = [
            ("model", offset_of!(PushConstants, model)),
            ("diffuse", offset_of!(PushConstants, diffuse)),
            ("specular", offset_of!(PushConstants, specular)),
            ("flags", offset_of!(PushConstants, flags)),
        ];
        for (name, offset) in expected {
            let glsl = push.iter().find(|m| m.0 == name).unwrap_or_else(|| panic!("member {name} in Push"));
            assert_eq!(glsl.1 as usize, offset, "Push.{name}");
        }
        assert_eq!(size_of::<PushConstants>(), 112);
        assert!(size_of::<PushConstants>() <= PUSH_CONSTANT_LIMIT);
    }

    // If this fails, the per-frame uniform block is laid out differently on the two sides.
    #[test]
    fn frame_uniforms_match_glsl() {
        let blocks = member_offsets(LIT_VERT);
        let frame = &blocks["FrameData"];
        let expected = [
            ("view_proj", offset_of!(FrameUniforms, view_proj)),
            ("eye", offset_of!(FrameUniforms, eye)),
            ("counts", offset_of!(FrameUniforms, counts)),
            ("shading", offset_of!(FrameUniforms, shading)),
        ];
        for (name, offset) in expected {
            let glsl = frame.iter().find(|m| m.0 == name).unwrap_or_else(|| panic!("member {name}"));
            assert_eq!(glsl.1 as usize, offset, "FrameData.{name}");
        }
    }

    // If this fails, lights would be read with the wrong stride or fields from the storage buffer.
    #[test]
    fn light_struct_matches_glsl() {
        let blocks = member_offsets(LIT_FRAG);
        let light = &blocks["Light"];
        let expected = [
            ("position", offset_of!(GpuLight, position)),
            ("direction", offset_of!(GpuLight, direction)),
            ("ambient", offset_of!(GpuLight, ambient)),
            ("diffuse", offset_of!(GpuLight, diffuse)),
            ("specular", offset_of!(GpuLight, specular)),
            ("attenuation", offset_of!(GpuLight, attenuation)),
            ("cone", offset_of!(GpuLight, cone)),
            ("info", offset_of!(GpuLight, info)),
        ];
        assert_eq!(light.len(), expected.len(), "Light has {} members in GLSL", light.len());
        for (name, offset) in expected {
            let glsl = light.iter().find(|m| m.0 == name).unwrap_or_else(|| panic!("member {name}"));
            assert_eq!(glsl.1 as usize, offset, "Light.{name}");
        }
        // std430 array stride = struct size rounded to 16.
        assert_eq!(size_of::<GpuLight>() % 16, 0);
    }

    const LIT_SHADOW_FRAG: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/lit_shadow.frag.spv"));
    const SHADOW_VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/shadow.vert.spv"));

    // If this fails, light views would be read with the wrong stride or fields, in the main pass
    // or in the shadow pass.
    #[test]
    fn shadow_view_matches_glsl() {
        for (spirv, block) in [(LIT_SHADOW_FRAG, "ShadowView"), (SHADOW_VERT, "ShadowViewMatrix")] {
            let blocks = member_offsets(spirv);
            let view = &blocks[block];
            let expected = [
                ("view_proj", offset_of!(GpuShadowView, view_proj)),
                ("params", offset_of!(GpuShadowView, params)),
                ("layers", offset_of!(GpuShadowView, layers)),
                ("extra", offset_of!(GpuShadowView, extra)),
            ];
            assert_eq!(view.len(), expected.len());
            for (name, offset) in expected {
                let glsl = view.iter().find(|m| m.0 == name).unwrap_or_else(|| panic!("member {name}"));
                assert_eq!(glsl.1 as usize, offset, "{block}.{name}");
            }
        }
        let push = &member_offsets(SHADOW_VERT)["ShadowPush"];
        for (name, offset) in [
            ("model", offset_of!(ShadowPush, model)),
            ("colour", offset_of!(ShadowPush, colour)),
            ("view", offset_of!(ShadowPush, view)),
        ] {
            let glsl = push.iter().find(|m| m.0 == name).unwrap_or_else(|| panic!("member {name}"));
            assert_eq!(glsl.1 as usize, offset, "ShadowPush.{name}");
        }
    }

    // If this fails, the vertex attributes would read garbage.
    #[test]
    fn vertex_is_tightly_packed() {
        assert_eq!(size_of::<Vertex>(), 32);
        assert_eq!(offset_of!(Vertex, normal), 12);
        assert_eq!(offset_of!(Vertex, uv), 24);
    }
}
