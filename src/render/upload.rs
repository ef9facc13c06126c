//! Scene data on the GPU: one vertex and index buffer per mesh, one sampled image per texture,
//! one descriptor set per textured material, and the light storage buffer. Built once per scene
//! through the staging path; everything here is immutable afterwards.

use std::sync::Arc;

use ash::vk;
use glam::Vec3;

use super::bounds::Aabb;
use super::chunks::{self, Chunk};
use super::constants::*;
use super::gpu_types::{GpuLight, LightShadowInfo, Vertex, v4};
use super::light_views::light_range;
use crate::scene::{ColourSource, Light, LightKind, Mesh, Scene, primitives};
use crate::vk::commands::{upload_buffer, upload_image};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, write_image};
use crate::vk::image::ImageDesc;
use crate::vk::{Buffer, Device, Image, ImageView, Recorder, Result, SamplerDesc};

pub struct GpuMesh {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
    /// A planar mesh drawn by one object: its index buffer in chunks (`chunks.rs`), which the
    /// opaque pass may draw with different shaders. Empty otherwise.
    pub chunks: Vec<Chunk>,
    /// Where a chunked mesh tiles a rectangle: the two triangles after its own indices
    /// (`chunks::outline`), which the shadow passes draw instead, and the opaque pass wherever it
    /// draws the mesh whole.
    pub outline: Option<(u32, u32)>,
    /// A chunked mesh's tree of cuts (`chunks::Region`), and per region the index range of its
    /// outline (after the mesh's outline) where it has one.
    pub regions: Vec<chunks::Region>,
    pub region_outlines: Vec<Option<(u32, u32)>>,
    /// The mesh's triangles with each vertex replaced by the first of its position (`welded`),
    /// after the outlines, where that leaves fewer vertices to shade: a shadow pass reads only
    /// positions, so a cube's 24 vertices (four per face, for the faces' normals) are 8 there.
    pub welded: Option<(u32, u32)>,
    /// Indices in the buffer: `index_count`, the outlines' and the welded triangles' after them.
    buffer_indices: u32,
}

/// Meshes of at most this many vertices are welded for the shadow passes (`welded`): the map of
/// positions it builds grows with the mesh, and a big mesh is loaded within a memory bound
/// (docs/PERF.md, "A 10-million-triangle OBJ"); the meshes it pays for are small and repeated.
const WELD_VERTICES: usize = 1 << 16;

/// `indices` with each vertex of `mesh` replaced by the first at its position
/// (`Mesh::first_at_position`: bit for bit, so the shadow passes rasterise the same triangles),
/// where that leaves at most three quarters of its vertices; `None` otherwise, or for an index
/// past them.
fn welded(mesh: &Mesh, indices: &[u32]) -> Option<Vec<u32>> {
    if mesh.positions.len() > WELD_VERTICES || indices.is_empty() {
        return None;
    }
    let (first, positions) = mesh.first_at_position();
    if positions * 4 > mesh.positions.len() * 3 {
        return None;
    }
    indices.iter().map(|&i| first.get(i as usize).copied()).collect()
}

impl GpuMesh {
    /// `chunk_plane`: the plane of a planar mesh to split into chunks (`chunks::chunk`), `None`
    /// to keep it whole.
    pub fn new(device: &Arc<Device>, name: &str, mesh: &Mesh, chunk_plane: Option<(Vec3, f32)>) -> Result<Self> {
        let mut split = chunks::chunk(mesh, chunk_plane);
        let outline = split.as_ref().zip(chunk_plane).and_then(|(_, p)| chunks::outline(mesh, p));
        let mut region_outlines = Vec::new();
        // Region outlines that reach past their inner edges (`chunks::overlapped`): four
        // vertices each, after the mesh's own.
        let mut overlap: Vec<(Vec3, glam::Vec2, Vec3)> = Vec::new();
        let drawn = split.as_ref().map_or(mesh.indices.len(), |c| c.indices.len()) as u32;
        let (indices, chunks, regions) = match &mut split {
            Some(c) => {
                c.indices.extend(outline.iter().flatten());
                for r in &c.regions {
                    region_outlines.push(r.outline.map(|o| {
                        let first = c.indices.len() as u32;
                        match chunks::overlapped(mesh, o, outline) {
                            Some(corners) => {
                                let base = (mesh.positions.len() + overlap.len()) as u32;
                                for (k, (p, uv)) in corners.into_iter().enumerate() {
                                    let corner = chunks::corners(o)[k] as usize;
                                    let n = mesh.normals.get(corner).copied().unwrap_or(Vec3::Y);
                                    overlap.push((p, uv, n));
                                }
                                c.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
                            }
                            None => c.indices.extend(o),
                        }
                        (first, 6)
                    }));
                }
                (&c.indices, c.chunks.clone(), std::mem::take(&mut c.regions))
            }
            None => (&mesh.indices, Vec::new(), Vec::new()),
        };
        // A chunked mesh with an outline is drawn into shadow layers as its outline (four vertices).
        let welded = if outline.is_some() { None } else { welded(mesh, &indices[..drawn as usize]) };
        let mut indices = std::borrow::Cow::Borrowed(indices);
        let welded = welded.map(|w| {
            let first = indices.len() as u32;
            indices.to_mut().extend_from_slice(&w);
            (first, w.len() as u32)
        });
        let vertices: Vec<Vertex> = mesh
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| Vertex {
                position: p.to_array(),
                normal: mesh.normals.get(i).copied().unwrap_or(Vec3::Y).to_array(),
                uv: mesh.uvs.get(i).map_or([0.0; 2], |uv| uv.to_array()),
            })
            .chain(overlap.iter().map(|(p, uv, n)| Vertex {
                position: p.to_array(),
                normal: n.to_array(),
                uv: uv.to_array(),
            }))
            .collect();
        // An empty mesh still gets valid (tiny) buffers; it just draws nothing.
        let vertex_bytes: &[u8] = if vertices.is_empty() { &[0; 32] } else { bytemuck::cast_slice(&vertices) };
        let index_bytes: &[u8] = if indices.is_empty() { &[0; 4] } else { bytemuck::cast_slice(&indices) };
        Ok(Self {
            vertices: upload_buffer(
                device,
                &format!("{name} vertices"),
                vertex_bytes,
                vk::BufferUsageFlags::VERTEX_BUFFER,
            )?,
            indices: upload_buffer(
                device,
                &format!("{name} indices"),
                index_bytes,
                vk::BufferUsageFlags::INDEX_BUFFER,
            )?,
            index_count: drawn,
            chunks,
            outline: outline.map(|_| (drawn, 6)),
            regions,
            region_outlines,
            welded,
            buffer_indices: indices.len() as u32,
        })
    }

    pub fn draw(&self, rec: &Recorder<'_>) {
        self.draw_instanced(rec, 1, 0);
    }

    /// `count` instances starting at `first` (the layered shadow pass: one per light view).
    pub fn draw_instanced(&self, rec: &Recorder<'_>, count: u32, first: u32) {
        if self.index_count > 0 {
            rec.draw_indexed(&self.vertices, &self.indices, (0, self.index_count), count, first);
        }
    }

    /// `count` instances from `first` into a shadow layer: the mesh, its outline where it has
    /// one, or, with `weld`, its welded triangles where it has them (not for a cut-out caster,
    /// whose mask reads each vertex's coordinate).
    pub fn draw_caster(&self, rec: &Recorder<'_>, count: u32, first: u32, weld: bool) {
        match (self.outline, self.welded.filter(|_| weld)) {
            (Some(range), _) | (None, Some(range)) => {
                rec.draw_indexed(&self.vertices, &self.indices, range, count, first)
            }
            (None, None) => self.draw_instanced(rec, count, first),
        }
    }

    /// Indices `range` (first, count: a run of chunks or an outline, never the welded triangles,
    /// which have no normals or coordinates) of `count` instances from `first`.
    pub fn draw_range(&self, rec: &Recorder<'_>, range: (u32, u32), count: u32, first: u32) {
        let end = self.welded.map_or(self.buffer_indices, |w| w.0);
        if range.1 > 0 && range.0.saturating_add(range.1) <= end {
            rec.draw_indexed(&self.vertices, &self.indices, range, count, first);
        }
    }
}

pub struct GpuTexture {
    pub view: ImageView,
    pub image: Image,
}

impl GpuTexture {
    /// sRGB-encoded RGBA8 texels, decoded to linear by the sampler before filtering (S6).
    fn new(device: &Arc<Device>, name: &str, width: u32, height: u32, levels: &[&[u8]]) -> Result<Self> {
        Self::with_format(device, name, vk::Format::R8G8B8A8_SRGB, (width, height), levels)
    }

    fn with_format(
        device: &Arc<Device>,
        name: &str,
        format: vk::Format,
        (width, height): (u32, u32),
        levels: &[&[u8]],
    ) -> Result<Self> {
        let desc = ImageDesc::new_2d(vk::Extent2D { width, height }, format, vk::ImageUsageFlags::SAMPLED);
        let image = upload_image(device, name, desc, levels)?;
        let view = image.view(name)?;
        Ok(Self { view, image })
    }
}

pub struct SceneGpu {
    pub meshes: Vec<GpuMesh>,
    /// Per object: the world plane (unit normal n, offset d: n·p = d) its mesh lies on, if it is
    /// planar (`chunks::plane_of`): such an object cannot shadow itself.
    pub planes: Vec<Option<(Vec3, f32)>>,
    /// Per object: the world boxes of its mesh's chunks (empty for a mesh drawn whole), computed
    /// once: objects do not move.
    pub chunk_boxes: Vec<Vec<Aabb>>,
    /// The corners of each chunk's mesh-space box in the world (`receivers::oriented`), as
    /// `chunk_boxes`: the receiver tiers' solids.
    pub chunk_corners: Vec<Vec<[Vec3; 8]>>,
    /// Per object: a closed, outward-facing mesh (`Mesh::is_closed`) not mirrored by its
    /// transform (a negative determinant turns its winding inside out), so seen from outside its
    /// back faces may be culled. Decided once: meshes and transforms do not change.
    pub closed: Vec<bool>,
    /// The small sphere drawn at each point/spot light.
    pub marker_mesh: GpuMesh,
    /// `Some` for materials with at least one texture or a cut-out mask.
    pub material_sets: Vec<Option<vk::DescriptorSet>>,
    pub lights: Buffer,
    /// What `lights` holds, kept on the CPU: the frame's uniforms copy the slots' lights from it.
    pub light_data: Vec<GpuLight>,
    _pool: Option<DescriptorPool>,
    _textures: Vec<GpuTexture>,
    /// Cut-out masks (`R8_UNORM`), per texture index that some material uses as its mask.
    _masks: Vec<GpuTexture>,
    _white: Option<GpuTexture>,
}

impl SceneGpu {
    pub fn new(
        device: &Arc<Device>,
        scene: &Scene,
        material_layout: &DescriptorSetLayout,
        shadow_info: &[LightShadowInfo],
    ) -> Result<Self> {
        // Only a mesh one object draws is chunked: chunks are drawn per object, and instanced
        // meshes stay one draw for all their objects.
        let mut users = vec![0usize; scene.meshes.len()];
        for o in &scene.objects {
            if let Some(u) = users.get_mut(o.mesh) {
                *u += 1;
            }
        }
        let mesh_planes: Vec<Option<(Vec3, f32)>> = scene.meshes.iter().map(chunks::plane_of).collect();
        let meshes = scene
            .meshes
            .iter()
            .enumerate()
            .map(|(i, m)| {
                GpuMesh::new(device, &format!("mesh {i} {}", m.name), m, mesh_planes[i].filter(|_| users[i] == 1))
            })
            .collect::<Result<Vec<_>>>()?;
        let planes = scene
            .objects
            .iter()
            .map(|o| mesh_planes.get(o.mesh).copied().flatten().and_then(|p| world_plane(o.transform, p)))
            .collect();
        let marker = primitives::build(primitives::Primitive::Sphere { segments: 16, rings: 8 });
        let marker_mesh = GpuMesh::new(device, "light marker", &marker, None)?;

        let textures = scene
            .textures
            .iter()
            .map(|t| {
                let levels: Vec<&[u8]> = t.levels.iter().map(|l| l.as_slice()).collect();
                GpuTexture::new(device, &format!("texture {}", t.name), t.width, t.height, &levels)
            })
            .collect::<Result<Vec<_>>>()?;

        // Trilinear, repeating, anisotropic where the device has it.
        let sampler = device.sampler(&SamplerDesc {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::LINEAR,
            address: [vk::SamplerAddressMode::REPEAT; 3],
            border: vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
            compare: None,
            all_levels: true,
            max_anisotropy: Some(8),
        })?;
        // Masks are read at their base level (`cutout.glsl`), bilinear as the CPU reference reads
        // them, and never anisotropically: lavapipe's anisotropic filter spreads even an
        // explicit-level lookup along the pixel's footprint, which moves a minified mask's edges
        // by several texels.
        let mask_sampler = device.sampler(&SamplerDesc {
            filter: vk::Filter::LINEAR,
            mipmap: vk::SamplerMipmapMode::NEAREST,
            address: [vk::SamplerAddressMode::REPEAT; 3],
            border: vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
            compare: None,
            all_levels: false,
            max_anisotropy: None,
        })?;

        // One mask per texture some material cuts out with: its mask channel alone, linear.
        let mut mask_of = std::collections::HashMap::new();
        let mut masks = Vec::new();
        for t in scene.materials.iter().filter_map(|m| m.cutout) {
            let Some(image) = scene.textures.get(t).filter(|_| !mask_of.contains_key(&t)) else { continue };
            let texels = image.mask_texels();
            let name = format!("cut-out mask {}", image.name);
            let size = (image.width, image.height);
            mask_of.insert(t, masks.len());
            masks.push(GpuTexture::with_format(device, &name, vk::Format::R8_UNORM, size, &[&texels])?);
        }

        let textured: Vec<usize> = scene
            .materials
            .iter()
            .enumerate()
            .filter(|(_, m)| {
                matches!(m.diffuse, ColourSource::Texture(_))
                    || matches!(m.specular, ColourSource::Texture(_))
                    || m.is_cutout()
            })
            .map(|(i, _)| i)
            .collect();
        let mut material_sets = vec![None; scene.materials.len()];
        let (pool, white) = if textured.is_empty() {
            // No textured material: no pool, no sets, no placeholder texture (S21).
            (None, None)
        } else {
            // Both samplers are statically used by the textured shader, so a material with only
            // one texture binds this 1×1 white image for the other (and, as its mask, where it
            // has none: lavapipe reads every binding of a bound set).
            let white = GpuTexture::new(device, "white 1x1", 1, 1, &[&[255, 255, 255, 255]])?;
            let n = textured.len() as u32;
            let pool = DescriptorPool::new(
                device,
                n,
                &[vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 3 * n }],
            )?;
            let layouts = vec![material_layout.raw; textured.len()];
            let sets = pool.allocate(&layouts)?;
            for (&mi, &set) in textured.iter().zip(&sets) {
                let m = &scene.materials[mi];
                let view_of = |c: &ColourSource| match c {
                    ColourSource::Texture(t) => textures.get(*t).map_or(white.view.raw, |t| t.view.raw),
                    ColourSource::Constant(_) => white.view.raw,
                };
                write_image(device, set, BINDING_DIFFUSE_TEXTURE, view_of(&m.diffuse), sampler);
                write_image(device, set, BINDING_SPECULAR_TEXTURE, view_of(&m.specular), sampler);
                let mask = m.cutout.and_then(|t| mask_of.get(&t)).map_or(white.view.raw, |&i| masks[i].view.raw);
                write_image(device, set, BINDING_CUTOUT_MASK, mask, mask_sampler);
                material_sets[mi] = Some(set);
            }
            (Some(pool), Some(white))
        };

        let (lights, light_data) = lights_buffer(device, scene, shadow_info)?;
        let closed_mesh: Vec<bool> = scene.meshes.iter().map(|m| m.is_closed()).collect();
        // A cut-out opens its surface: its back faces can show.
        let cut = |o: &crate::scene::Object| scene.materials.get(o.material).is_some_and(|m| m.is_cutout());
        let closed =
            scene.objects.iter().map(|o| closed_mesh[o.mesh] && o.transform.determinant() > 0.0 && !cut(o)).collect();
        let chunk_boxes = scene
            .objects
            .iter()
            .map(|o| meshes[o.mesh].chunks.iter().map(|c| c.bounds.transformed(o.transform)).collect())
            .collect();
        let chunk_corners = scene
            .objects
            .iter()
            .map(|o| meshes[o.mesh].chunks.iter().map(|c| super::receivers::oriented(&c.bounds, o.transform)).collect())
            .collect();
        Ok(Self {
            meshes,
            planes,
            chunk_boxes,
            chunk_corners,
            closed,
            marker_mesh,
            material_sets,
            lights,
            light_data,
            _pool: pool,
            _textures: textures,
            _masks: masks,
            _white: white,
        })
    }
}

/// The mesh-space plane n·p = d through `transform`, as a world plane with a unit normal.
fn world_plane(transform: glam::Mat4, (n, d): (Vec3, f32)) -> Option<(Vec3, f32)> {
    let point = transform.transform_point3(n * d);
    let normal = transform.inverse().transpose().transform_vector3(n).try_normalize()?;
    point.is_finite().then(|| (normal, normal.dot(point)))
}

/// The lights storage buffer: every light as the shaders read it, with its shadow info; and its
/// contents (`SceneGpu::light_data`).
pub fn lights_buffer(
    device: &Arc<Device>,
    scene: &Scene,
    shadow_info: &[LightShadowInfo],
) -> Result<(Buffer, Vec<GpuLight>)> {
    let mut gpu_lights: Vec<GpuLight> = scene
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| GpuLight::from_light(l, shadow_info.get(i).copied().unwrap_or_default()))
        .collect();
    if gpu_lights.is_empty() {
        // A storage buffer cannot be empty; the shader reads none of it (count 0).
        gpu_lights.push(bytemuck::Zeroable::zeroed());
    }
    let buffer =
        upload_buffer(device, "lights", bytemuck::cast_slice(&gpu_lights), vk::BufferUsageFlags::STORAGE_BUFFER)?;
    Ok((buffer, gpu_lights))
}

/// A light as the shaders read it (`Light` in interface.glsl): here rather than beside the layout
/// in gpu_types.rs, which depends on nothing but the constants, because it needs the light's
/// range, a decision of light_views.rs.
impl GpuLight {
    /// Colours and strengths are kept apart: light through a transparent object changes the colour
    /// before the strength applies (S9).
    pub fn from_light(light: &Light, shadow: LightShadowInfo) -> Self {
        let [a, b, c] = light.attenuation;
        let (position, direction, kind, [cos_outer, cos_inner]) = match light.kind {
            LightKind::Directional { direction } => (Vec3::ZERO, direction, LIGHT_DIRECTIONAL, [0.0; 2]),
            LightKind::Point { position } => (position, Vec3::ZERO, LIGHT_POINT, [0.0; 2]),
            LightKind::Spot { position, direction, inner_deg, outer_deg } => {
                (position, direction, LIGHT_SPOT, [outer_deg.to_radians().cos(), inner_deg.to_radians().cos()])
            }
        };
        Self {
            position: v4(position, 1.0),
            direction: v4(direction, 0.0),
            ambient: v4(light.ambient, light.k_ambient),
            diffuse: v4(light.diffuse, light.k_diffuse),
            specular: v4(light.specular, light.k_specular),
            attenuation: [a, b, c],
            range: light_range(light),
            cos_outer,
            cos_inner,
            filter_size: shadow.filter_size,
            windowed: if light.range.is_some() { 1.0 } else { 0.0 },
            kind,
            first_shadow_view: shadow.first_view,
            shadow_view_count: shadow.view_count,
            shadow_filter: shadow.filter,
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::{WELD_VERTICES, welded};
    use crate::scene::primitives::{Primitive, build};

    // If this fails, the shadow passes shade a flat-faced mesh's vertices once per face (a
    // cube's 24, not its 8), or draw other triangles than the mesh's (a vertex moved to another
    // position, a triangle lost), or weld a mesh where it saves nothing.
    #[test]
    fn welding_keeps_the_triangles_and_leaves_a_vertex_per_position() {
        let cube = build(Primitive::Cube);
        let w = welded(&cube, &cube.indices).expect("a cube welds");
        assert_eq!(w.len(), cube.indices.len());
        for (a, b) in w.iter().zip(&cube.indices) {
            assert_eq!(cube.positions[*a as usize], cube.positions[*b as usize], "the same corner");
        }
        let mut used: Vec<u32> = w.clone();
        used.sort_unstable();
        used.dedup();
        assert_eq!(used.len(), 8, "a cube has 8 corners");
        // A smooth sphere shares its vertices already but for its seam and poles: too few to weld.
        let sphere = build(Primitive::Sphere { segments: 32, rings: 16 });
        assert!(welded(&sphere, &sphere.indices).is_none());
        // Bad input: an index past the vertices, and a mesh over the bound.
        assert!(welded(&cube, &[0, 1, 99]).is_none());
        assert!(welded(&cube, &[]).is_none(), "nothing to draw");
        let mut big = cube.clone();
        big.positions = vec![Vec3::ZERO; WELD_VERTICES + 1];
        assert!(welded(&big, &[0, 1, 2]).is_none());
    }
}
