//! The min/max depth hierarchy of the shadow layers (hierarchical shadow maps): for every depth
//! layer, opaque and transparent, a mip chain whose level k texel holds the nearest and the
//! farthest stored depth of the 2^(k+1) × 2^(k+1) depth texels under it (the last texel of an
//! odd level takes the remainder). A shadow filter's first lookup reads the 2×2 texels of the
//! level that cover its footprint (`shadow.glsl`, `footprint_class`): a receiver nearer than
//! every stored depth there is fully lit and one farther than all of them fully shadowed, with no
//! tap; only the rest run the filter. Exact on the opaque layers: the class is decided only where
//! every tap the filter would take agrees. On a transparent-depth layer (after the box test of
//! `sees_transparent`) lit is as exact, and a receiver behind every transparent texel takes one
//! tap at the centre for the colour they transmit instead of the kernel's.
//!
//! Built on the GPU (`shadow_minmax.comp`, one dispatch per layer and level) right after the
//! shadow passes, over the texels those passes changed since the layer's last build (`dirty.rs`),
//! so it is cached with the layers and costs little when they re-render every frame. The whole chain
//! of a layer lives in one image level, an atlas (`level_origin`, shaders/include/
//! hierarchy_atlas.glsl), not in mip levels: on lavapipe a fragment shader read other values than
//! the stored ones from every mip level from the fifth on (docs/ARCHITECTURE.md "Hierarchical
//! shadow maps"). The atlas stays in GENERAL layout: written as a storage image level by level,
//! read by the next level and the lit shader. Its barriers are below, next to the dispatches they
//! order.

use std::sync::Arc;

use ash::vk;

use super::dirty::TexelRect;
use crate::render::constants::*;
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_images, write_storage_image};
use crate::vk::image::ImageDesc;
use crate::vk::pipeline::{Pipeline, PipelineLayout};
use crate::vk::shader::ShaderModule;
use crate::vk::{Device, Image, ImageView, Recorder, Result, SamplerDesc};

/// Two 32-bit floats: the hierarchy must hold the depth values exactly (a rounded min or max
/// would have to be rounded outwards, and would classify fewer fragments). Sampled and storage
/// use of this format are mandatory in Vulkan, so no device lacks it.
pub const HIERARCHY_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;

/// Texels read as stored (the lit shader fetches them: the sampler only completes the descriptor).
pub(super) const HIERARCHY_SAMPLER: SamplerDesc = SamplerDesc {
    filter: vk::Filter::NEAREST,
    mipmap: vk::SamplerMipmapMode::NEAREST,
    address: [vk::SamplerAddressMode::CLAMP_TO_EDGE; 3],
    border: vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
    compare: None,
    all_levels: false,
    max_anisotropy: None,
};

/// Where the chain lives between uses: GENERAL, written by the build's compute shader and read by
/// it and by the lit shader.
const GENERAL: crate::vk::commands::ImageState = crate::vk::commands::ImageState {
    layout: vk::ImageLayout::GENERAL,
    stage: vk::PipelineStageFlags::from_raw(
        vk::PipelineStageFlags::COMPUTE_SHADER.as_raw() | vk::PipelineStageFlags::FRAGMENT_SHADER.as_raw(),
    ),
    access: vk::AccessFlags::from_raw(vk::AccessFlags::SHADER_READ.as_raw() | vk::AccessFlags::SHADER_WRITE.as_raw()),
};

/// Workgroup side of `shadow_minmax.comp`.
const GROUP: u32 = 8;

/// The side of level 0 and the level count for a depth array of side `resolution`: level 0 is
/// half the depth (a filter's footprint is at least a bilinear tap's 2×2 texels), and Vulkan's
/// mip sizes (floor, at least 1) go down to 1×1.
pub fn levels(resolution: u32) -> (u32, u32) {
    let base = (resolution / 2).max(1);
    (base, base.ilog2() + 1)
}

/// The side of level `level` of a chain whose level 0 has side `base`.
pub fn level_side(level: u32, base: u32) -> u32 {
    (base >> level).max(1)
}

/// Where level `level` lies in the atlas (`hierarchy_atlas.glsl` has the same rule): level 0 at
/// the origin, level k ≥ 1 in the column right of it, each below the one before (level k starts
/// where base − base >> (k − 1) leaves room for it and the rest).
pub fn level_origin(level: u32, base: u32) -> (u32, u32) {
    if level == 0 { (0, 0) } else { (base, base - (base >> (level - 1))) }
}

/// The atlas's extent for level 0 of side `base`: level 0 and, beside it, level 1's column.
pub fn atlas_extent(base: u32) -> vk::Extent2D {
    vk::Extent2D { width: base + (base >> 1), height: base }
}

/// Bytes of the hierarchy of `layers` layers at `resolution` (for the shadow budget).
pub fn bytes(resolution: u32, layers: u32) -> u64 {
    let extent = atlas_extent(levels(resolution).0);
    u64::from(extent.width) * u64::from(extent.height) * 8 * u64::from(layers)
}

pub(super) struct Hierarchy {
    /// Every layer's atlas, for the lit shader (`shadow_minmax` in shadow.glsl) and the build.
    pub(super) view: ImageView,
    /// The build's descriptor set: the depth array (level 0's source) and the atlas.
    set: vk::DescriptorSet,
    from_depth: Pipeline,
    from_level: Pipeline,
    layout: PipelineLayout,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
    /// The side of level 0.
    base: u32,
    /// The number of levels, down to 1×1.
    count: u32,
    image: Image,
}

/// The build's push constants (`HierarchyPush` in shadow_minmax.comp).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct HierarchyPush {
    first_layer: u32,
    level: u32,
    base: u32,
    offset_x: u32,
    offset_y: u32,
}

/// The texels of level `level` (of a chain whose level 0 has side `base`) over the depth texels
/// `rect`: first and last, inclusive. A level-k texel covers 2^(k+1) depth texels per axis, and
/// the last one also the remainder of an odd side, hence the clamp.
pub fn level_span(rect: &TexelRect, level: u32, base: u32) -> ([u32; 2], [u32; 2]) {
    let last = level_side(level, base) - 1;
    let shift = (level + 1).min(31);
    let first = [(rect.lo[0] >> shift).min(last), (rect.lo[1] >> shift).min(last)];
    let end = [((rect.hi[0] - 1) >> shift).min(last), ((rect.hi[1] - 1) >> shift).min(last)];
    (first, end)
}

impl Hierarchy {
    /// The chain for `layers` depth layers of side `resolution`, read from `depth` (the depth
    /// array's view, in SHADER_READ_ONLY_OPTIMAL) with `depth_sampler`. Cleared to depth 0 (empty,
    /// as the depth array starts) and left in GENERAL.
    pub(super) fn new(
        device: &Arc<Device>,
        resolution: u32,
        layers: u32,
        depth: vk::ImageView,
        depth_sampler: vk::Sampler,
    ) -> Result<Self> {
        let (base, count) = levels(resolution);
        let image = Image::new(
            device,
            "shadow hierarchy",
            ImageDesc {
                layers,
                ..ImageDesc::new_2d(
                    atlas_extent(base),
                    HIERARCHY_FORMAT,
                    vk::ImageUsageFlags::STORAGE
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_DST
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                )
            },
        )?;
        let array = vk::ImageViewType::TYPE_2D_ARRAY;
        let view = ImageView::new(device, "shadow hierarchy", image.raw, HIERARCHY_FORMAT, array, image.full_range())?;
        let compute = vk::ShaderStageFlags::COMPUTE;
        let set_layout = DescriptorSetLayout::new(
            device,
            &[
                binding(HIERARCHY_SOURCE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, compute),
                binding(HIERARCHY_TARGET, vk::DescriptorType::STORAGE_IMAGE, compute),
            ],
        )?;
        let pool = DescriptorPool::new(
            device,
            1,
            &[
                vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 1 },
                vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_IMAGE, descriptor_count: 1 },
            ],
        )?;
        let set = pool.allocate(&[set_layout.raw])?[0];
        write_images(device, set, HIERARCHY_SOURCE, depth, depth_sampler, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL);
        write_storage_image(device, set, HIERARCHY_TARGET, view.raw);
        let push_size = std::mem::size_of::<HierarchyPush>() as u32;
        let push = [vk::PushConstantRange { stage_flags: compute, offset: 0, size: push_size }];
        let layout = PipelineLayout::new(device, &[set_layout.raw], &push)?;
        let spirv_depth = include_bytes!(concat!(env!("OUT_DIR"), "/shadow_minmax_depth.comp.spv"));
        let spirv_level = include_bytes!(concat!(env!("OUT_DIR"), "/shadow_minmax.comp.spv"));
        let from_depth = Pipeline::compute(
            device,
            &ShaderModule::new(device, "shadow_minmax_depth.comp", spirv_depth)?,
            layout.raw,
        )?;
        let from_level =
            Pipeline::compute(device, &ShaderModule::new(device, "shadow_minmax.comp", spirv_level)?, layout.raw)?;
        let hierarchy = Self {
            view,
            set,
            from_depth,
            from_level,
            layout,
            _pool: pool,
            _set_layout: set_layout,
            base,
            count,
            image,
        };
        hierarchy.initialise(device)?;
        Ok(hierarchy)
    }

    /// Clear every level to depth 0 and leave the chain in GENERAL, so a layer never rendered
    /// reads as empty (lit), like its depth layer.
    fn initialise(&self, device: &Arc<Device>) -> Result<()> {
        use crate::vk::commands::{ImageState, image_barrier, one_shot};
        let range = self.image.full_range();
        let raw = self.image.raw;
        // SAFETY: `one_shot` hands over a recording command buffer and waits for it; the image is
        // alive and fresh (UNDEFINED).
        one_shot(device, |cmd| unsafe {
            image_barrier(device, cmd, raw, range, ImageState::UNDEFINED, ImageState::TRANSFER_DST);
            let clear = vk::ClearColorValue { float32: [0.0; 4] };
            device.raw.cmd_clear_color_image(cmd, raw, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &clear, &[range]);
            image_barrier(device, cmd, raw, range, ImageState::TRANSFER_DST, GENERAL);
        })
    }

    /// Rebuild the chain of the depth layers in `layers` over the texels their shadow passes
    /// changed (what the last render drew and what this one drew: `dirty.rs`), after those
    /// passes. Everywhere else a layer holds what it held, and so does its chain; a dispatch per
    /// layer and level covers the texels of that level over the changed ones.
    pub(super) fn record(&self, rec: Recorder<'_>, layers: &[(u32, TexelRect)]) {
        if layers.is_empty() {
            return;
        }
        let _label = rec.label("shadow hierarchy");
        let compute = vk::PipelineStageFlags::COMPUTE_SHADER;
        let (read, write) = (vk::AccessFlags::SHADER_READ, vk::AccessFlags::SHADER_WRITE);
        // The depth layers' writes: the shadow passes' final dependency makes them visible to
        // fragment shaders only, so chain on from there to this compute read. And the chain's
        // previous contents were read by earlier frames' lit shaders (write-after-read).
        rec.memory_barrier(
            (
                vk::PipelineStageFlags::LATE_FRAGMENT_TESTS | vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
            (compute, read | write),
        );
        for k in 0..self.count {
            let pipeline = if k == 0 { &self.from_depth } else { &self.from_level };
            rec.bind_compute(pipeline, self.layout.raw, 0, &[self.set]);
            for (layer, rect) in layers {
                let (first, end) = level_span(rect, k, self.base);
                let push = HierarchyPush {
                    first_layer: *layer,
                    level: k,
                    base: self.base,
                    offset_x: first[0],
                    offset_y: first[1],
                };
                rec.push(self.layout.raw, vk::ShaderStageFlags::COMPUTE, &push);
                let (w, h) = (end[0] - first[0] + 1, end[1] - first[1] + 1);
                rec.dispatch([w.div_ceil(GROUP), h.div_ceil(GROUP), 1]);
            }
            // Level k is the next level's source.
            rec.memory_barrier((compute, write), (compute, read));
        }
        // The whole chain is read by this frame's lit shader.
        rec.memory_barrier((compute, write), (vk::PipelineStageFlags::FRAGMENT_SHADER, read));
    }
}

impl Hierarchy {
    /// Read back level `level` of layer `layer` (after the frame that built it has completed):
    /// (side, the (farthest, nearest) depth of each texel, row-major). For tests and tools.
    pub(super) fn read(&self, device: &Arc<Device>, layer: u32, level: u32) -> Result<(u32, Vec<[f32; 2]>)> {
        use crate::vk::commands::{ImageState, image_barrier, one_shot, transfer_to_host_barrier};
        // Past the last level there is nothing stored: the last one (1×1) stands for them.
        let level = level.min(self.count - 1);
        let side = level_side(level, self.base);
        let bytes = u64::from(side) * u64::from(side) * 8;
        let buffer = crate::vk::Buffer::new(
            device,
            "shadow hierarchy readback",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            gpu_allocator::MemoryLocation::GpuToCpu,
        )?;
        let extent = vk::Extent2D { width: side, height: side };
        let mut copy = crate::vk::commands::level_to_buffer(vk::ImageAspectFlags::COLOR, 0, layer, extent);
        let (x, y) = level_origin(level, self.base);
        copy.image_offset = vk::Offset3D { x: x as i32, y: y as i32, z: 0 };
        let region = [copy];
        let (image, raw) = (self.image.raw, buffer.raw);
        let range = vk::ImageSubresourceRange { base_array_layer: layer, layer_count: 1, ..self.image.full_range() };
        // SAFETY: `one_shot` hands over a recording command buffer and waits for it; the image and
        // the buffer outlive that wait; the level goes from GENERAL (after the compute writes) to
        // TRANSFER_SRC for the copy and back, and the copy is made visible to the host.
        one_shot(device, |cmd| unsafe {
            image_barrier(device, cmd, image, range, GENERAL, ImageState::TRANSFER_SRC);
            device.raw.cmd_copy_image_to_buffer(cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, raw, &region);
            transfer_to_host_barrier(device, cmd);
            image_barrier(device, cmd, image, range, ImageState::TRANSFER_SRC, GENERAL);
        })?;
        let data = buffer.mapped().map(|b| bytemuck::cast_slice::<u8, [f32; 2]>(b).to_vec()).unwrap_or_default();
        Ok((side, data))
    }
}

/// The hierarchy level below `source` (side `side`, (farthest, nearest) per texel), as
/// `shadow_minmax.comp` builds it: the CPU twin the tests check the GPU's levels against.
pub fn reduce(source: &[[f32; 2]], side: u32) -> (u32, Vec<[f32; 2]>) {
    let half = (side / 2).max(1);
    let mut out = vec![[1.0f32, 0.0f32]; (half * half) as usize];
    for y in 0..half {
        for x in 0..half {
            let hi = |v: u32| if v == half - 1 { side - 1 } else { (2 * v + 1).min(side - 1) };
            let r = &mut out[(y * half + x) as usize];
            for sy in 2 * y..=hi(y) {
                for sx in 2 * x..=hi(x) {
                    let t = source[(sy * side + sx) as usize];
                    *r = [r[0].min(t[0]), r[1].max(t[1])];
                }
            }
        }
    }
    (half, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    // If this fails, the chain stops short of 1×1 (a footprint wider than the map would find no
    // level that covers it) or has a level of size 0 (Vulkan rejects the image).
    #[test]
    fn levels_reach_one_texel_for_every_resolution() {
        assert_eq!(levels(1024), (512, 10));
        assert_eq!(levels(16), (8, 4));
        assert_eq!(levels(17), (8, 4));
        assert_eq!(levels(8192), (4096, 13));
        for r in 16..=3000 {
            let (base, count) = levels(r);
            assert_eq!(base >> (count - 1), 1, "resolution {r}");
            // Level k's texels, 2^(k+1) depth texels each (the last also the remainder), cover the layer.
            assert!(base * 2 <= r && r < base * 2 + 2, "resolution {r}");
        }
    }

    // If this fails, a changed depth texel's chain is not rebuilt at some level (a lookup there
    // would read what the layer held before its last render): every texel of every level over a
    // changed rectangle, at odd and even sides, lies in that level's span.
    #[test]
    fn level_spans_cover_every_changed_texel() {
        for resolution in [16u32, 17, 100, 257, 1024] {
            let (base, count) = levels(resolution);
            for (lo, hi) in [
                ([0, 0], [1, 1]),
                ([3, 5], [9, 6]),
                ([0, 0], [resolution, resolution]),
                ([resolution - 1, 2], [resolution, 3]),
            ] {
                let rect = TexelRect { lo, hi };
                for k in 0..count {
                    let (first, end) = level_span(&rect, k, base);
                    let last = level_side(k, base) - 1;
                    for axis in 0..2 {
                        assert!(first[axis] <= end[axis] && end[axis] <= last, "resolution {resolution}, level {k}");
                        for d in rect.lo[axis]..rect.hi[axis] {
                            let texel = (d >> (k + 1)).min(last);
                            assert!(
                                first[axis] <= texel && texel <= end[axis],
                                "resolution {resolution}, level {k}, texel {d}"
                            );
                        }
                    }
                }
            }
        }
    }

    // If this fails, the budget under-counts the chain: the atlas of 1024² layers is 768 × 512
    // texels of 8 bytes, per layer, and holds every level.
    #[test]
    fn bytes_count_every_level() {
        assert_eq!(bytes(1024, 3), 768 * 512 * 8 * 3);
        let texels: u64 = (0..10).map(|k| (512u64 >> k).pow(2)).sum();
        assert!(bytes(1024, 1) >= texels * 8);
    }

    // If this fails, two levels of the atlas overlap or one leaves it (a build would overwrite a
    // level another lookup reads): at powers of two and odd and even sides between, every level's
    // square lies inside the atlas, level 0 alone in its square, each later one below the last.
    #[test]
    fn atlas_levels_are_disjoint_and_inside() {
        for resolution in 2..=3000 {
            let (base, count) = levels(resolution);
            let extent = atlas_extent(base);
            let mut bottom = 0;
            for k in 0..count {
                let (x, y) = level_origin(k, base);
                let side = level_side(k, base);
                assert!(x + side <= extent.width && y + side <= extent.height, "resolution {resolution}, level {k}");
                if k == 0 {
                    assert_eq!((x, y, side), (0, 0, base));
                } else {
                    assert_eq!(x, base, "resolution {resolution}, level {k}");
                    assert!(y >= bottom, "resolution {resolution}: level {k} overlaps level {}", k - 1);
                    bottom = y + side;
                }
            }
        }
    }
}
