//! The desktop viewer (S15): a winit window, the swapchain recreated on resize and out-of-date,
//! minimise pauses rendering, frames in flight, camera control, a screenshot key, and the cost of
//! the last finished frame in the title (CPU submission to fence, GPU per pass; `bench.rs`).
//! `--frames N` is the benchmark mode (N frames back to back, optionally along `--camera-path`,
//! then profile's table) and with `--resize-every K` drives it without a person (tests). Key M
//! (or `--shadow-layer N`) shows the depth layers of the shadow-map array one at a time.

pub mod bench;
pub mod camera_control;

use std::ffi::CStr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec3;

use anyhow::{Context, anyhow};
use ash::vk;
use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::render::Renderer;
use crate::render::light_views::Projection;
use crate::render::present::{LayerSource, Present};
use crate::render::targets::{Consumer, Targets};
use crate::scene::{Camera, Scene};
use crate::vk::frame::{Frames, PerFrame, Slot};
use crate::vk::query::Timestamps;
use crate::vk::render_pass::Framebuffer;
use crate::vk::swapchain::{Acquire, Surface, Swapchain};
use crate::vk::{Device, DeviceRequest, Instance, InstanceRequest};
use bench::{BenchRecord, CameraPath, FrameCost, camera_on_path};
use camera_control::{CameraControl, Motion};

#[derive(Clone, Debug)]
pub struct ViewerOptions {
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub validation: bool,
    pub device_index: Option<usize>,
    /// Exit after this many presented frames.
    pub max_frames: Option<u64>,
    /// Request a new window size every this many frames (a stress test of swapchain recreation).
    pub resize_every: Option<u64>,
    /// Render every frame even when nothing changed (profiling); otherwise a frame is rendered
    /// only after input, a resize, or while a movement key is held (S21).
    pub continuous: bool,
    /// Start in the shadow-layer view, showing this depth layer of the shadow-map array (key M).
    pub shadow_layer: Option<u32>,
    /// Move the camera along this path (over `max_frames` frames) instead of by input.
    pub camera_path: Option<CameraPath>,
    /// Write the last frame to this PNG on exit.
    pub screenshot: Option<PathBuf>,
}

impl ViewerOptions {
    /// Driven runs (a frame count or resizes) and profiling render every frame.
    fn continuous(&self) -> bool {
        self.continuous || self.max_frames.is_some() || self.resize_every.is_some()
    }
}

/// What a run did, for tests and the exit message.
#[derive(Clone, Debug, Default)]
pub struct ViewerStats {
    pub frames: u64,
    pub swapchain_recreations: u64,
    pub validation_errors: u32,
    pub validation_warnings: u32,
    /// With `max_frames`: the benchmark's report (profile's table).
    pub benchmark: Option<String>,
}

/// True where a window can be opened (an X11 or Wayland display is named in the environment).
pub fn display_available() -> bool {
    std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty())
        || std::env::var_os("WAYLAND_DISPLAY").is_some_and(|d| !d.is_empty())
}

/// Timestamps the viewer's own queries can hold per frame (the passes of one frame).
const TIMESTAMPS_PER_FRAME: u32 = 64;

/// Why the scene has no layer to show (the message of key M and of `--shadow-layer`).
const NO_LAYERS: &str =
    "the scene has no shadow layers (no light casts a shadow onto anything; `ashlight plan` lists them)";

/// Refuses a `--shadow-layer` past the scene's last depth layer before any window opens.
fn check_shadow_layer(scene: &Scene, layer: Option<u32>) -> anyhow::Result<()> {
    let Some(layer) = layer else { return Ok(()) };
    match crate::render::shadow::plan(scene).depth_layers() {
        0 => Err(anyhow!("--shadow-layer {layer}: {NO_LAYERS}")),
        n if layer >= n => Err(anyhow!(
            "--shadow-layer {layer}: the scene has {n} shadow depth layer(s), numbered 0 to {} (`ashlight plan` lists them)",
            n - 1
        )),
        _ => Ok(()),
    }
}

pub fn run(scene: Scene, options: ViewerOptions) -> anyhow::Result<ViewerStats> {
    check_shadow_layer(&scene, options.shadow_layer)?;
    let event_loop = EventLoop::new().context("cannot connect to the window system")?;
    event_loop.set_control_flow(if options.continuous() { ControlFlow::Poll } else { ControlFlow::Wait });
    let mut app = App { scene, options, state: None, error: None, stats: ViewerStats::default() };
    event_loop.run_app(&mut app).context("window event loop")?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    Ok(app.stats)
}

struct App {
    scene: Scene,
    options: ViewerOptions,
    state: Option<State>,
    error: Option<anyhow::Error>,
    stats: ViewerStats,
}

/// Field order is destruction order: `frames` waits for the GPU first, then everything the GPU
/// used goes, then the swapchain, the surface, the device and the window.
struct State {
    frames: Frames,
    /// The viewer's own timestamp queries per frame slot, read when that slot's fence has
    /// signalled: at once when the viewer goes idle, or when the ring reuses the slot.
    timings: PerFrame<Option<Timestamps>>,
    framebuffers: Vec<Framebuffer>,
    present: Present,
    targets: Targets,
    renderer: Renderer,
    swapchain: Swapchain,
    surface: Surface,
    device: Arc<Device>,
    window: Arc<Window>,
    control: CameraControl,
    motion_keys: [bool; 6],
    dragging: bool,
    last_cursor: Option<(f64, f64)>,
    last_frame: Instant,
    title_timer: Instant,
    /// Frames submitted whose fence has not been seen yet: their slot and when they were submitted.
    pending: Vec<(Slot, Instant)>,
    /// The cost of the last finished frame: the title's figure.
    last_cost: Option<FrameCost>,
    /// With `--frames`: what the benchmark measured so far.
    bench: Option<BenchRecord>,
    /// The scene box's centre, which camera paths go round.
    centre: Vec3,
    /// The camera of the last frame rendered (what `--screenshot` renders again).
    last_camera: Camera,
    needs_recreate: bool,
    /// Something changed since the last frame (input, camera, settings): render one more.
    dirty: bool,
    screenshot_count: u32,
    /// The depth layer of the shadow-map array shown instead of the scene (key M), if any.
    shadow_layer: Option<u32>,
    /// The title must change now (the view changed), not at the next timed update.
    title_stale: bool,
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<State> {
        let attributes = Window::default_attributes()
            .with_title("ashlight")
            .with_inner_size(PhysicalSize::new(self.options.width, self.options.height));
        let window = Arc::new(event_loop.create_window(attributes).context("cannot create a window")?);
        let display = window.display_handle().map_err(|e| anyhow!("display handle: {e}"))?.as_raw();
        let handle = window.window_handle().map_err(|e| anyhow!("window handle: {e}"))?.as_raw();
        let required = ash_window::enumerate_required_extensions(display)
            .map_err(|e| anyhow!("this window system is not supported by Vulkan: {e}"))?;
        // SAFETY: ash-window returns pointers to static NUL-terminated extension names.
        let extensions: Vec<&'static CStr> = required.iter().map(|&p| unsafe { CStr::from_ptr(p) }).collect();
        let instance = Instance::new(&InstanceRequest { validation: self.options.validation, extensions })?;
        let surface = Surface::new(&instance, display, handle)?;
        let device = Device::new(
            instance,
            &DeviceRequest {
                index: self.options.device_index,
                surface: Some((surface.raw, surface.loader.clone())),
                extensions: vec![ash::khr::swapchain::NAME],
            },
        )?;
        let size = window.inner_size();
        let extent = vk::Extent2D { width: size.width.max(1), height: size.height.max(1) };
        let swapchain = Swapchain::new(&device, &surface, extent, None)?;
        let renderer = Renderer::new(&device, &self.scene, self.options.samples, Consumer::Present)?;
        let targets = Targets::new(&device, &renderer.pass, swapchain.extent)?;
        let present = Present::new(&device, swapchain.format)?;
        let framebuffers = swapchain
            .views
            .iter()
            .map(|v| Framebuffer::new(&device, &present.pass, &[v.raw], swapchain.extent))
            .collect::<crate::vk::Result<Vec<_>>>()?;
        let frames = Frames::new(&device)?;
        let timings = PerFrame::new(|_| Timestamps::new(&device, TIMESTAMPS_PER_FRAME))?;
        let centre = crate::render::bounds::SceneBounds::new(&self.scene).scene_box().centre();
        log::info!("viewer: {}×{}, {} samples", swapchain.extent.width, swapchain.extent.height, renderer.samples());
        Ok(State {
            frames,
            timings,
            framebuffers,
            present,
            targets,
            renderer,
            swapchain,
            surface,
            device,
            window,
            control: CameraControl::new(self.scene.camera),
            motion_keys: [false; 6],
            dragging: false,
            last_cursor: None,
            last_frame: Instant::now(),
            title_timer: Instant::now(),
            pending: Vec::new(),
            last_cost: None,
            bench: self.options.max_frames.map(|_| BenchRecord::default()),
            centre,
            last_camera: self.scene.camera,
            needs_recreate: false,
            dirty: true,
            screenshot_count: 0,
            shadow_layer: None,
            title_stale: true,
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }
}

impl State {
    /// New swapchain, targets and framebuffers for the window's current size. Waits for the GPU:
    /// the old swapchain's images and semaphores may still be in use by the presentation engine.
    fn recreate(&mut self) -> anyhow::Result<bool> {
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(false);
        }
        self.frames.wait_all()?;
        self.device.wait_idle()?;
        let extent = vk::Extent2D { width: size.width, height: size.height };
        self.framebuffers.clear();
        let swapchain = Swapchain::new(&self.device, &self.surface, extent, Some(&self.swapchain))?;
        self.swapchain = swapchain;
        self.targets = Targets::new(&self.device, &self.renderer.pass, self.swapchain.extent)?;
        self.framebuffers = self
            .swapchain
            .views
            .iter()
            .map(|v| Framebuffer::new(&self.device, &self.present.pass, &[v.raw], self.swapchain.extent))
            .collect::<crate::vk::Result<Vec<_>>>()?;
        self.needs_recreate = false;
        Ok(true)
    }

    /// Render and present one frame (frame `frame` of a `--frames` run). Ok(false): nothing was
    /// presented (minimised, or recreated).
    fn draw(
        &mut self,
        scene: &Scene,
        options: &ViewerOptions,
        frame: u64,
        stats: &mut ViewerStats,
    ) -> anyhow::Result<bool> {
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            // Minimised: render nothing until the window has pixels again.
            return Ok(false);
        }
        if self.needs_recreate
            || size.width != self.swapchain.extent.width
            || size.height != self.swapchain.extent.height
        {
            if self.recreate()? {
                stats.swapchain_recreations += 1;
            }
            return Ok(false);
        }
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f32().min(0.25);
        self.last_frame = now;
        let k = self.motion_keys;
        let axis = |pos: bool, neg: bool| f32::from(u8::from(pos)) - f32::from(u8::from(neg));
        self.control.update(Motion { forward: axis(k[0], k[1]), right: axis(k[3], k[2]), up: axis(k[5], k[4]) }, dt);
        let mut camera = match (options.camera_path, options.max_frames) {
            (Some(path), Some(frames)) => camera_on_path(path, &scene.camera, self.centre, frame, frames),
            _ => self.control.camera,
        };
        camera.fov_y_deg = scene.camera.fov_y_deg;
        if !self.render_frame(scene, &camera)? {
            return Ok(false);
        }
        self.last_camera = camera;
        if let Some(bench) = &mut self.bench {
            bench.presented(Instant::now());
        }
        self.update_title(false);
        Ok(true)
    }

    /// Record, submit and present one frame seen by `camera`. Ok(false): the swapchain must be
    /// recreated first.
    fn render_frame(&mut self, scene: &Scene, camera: &Camera) -> anyhow::Result<bool> {
        let frame = self.frames.begin()?;
        let (slot, cmd, image_available) = (frame.slot, frame.cmd, frame.image_available);
        // `begin` waited for this slot's fence: the frame it last carried is finished.
        self.settle(slot)?;
        let index = match self.swapchain.acquire(image_available)? {
            Acquire::Image(i) => i,
            Acquire::Recreate => {
                self.frames.abandon()?;
                self.needs_recreate = true;
                return Ok(false);
            }
        };
        let timings = &mut self.timings[slot];
        if let Some(ts) = timings.as_mut() {
            ts.begin(cmd);
        }
        // The scene is still rendered in the layer view: its frame renders the shadow layers.
        // SAFETY: `frames.begin()` put `cmd` in the recording state; it is submitted below.
        let rec = unsafe { crate::vk::Recorder::new(&self.device, cmd) };
        self.renderer.record(rec, slot, &self.targets, scene, camera, timings.as_mut())?;
        let framebuffer = &self.framebuffers[index as usize];
        match self.shadow_layer.and_then(|l| layer_source(&self.renderer, l)) {
            Some(source) => self.present.record_layer(rec, slot, &source, framebuffer)?,
            None => self.present.record(rec, slot, self.targets.resolved.1.raw, framebuffer),
        }
        if let Some(ts) = timings.as_mut() {
            ts.mark(cmd, "present");
        }
        let render_finished = self.swapchain.render_finished[index as usize];
        let submitted = Instant::now();
        self.frames
            .submit(Some((image_available, vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)), Some(render_finished))?;
        // Only a submitted frame's queries are ever read.
        self.pending.push((slot, submitted));
        if self.swapchain.present(index)? {
            self.needs_recreate = true;
        }
        Ok(true)
    }

    /// The frame `slot` last carried has finished (its fence was waited for): its cost is the
    /// title's figure and, in a benchmark, one more sample.
    fn settle(&mut self, slot: Slot) -> anyhow::Result<()> {
        let Some(at) = self.pending.iter().position(|(s, _)| *s == slot) else { return Ok(()) };
        let (_, submitted) = self.pending.remove(at);
        let passes = match &self.timings[slot] {
            Some(ts) => ts.read()?,
            None => Vec::new(),
        };
        let cost = FrameCost::new(submitted, passes);
        if let Some(bench) = &mut self.bench {
            bench.add(&cost);
        }
        self.last_cost = Some(cost);
        Ok(())
    }

    /// Wait for every frame in flight and take their costs: when the viewer goes idle (so the
    /// title shows the last frame, not one two frames back) and before a benchmark reports.
    fn settle_all(&mut self) -> anyhow::Result<()> {
        if self.pending.is_empty() {
            return Ok(());
        }
        self.frames.wait_all()?;
        let slots: Vec<Slot> = self.pending.iter().map(|(s, _)| *s).collect();
        for slot in slots {
            self.settle(slot)?;
        }
        self.update_title(true);
        Ok(())
    }

    /// The title: the view and the last finished frame's cost, at most twice a second unless
    /// `now` (or the view changed).
    fn update_title(&mut self, now: bool) {
        if !(now || self.title_stale || self.title_timer.elapsed() > Duration::from_millis(500)) {
            return;
        }
        let view = match self.shadow_layer {
            Some(layer) => {
                let stale = if self.renderer.shadow_layer_current(layer) {
                    ""
                } else {
                    " (out of date: its light is outside this view, so its layers are not rendered)"
                };
                format!("{}{stale} | ", self.layer_label(layer))
            }
            None => String::new(),
        };
        let cost = self.last_cost.as_ref().map_or_else(|| "rendering the first frame".to_owned(), FrameCost::title);
        self.window.set_title(&format!("ashlight: {view}{cost}"));
        self.title_timer = Instant::now();
        self.title_stale = false;
    }

    /// The layer view's name for `layer`: which light and face rendered it, and its depth range.
    fn layer_label(&self, layer: u32) -> String {
        let Some(plan) = self.renderer.shadow_plan() else { return format!("shadow layer {layer}: none") };
        let Some(shown) = plan.depth_layer_view(layer) else {
            return format!("shadow layer {layer} of {}: none", plan.depth_layers());
        };
        let v = &shown.view;
        let kind = match v.projection {
            Projection::Perspective { fov_rad } => format!("perspective {:.1}°", fov_rad.to_degrees()),
            Projection::Orthographic { width } => format!("orthographic {width:.2} wide"),
        };
        let transparent = if layer as usize >= plan.layers.len() { ", transparent casters" } else { "" };
        format!(
            "shadow layer {layer} of {}: light {} face {}{transparent}, {kind}, near {:.4} far {:.3}, {}² texels",
            plan.depth_layers(),
            v.light,
            v.face,
            v.near,
            v.far,
            shown.size
        )
    }

    /// Show depth layer `layer` (`None`: the normal view) and say so on stdout and in the title.
    fn show_layer(&mut self, layer: Option<u32>) {
        self.shadow_layer = layer;
        self.title_stale = true;
        match layer {
            Some(l) => println!("shadow layer view: {}", self.layer_label(l)),
            None => println!("shadow layer view: off"),
        }
    }

    /// Key M: the next depth layer, and the normal view after the last one.
    fn cycle_layer(&mut self) {
        let layers = self.renderer.shadow_plan().map_or(0, |p| p.depth_layers());
        if layers == 0 {
            println!("shadow layer view: {NO_LAYERS}");
            return;
        }
        self.show_layer(next_layer(self.shadow_layer, layers));
    }

    /// The scene's shadow filter or bias changed: change them in place (new pipelines at most),
    /// or build a new renderer where the change needs other shadow resources.
    fn retune(&mut self, scene: &Scene) -> anyhow::Result<()> {
        self.frames.wait_all()?;
        if self.renderer.retune_shadows(scene)? {
            self.title_stale = true;
            return Ok(());
        }
        self.rebuild(scene)
    }

    /// Rebuild the renderer for shadow settings that need other shadow resources. Waits for the
    /// GPU: the old pipelines and shadow maps may be in use by frames in flight.
    fn rebuild(&mut self, scene: &Scene) -> anyhow::Result<()> {
        self.frames.wait_all()?;
        let debug = self.renderer.debug_shadow_fractions;
        self.renderer = Renderer::new(&self.device, scene, self.renderer.samples(), Consumer::Present)?;
        self.renderer.debug_shadow_fractions = debug;
        self.targets = Targets::new(&self.device, &self.renderer.pass, self.swapchain.extent)?;
        // The new plan may have fewer layers: past its last, the layer view ends.
        let layers = self.renderer.shadow_plan().map_or(0, |p| p.depth_layers());
        if self.shadow_layer.is_some_and(|l| l >= layers) {
            self.show_layer(None);
        }
        self.title_stale = true;
        Ok(())
    }

    /// Render the last frame's view again headless at the window's size and write it as a PNG:
    /// to `path`, or numbered in the working folder. The shadow-layer view is not captured.
    fn screenshot(&mut self, scene: &Scene, path: Option<&std::path::Path>) -> anyhow::Result<PathBuf> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => {
                self.screenshot_count += 1;
                PathBuf::from(format!("ashlight-screenshot-{}.png", self.screenshot_count))
            }
        };
        let extent = self.swapchain.extent;
        let mut headless = crate::render::headless::Headless::new(
            &self.device,
            scene,
            extent.width,
            extent.height,
            self.renderer.samples(),
        )?;
        headless.renderer.debug_shadow_fractions = self.renderer.debug_shadow_fractions;
        let image = headless.render(scene, &self.last_camera)?;
        crate::output::write_image(&path, image.width, image.height, &image.rgba)?;
        Ok(path)
    }

    /// The benchmark's report, after every frame in flight has finished.
    fn benchmark_report(&mut self, options: &ViewerOptions) -> anyhow::Result<Option<String>> {
        self.settle_all()?;
        let Some(bench) = &self.bench else { return Ok(None) };
        let device = format!("{} ({})", self.device.info.name, self.device.info.driver);
        let extent = self.swapchain.extent;
        let mut report =
            bench.report(&device, extent.width, extent.height, self.renderer.samples(), options.camera_path);
        report.push_str(&crate::profile::swap_line(&self.renderer.shadow_swap_ms, self.renderer.shadow_rebuilds));
        Ok(Some(report))
    }
}

/// Key M's cycle over `layers` depth layers: normal view → 0 → 1 → … → last → normal view.
fn next_layer(current: Option<u32>, layers: u32) -> Option<u32> {
    match current {
        None if layers > 0 => Some(0),
        Some(l) if l.saturating_add(1) < layers => Some(l + 1),
        _ => None,
    }
}

/// What the layer view samples for depth layer `layer`; `None` without shadows or past the last
/// layer (the normal view is shown then). Read after the frame's plan: directional layers are
/// refitted to the camera, which moves their near and far planes.
fn layer_source(renderer: &Renderer, layer: u32) -> Option<LayerSource> {
    let (view, sampler) = renderer.shadow_depth_array()?;
    let shown = renderer.shadow_plan()?.depth_layer_view(layer)?;
    Some(LayerSource {
        view,
        sampler,
        layer,
        texels: shown.size,
        near: shown.view.near,
        far: shown.view.far,
        perspective: matches!(shown.view.projection, Projection::Perspective { .. }),
    })
}

impl App {
    /// A key went down (not a repeat): the viewer's commands.
    fn key_pressed(&mut self, event_loop: &ActiveEventLoop, code: KeyCode) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        match code {
            KeyCode::Escape => event_loop.exit(),
            KeyCode::KeyR => state.control.reset(),
            KeyCode::KeyF => {
                let next = self.scene.shadows.filter.next();
                self.scene.shadows.filter = next;
                // Lights that override the filter keep their own.
                println!("shadow filter: {next}");
                if let Err(e) = state.retune(&self.scene) {
                    self.fail(event_loop, e);
                }
            }
            KeyCode::KeyB | KeyCode::KeyN => {
                let step = if code == KeyCode::KeyB { 0.5 } else { -0.5 };
                let bias = &mut self.scene.shadows.bias;
                bias.slope = (bias.slope + step).clamp(0.0, 64.0);
                println!("shadow bias: {bias:?}");
                if let Err(e) = state.retune(&self.scene) {
                    self.fail(event_loop, e);
                }
            }
            KeyCode::KeyL => {
                // Cycle: colour → s~/s~_t of light 0 → light 1 → … → colour.
                let n = self.scene.lights.len() as u32;
                state.renderer.debug_shadow_fractions = match state.renderer.debug_shadow_fractions {
                    None if n > 0 => Some(0),
                    Some(i) if i + 1 < n => Some(i + 1),
                    _ => None,
                };
                println!("shadow view: {:?}", state.renderer.debug_shadow_fractions);
            }
            KeyCode::KeyM => state.cycle_layer(),
            KeyCode::KeyC => {
                state.renderer.debug_clusters = !state.renderer.debug_clusters;
                println!(
                    "light clusters heat map: {} (blue 0, green 8, red 16 or more lights visited per pixel)",
                    if state.renderer.debug_clusters { "on" } else { "off" }
                );
            }
            KeyCode::KeyK => {
                state.renderer.debug_cascades = !state.renderer.debug_cascades;
                println!(
                    "cascade view: {} (each pixel in its directional light's cascade colour: red, green, blue, yellow, …; darker where shadowed)",
                    if state.renderer.debug_cascades { "on" } else { "off" }
                );
            }
            KeyCode::KeyP | KeyCode::F12 => match state.screenshot(&self.scene, None) {
                Ok(path) => println!("screenshot written to {}", path.display()),
                Err(e) => eprintln!("screenshot failed: {e:#}"),
            },
            _ => {}
        }
    }

    /// Draw a frame if anything changed, and the `--resize-every` and `--frames` bookkeeping.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        match state.draw(&self.scene, &self.options, self.stats.frames, &mut self.stats) {
            Ok(true) => {
                self.stats.frames += 1;
                state.dirty = false;
            }
            Ok(false) => {}
            Err(e) => {
                self.fail(event_loop, e);
                return;
            }
        }
        let frames = self.stats.frames;
        if let (Some(every), Some(state)) = (self.options.resize_every, self.state.as_ref())
            && frames > 0
            && frames.is_multiple_of(every)
        {
            let base = (self.options.width, self.options.height);
            let k = (frames / every) % 4;
            let size = PhysicalSize::new(base.0 + 16 * k as u32, base.1 + 8 * k as u32);
            let _ = state.window.request_inner_size(size);
        }
        if self.options.max_frames.is_some_and(|max| frames >= max) {
            if let Some(state) = self.state.as_mut() {
                match state.benchmark_report(&self.options) {
                    Ok(report) => self.stats.benchmark = report,
                    Err(e) => {
                        self.error.get_or_insert(e);
                    }
                }
            }
            event_loop.exit();
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        match self.init(event_loop) {
            Ok(mut state) => {
                if let Some(layer) = self.options.shadow_layer {
                    state.show_layer(Some(layer));
                }
                self.state = Some(state);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        if !matches!(event, WindowEvent::RedrawRequested) {
            state.dirty = true;
        }
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(_) => state.needs_recreate = true,
            WindowEvent::KeyboardInput { event, .. } => {
                let pressed = event.state == ElementState::Pressed;
                let PhysicalKey::Code(code) = event.physical_key else {
                    return;
                };
                let slot = match code {
                    KeyCode::KeyW => Some(0),
                    KeyCode::KeyS => Some(1),
                    KeyCode::KeyA => Some(2),
                    KeyCode::KeyD => Some(3),
                    KeyCode::KeyQ => Some(4),
                    KeyCode::KeyE => Some(5),
                    _ => None,
                };
                if let Some(s) = slot {
                    state.motion_keys[s] = pressed;
                }
                if pressed && !event.repeat {
                    self.key_pressed(event_loop, code);
                }
            }
            WindowEvent::MouseInput { state: button_state, button: MouseButton::Left, .. } => {
                state.dragging = button_state == ElementState::Pressed;
                state.last_cursor = None;
            }
            WindowEvent::CursorMoved { position, .. } if state.dragging => {
                if let Some((x, y)) = state.last_cursor {
                    state.control.look((position.x - x) as f32, (position.y - y) as f32);
                }
                state.last_cursor = Some((position.x, position.y));
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let notches = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                state.control.wheel(notches);
            }
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let continuous = self.options.continuous();
        let Some(state) = self.state.as_mut() else { return };
        if continuous || state.motion_keys.iter().any(|&k| k) || state.needs_recreate || state.dirty {
            state.window.request_redraw();
        } else if let Err(e) = state.settle_all() {
            // Idle: waiting for the last frame costs nothing, and the title then shows its cost.
            self.fail(event_loop, e);
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        if let (Some(state), Some(path)) = (self.state.as_mut(), self.options.screenshot.as_deref()) {
            match state.screenshot(&self.scene, Some(path)) {
                Ok(path) => println!("screenshot of the last frame written to {}", path.display()),
                Err(e) => {
                    self.error.get_or_insert(e.context(format!("--screenshot {}", path.display())));
                }
            }
        }
        if let Some(state) = self.state.take() {
            // Counted after teardown, so messages about destruction are included.
            let instance = state.device.instance.clone();
            drop(state);
            let counts = instance.validation_counts();
            self.stats.validation_errors = counts.errors();
            self.stats.validation_warnings = counts.warnings();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::next_layer;

    // If this fails, key M skips a layer, never returns to the normal view, or leaves the normal
    // view in a scene without layers.
    #[test]
    fn m_cycles_every_layer_then_the_normal_view() {
        let mut seen = Vec::new();
        let mut current = next_layer(None, 3);
        while let Some(l) = current {
            seen.push(l);
            current = next_layer(current, 3);
        }
        assert_eq!(seen, [0, 1, 2]);
        assert_eq!(next_layer(None, 0), None);
        // A layer past the end (the plan shrank) goes back to the normal view.
        assert_eq!(next_layer(Some(7), 3), None);
        assert_eq!(next_layer(Some(u32::MAX), u32::MAX), None);
    }
}
