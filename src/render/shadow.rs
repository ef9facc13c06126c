//! Shadows for every light (S7-S12): ONE depth image array with a layer per directional and spot
//! light and six per point light, rendered one layer at a time through single-layer views, and
//! sampled in the main pass through one 2D-array view with a comparison sampler (the layer is a
//! texture coordinate, so no descriptor indexing is needed).
//!
//! Light through transparent objects (S9, S10): for each view that sees a transparent caster, a
//! second layer of the same depth array holds the depth of the transparent surface nearest the
//! light, and a layer of a colour array holds the composed transmittance (A, B) of every
//! transparent surface along the ray (see `transmit.frag`). Exact for transparent layers that do
//! not interleave with receivers along a light ray; docs/ARCHITECTURE.md says more.

use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec3, Vec4};
use gpu_allocator::MemoryLocation;

use super::constants::*;
use super::forward::{VERTEX_ATTRIBUTES, VERTEX_BINDINGS};
use super::gpu_types::{GpuShadowView, LightShadowInfo, ShadowPush};
use super::light_views::{LightView, Projection, scene_bounds, scene_box, views_for_camera, views_of};
use super::upload::SceneGpu;
use crate::scene::{Camera, ColourSource, LightKind, Scene, ShadowBias, ShadowFilter};
use crate::vk::commands::{ImageState, image_barrier, one_shot, transfer_to_host_barrier};
use crate::vk::descriptors::{DescriptorPool, DescriptorSetLayout, binding, write_buffer};
use crate::vk::image::ImageDesc;
use crate::vk::pipeline::{Blend, GraphicsDesc, Pipeline, PipelineLayout, set_viewport_rect};
use crate::vk::query::Timestamps;
use crate::vk::render_pass::{Framebuffer, RenderPass};
use crate::vk::shader::ShaderModule;
use crate::vk::{Buffer, Device, Image, ImageView, Result, Sampler};

pub const SHADOW_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
pub const TRANSMITTANCE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

/// Default Poisson radius in texels.
pub const POISSON_RADIUS_TEXELS: f32 = 2.5;
/// The widest PCSS filter radius in texels (`MAX_FILTER_RADIUS` in shadow.glsl).
pub const MAX_FILTER_RADIUS: f32 = 6.0;

/// One layer to render: a light view and how to render it.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowLayer {
    pub view: LightView,
    pub bias: ShadowBias,
    /// Side of the rendered square (resolution × the light's scale).
    pub size: u32,
    /// Index among transparent layers, for views that see a transparent caster.
    pub transparent: Option<u32>,
    /// How far (texels) the light's filter reads from the centre tap. A tap r texels away on a
    /// receiver sloped against the light sees the receiver's own depth change by r × slope; the
    /// shader's receiver-plane bias follows that slope per tap (shadow.glsl `receiver_plane`), so
    /// this no longer widens the rasteriser's slope bias (it did, at the cost of peter-panning).
    pub filter_extent: f32,
    /// Largest depth bias (depth units, ≥ 0) the rasteriser may add to this layer's casters: the
    /// slope-scaled bias of a surface at `BIAS_CLAMP_DEGREES` to the light at the nearest caster
    /// distance (see `bias_clamp`). Applied where the device has `depthBiasClamp`.
    pub bias_clamp: f32,
}

/// The slope-scaled bias stops growing at this angle between a caster's surface and the light's
/// view direction. The slope term is slope × tan θ texels of depth, unbounded as a face turns
/// edge-on (θ → 90°): such faces would be pushed back by many texels and their shadows detach
/// (light leaks under thin or grazing casters). 87° (tan 87° ≈ 19 texels of depth per texel) lies
/// beyond the 85° that the acne test covers, so every receiver the test sweeps keeps its full
/// bias (measured: zero acne pixels at every angle and filter, docs/ACCURACY.md).
pub const BIAS_CLAMP_DEGREES: f32 = 87.0;

/// The depth-bias clamp of a layer rendered at `size` texels with `bias` (see `ShadowLayer::bias_clamp`).
/// `nearest` is the smallest view-axis distance of any caster in the view (perspective only).
///
/// Orthographic: depth is linear, one world unit is 1 / (far − near) of depth, and a surface at θ
/// changes depth by tan θ × texel width per texel. Perspective (reversed Z): depth = n·(f − d) /
/// (d·(f − n)), whose derivative n·f / (d²·(f − n)) times the texel width d × 2·tan(fov/2) / size
/// gives the per-texel depth change tan θ × 2·tan(fov/2)·n·f / (size·d·(f − n)), largest for the
/// nearest caster; 1 / cos²(fov/2) covers the wider texels at the edge of the view.
pub fn bias_clamp(view: &LightView, size: u32, bias: &ShadowBias, nearest: f32) -> f32 {
    let tan_max = BIAS_CLAMP_DEGREES.to_radians().tan();
    let per_texel = match view.projection {
        Projection::Orthographic { width } => width / size as f32 / (view.far - view.near).max(1e-30),
        Projection::Perspective { fov_rad } => {
            let t = (fov_rad * 0.5).tan();
            let (n, f) = (view.near, view.far);
            2.0 * t * n * f / (size as f32 * nearest.max(n) * (f - n).max(1e-30)) * (1.0 + t * t)
        }
    };
    // The constant term (a few units of D32's 2^-23-relative step) is far below this; the factor
    // 2 keeps the clamp clear of the max(|dz/dx|, |dz/dy|) or length approximation of m.
    2.0 * bias.slope.max(0.0) * tan_max * per_texel
}

/// The smallest view-axis distance (≥ the near plane) of any box corner in `boxes` that the view sees.
fn nearest_caster(view: &LightView, boxes: &[(Vec3, Vec3)], casts: impl Fn(usize) -> bool) -> f32 {
    let mut nearest = view.far;
    for (i, &(lo, hi)) in boxes.iter().enumerate() {
        if !casts(i) || aabb_outside(view.view_proj, lo, hi) {
            continue;
        }
        for k in 0..8 {
            let p = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            nearest = nearest.min(-view.view.transform_point3(p).z);
        }
    }
    nearest.max(view.near)
}

/// The CPU plan of the shadow passes: which layers exist and what each light's shader data is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShadowPlan {
    pub resolution: u32,
    pub layers: Vec<ShadowLayer>,
    pub light_info: Vec<LightShadowInfo>,
    pub transparent_layers: u32,
}

impl ShadowPlan {
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }

    /// Layers in the depth array: opaque layers first, then transparent-depth layers.
    pub fn depth_layers(&self) -> u32 {
        self.layers.len() as u32 + self.transparent_layers
    }

    /// Depth layers (opaque and transparent) of the lights marked in `lights`.
    pub fn layers_of(&self, lights: &[bool]) -> u32 {
        let rendered = |l: &ShadowLayer| lights.get(l.view.light).copied().unwrap_or(false);
        self.layers.iter().filter(|l| rendered(l)).map(|l| 1 + u32::from(l.transparent.is_some())).sum()
    }

    /// The view that rendered depth layer `layer` (an opaque layer, or the transparent-depth layer
    /// of a view that sees transparent casters); `None` past the last depth layer.
    pub fn depth_layer_view(&self, layer: u32) -> Option<&ShadowLayer> {
        let opaque = self.layers.len() as u32;
        if layer < opaque {
            self.layers.get(layer as usize)
        } else {
            self.layers.iter().find(|l| l.transparent.is_some_and(|t| opaque + t == layer))
        }
    }
}

impl std::fmt::Display for ShadowPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.layers.is_empty() {
            return write!(f, "shadow layers:       none (no light casts a shadow onto anything: no array, no pass)");
        }
        writeln!(
            f,
            "shadow layers:       {} opaque + {} transparent depth, {} transmittance, {}² texels",
            self.layers.len(),
            self.transparent_layers,
            self.transparent_layers,
            self.resolution
        )?;
        for (i, l) in self.layers.iter().enumerate() {
            let kind = match l.view.projection {
                Projection::Perspective { fov_rad } => format!("perspective {:.1}°", fov_rad.to_degrees()),
                Projection::Orthographic { width } => format!("orthographic {width:.2} wide"),
            };
            writeln!(
                f,
                "  layer {i:3}: light {} face {} {kind}, near {:.4} far {:.3}, {}², transparent {}",
                l.view.light,
                l.view.face,
                l.view.near,
                l.view.far,
                l.size,
                l.transparent.map_or("-".to_string(), |t| t.to_string())
            )?;
        }
        Ok(())
    }
}

/// World-space AABB of object `i`.
pub fn object_aabb(scene: &Scene, i: usize) -> (Vec3, Vec3) {
    let o = &scene.objects[i];
    let mut lo = Vec3::splat(f32::MAX);
    let mut hi = Vec3::splat(f32::MIN);
    for p in &scene.meshes[o.mesh].positions {
        let w = o.transform.transform_point3(*p);
        lo = lo.min(w);
        hi = hi.max(w);
    }
    (lo, hi)
}

/// True when the box lies entirely outside one clip plane of `view_proj` (conservative cull).
pub fn aabb_outside(view_proj: Mat4, lo: Vec3, hi: Vec3) -> bool {
    if lo.x > hi.x {
        return true;
    }
    let corners: Vec<Vec4> = (0..8)
        .map(|i| {
            let p = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            view_proj * p.extend(1.0)
        })
        .collect();
    let planes: [fn(Vec4) -> bool; 6] =
        [|c| c.x < -c.w, |c| c.x > c.w, |c| c.y < -c.w, |c| c.y > c.w, |c| c.z < 0.0, |c| c.z > c.w];
    planes.iter().any(|outside| corners.iter().all(|c| outside(*c)))
}

fn is_transparent_caster(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    o.casts_shadows && scene.materials[o.material].is_transparent()
}

fn is_opaque_caster(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    o.casts_shadows && !scene.materials[o.material].is_transparent()
}

/// Which layers the scene needs: lights that cast shadows and have a caster in some view.
pub fn plan(scene: &Scene) -> ShadowPlan {
    let resolution = scene.shadows.resolution.max(16);
    let mut plan = ShadowPlan {
        resolution,
        light_info: vec![LightShadowInfo::default(); scene.lights.len()],
        ..Default::default()
    };
    let boxes: Vec<(Vec3, Vec3)> = (0..scene.objects.len()).map(|i| object_aabb(scene, i)).collect();
    let bounds = scene_bounds(scene);
    for (li, light) in scene.lights.iter().enumerate() {
        if !light.cast_shadows {
            continue;
        }
        let views = views_of(scene, li, resolution, bounds);
        let sees = |v: &LightView, pred: &dyn Fn(usize) -> bool| {
            (0..scene.objects.len()).any(|i| pred(i) && !aabb_outside(v.view_proj, boxes[i].0, boxes[i].1))
        };
        // A light with no caster in any of its views needs no layer and no pass (S21).
        if !views.iter().any(|v| sees(v, &|i| scene.objects[i].casts_shadows)) {
            continue;
        }
        let filter = light.shadow.filter.unwrap_or(scene.shadows.filter);
        let (kind, size) = match filter {
            ShadowFilter::Hard => (FILTER_HARD, 1.0),
            ShadowFilter::Pcf { size } => (FILTER_PCF, size.clamp(1, 7) as f32),
            ShadowFilter::Poisson => (FILTER_POISSON, POISSON_RADIUS_TEXELS),
            ShadowFilter::Pcss => (FILTER_PCSS, 0.0),
        };
        // The farthest texel centre a filter compares against: its radius, plus one texel for
        // the bilinear footprint of each comparison tap.
        let filter_extent = match filter {
            ShadowFilter::Hard => 0.0,
            ShadowFilter::Pcf { size } => (size.clamp(1, 7) / 2) as f32 + 1.0,
            ShadowFilter::Poisson => POISSON_RADIUS_TEXELS + 1.0,
            ShadowFilter::Pcss => MAX_FILTER_RADIUS + 1.0,
        };
        let scale =
            if light.shadow.resolution_scale > 0.0 { light.shadow.resolution_scale.clamp(0.0625, 1.0) } else { 1.0 };
        let size_texels = ((resolution as f32 * scale) as u32).max(16);
        plan.light_info[li] = LightShadowInfo {
            first_view: plan.layers.len() as u32,
            view_count: views.len() as u32,
            filter: kind,
            filter_size: size,
        };
        for v in views {
            let transparent = if sees(&v, &|i| is_transparent_caster(scene, i)) {
                plan.transparent_layers += 1;
                Some(plan.transparent_layers - 1)
            } else {
                None
            };
            let bias = light.shadow.bias.unwrap_or(scene.shadows.bias);
            let nearest = nearest_caster(&v, &boxes, |i| scene.objects[i].casts_shadows);
            let bias_clamp = bias_clamp(&v, size_texels, &bias, nearest);
            plan.layers.push(ShadowLayer { view: v, bias, size: size_texels, transparent, filter_extent, bias_clamp });
        }
    }
    plan
}

/// The shader's view of each layer.
fn gpu_views(scene: &Scene, plan: &ShadowPlan) -> Vec<GpuShadowView> {
    let opaque = plan.layers.len() as f32;
    plan.layers
        .iter()
        .enumerate()
        .map(|(i, layer)| {
            let v = &layer.view;
            let light = &scene.lights[v.light];
            let (texel, perspective) = match v.projection {
                Projection::Perspective { fov_rad } => (2.0 * (fov_rad * 0.5).tan() / layer.size as f32, 1.0),
                Projection::Orthographic { width } => (width / layer.size as f32, 0.0),
            };
            let radius = match light.kind {
                LightKind::Directional { .. } => light.shadow.radius.to_radians().tan(),
                _ => light.shadow.radius,
            };
            GpuShadowView {
                view_proj: v.view_proj.to_cols_array_2d(),
                params: [texel, perspective, v.near, v.far],
                layers: [
                    i as f32,
                    layer.transparent.map_or(-1.0, |t| opaque + t as f32),
                    layer.size as f32 / plan.resolution as f32,
                    layer.bias.normal_offset,
                ],
                extra: [radius, plan.resolution as f32, layer.transparent.map_or(0.0, |t| t as f32), 0.0],
            }
        })
        .collect()
}

/// One array image with a view per layer and a framebuffer per layer.
struct LayeredTarget {
    framebuffers: Vec<Framebuffer>,
    _layer_views: Vec<ImageView>,
    array_view: ImageView,
    image: Image,
}

impl LayeredTarget {
    fn new(
        device: &Arc<Device>,
        name: &str,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        resolution: u32,
        layers: u32,
        pass: &RenderPass,
    ) -> Result<Self> {
        let extent = vk::Extent2D { width: resolution, height: resolution };
        let image = Image::new(
            device,
            name,
            ImageDesc {
                layers,
                ..ImageDesc::new_2d(
                    extent,
                    format,
                    usage
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_DST
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                )
            },
        )?;
        // Always a 2D-array view, even with one layer: the shader samples an array.
        let range = image.full_range();
        let array_view = ImageView::new(device, name, image.raw, format, vk::ImageViewType::TYPE_2D_ARRAY, range)?;
        let mut layer_views = Vec::with_capacity(layers as usize);
        let mut framebuffers = Vec::with_capacity(layers as usize);
        for l in 0..layers {
            let view = image.layer_view(&format!("{name} layer {l}"), l)?;
            framebuffers.push(Framebuffer::new(device, pass, &[view.raw], extent)?);
            layer_views.push(view);
        }
        Ok(Self { framebuffers, _layer_views: layer_views, array_view, image })
    }

    /// Clear every layer once and leave it readable, so layers that are never rendered (and
    /// texels outside a smaller light's corner) read as lit and are in the sampled layout.
    fn initialise(&self, device: &Arc<Device>, clear: vk::ClearValue) -> Result<()> {
        let range = self.image.full_range();
        let raw = self.image.raw;
        let is_depth = range.aspect_mask.contains(vk::ImageAspectFlags::DEPTH);
        one_shot(device, |cmd| unsafe {
            image_barrier(device, cmd, raw, range, ImageState::UNDEFINED, ImageState::TRANSFER_DST);
            if is_depth {
                device.raw.cmd_clear_depth_stencil_image(
                    cmd,
                    raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &clear.depth_stencil,
                    &[range],
                );
            } else {
                device.raw.cmd_clear_color_image(
                    cmd,
                    raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &clear.color,
                    &[range],
                );
            }
            image_barrier(device, cmd, raw, range, ImageState::TRANSFER_DST, ImageState::SAMPLED);
        })
    }
}

/// A render pass with one attachment that is cleared, rendered and left for fragment-shader reads.
fn layer_pass(device: &Arc<Device>, format: vk::Format, depth: bool) -> Result<RenderPass> {
    let attachment = [vk::AttachmentDescription::default()
        .format(format)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::CLEAR)
        .store_op(vk::AttachmentStoreOp::STORE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::UNDEFINED)
        .final_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)];
    let (layout, stages, access) = if depth {
        (
            vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
            vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
        )
    } else {
        (
            vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
            vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
        )
    };
    let reference = [vk::AttachmentReference { attachment: 0, layout }];
    let mut subpass = vk::SubpassDescription::default().pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS);
    subpass =
        if depth { subpass.depth_stencil_attachment(&reference[0]) } else { subpass.color_attachments(&reference) };
    let dependencies = [
        // Before: the previous frame's main pass sampled this layer (write-after-read).
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
            .src_access_mask(vk::AccessFlags::empty())
            .dst_stage_mask(stages)
            .dst_access_mask(access),
        // After: the main pass samples what this pass wrote (read-after-write: depth or colour
        // attachment writes, then fragment-shader reads), as Sascha Willems' shadow samples do.
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(stages)
            .src_access_mask(access)
            .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER)
            .dst_access_mask(vk::AccessFlags::SHADER_READ),
    ];
    let subpasses = [subpass];
    let info =
        vk::RenderPassCreateInfo::default().attachments(&attachment).subpasses(&subpasses).dependencies(&dependencies);
    RenderPass::new(device, &info)
}

/// The layered alternative to one render pass per layer (measured in docs/PERF.md).
struct Layered {
    pipeline: Pipeline,
    framebuffer: Framebuffer,
    _view: ImageView,
}

pub struct Shadows {
    layered: Option<Layered>,
    /// Render opaque layers in one layered pass, instead of one pass per layer, when every layer
    /// is re-rendered (on by default where supported: measured faster, docs/PERF.md). A subset
    /// (a light coming into view, a refitted directional box) always renders layer by layer.
    pub use_layered: bool,
    depth_pipeline: Pipeline,
    transmit_front: Option<Pipeline>,
    transmit_back: Option<Pipeline>,
    pipeline_layout: PipelineLayout,
    pass_set: vk::DescriptorSet,
    /// Set `SET_SHADOW` of the main pass.
    pub main_set: vk::DescriptorSet,
    _pool: DescriptorPool,
    _pass_set_layout: DescriptorSetLayout,
    transmittance: Option<LayeredTarget>,
    depth: LayeredTarget,
    depth_pass: RenderPass,
    transmit_pass: Option<RenderPass>,
    views: Buffer,
    /// The scene's bounding sphere and box, for refitting directional boxes to the camera.
    scene_sphere: (Vec3, f32),
    scene_box: (Vec3, Vec3),
    _samplers: Vec<Sampler>,
    /// The non-comparison sampler of `BINDING_SHADOW_DEPTH` (owned by `_samplers`).
    depth_sampler: vk::Sampler,
    pub plan: ShadowPlan,
    /// World-space bounds of every object, computed once: culling casters per view must not walk
    /// every vertex every frame.
    bounds: Vec<(Vec3, Vec3)>,
    device: Arc<Device>,
}

impl Shadows {
    /// `None` when no light needs a shadow layer: then no image, pass or descriptor exists.
    pub fn new(
        device: &Arc<Device>,
        scene: &Scene,
        plan: ShadowPlan,
        main_layout: &DescriptorSetLayout,
    ) -> Result<Option<Self>> {
        if plan.is_empty() {
            return Ok(None);
        }
        let res = plan.resolution;
        let depth_pass = layer_pass(device, SHADOW_FORMAT, true)?;
        let depth = LayeredTarget::new(
            device,
            "shadow depth array",
            SHADOW_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            res,
            plan.depth_layers(),
            &depth_pass,
        )?;
        // Reversed depth: 0 is the far plane, so a cleared texel never occludes.
        depth.initialise(
            device,
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        )?;
        let (transmit_pass, transmittance) = if plan.transparent_layers > 0 {
            let pass = layer_pass(device, TRANSMITTANCE_FORMAT, false)?;
            let target = LayeredTarget::new(
                device,
                "transmittance array",
                TRANSMITTANCE_FORMAT,
                vk::ImageUsageFlags::COLOR_ATTACHMENT,
                res,
                plan.transparent_layers,
                &pass,
            )?;
            target
                .initialise(device, vk::ClearValue { color: vk::ClearColorValue { float32: [0.0, 0.0, 0.0, 1.0] } })?;
            (Some(pass), Some(target))
        } else {
            (None, None)
        };

        let views = gpu_views(scene, &plan);
        let views_buffer = Buffer::with_data(
            device,
            "shadow views",
            bytemuck::cast_slice(&views),
            // Transfer destination: directional views are refitted inside the command buffer.
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::CpuToGpu,
        )?;

        let compare = Sampler::new(
            device,
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::LINEAR)
                .min_filter(vk::Filter::LINEAR)
                .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                // Depth 0 outside the map: the far plane, which reads as lit (S12).
                .border_color(vk::BorderColor::FLOAT_TRANSPARENT_BLACK)
                .compare_enable(true)
                .compare_op(vk::CompareOp::GREATER_OR_EQUAL),
        )?;
        let raw = Sampler::new(
            device,
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::NEAREST)
                .min_filter(vk::Filter::NEAREST)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .border_color(vk::BorderColor::FLOAT_TRANSPARENT_BLACK),
        )?;
        let colour = Sampler::new(
            device,
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::LINEAR)
                .min_filter(vk::Filter::LINEAR)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_BORDER)
                .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                // (B, A) = (0, 1): light passes unchanged outside the map.
                .border_color(vk::BorderColor::FLOAT_OPAQUE_BLACK),
        )?;

        let pass_set_layout = DescriptorSetLayout::new(
            device,
            &[binding(0, vk::DescriptorType::STORAGE_BUFFER, vk::ShaderStageFlags::VERTEX)],
        )?;
        let pool = DescriptorPool::new(
            device,
            2,
            &[
                vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 2 },
                vk::DescriptorPoolSize { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, descriptor_count: 3 },
            ],
        )?;
        let sets = pool.allocate(&[pass_set_layout.raw, main_layout.raw])?;
        let (pass_set, main_set) = (sets[0], sets[1]);
        write_buffer(device, pass_set, 0, vk::DescriptorType::STORAGE_BUFFER, views_buffer.raw);
        write_buffer(device, main_set, BINDING_SHADOW_VIEWS, vk::DescriptorType::STORAGE_BUFFER, views_buffer.raw);
        crate::vk::descriptors::write_image(device, main_set, BINDING_SHADOW_MAP, depth.array_view.raw, compare.raw);
        crate::vk::descriptors::write_image(device, main_set, BINDING_SHADOW_DEPTH, depth.array_view.raw, raw.raw);
        if let Some(t) = &transmittance {
            crate::vk::descriptors::write_image(device, main_set, BINDING_TRANSMITTANCE, t.array_view.raw, colour.raw);
        }

        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            offset: 0,
            size: std::mem::size_of::<ShadowPush>() as u32,
        }];
        let pipeline_layout = PipelineLayout::new(device, &[pass_set_layout.raw], &push)?;
        let vert =
            ShaderModule::new(device, "shadow.vert", include_bytes!(concat!(env!("OUT_DIR"), "/shadow.vert.spv")))?;
        let position_only = [VERTEX_ATTRIBUTES[0]];
        // The depth-only pipeline, for the pass-per-layer vertex shader or the layered one.
        let depth_only = |vertex: &ShaderModule| {
            Pipeline::graphics(
                device,
                &GraphicsDesc {
                    vertex,
                    fragment: None,
                    specialization: None,
                    vertex_bindings: &VERTEX_BINDINGS,
                    vertex_attributes: &position_only,
                    // Both faces cast: open meshes and planes shadow from either side.
                    cull: vk::CullModeFlags::NONE,
                    depth_test: true,
                    depth_write: true,
                    depth_compare: vk::CompareOp::GREATER_OR_EQUAL,
                    dynamic_depth_bias: true,
                    // Casters between the light and its near plane still cast (pancaking).
                    depth_clamp: device.info.depth_clamp,
                    blend: Blend::NoColour,
                    samples: vk::SampleCountFlags::TYPE_1,
                    layout: pipeline_layout.raw,
                    render_pass: depth_pass.raw,
                },
            )
        };
        let depth_pipeline = depth_only(&vert)?;
        let layered = if device.info.shader_output_layer {
            let vert = ShaderModule::new(
                device,
                "shadow_layered.vert",
                include_bytes!(concat!(env!("OUT_DIR"), "/shadow_layered.vert.spv")),
            )?;
            let pipeline = depth_only(&vert)?;
            let n = plan.layers.len() as u32;
            let range = vk::ImageSubresourceRange {
                aspect_mask: vk::ImageAspectFlags::DEPTH,
                base_mip_level: 0,
                level_count: 1,
                base_array_layer: 0,
                layer_count: n,
            };
            let view = ImageView::new(
                device,
                "shadow opaque layers",
                depth.image.raw,
                SHADOW_FORMAT,
                vk::ImageViewType::TYPE_2D_ARRAY,
                range,
            )?;
            let extent = vk::Extent2D { width: res, height: res };
            let framebuffer = Framebuffer::layered(device, &depth_pass, &[view.raw], extent, n)?;
            Some(Layered { pipeline, framebuffer, _view: view })
        } else {
            None
        };
        let (transmit_front, transmit_back) = match &transmit_pass {
            Some(pass) => {
                let frag = ShaderModule::new(
                    device,
                    "transmit.frag",
                    include_bytes!(concat!(env!("OUT_DIR"), "/transmit.frag.spv")),
                )?;
                // (A, B) <- (a·A, a·B + b) with src = (b, a).
                let blend = vk::PipelineColorBlendAttachmentState::default()
                    .blend_enable(true)
                    .src_color_blend_factor(vk::BlendFactor::ONE)
                    .dst_color_blend_factor(vk::BlendFactor::SRC_ALPHA)
                    .color_blend_op(vk::BlendOp::ADD)
                    .src_alpha_blend_factor(vk::BlendFactor::ZERO)
                    .dst_alpha_blend_factor(vk::BlendFactor::SRC_ALPHA)
                    .alpha_blend_op(vk::BlendOp::ADD)
                    .color_write_mask(vk::ColorComponentFlags::RGBA);
                let make = |cull| {
                    Pipeline::graphics(
                        device,
                        &GraphicsDesc {
                            vertex: &vert,
                            fragment: Some(&frag),
                            specialization: None,
                            vertex_bindings: &VERTEX_BINDINGS,
                            vertex_attributes: &position_only,
                            cull,
                            depth_test: false,
                            depth_write: false,
                            depth_compare: vk::CompareOp::ALWAYS,
                            dynamic_depth_bias: false,
                            depth_clamp: false,
                            blend: Blend::Custom(blend),
                            samples: vk::SampleCountFlags::TYPE_1,
                            layout: pipeline_layout.raw,
                            render_pass: pass.raw,
                        },
                    )
                };
                // The light views flip y like the camera, so front faces face the light.
                (Some(make(vk::CullModeFlags::BACK)?), Some(make(vk::CullModeFlags::FRONT)?))
            }
            None => (None, None),
        };

        Ok(Some(Self {
            use_layered: layered.is_some(),
            layered,
            depth_pipeline,
            transmit_front,
            transmit_back,
            pipeline_layout,
            pass_set,
            main_set,
            _pool: pool,
            _pass_set_layout: pass_set_layout,
            transmittance,
            depth,
            depth_pass,
            transmit_pass,
            views: views_buffer,
            scene_sphere: scene_bounds(scene),
            scene_box: scene_box(scene),
            depth_sampler: raw.raw,
            _samplers: vec![compare, raw, colour],
            plan,
            bounds: (0..scene.objects.len()).map(|i| object_aabb(scene, i)).collect(),
            device: device.clone(),
        }))
    }

    /// Fit every directional light's box to `camera` (aspect = width / height). Layers whose view
    /// changed get their new view written into the views buffer, recorded into `cmd` (ordered
    /// after earlier frames' reads and before this frame's passes), and are returned: they need
    /// re-rendering. Stable boxes (light_views::views_for_camera) make this empty for small moves.
    pub fn fit_to_camera(&mut self, cmd: vk::CommandBuffer, scene: &Scene, camera: &Camera, aspect: f32) -> Vec<usize> {
        let mut changed = Vec::new();
        for (i, layer) in self.plan.layers.iter_mut().enumerate() {
            let li = layer.view.light;
            if !matches!(scene.lights.get(li).map(|l| l.kind), Some(LightKind::Directional { .. })) {
                continue;
            }
            let res = self.plan.resolution;
            let fitted = views_for_camera(scene, li, res, self.scene_sphere, self.scene_box, camera, aspect);
            let Some(view) = fitted.first() else { continue };
            if *view != layer.view {
                layer.view = *view;
                // Orthographic: the clamp does not depend on the nearest caster.
                layer.bias_clamp = bias_clamp(view, layer.size, &layer.bias, view.near);
                changed.push(i);
            }
        }
        if changed.is_empty() {
            return changed;
        }
        let views = gpu_views(scene, &self.plan);
        let d = &self.device.raw;
        let shaders = vk::PipelineStageFlags::VERTEX_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER;
        let before = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::SHADER_READ)
            .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE);
        let after = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::SHADER_READ);
        let size = std::mem::size_of::<GpuShadowView>();
        unsafe {
            // Earlier frames (same queue, earlier submissions) may still read the old views.
            d.cmd_pipeline_barrier(
                cmd,
                shaders,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[before],
                &[],
                &[],
            );
            for &i in &changed {
                d.cmd_update_buffer(cmd, self.views.raw, (i * size) as u64, bytemuck::bytes_of(&views[i]));
            }
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                shaders,
                vk::DependencyFlags::empty(),
                &[after],
                &[],
                &[],
            );
        }
        changed
    }

    /// Read back depth layer `layer` (after the frame that rendered it has completed), as
    /// linear depth values in [0, 1] (1 = at the light's near plane). For `--debug-shadow`.
    pub fn read_layer(&self, layer: u32) -> Result<(u32, Vec<f32>)> {
        let res = self.plan.resolution;
        let bytes = u64::from(res) * u64::from(res) * 4;
        let buffer = Buffer::new(
            &self.device,
            "shadow layer readback",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::DEPTH,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: layer,
            layer_count: 1,
        };
        let image = self.depth.image.raw;
        let d = &self.device.raw;
        one_shot(&self.device, |cmd| unsafe {
            // The earlier frame finished (the caller waited); the copy only waits for layouts.
            let sampled_before = ImageState { access: vk::AccessFlags::empty(), ..ImageState::SAMPLED };
            image_barrier(&self.device, cmd, image, range, sampled_before, ImageState::TRANSFER_SRC);
            let region = [vk::BufferImageCopy {
                buffer_offset: 0,
                buffer_row_length: 0,
                buffer_image_height: 0,
                image_subresource: vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::DEPTH,
                    mip_level: 0,
                    base_array_layer: layer,
                    layer_count: 1,
                },
                image_offset: vk::Offset3D::default(),
                image_extent: vk::Extent3D { width: res, height: res, depth: 1 },
            }];
            d.cmd_copy_image_to_buffer(cmd, image, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.raw, &region);
            // The copy's writes reach the host; the layer goes back to being sampled.
            transfer_to_host_barrier(&self.device, cmd);
            let read_done = ImageState { access: vk::AccessFlags::empty(), ..ImageState::TRANSFER_SRC };
            image_barrier(&self.device, cmd, image, range, read_done, ImageState::SAMPLED);
        })?;
        let data = buffer.mapped().map(|b| bytemuck::cast_slice::<u8, f32>(b).to_vec()).unwrap_or_default();
        Ok((res, data))
    }

    /// Every opaque layer in one render pass: per light, one instanced draw per caster covers all
    /// of that light's views (the instance index is the view, gl_Layer its layer).
    fn record_layered(
        &self,
        cmd: vk::CommandBuffer,
        scene: &Scene,
        gpu: &SceneGpu,
        layered: &Layered,
        lights: &[bool],
    ) {
        let d = &self.device.raw;
        let depth_clear = vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } };
        self.begin(cmd, &self.depth_pass, &layered.framebuffer, self.plan.resolution, depth_clear);
        unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, layered.pipeline.raw) };
        let boxes = &self.bounds;
        let rendered = |l: &usize| lights.get(*l).copied().unwrap_or(false);
        for info in
            self.plan.light_info.iter().enumerate().filter(|(l, i)| i.view_count > 0 && rendered(l)).map(|e| e.1)
        {
            let first = info.first_view as usize;
            let views = &self.plan.layers[first..first + info.view_count as usize];
            let layer = &views[0];
            set_viewport_rect(&self.device, cmd, vk::Extent2D { width: layer.size, height: layer.size });
            self.set_depth_bias(cmd, layer);
            for (i, o) in scene.objects.iter().enumerate() {
                let seen = views.iter().any(|v| !aabb_outside(v.view.view_proj, boxes[i].0, boxes[i].1));
                if !is_opaque_caster(scene, i) || !seen {
                    continue;
                }
                self.push(cmd, &ShadowPush { model: o.transform.to_cols_array_2d(), colour: [0.0; 4], view: [0; 4] });
                gpu.meshes[o.mesh].draw_instanced(&self.device, cmd, info.view_count, info.first_view);
            }
        }
        unsafe { d.cmd_end_render_pass(cmd) };
    }

    /// The layer's rasteriser bias. Reversed depth: pushing a caster away from the light makes
    /// its depth smaller, so every term is negative, and so is the clamp (a floor on the sum).
    /// Without the `depthBiasClamp` feature the clamp must be 0 (none).
    fn set_depth_bias(&self, cmd: vk::CommandBuffer, layer: &ShadowLayer) {
        let clamp = if self.device.info.depth_bias_clamp { -layer.bias_clamp } else { 0.0 };
        unsafe { self.device.raw.cmd_set_depth_bias(cmd, -layer.bias.constant, clamp, -layer.bias.slope) };
    }

    /// The depth array's 2D-array view (every layer) and the non-comparison sampler that reads
    /// raw depth. Outside the shadow passes the array is in SHADER_READ_ONLY_OPTIMAL, and the
    /// passes' final dependency makes their writes visible to later fragment-shader reads.
    pub fn depth_array(&self) -> (vk::ImageView, vk::Sampler) {
        (self.depth.array_view.raw, self.depth_sampler)
    }

    pub fn supports_layered(&self) -> bool {
        self.layered.is_some()
    }

    pub fn has_transmittance(&self) -> bool {
        self.transmittance.is_some()
    }

    fn push(&self, cmd: vk::CommandBuffer, push: &ShadowPush) {
        unsafe {
            self.device.raw.cmd_push_constants(
                cmd,
                self.pipeline_layout.raw,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(push),
            )
        };
    }

    fn draw_casters(&self, cmd: vk::CommandBuffer, scene: &Scene, gpu: &SceneGpu, view: u32, objects: &[usize]) {
        for &i in objects {
            let o = &scene.objects[i];
            let m = &scene.materials[o.material];
            let c = match m.diffuse {
                ColourSource::Constant(c) => c,
                ColourSource::Texture(_) => Vec3::ONE,
            };
            self.push(
                cmd,
                &ShadowPush {
                    model: o.transform.to_cols_array_2d(),
                    colour: [c.x, c.y, c.z, m.alpha],
                    view: [view, 0, 0, 0],
                },
            );
            gpu.meshes[o.mesh].bind_and_draw(&self.device, cmd);
        }
    }

    fn begin(
        &self,
        cmd: vk::CommandBuffer,
        pass: &RenderPass,
        framebuffer: &Framebuffer,
        size: u32,
        clear: vk::ClearValue,
    ) {
        let extent = vk::Extent2D { width: size, height: size };
        let clear = [clear];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(pass.raw)
            .framebuffer(framebuffer.raw)
            .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent: framebuffer.extent })
            .clear_values(&clear);
        unsafe {
            self.device.raw.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            self.device.raw.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.pipeline_layout.raw,
                0,
                &[self.pass_set],
                &[],
            );
        }
        set_viewport_rect(&self.device, cmd, extent);
    }

    /// Record the opaque depth layers marked in `layers` (indexed like `plan.layers`) and their
    /// transparent layers (nearest transparent depth and composed transmittance, where the view
    /// sees transparent casters). Returns the depth layers rendered.
    ///
    /// Timed per group (`SHADOW_GROUPS`), a mark after each group that rendered something, so at
    /// most four marks a frame whatever the layer count: the opaque layers grouped by their
    /// light's kind (or the one layered pass), then every transmittance layer. Each layer has its
    /// own framebuffer and render pass, so the order they are recorded in changes nothing.
    pub fn record(
        &self,
        cmd: vk::CommandBuffer,
        scene: &Scene,
        gpu: &SceneGpu,
        layers: &[bool],
        mut timestamps: Option<&mut Timestamps>,
    ) -> u32 {
        let mut mark = |name: &'static str| {
            if let Some(ts) = timestamps.as_deref_mut() {
                ts.mark(cmd, name);
            }
        };
        let wanted = |vi: usize| layers.get(vi).copied().unwrap_or(false);
        let every_layer = layers.len() == self.plan.layers.len() && layers.iter().all(|&m| m);
        let layered = self.layered.as_ref().filter(|_| self.use_layered && every_layer);
        let mut rendered = 0;
        if let Some(layered) = layered {
            let lights: Vec<bool> = (0..scene.lights.len())
                .map(|l| self.plan.layers.iter().zip(layers).any(|(layer, &m)| m && layer.view.light == l))
                .collect();
            self.record_layered(cmd, scene, gpu, layered, &lights);
            rendered += self.plan.layers.iter().filter(|l| lights[l.view.light]).count() as u32;
            mark(LAYERED_GROUP);
        } else {
            for (kind, name) in KIND_GROUPS.iter().enumerate() {
                let group: Vec<usize> = (0..self.plan.layers.len())
                    .filter(|&vi| wanted(vi) && kind_group(scene, &self.plan.layers[vi]) == kind)
                    .collect();
                for &vi in &group {
                    self.record_opaque_layer(cmd, scene, gpu, vi);
                }
                if !group.is_empty() {
                    rendered += group.len() as u32;
                    mark(name);
                }
            }
        }
        let transparent: Vec<usize> = (0..self.plan.layers.len())
            .filter(|&vi| wanted(vi) && self.plan.layers[vi].transparent.is_some())
            .collect();
        for &vi in &transparent {
            rendered += self.record_transparent_layers(cmd, scene, gpu, vi);
        }
        if !transparent.is_empty() {
            mark(TRANSMITTANCE_GROUP);
        }
        rendered
    }

    /// Opaque depth layer `vi`: the opaque casters its view sees.
    fn record_opaque_layer(&self, cmd: vk::CommandBuffer, scene: &Scene, gpu: &SceneGpu, vi: usize) {
        let d = &self.device.raw;
        let layer = &self.plan.layers[vi];
        let depth_clear = vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } };
        let opaque: Vec<usize> =
            (0..scene.objects.len()).filter(|&i| is_opaque_caster(scene, i) && self.sees(&layer.view, i)).collect();
        self.begin(cmd, &self.depth_pass, &self.depth.framebuffers[vi], layer.size, depth_clear);
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.depth_pipeline.raw);
            self.set_depth_bias(cmd, layer);
        }
        self.draw_casters(cmd, scene, gpu, vi as u32, &opaque);
        unsafe { d.cmd_end_render_pass(cmd) };
    }

    /// Whether object `i`'s box is inside `view`'s frustum (casters outside are not drawn).
    fn sees(&self, view: &LightView, i: usize) -> bool {
        let (lo, hi) = self.bounds[i];
        !aabb_outside(view.view_proj, lo, hi)
    }

    /// The transparent layers of view `vi` (if it sees transparent casters): the nearest
    /// transparent depth and the composed transmittance. Returns the depth layers rendered.
    fn record_transparent_layers(&self, cmd: vk::CommandBuffer, scene: &Scene, gpu: &SceneGpu, vi: usize) -> u32 {
        let d = &self.device.raw;
        let layer = &self.plan.layers[vi];
        let v = &layer.view;
        let (Some(t), Some(target), Some(pass), Some(front), Some(back)) =
            (layer.transparent, &self.transmittance, &self.transmit_pass, &self.transmit_front, &self.transmit_back)
        else {
            return 0;
        };
        let mut transparent: Vec<(f32, usize)> = (0..scene.objects.len())
            .filter(|&i| is_transparent_caster(scene, i) && self.sees(v, i))
            .map(|i| {
                let (lo, hi) = self.bounds[i];
                let centre = (lo + hi) * 0.5;
                let distance = match scene.lights[v.light].kind {
                    LightKind::Directional { direction } => centre.dot(direction),
                    _ => centre.distance(v.origin),
                };
                (distance, i)
            })
            .collect();
        // Nearest the light first: the blend composes layers in drawing order.
        transparent.sort_by(|a, b| a.0.total_cmp(&b.0));
        let ordered: Vec<usize> = transparent.iter().map(|e| e.1).collect();

        let depth_clear = vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } };
        let opaque_layers = self.plan.layers.len();
        self.begin(
            cmd,
            &self.depth_pass,
            &self.depth.framebuffers[opaque_layers + t as usize],
            layer.size,
            depth_clear,
        );
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.depth_pipeline.raw);
            self.set_depth_bias(cmd, layer);
        }
        self.draw_casters(cmd, scene, gpu, vi as u32, &ordered);
        unsafe { d.cmd_end_render_pass(cmd) };

        let clear = vk::ClearValue { color: vk::ClearColorValue { float32: [0.0, 0.0, 0.0, 1.0] } };
        self.begin(cmd, pass, &target.framebuffers[t as usize], layer.size, clear);
        for &i in &ordered {
            // Per object: the surface facing the light, then the one facing away.
            unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, front.raw) };
            self.draw_casters(cmd, scene, gpu, vi as u32, &[i]);
            unsafe { d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, back.raw) };
            self.draw_casters(cmd, scene, gpu, vi as u32, &[i]);
        }
        unsafe { d.cmd_end_render_pass(cmd) };
        1
    }
}

/// The timestamp scope of the layered pass (every opaque layer at once).
pub const LAYERED_GROUP: &str = "shadows: layered";
/// The scopes of the opaque layers rendered one pass per layer, by light kind (`kind_group`).
pub const KIND_GROUPS: [&str; 3] = ["shadows: directional", "shadows: spot", "shadows: point"];
/// The scope of every transmittance layer (transparent depth and composed (A, B)): a technique
/// of its own (S9), timed apart in both paths, since the layered pass renders only opaque layers.
pub const TRANSMITTANCE_GROUP: &str = "shadows: transmittance";
/// Every shadow scope a frame may have, in recording order.
pub const SHADOW_GROUPS: [&str; 5] =
    [LAYERED_GROUP, KIND_GROUPS[0], KIND_GROUPS[1], KIND_GROUPS[2], TRANSMITTANCE_GROUP];

/// Whether a timestamp scope is one of the shadow passes' (their sum is the shadow time).
pub fn is_shadow_pass(name: &str) -> bool {
    SHADOW_GROUPS.contains(&name)
}

/// Index into `KIND_GROUPS` of the light that `layer` belongs to.
fn kind_group(scene: &Scene, layer: &ShadowLayer) -> usize {
    match scene.lights.get(layer.view.light).map(|l| l.kind) {
        Some(LightKind::Directional { .. }) => 0,
        Some(LightKind::Spot { .. }) => 1,
        _ => 2,
    }
}

#[cfg(test)]
mod tests {
    // If this fails, a depth layer is labelled (and linearised, in the viewer's layer view) with
    // another view's light, face or depth range: opaque layers are the plan's layers in order,
    // and each transparent-depth layer belongs to the view whose `transparent` index it carries.
    #[test]
    fn depth_layer_view_maps_every_depth_layer() {
        let scene = crate::scene::description::default_scene().expect("default scene");
        let plan = super::plan(&scene);
        let opaque = plan.layers.len() as u32;
        assert!(plan.transparent_layers > 0, "the default scene has transparent layers to check");
        for layer in 0..opaque {
            assert_eq!(plan.depth_layer_view(layer), plan.layers.get(layer as usize));
        }
        for t in 0..plan.transparent_layers {
            let view = plan.depth_layer_view(opaque + t).expect("every transparent-depth layer has a view");
            assert_eq!(view.transparent, Some(t));
        }
        assert_eq!(plan.depth_layer_view(plan.depth_layers()), None);
        assert_eq!(plan.depth_layer_view(u32::MAX), None);
    }
}
