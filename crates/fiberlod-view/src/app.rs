//! The window (winit 0.30, drawn through wgpu with an egui panel): input
//! to the camera and the settings, the frame loop, drag and drop, and
//! scripted runs (`--frames N --screenshot OUT.png`, `--script`,
//! `--camera-path`) that draw, save the window's content and exit.
//!
//! While the camera moves the methods are drawn at a reduced size, chosen
//! so that a frame fits `budget_ms` at the last measured cost per pixel;
//! when it rests the view is drawn whole, once, and then only the
//! reference's passes are drawn (while it is shown).

use crate::input::{action_of, motion_of, Action, Button, Event, Path3, Script};
use crate::orbit::{DRAG_TURN, WHEEL_ZOOM};
use crate::panel::{self, Status};
use crate::source;
use crate::viewer::{DivisorCosts, Side, Viewer};
use fiberlod_wgpu::passes::composite::Overlay;
use fiberlod_wgpu::Gpu;
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// After the last input, the camera counts as moving for this long.
const SETTLE: Duration = Duration::from_millis(150);
/// At rest, reference passes are drawn for about this long per frame.
const REFERENCE_MS: f64 = 40.0;

/// How the viewer runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// A scene, sidecar, map, bake or mesh.
    pub source: String,
    /// The map of a mesh.
    pub map: Option<String>,
    /// Replaces the scene's `texture.tiles` (`--tiles`).
    pub tiles: Option<f32>,
    /// Replaces the scene's `texture.rotation_deg` (`--rotate`).
    pub rotate: Option<f32>,
    /// The window's inner size in physical pixels.
    pub size: (u32, u32),
    /// Scripted: draw this many frames, then exit.
    pub frames: Option<u32>,
    /// Scripted: the screenshot written before exiting.
    pub screenshot: Option<PathBuf>,
    pub script: Script,
    pub camera_path: Option<Path3>,
    pub method: Option<fiberlod_wgpu::passes::mesh::Shading>,
    pub right: Side,
    pub overlay: Overlay,
    pub panel: bool,
    /// A moving frame's budget in milliseconds.
    pub budget_ms: f64,
    /// Where the scripted run's per-frame report goes (JSON).
    pub report: Option<PathBuf>,
}

/// One frame of a run's report.
#[derive(Clone, Debug, serde::Serialize)]
struct FrameReport {
    frame: u32,
    divisor: u32,
    /// From the frame's start to its present.
    frame_ms: f64,
    /// The longest an input event waited for the frame after it to present.
    input_wait_ms: Option<f64>,
    /// The viewer's drawing of the view, fenced (the methods, the reference, the composite).
    draw_ms: f64,
    /// Of which the left method's drawing.
    left_ms: f64,
    /// The panel and the present after it.
    panel_ms: f64,
    reference_spp: u32,
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    viewer: Viewer,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

struct App {
    options: Options,
    /// What to open, until the window is made.
    source: Option<source::Source>,
    running: Option<Running>,
    error: Option<String>,
    frame: u32,
    status: Status,
    held: HashSet<String>,
    cursor: (f32, f32),
    drag: Option<(Button, (f32, f32), bool)>,
    last_input: Option<Instant>,
    /// The first input event since the last presented frame.
    pending_input: Option<Instant>,
    last_frame: Option<Instant>,
    panel: bool,
    /// What the view's drawing cost at each divisor while moving.
    costs: DivisorCosts,
    /// The scene and settings of the last frame drawn, restored when a change cannot be drawn.
    good: Option<(fiberlod_scene::scene_file::SceneFile, crate::viewer::Settings)>,
    fps: f64,
    reports: Vec<FrameReport>,
    last_error_read: Option<Instant>,
    /// Scripted: frames drawn past `frames` while waiting for the view to be whole.
    settled: bool,
}

/// Opens the window and runs until it is closed (or a scripted run ends).
pub fn run(options: Options) -> Result<(), String> {
    // What to open is checked before a window is asked for.
    let source = source::open(&options.source, options.map.as_deref())?.with_map(options.tiles, options.rotate)?;
    let event_loop = EventLoop::new().map_err(|e| {
        format!(
            "cannot open a window ({e}); on a machine without a display run it under Xvfb: xvfb-run -a fiberlod view …"
        )
    })?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut app = App {
        source: Some(source),
        panel: options.panel,
        options,
        running: None,
        error: None,
        frame: 0,
        status: Status::default(),
        held: HashSet::new(),
        cursor: (0.0, 0.0),
        drag: None,
        last_input: None,
        pending_input: None,
        last_frame: None,
        costs: DivisorCosts::default(),
        good: None,
        fps: 0.0,
        reports: Vec::new(),
        last_error_read: None,
        settled: false,
    };
    event_loop.run_app(&mut app).map_err(|e| e.to_string())?;
    if let Some(e) = app.error {
        return Err(e);
    }
    if let Some(path) = &app.options.report {
        let text = serde_json::to_string_pretty(&app.reports).expect("serialises") + "\n";
        fiberlod::fs::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
        fiberlod_eval::outln!("{}", summary(&app.reports));
        fiberlod_eval::outln!("report: {}", path.display());
    }
    Ok(())
}

/// A scripted run's frames in a few numbers: the frames drawn smaller
/// (the camera moving), their median and largest time, the longest any
/// input waited for its frame, and how long the view took to be whole
/// again after the last of them.
/// The viewer's [`Viewer::warnings`] on stderr, one `warning:` line each
/// (the parts of the mesh not drawn), and with `texture.map = "materials"`
/// the materials drawn, on stdout.
fn warn(v: &Viewer) {
    for w in v.warnings() {
        eprintln!("warning: {w}");
    }
    let m = v.materials();
    if !m.is_empty() {
        fiberlod_eval::outln!(
            "{} material{} drawn, each on its own primitives: {}",
            m.len(),
            if m.len() == 1 { "" } else { "s" },
            m.join(", ")
        );
    }
}

fn summary(reports: &[FrameReport]) -> String {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let moving: Vec<&FrameReport> = reports.iter().filter(|f| f.divisor > 1).collect();
    let wait = reports.iter().filter_map(|f| f.input_wait_ms).fold(0.0, f64::max);
    let mut s = format!("{} frames", reports.len());
    if !moving.is_empty() {
        let (lo, hi) = moving.iter().fold((u32::MAX, 0), |(a, b), f| (a.min(f.divisor), b.max(f.divisor)));
        let ms: Vec<f64> = moving.iter().map(|f| f.frame_ms).collect();
        let longest = ms.iter().copied().fold(0.0, f64::max);
        let median_ms = median(ms);
        s += &format!(
            "; {} while moving, drawn at 1/{lo}–1/{hi} size: median {median_ms:.0} ms ({:.1} fps), longest {longest:.0} ms",
            moving.len(),
            1e3 / median_ms,
        );
        let last = reports.iter().rposition(|f| f.divisor > 1).expect("one moving frame");
        let after = &reports[last + 1..];
        if let Some(whole) = after.iter().position(|f| f.left_ms == 0.0) {
            let ms: f64 = after[..whole].iter().map(|f| f.frame_ms).sum();
            s += &format!(
                "; at rest, whole again after {whole} frames ({:.1} s, each at most {:.0} ms)",
                ms / 1e3,
                after[..whole].iter().map(|f| f.frame_ms).fold(0.0, f64::max)
            );
        }
    }
    if wait > 0.0 {
        s += &format!("; the longest input waited {wait:.0} ms for its frame");
    }
    s
}

fn key_name(key: &Key) -> Option<String> {
    Some(match key {
        Key::Character(s) => s.to_uppercase(),
        Key::Named(NamedKey::Space) => "Space".into(),
        Key::Named(NamedKey::Tab) => "Tab".into(),
        Key::Named(NamedKey::Escape) => "Escape".into(),
        Key::Named(NamedKey::ArrowLeft) => "ArrowLeft".into(),
        Key::Named(NamedKey::ArrowRight) => "ArrowRight".into(),
        Key::Named(NamedKey::ArrowUp) => "ArrowUp".into(),
        Key::Named(NamedKey::ArrowDown) => "ArrowDown".into(),
        _ => return None,
    })
}

impl App {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let src = self.source.take().ok_or("the window was made twice")?;
        let (w, h) = self.options.size;
        let attrs = Window::default_attributes()
            .with_title(format!("fiberlod view: {}", src.label))
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| format!("cannot open a window: {e}"))?);
        let desc =
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(event_loop.owned_display_handle()));
        let instance = Gpu::instance(desc);
        let surface =
            instance.create_surface(Arc::clone(&window)).map_err(|e| format!("cannot draw to the window: {e}"))?;
        let gpu = Gpu::open(&instance, Some(&surface)).map_err(|e| e.to_string())?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&gpu.adapter);
        // The view is already sRGB-encoded: a non-sRGB surface shows its values as they are.
        let format = caps.formats.iter().copied().find(|f| !f.is_srgb()).ok_or_else(|| {
            format!(
                "the window's surface offers only sRGB formats ({:?}); fiberlod view needs a plain 8-bit one",
                caps.formats
            )
        })?;
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or("the window's surface is not supported by the adapter")?;
        config.format = format;
        config.view_formats = vec![];
        if caps.usages.contains(wgpu::TextureUsages::COPY_SRC) {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        // Input must not wait for a display refresh on a slow device.
        if caps.present_modes.contains(&wgpu::PresentMode::Mailbox) {
            config.present_mode = wgpu::PresentMode::Mailbox;
        } else if caps.present_modes.contains(&wgpu::PresentMode::Immediate) {
            config.present_mode = wgpu::PresentMode::Immediate;
        }
        surface.configure(&gpu.device, &config);
        fiberlod_eval::outln!("fiberlod view: {} on {gpu}", src.label);
        let mut viewer = Viewer::new(&gpu, src)?;
        warn(&viewer);
        if let Some(m) = self.options.method {
            viewer.settings.left = m;
        }
        viewer.settings.right = self.options.right;
        viewer.settings.overlay = self.options.overlay;
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            event_loop,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        self.status.adapter = gpu.info.name.clone();
        self.running = Some(Running { window, surface, config, gpu, viewer, egui_ctx, egui_state, egui_renderer });
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: String) {
        self.error = Some(e);
        event_loop.exit();
    }

    fn touched(&mut self) {
        let now = Instant::now();
        self.last_input = Some(now);
        self.pending_input.get_or_insert(now);
    }

    fn moving(&self) -> bool {
        !self.held.is_empty() || self.drag.is_some() || self.last_input.is_some_and(|t| t.elapsed() < SETTLE)
    }

    fn act(&mut self, event_loop: &ActiveEventLoop, a: Action) {
        let Some(r) = self.running.as_mut() else { return };
        let v = &mut r.viewer;
        match a {
            Action::Reset => v.orbit.reset(),
            Action::Swap => v.settings.swap(),
            Action::ToggleSplit => {
                v.settings.right = if v.settings.right == Side::None { Side::Reference } else { Side::None }
            }
            Action::Method(m) => v.settings.left = m.into(),
            Action::Overlay(o) => v.settings.overlay = if v.settings.overlay == o { Overlay::None } else { o },
            Action::Screenshot => self.status.screenshot = true,
            Action::TogglePanel => self.panel = !self.panel,
            Action::Quit => event_loop.exit(),
        }
        self.touched();
    }

    fn press(&mut self, button: Button, at: (f32, f32)) {
        let Some(r) = self.running.as_ref() else { return };
        let w = r.config.width as f32;
        let on_divider = r.viewer.settings.right != Side::None && (at.0 - r.viewer.settings.split * w).abs() < 6.0;
        self.drag = Some((button, at, on_divider && button == Button::Left));
        self.cursor = at;
    }

    fn move_to(&mut self, at: (f32, f32)) {
        let Some((button, from, divider)) = self.drag else {
            self.cursor = at;
            return;
        };
        let Some(r) = self.running.as_mut() else { return };
        let (w, h) = (r.config.width as f32, r.config.height as f32);
        let (dx, dy) = (at.0 - from.0, at.1 - from.1);
        let v = &mut r.viewer;
        if divider {
            v.settings.split = (at.0 / w).clamp(0.0, 1.0);
        } else if button == Button::Left {
            v.orbit.turn(-dx / h * DRAG_TURN, dy / h * DRAG_TURN);
        } else {
            v.orbit.pan(dx / h, dy / h);
        }
        self.drag = Some((button, at, divider));
        self.cursor = at;
        self.touched();
    }

    fn release(&mut self) {
        self.drag = None;
        self.touched();
    }

    fn scripted(&mut self, event_loop: &ActiveEventLoop) {
        let events: Vec<Event> = self.options.script.at(self.frame).cloned().collect();
        for e in events {
            match e {
                Event::Drag { from, to, button } => {
                    self.press(button, (from[0], from[1]));
                    // In steps, as a hand would, so each step turns by its own part.
                    for i in 1..=8 {
                        let t = i as f32 / 8.0;
                        self.move_to((from[0] + (to[0] - from[0]) * t, from[1] + (to[1] - from[1]) * t));
                    }
                    self.release();
                }
                Event::Key(a) => self.act(event_loop, a),
                Event::Scroll(s) => {
                    if let Some(r) = self.running.as_mut() {
                        r.viewer.orbit.zoom(WHEEL_ZOOM.powf(-s));
                    }
                    self.touched();
                }
                Event::Method(m) => self.act(event_loop, Action::Method(m)),
                Event::Screenshot(p) => {
                    if let Err(e) = self.screenshot(&p) {
                        self.fail(event_loop, e);
                    }
                }
            }
        }
        if let (Some(path), Some(r)) = (&self.options.camera_path, self.running.as_mut()) {
            let frames = self.options.frames.unwrap_or(1);
            let cam = path.camera_at(&r.viewer.source.scene, self.frame, frames);
            // A camera the scene cannot be drawn from (its up along the
            // view) is an error, not a blank frame.
            if let Err(e) = cam.validate() {
                let frame = self.frame;
                self.fail(event_loop, format!("--camera-path: frame {frame}: {e}"));
                return;
            }
            if let Some(r) = self.running.as_mut() {
                r.viewer.orbit.place(&cam);
            }
        }
    }

    fn screenshot(&mut self, png: &std::path::Path) -> Result<(), String> {
        let r = self.running.as_ref().ok_or("no window")?;
        crate::shot::write(&r.gpu, &r.viewer, png)?;
        fiberlod_eval::outln!(
            "screenshot: {} (the view), {} and {}",
            png.display(),
            png.with_extension("exr").display(),
            png.with_extension("json").display()
        );
        Ok(())
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), String> {
        let scripted = self.options.frames.is_some();
        if scripted {
            self.scripted(event_loop);
        }
        let now = Instant::now();
        let dt = self.last_frame.map_or(0.0, |t| (now - t).as_secs_f32().min(0.25));
        self.last_frame = Some(now);
        let moving = self.moving();
        let Some(r) = self.running.as_mut() else { return Ok(()) };
        // Held keys: rate × time.
        let (mut turn, mut zoom) = ((0.0, 0.0), 0.0);
        for k in &self.held {
            if let Some((t, z)) = motion_of(k) {
                turn = (turn.0 + t.0, turn.1 + t.1);
                zoom += z;
            }
        }
        r.viewer.orbit.hold(turn, zoom, dt);
        if let Err(e) = r.viewer.poll_bake() {
            self.status.message = Some(format!("bake failed: {e}"));
        }
        let size = (r.config.width, r.config.height);
        let last = scripted && self.frame + 1 >= self.options.frames.unwrap_or(0);
        // Each side's drawing is costed on its own: a split view draws two.
        let sides = 1 + u64::from(r.viewer.settings.right != Side::None) + u64::from(r.viewer.settings.overlay.draws());
        let divisor = self.costs.divisor(moving && !last, self.options.budget_ms);
        let band_ms = self.options.budget_ms / sides as f64;
        let t_draw = Instant::now();
        let drew = match r.viewer.draw(&r.gpu, size, divisor, band_ms, REFERENCE_MS) {
            Ok(d) => {
                self.good = Some((r.viewer.scene.clone(), r.viewer.settings.clone()));
                d
            }
            // Interactive, a setting the scene cannot draw (vmf on a bake without second moments, say) is
            // refused in the panel and undone; a scripted run stops with it.
            Err(e) => match self.good.clone().filter(|_| !scripted) {
                Some((scene, settings)) => {
                    self.status.message = Some(e);
                    r.viewer.scene = scene;
                    r.viewer.settings = settings;
                    r.window.request_redraw();
                    return Ok(());
                }
                None => return Err(e),
            },
        };
        let draw_ms = t_draw.elapsed().as_secs_f64() * 1e3;
        let t = &drew.timings;
        if !drew.banded && t.left_ms + t.right_ms + t.overlay_ms > 0.0 {
            self.costs.record(drew.divisor, draw_ms);
        }
        let t_panel = Instant::now();
        if self.last_error_read.is_none_or(|t| t.elapsed() > Duration::from_secs(1)) && r.viewer.reference_spp() > 1 {
            self.status.reference_error = r.viewer.reference_error(&r.gpu)?;
            self.last_error_read = Some(Instant::now());
        }

        // The view, then the panel over it.
        let frame = match r.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                r.surface.configure(&r.gpu.device, &r.config);
                r.window.request_redraw();
                return Ok(());
            }
            _ => {
                r.window.request_redraw();
                return Ok(());
            }
        };
        let target = frame.texture.create_view(&Default::default());
        let mut enc = r.gpu.device.create_command_encoder(&Default::default());
        r.viewer.blit(&r.gpu, &mut enc, &target, r.config.format);
        self.status.fps = self.fps;
        let raw = r.egui_state.take_egui_input(&r.window);
        let show_panel = self.panel;
        let mut changed = false;
        let mut out = r.egui_ctx.run_ui(raw, |ui| {
            if show_panel {
                changed = panel::show(ui.ctx(), &mut r.viewer, &mut self.status);
            }
        });
        r.egui_state.handle_platform_output(&r.window, out.platform_output);
        let jobs = r.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
        let screen =
            egui_wgpu::ScreenDescriptor { size_in_pixels: [size.0, size.1], pixels_per_point: out.pixels_per_point };
        for (id, deltas) in &out.textures_delta.set {
            for delta in deltas {
                r.egui_renderer.update_texture(&r.gpu.device, &r.gpu.queue, *id, delta);
            }
        }
        let extra = r.egui_renderer.update_buffers(&r.gpu.device, &r.gpu.queue, &mut enc, &jobs, &screen);
        {
            let mut rp = enc
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("panel"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            r.egui_renderer.render(&mut rp, &jobs, &screen);
        }
        for id in &out.textures_delta.free {
            r.egui_renderer.free_texture(id);
        }
        // Applied above (egui checks, in debug builds, that none is dropped unapplied).
        out.textures_delta.clear();
        // The whole window, panel included, is saved beside a scripted screenshot.
        let last_scripted = last && drew.complete;
        let window_png =
            self.options.screenshot.as_ref().filter(|_| last_scripted).map(|p| p.with_extension("window.png"));
        let readback = window_png
            .as_ref()
            .filter(|_| r.config.usage.contains(wgpu::TextureUsages::COPY_SRC))
            .map(|_| copy_surface(&r.gpu, &mut enc, &frame.texture));
        r.gpu.queue.submit(extra.into_iter().chain([enc.finish()]));
        r.window.pre_present_notify();
        r.gpu.queue.present(frame);
        let frame_ms = now.elapsed().as_secs_f64() * 1e3;
        let panel_ms = t_panel.elapsed().as_secs_f64() * 1e3;
        self.fps = if self.fps == 0.0 { 1e3 / frame_ms } else { 0.8 * self.fps + 0.2 * 1e3 / frame_ms };
        let input_wait_ms = self.pending_input.take().map(|t| t.elapsed().as_secs_f64() * 1e3);
        self.reports.push(FrameReport {
            frame: self.frame,
            divisor: drew.divisor,
            frame_ms,
            input_wait_ms,
            draw_ms,
            left_ms: drew.timings.left_ms,
            panel_ms,
            reference_spp: r.viewer.reference_spp(),
        });
        if let (Some(png), Some(buf)) = (&window_png, readback) {
            let (w, h) = size;
            let rgb = read_surface(&r.gpu, &buf, (w, h), r.config.format)?;
            let bytes = fiberlod::image::encode_rgb8_png(png, w, h, &rgb).map_err(|e| e.to_string())?;
            fiberlod::fs::write_atomic(png, &bytes).map_err(|e| e.to_string())?;
        }
        if changed {
            self.touched();
        }
        if std::mem::take(&mut self.status.screenshot) {
            let stamp = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
            let p = PathBuf::from(format!("fiberlod-shot-{stamp}.png"));
            match self.screenshot(&p) {
                Ok(()) => self.status.message = Some(format!("wrote {} (.exr, .json beside it)", p.display())),
                Err(e) => self.status.message = Some(e),
            }
        }
        if scripted {
            self.frame += 1;
            let frames = self.options.frames.unwrap_or(0);
            if self.frame >= frames && drew.complete && !self.settled {
                // The last frame is whole; with a bake still running, wait for it.
                let r = self.running.as_mut().expect("running");
                r.viewer.finish_bake()?;
                self.settled = true;
                if self.options.screenshot.is_none() {
                    event_loop.exit();
                } else {
                    // One more whole frame, with the finished bake, for the screenshot.
                    r.window.request_redraw();
                }
                return Ok(());
            }
            if self.settled {
                if let Some(p) = self.options.screenshot.clone() {
                    self.screenshot(&p)?;
                }
                event_loop.exit();
                return Ok(());
            }
        }
        let r = self.running.as_ref().expect("running");
        let accumulating = r.viewer.settings.right == Side::Reference || r.viewer.settings.overlay == Overlay::Flip;
        if scripted || self.moving() || accumulating || r.viewer.baking().is_some() || !drew.complete {
            r.window.request_redraw();
        }
        Ok(())
    }
}

/// Appends a copy of the surface texture to a buffer (rows padded).
fn copy_surface(gpu: &Gpu, enc: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) -> wgpu::Buffer {
    let (w, h) = (texture.width(), texture.height());
    let row = (4 * w).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("window readback"),
        size: u64::from(row * h),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buf,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    buf
}

/// The copied surface as RGB8 (BGRA surfaces swapped).
fn read_surface(
    gpu: &Gpu,
    buf: &wgpu::Buffer,
    (w, h): (u32, u32),
    format: wgpu::TextureFormat,
) -> Result<Vec<u8>, String> {
    let row = ((4 * w).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) as usize;
    buf.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| e.to_string())?;
    let data = buf.slice(..).get_mapped_range().map_err(|e| e.to_string())?;
    let bgra = matches!(format, wgpu::TextureFormat::Bgra8Unorm);
    let mut out = Vec::with_capacity((3 * w * h) as usize);
    for y in 0..h as usize {
        for p in data[y * row..y * row + 4 * w as usize].chunks_exact(4) {
            out.extend(if bgra { [p[2], p[1], p[0]] } else { [p[0], p[1], p[2]] });
        }
    }
    Ok(out)
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_none() {
            if let Err(e) = self.start(event_loop) {
                self.fail(event_loop, e);
                return;
            }
            self.running.as_ref().expect("started").window.request_redraw();
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else { return };
        // egui tracks the window (its size, the pointer) with the panel hidden too.
        let consumed = r.egui_state.on_window_event(&r.window, &event).consumed && self.panel;
        let window = Arc::clone(&r.window);
        let scripted = self.options.frames.is_some();
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(s) if s.width > 0 && s.height > 0 => {
                r.config.width = s.width;
                r.config.height = s.height;
                r.surface.configure(&r.gpu.device, &r.config);
                window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::DroppedFile(path) => {
                let p = path.to_string_lossy().into_owned();
                let opened = source::open(&p, None).and_then(|s| r.viewer.open(&r.gpu, s));
                if opened.is_ok() {
                    warn(&r.viewer);
                }
                // What the old scene could draw says nothing of the new one.
                self.good = None;
                window.set_title(&format!("fiberlod view: {}", r.viewer.source.label));
                self.status.message = Some(match opened {
                    Ok(()) => format!("opened {p}"),
                    Err(e) => e,
                });
                self.touched();
                window.request_redraw();
            }
            // A scripted run takes only its script's input.
            _ if scripted || consumed => window.request_redraw(),
            WindowEvent::KeyboardInput { event, .. } => {
                let Some(name) = key_name(&event.logical_key) else { return };
                match event.state {
                    ElementState::Pressed => {
                        if motion_of(&name).is_some() {
                            self.held.insert(name);
                        } else if !event.repeat {
                            if let Some(a) = action_of(&name) {
                                self.act(event_loop, a);
                            }
                        }
                    }
                    ElementState::Released => {
                        self.held.remove(&name);
                    }
                }
                self.touched();
                window.request_redraw();
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.move_to((position.x as f32, position.y as f32));
                if self.drag.is_some() {
                    window.request_redraw();
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let b = match button {
                    MouseButton::Left => Button::Left,
                    MouseButton::Right => Button::Right,
                    MouseButton::Middle => Button::Middle,
                    _ => return,
                };
                match state {
                    ElementState::Pressed => self.press(b, self.cursor),
                    ElementState::Released => self.release(),
                }
                window.request_redraw();
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                r.viewer.orbit.zoom(WHEEL_ZOOM.powf(-steps));
                self.touched();
                window.request_redraw();
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        // Held keys and the settling after input keep frames coming.
        if let Some(r) = &self.running {
            if self.moving() {
                r.window.request_redraw();
            }
        }
    }
}
