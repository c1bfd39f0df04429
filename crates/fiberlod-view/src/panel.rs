//! The viewer's egui panel: methods and the split view, overlays with
//! their colour bars, the reference's progress, the material, the bake's K
//! and cluster mode, the render settings, the lights (added, removed, each
//! dragged on a sphere or edited as fields),
//! the exposure, and the frame's timings. Every change lands in the
//! [`Viewer`]'s scene or settings, so the next frame shows it.

use crate::input::KEYS;
use crate::viewer::colour_maps;
use crate::viewer::{Side, Viewer};
use egui::{Color32, RichText, Ui};
use fiberlod::bake::ClusterMode;
use fiberlod::bsdf::Preset;
use fiberlod::Method;
use fiberlod_scene::scene_file::{Albedo, Light, RenderSpec, MAX_LIGHTS};
use fiberlod_wgpu::passes::composite::{lut_entry, Overlay};
use fiberlod_wgpu::passes::mesh::Shading;
use fiberlod_wgpu::uniforms::composite_constant;

/// What the window tells the panel, and what the panel asks of it.
#[derive(Default)]
pub struct Status {
    pub fps: f64,
    pub adapter: String,
    pub reference_error: Option<f64>,
    pub message: Option<String>,
    /// Set by the panel's screenshot button.
    pub screenshot: bool,
}

/// Draws the panel; returns whether anything in the scene or settings changed.
pub fn show(ctx: &egui::Context, v: &mut Viewer, status: &mut Status) -> bool {
    let before = (v.scene.clone(), v.settings.clone());
    egui::Window::new("fiberlod")
        .anchor(egui::Align2::RIGHT_TOP, [-6.0, 6.0])
        .default_width(290.0)
        .resizable(false)
        .show(ctx, |ui| {
            egui::ScrollArea::vertical().max_height(ctx.content_rect().height() - 60.0).show(ui, |ui| {
                ui.label(RichText::new(&v.source.label).strong());
                let materials = v.materials();
                if !materials.is_empty() {
                    ui.small(format!("each primitive with its material's map: {}", materials.join(", ")));
                }
                for w in v.warnings() {
                    ui.small(RichText::new(w).color(Color32::from_rgb(255, 170, 90)));
                }
                if let Some(m) = &status.message {
                    ui.colored_label(Color32::from_rgb(255, 170, 90), m);
                }
                methods(ui, v);
                overlay(ui, v);
                reference(ui, v, status);
                egui::CollapsingHeader::new("Material").default_open(false).show(ui, |ui| material(ui, v));
                egui::CollapsingHeader::new("Bake").default_open(false).show(ui, |ui| bake(ui, v));
                egui::CollapsingHeader::new("Render").default_open(false).show(ui, |ui| render(ui, v));
                egui::CollapsingHeader::new("Lights").default_open(false).show(ui, |ui| light(ui, v));
                timings(ui, v, status);
                egui::CollapsingHeader::new("Keys").default_open(false).show(ui, |ui| {
                    egui::Grid::new("keys").show(ui, |ui| {
                        for (k, what) in KEYS {
                            ui.monospace(*k);
                            ui.label(*what);
                            ui.end_row();
                        }
                        ui.monospace("mouse");
                        ui.label("left drag: orbit (on the divider: move it); right or middle drag: pan; wheel: zoom");
                        ui.end_row();
                        ui.monospace("drop");
                        ui.label("a scene, sidecar, map, bake or mesh file onto the window to open it");
                        ui.end_row();
                    });
                });
                if ui.button("Screenshot (P)").clicked() {
                    status.screenshot = true;
                }
            });
        });
    (v.scene.clone(), v.settings.clone()) != before
}

/// Every method, and `separate` (vmf with the footprint's mean colour; vmf
/// itself on an uncoloured map).
fn shadings() -> impl Iterator<Item = Shading> {
    Method::ALL.into_iter().map(Shading::from).chain([Shading::SEPARATE])
}

fn method_combo(ui: &mut Ui, id: &str, m: &mut Shading) {
    egui::ComboBox::from_id_salt(id).selected_text(m.name()).show_ui(ui, |ui| {
        for x in shadings() {
            ui.selectable_value(m, x, x.name());
        }
    });
}

fn methods(ui: &mut Ui, v: &mut Viewer) {
    egui::Grid::new("methods").num_columns(2).show(ui, |ui| {
        ui.label("Method");
        method_combo(ui, "left", &mut v.settings.left);
        ui.end_row();
        ui.label("Split with");
        let name = match v.settings.right {
            Side::None => "nothing".to_string(),
            Side::Method(m) => m.name().to_string(),
            Side::Reference => "reference (progressive)".to_string(),
        };
        egui::ComboBox::from_id_salt("right").selected_text(name).show_ui(ui, |ui| {
            ui.selectable_value(&mut v.settings.right, Side::None, "nothing");
            ui.selectable_value(&mut v.settings.right, Side::Reference, "reference (progressive)");
            for m in shadings() {
                ui.selectable_value(&mut v.settings.right, Side::Method(m), m.name());
            }
        });
        ui.end_row();
    });
    if v.settings.right != Side::None {
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut v.settings.split, 0.0..=1.0).text("divider"));
            if ui.button("Swap (Space)").clicked() {
                v.settings.swap();
            }
        });
    }
}

/// A colour bar of `map` from `lo` to `hi`.
fn colour_bar(ui: &mut Ui, colour: impl Fn(f32) -> Color32, lo: &str, hi: &str) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width().min(260.0), 12.0), egui::Sense::hover());
    let n = 64;
    for i in 0..n {
        let x0 = rect.left() + rect.width() * i as f32 / n as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
        let r = egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom()));
        ui.painter().rect_filled(r, 0.0, colour((i as f32 + 0.5) / n as f32));
    }
    ui.horizontal(|ui| {
        ui.small(lo);
        ui.add_space((rect.width() - 60.0).max(0.0));
        ui.small(hi);
    });
}

/// Entry `x` of colour map `map`, as the view shows it.
fn colour(map: &str, x: f32) -> Color32 {
    let [r, g, b, _] = lut_entry(colour_maps(), composite_constant(map), x);
    Color32::from_rgb(r, g, b)
}

fn magma(x: f32) -> Color32 {
    colour("LUT_MAGMA", x)
}

fn turbo32(x: f32) -> Color32 {
    colour("LUT_TURBO", x)
}

fn overlay(ui: &mut Ui, v: &mut Viewer) {
    ui.horizontal(|ui| {
        ui.label("Overlay");
        for (o, label) in
            [(Overlay::None, "none"), (Overlay::Flip, "FLIP"), (Overlay::Lod, "LoD"), (Overlay::Clusters, "clusters")]
        {
            ui.radio_value(&mut v.settings.overlay, o, label);
        }
    });
    match v.settings.overlay {
        Overlay::Flip => {
            colour_bar(ui, magma, "0", "1");
            match v.flip_mean() {
                Some((m, spp)) => ui.label(format!("mean FLIP over the cloth {m:.4}, against {spp} spp")),
                None => ui.label("FLIP appears once the camera rests and the reference has passes"),
            };
        }
        Overlay::Lod => colour_bar(ui, turbo32, "LoD 0", &format!("LoD {:.0}", v.max_lod())),
        Overlay::Clusters => {
            colour_bar(ui, turbo32, "0", &format!("{} clusters read", v.scene.texture.k));
            if !matches!(v.settings.left.method, Method::Vmf | Method::VmfPaper) {
                ui.label(format!("{} reads no clusters: it shows 0", v.settings.left));
            }
        }
        Overlay::None => {}
    }
}

fn reference(ui: &mut Ui, v: &Viewer, status: &Status) {
    let shown = v.settings.right == Side::Reference || v.settings.overlay == Overlay::Flip;
    if !shown {
        return;
    }
    let spp = v.reference_spp();
    let se = status.reference_error.map_or("–".to_string(), |e| format!("{:.2} %", 100.0 * e));
    ui.label(format!("Reference: {spp} spp, mean relative standard error {se} (accumulates while the camera rests)"));
}

fn degrees(ui: &mut Ui, label: &str, value: &mut Option<f32>, default: f32, range: std::ops::RangeInclusive<f32>) {
    let mut x = value.unwrap_or(default);
    if ui.add(egui::Slider::new(&mut x, range).text(label).suffix("°")).changed() {
        *value = Some(x);
    }
}

fn albedo(ui: &mut Ui, label: &str, value: &mut Option<Albedo>, default: glam::Vec3) {
    let c = match *value {
        Some(Albedo::Grey(g)) => [g; 3],
        Some(Albedo::Rgb(c)) => c,
        None => default.to_array(),
    };
    let mut rgb = c;
    ui.horizontal(|ui| {
        if ui.color_edit_button_rgb(&mut rgb).changed() {
            *value = Some(Albedo::Rgb(rgb));
        }
        ui.label(format!("{label} ({:.2}, {:.2}, {:.2})", rgb[0], rgb[1], rgb[2]));
    });
}

fn material(ui: &mut Ui, v: &mut Viewer) {
    let m = &mut v.scene.material;
    let mut preset = m.preset;
    egui::ComboBox::from_label("preset").selected_text(format!("{preset:?}")).show_ui(ui, |ui| {
        for p in Preset::ALL {
            ui.selectable_value(&mut preset, p, format!("{p:?}"));
        }
    });
    if preset != m.preset {
        // A new preset replaces the parameters edited so far.
        *m = fiberlod_scene::scene_file::Material { preset, ..Default::default() };
    }
    let p = m.params();
    degrees(ui, "β_R", &mut m.beta_r_deg, p.beta_r.to_degrees(), 0.5..=90.0);
    degrees(ui, "α_R", &mut m.alpha_r_deg, p.alpha_r.to_degrees(), -30.0..=30.0);
    degrees(ui, "β_TT", &mut m.beta_tt_deg, p.beta_tt.to_degrees(), 0.5..=90.0);
    degrees(ui, "α_TT", &mut m.alpha_tt_deg, p.alpha_tt.to_degrees(), -30.0..=30.0);
    degrees(ui, "γ_TT", &mut m.gamma_tt_deg, p.gamma_tt.to_degrees(), 0.5..=90.0);
    albedo(ui, "A_R", &mut m.a_r, p.a_r);
    albedo(ui, "A_TT", &mut m.a_tt, p.a_tt);
    albedo(ui, "A_D", &mut m.a_d, p.a_d);
}

fn bake(ui: &mut Ui, v: &mut Viewer) {
    if v.is_fixed_bake() {
        ui.label("A .flbake is shaded as it was baked: its K and cluster mode are its own.");
        return;
    }
    if !v.materials().is_empty() {
        ui.label("K and the cluster mode apply to every material's bake.");
    }
    let mut k = v.scene.texture.k;
    ui.add(egui::Slider::new(&mut k, 1..=fiberlod::bake::K_MAX).text("K (clusters)"));
    // Rebake once the slider is let go, not at every step of a drag.
    if k != v.scene.texture.k && !ui.ctx().input(|i| i.pointer.any_down()) {
        v.scene.texture.k = k;
    } else if k != v.scene.texture.k {
        ui.label(format!("K = {k} on release"));
    }
    let mut mode = v.scene.texture.clusters;
    ui.horizontal(|ui| {
        ui.label("clusters");
        ui.radio_value(&mut mode, None, "method's own");
        ui.radio_value(&mut mode, Some(ClusterMode::Adaptive), "adaptive");
        ui.radio_value(&mut mode, Some(ClusterMode::Fixed), "fixed");
    });
    v.scene.texture.clusters = mode;
    if let Some(b) = v.baking() {
        let f = (b.elapsed.as_secs_f32() / b.expected.as_secs_f32().max(1e-3)).min(0.99);
        ui.add(egui::ProgressBar::new(f).text(format!(
            "baking K = {} ({}): {:.1} s of about {:.1} s; the old bake is drawn meanwhile",
            b.k,
            b.mode.name(),
            b.elapsed.as_secs_f32(),
            b.expected.as_secs_f32()
        )));
        ui.ctx().request_repaint();
    }
}

fn choice(ui: &mut Ui, label: &str, value: &mut u32, allowed: &[u32]) {
    ui.horizontal(|ui| {
        ui.label(label);
        for &a in allowed {
            ui.radio_value(value, a, a.to_string());
        }
    });
}

fn render(ui: &mut Ui, v: &mut Viewer) {
    let r = &mut v.scene.render;
    ui.add(egui::Slider::new(&mut r.anisotropy, RenderSpec::ANISOTROPY).text("anisotropy (pieces)"));
    choice(ui, "footprint taps", &mut r.taps, &RenderSpec::TAPS);
    choice(ui, "MSAA", &mut r.msaa, &RenderSpec::MSAA);
    choice(ui, "shading points per axis", &mut r.ssaa, &RenderSpec::SSAA);
    ui.checkbox(&mut r.frame_aware, "frame-aware filtering (MATH §10)");
    ui.checkbox(&mut r.swing_nodes, "vmf swing nodes (MATH §5.6)");
    let mut auto = v.settings.exposure.is_none();
    ui.horizontal(|ui| {
        ui.checkbox(&mut auto, "auto exposure");
        let mut e = v.exposure();
        if !auto && ui.add(egui::Slider::new(&mut e, 1e-3..=1e3).logarithmic(true).text("exposure")).changed() {
            v.settings.exposure = Some(e);
        }
    });
    if auto {
        v.settings.exposure = None;
    } else if v.settings.exposure.is_none() {
        v.settings.exposure = Some(v.exposure());
    }
}

/// The lights (MATH.md §2.7), up to [`MAX_LIGHTS`]: add one (a
/// directional light from above the camera, [`add_light`]), remove one
/// ([`remove_light`]), change its kind, and edit the selected one: its
/// direction dragged on a sphere seen from the camera (the disk is the
/// hemisphere facing the camera, or with "from behind" the one facing away:
/// a back light; a point or spot light keeps its distance from the orbit
/// target), its position, aim point, strength and cone as fields.
fn light(ui: &mut Ui, v: &mut Viewer) {
    let id = ui.scope_id().with("fiberlod-selected-light");
    let mut selected = ui.data_mut(|d| *d.get_temp_mut_or(id, 0usize)).min(v.scene.lights.len().saturating_sub(1));
    ui.horizontal(|ui| {
        if ui.add_enabled(v.scene.lights.len() < MAX_LIGHTS, egui::Button::new("add light")).clicked() {
            selected = add_light(v);
        }
        let can_remove = v.scene.lights.len() > 1;
        if ui.add_enabled(can_remove, egui::Button::new(format!("remove light {}", selected + 1))).clicked() {
            remove_light(v, selected);
            selected = selected.min(v.scene.lights.len() - 1);
        }
    });
    ui.horizontal_wrapped(|ui| {
        for (i, l) in v.scene.lights.iter().enumerate() {
            ui.selectable_value(&mut selected, i, format!("{} {}", i + 1, kind_name(l)));
        }
    });
    ui.data_mut(|d| d.insert_temp(id, selected));
    let Some(light) = v.scene.lights.get_mut(selected) else { return };
    let mut kind = kind_name(light);
    egui::ComboBox::from_id_salt("light-kind").selected_text(kind).show_ui(ui, |ui| {
        for k in ["directional", "point", "spot"] {
            ui.selectable_value(&mut kind, k, k);
        }
    });
    if kind != kind_name(light) {
        *light = with_kind(light, kind, v.orbit.target, v.orbit.eye());
    }
    direction_sphere(ui, v, selected);
    let light = &mut v.scene.lights[selected];
    let xyz = |ui: &mut Ui, label: &str, p: &mut [f32; 3]| {
        ui.horizontal(|ui| {
            ui.label(label);
            for c in p.iter_mut() {
                ui.add(egui::DragValue::new(c).speed(0.02).range(-1e6..=1e6).max_decimals(3));
            }
        });
    };
    let strength = |ui: &mut Ui, label: &str, x: &mut f32| {
        ui.add(egui::Slider::new(x, 1e-3..=1e3).logarithmic(true).text(label));
    };
    match light {
        Light::Directional { towards, irradiance } => {
            xyz(ui, "towards", towards);
            if glam::Vec3::from(*towards).length() < 1e-6 {
                *towards = [0.0, 0.0, 1.0];
            }
            strength(ui, "irradiance", irradiance);
        }
        Light::Point { position, intensity } => {
            xyz(ui, "position", position);
            strength(ui, "intensity", intensity);
        }
        Light::Spot { position, towards, intensity, inner_deg, outer_deg } => {
            xyz(ui, "position", position);
            xyz(ui, "aims at", towards);
            if (glam::Vec3::from(*towards) - glam::Vec3::from(*position)).length() < 1e-3 {
                towards[2] = position[2] - 1.0;
            }
            strength(ui, "intensity", intensity);
            ui.add(egui::Slider::new(outer_deg, 0.5..=180.0).text("outer cone (°)"));
            let max_inner = (*outer_deg - 0.1).max(0.0);
            ui.add(egui::Slider::new(inner_deg, 0.0..=max_inner).text("inner cone (°)"));
            *inner_deg = inner_deg.min(max_inner);
        }
    }
    ui.label(format!("{} of {MAX_LIGHTS} lights, shaded from one read of each footprint", v.scene.lights.len()));
}

/// A light's `kind` as a scene file names it.
fn kind_name(l: &Light) -> &'static str {
    match l {
        Light::Directional { .. } => "directional",
        Light::Point { .. } => "point",
        Light::Spot { .. } => "spot",
    }
}

/// `l` as a light of `kind`, in the same direction from `target`: a point
/// or spot light half the camera's distance away (a spot aimed at
/// `target`), a directional light towards where `l` was.
fn with_kind(l: &Light, kind: &str, target: glam::Vec3, eye: glam::Vec3) -> Light {
    let dist = 0.5 * (eye - target).length().max(1e-3);
    let (dir, strength) = match *l {
        Light::Directional { towards, irradiance } => (glam::Vec3::from(towards).normalize(), irradiance),
        Light::Point { position, intensity } | Light::Spot { position, intensity, .. } => {
            let d = glam::Vec3::from(position) - target;
            (d.normalize_or(glam::Vec3::Z), intensity / d.length_squared().max(1e-6))
        }
    };
    let position = (target + dir * dist).to_array();
    match kind {
        "directional" => Light::Directional { towards: dir.to_array(), irradiance: strength },
        "point" => Light::Point { position, intensity: strength * dist * dist },
        _ => Light::Spot {
            position,
            towards: target.to_array(),
            intensity: strength * dist * dist,
            inner_deg: 15.0,
            outer_deg: 30.0,
        },
    }
}

/// Adds a directional light (irradiance ½) from above the camera, towards
/// the orbit target; returns its index. Refused past [`MAX_LIGHTS`] (the
/// index of the last light is returned).
pub fn add_light(v: &mut Viewer) -> usize {
    if v.scene.lights.len() < MAX_LIGHTS {
        let (toward_camera, right, up) = v.orbit.view_axes();
        let d = (toward_camera + 0.8 * up + 0.3 * right).normalize();
        v.scene.lights.push(Light::Directional { towards: d.to_array(), irradiance: 0.5 });
    }
    v.scene.lights.len() - 1
}

/// Removes light `i`, unless it is the only one.
pub fn remove_light(v: &mut Viewer, i: usize) {
    if v.scene.lights.len() > 1 && i < v.scene.lights.len() {
        v.scene.lights.remove(i);
    }
}

/// Light `i`'s direction from the orbit target, dragged on a sphere seen
/// from the camera.
fn direction_sphere(ui: &mut Ui, v: &mut Viewer, i: usize) {
    let (toward_camera, right, up) = v.orbit.view_axes();
    let target = v.orbit.target;
    let Some(light) = v.scene.lights.get_mut(i) else { return };
    let dir = match *light {
        Light::Directional { towards, .. } => glam::Vec3::from(towards).normalize(),
        Light::Point { position, .. } | Light::Spot { position, .. } => {
            (glam::Vec3::from(position) - target).normalize()
        }
    };
    let (x, y, z) = (dir.dot(right), dir.dot(up), dir.dot(toward_camera));
    let size = 110.0;
    let (rect, response) = ui.allocate_exact_size(egui::vec2(size, size), egui::Sense::click_and_drag());
    let c = rect.center();
    let r = size * 0.5 - 2.0;
    let painter = ui.painter();
    painter.circle_filled(c, r, Color32::from_gray(if z >= 0.0 { 60 } else { 30 }));
    painter.circle_stroke(c, r, egui::Stroke::new(1.0, Color32::GRAY));
    painter.circle_filled(c + egui::vec2(x, -y) * r, 5.0, if z >= 0.0 { Color32::YELLOW } else { Color32::ORANGE });
    let mut behind = z < 0.0;
    let flipped = ui.checkbox(&mut behind, "from behind (back light)").changed();
    let new = if let Some(p) = response.interact_pointer_pos().filter(|_| response.dragged() || response.clicked()) {
        let d = (p - c) / r;
        let (px, py) = (d.x, -d.y);
        let l = (px * px + py * py).sqrt();
        let (px, py) = if l > 1.0 { (px / l, py / l) } else { (px, py) };
        let pz = (1.0 - px * px - py * py).max(0.0).sqrt() * if behind { -1.0 } else { 1.0 };
        Some(right * px + up * py + toward_camera * pz)
    } else if flipped {
        Some(right * x + up * y - toward_camera * z)
    } else {
        None
    };
    if let Some(d) = new.filter(|d| d.length() > 1e-3) {
        let d = d.normalize();
        match light {
            Light::Directional { towards, .. } => *towards = d.to_array(),
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                let dist = (glam::Vec3::from(*position) - target).length();
                *position = (target + d * dist).to_array();
            }
        }
    }
    ui.label(format!(
        "light {} of {}: towards ({:.2}, {:.2}, {:.2}) from the target",
        i + 1,
        v.scene.lights.len(),
        dir.x,
        dir.y,
        dir.z
    ));
}

fn timings(ui: &mut Ui, v: &Viewer, status: &Status) {
    let Some(d) = &v.last else { return };
    let t = &d.timings;
    let clock = match t.clock {
        Some(fiberlod_wgpu::timing::Clock::GpuTimestamps) => "GPU timestamps",
        _ => "CPU-fenced (no timestamp queries on this device)",
    };
    ui.separator();
    ui.label(format!("{:.1} fps on {}", status.fps, status.adapter));
    egui::Grid::new("timings").num_columns(2).show(ui, |ui| {
        for (name, ms) in [
            (format!("{} (left)", v.settings.left), t.left_ms),
            ("right side".into(), t.right_ms),
            ("overlay".into(), t.overlay_ms),
            ("reference passes".into(), t.reference_ms),
            ("composite (fenced)".into(), t.composite_ms),
        ] {
            ui.label(name);
            ui.label(if ms > 0.0 { format!("{ms:.1} ms") } else { "–".into() });
            ui.end_row();
        }
    });
    ui.small(format!("passes timed by {clock}; a pass shown as – was reused from the last frame"));
    if d.divisor > 1 {
        ui.small(format!("moving: drawn at 1/{} resolution, refined when the camera rests", d.divisor));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Draws until the view is whole; returns its pixels.
    fn settled(v: &mut Viewer, gpu: &fiberlod_wgpu::Gpu, size: (u32, u32)) -> Vec<u8> {
        for _ in 0..200 {
            if v.draw(gpu, size, 1, 5.0, 5.0).unwrap().complete {
                return v.read_view(gpu).unwrap().2;
            }
        }
        panic!("the view never became whole");
    }

    /// The panel's light controls, headless: adding a light changes the
    /// view and removing it restores it bit for bit; a spot made from it
    /// draws; the last light cannot be removed, nor a seventeenth added.
    #[test]
    fn adding_a_light_changes_the_view_and_removing_it_restores_it() {
        let gpu = fiberlod_wgpu::Gpu::new().unwrap_or_else(|e| panic!("the viewer's tests need a device: {e}"));
        let size = (64, 36);
        let mut v = Viewer::new(&gpu, crate::source::open("builtin:knit", None).unwrap()).unwrap();
        let one = settled(&mut v, &gpu, size);
        let i = add_light(&mut v);
        assert_eq!((i, v.scene.lights.len()), (1, 2));
        let two = settled(&mut v, &gpu, size);
        assert_ne!(two, one, "an added light shows");
        let spot = with_kind(&v.scene.lights[1], "spot", v.orbit.target, v.orbit.eye());
        assert!(matches!(spot, Light::Spot { .. }));
        v.scene.lights[1] = spot;
        let spotted = settled(&mut v, &gpu, size);
        assert!(spotted != one && spotted != two, "a spot instead of the directional light shows");
        remove_light(&mut v, 1);
        assert_eq!(settled(&mut v, &gpu, size), one, "removing the light restores the view");
        remove_light(&mut v, 0);
        assert_eq!(v.scene.lights.len(), 1, "the last light stays");
        while v.scene.lights.len() < MAX_LIGHTS {
            add_light(&mut v);
        }
        assert_eq!(add_light(&mut v), MAX_LIGHTS - 1);
        assert_eq!(v.scene.lights.len(), MAX_LIGHTS);
        let many = settled(&mut v, &gpu, size);
        assert_ne!(many, one, "sixteen lights draw");
        // The controls of each kind draw headless, and drawing them alone
        // changes no light.
        for (i, kind) in ["directional", "point", "spot"].into_iter().enumerate() {
            v.scene.lights[i] = with_kind(&v.scene.lights[i], kind, v.orbit.target, v.orbit.eye());
        }
        let ctx = egui::Context::default();
        for i in 0..3 {
            ctx.data_mut(|d| d.clear());
            let before = v.scene.lights.clone();
            let mut out = ctx.run_ui(Default::default(), |ui| {
                ui.data_mut(|d| d.insert_temp(ui.scope_id().with("fiberlod-selected-light"), i));
                light(ui, &mut v);
            });
            out.textures_delta.clear();
            assert_eq!(v.scene.lights, before, "drawing light {i}'s controls changed it");
        }
    }
}
