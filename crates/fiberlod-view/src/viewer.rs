//! The viewer's core, without a window: the scene as the panel and the
//! camera have it, its bakes (rebaked in the background when K or the
//! cluster mode changes, the old bake drawn meanwhile), the methods and the
//! progressive reference drawn on the GPU, the overlays, and the composite
//! a window shows. [`crate::app`] puts it in a window; tests drive it
//! headless.
//!
//! With `texture.map = "materials"` every bake is a set of bakes, one per
//! glTF material drawn ([`SceneTexture::part_bakes`]), and every drawing
//! (each method, `separate`, either side of the split, the overlays, the
//! progressive reference) draws each primitive from its own material's,
//! as `fiberlod render` does.

use crate::orbit::Orbit;
use crate::source::Source;
use fiberlod::bake::ClusterMode;
use fiberlod::image::Image;
use fiberlod::{Bake, Method};
use fiberlod_scene::mesh::Mesh;
use fiberlod_scene::mesh_io::MeshPart;
use fiberlod_scene::scene_file::{MeshSpec, RenderSpec, SceneFile, Texture};
use fiberlod_scene::texture::SceneTexture;
use fiberlod_wgpu::bake_texture::{GpuBake, Layout};
use fiberlod_wgpu::passes::composite::{self, Compositor, Inputs, Overlay, Right, LUT_SIZE, VIEW_FORMAT};
use fiberlod_wgpu::passes::mesh::{Banded, Drawn, Frame, Kernel, MeshRenderer, Part, Progressive, Shading};
use fiberlod_wgpu::timing::Clock;
use fiberlod_wgpu::{Gpu, GpuError};
use std::collections::HashMap;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The most a moving view's procedural mesh is coarsened, per side
/// ([`SceneFile::mesh_coarse`]).
pub const MAX_COARSE: u32 = 4;

/// The right side of a split view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// No split: the left method fills the view.
    None,
    /// A second method (or `separate`).
    Method(Shading),
    /// The progressive reference (the `pixel` kernel: what a camera sees).
    Reference,
}

/// What the panel and the keys set, besides the scene itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The method on the left (the whole view without a split), or
    /// `separate`.
    pub left: Shading,
    pub right: Side,
    /// The divider's place, as a fraction of the view's width.
    pub split: f32,
    pub overlay: Overlay,
    /// The exposure; `None` takes it from the first full frame of each
    /// scene (as `fiberlod render`'s PNG takes it from its image).
    pub exposure: Option<f32>,
}

impl Settings {
    /// The scene's method alone, no overlay.
    pub fn of(scene: &SceneFile) -> Settings {
        Settings {
            left: Shading::by_name(&scene.render.method).unwrap_or(Method::Vmf.into()),
            right: Side::None,
            split: 0.5,
            overlay: Overlay::None,
            exposure: None,
        }
    }

    /// The two sides swapped (a reference cannot go on the left, so with
    /// one on the right the method moves nowhere).
    pub fn swap(&mut self) {
        if let Side::Method(m) = self.right {
            self.right = Side::Method(self.left);
            self.left = m;
        }
    }
}

/// Which bake a method shades: the map clustered at K with a mode and
/// with or without second moments (vmf-paper's bakes have none).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct BakeKey {
    k: usize,
    mode: ClusterMode,
    covariance: bool,
}

/// The bakes of one [`BakeKey`] ([`SceneTexture::part_bakes`]): one for a
/// map or a `.flbake`; with `texture.map = "materials"`, one per material
/// drawn, in the order the mesh first meets them.
struct Baked {
    bakes: Vec<Bake>,
    /// What each of `bakes` is of: `texture.map`, `texture.bake`, or a
    /// material (`material 1 'Denim'`).
    labels: Vec<String>,
    /// With materials, each drawn primitive's indices and its bake's place
    /// in `bakes` (a primitive without an anisotropic material is in none,
    /// so not drawn); else empty: the whole mesh draws from `bakes[0]`, as
    /// the coarse stand-in of a procedural mesh (other indices) must.
    parts: Vec<(std::ops::Range<u32>, usize)>,
    /// The primitives not drawn, each with why.
    skipped: Vec<String>,
}

impl Baked {
    /// `texture`'s bakes for `method` at `tex`'s K and cluster mode, for
    /// the mesh whose parts are `parts`.
    fn make(texture: &SceneTexture, method: Method, tex: &Texture, parts: &[MeshPart]) -> Result<Baked, String> {
        let b = texture.part_bakes(method, tex, parts)?;
        let materials = matches!(texture, SceneTexture::Materials(_));
        Ok(Baked {
            bakes: b.bakes.into_iter().map(|b| b.into_owned()).collect(),
            labels: b.labels,
            parts: if materials { b.parts } else { Vec::new() },
            skipped: b.skipped,
        })
    }

    /// The [`Frame::parts`] of these bakes uploaded as `gpu` (one each, in order).
    fn frame_parts<'a>(&self, gpu: &'a [GpuBake]) -> Vec<Part<'a>> {
        self.parts.iter().map(|(indices, b)| Part { indices: indices.clone(), bake: &gpu[*b] }).collect()
    }
}

/// Which upload of a key's bakes: the key, and each bake's layout.
type UploadKey = (BakeKey, Vec<Layout>);

/// A bake being made on another thread.
struct Job {
    key: BakeKey,
    started: Instant,
    expected: Duration,
    done: mpsc::Receiver<Result<Baked, String>>,
}

/// Milliseconds of each of the last frame's passes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    pub left_ms: f64,
    pub right_ms: f64,
    pub overlay_ms: f64,
    /// The reference passes drawn this frame, their total.
    pub reference_ms: f64,
    /// The composite and its upload, fenced.
    pub composite_ms: f64,
    /// How the passes were timed.
    pub clock: Option<Clock>,
}

/// The parts of the view that show a drawing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Slot {
    Left,
    Right,
    Overlay,
}

/// What one [`Viewer::draw`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Drew {
    /// The methods were drawn at 1/`divisor` of the view's size per axis.
    pub divisor: u32,
    /// Every part of the view shows its full-size drawing of this view.
    pub complete: bool,
    /// A drawing advanced by a band of rows only (its time is a band's).
    pub banded: bool,
    pub timings: Timings,
}

/// The progress of a background bake, for the panel's bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Baking {
    pub k: usize,
    pub mode: ClusterMode,
    pub elapsed: Duration,
    /// The time the last bake of this map took, scaled by K.
    pub expected: Duration,
}

/// The reference being accumulated, and the view it belongs to.
struct Reference {
    key: String,
    progressive: Progressive,
}

/// ꟻLIP of the left method against the reference, once computed.
struct FlipMap {
    key: String,
    spp: u32,
    texture: wgpu::Texture,
    mean: f32,
}

pub struct Viewer {
    pub source: Source,
    /// The scene as the panel has it (its camera is the orbit's at draw time).
    pub scene: SceneFile,
    pub orbit: Orbit,
    pub settings: Settings,
    texture: Arc<SceneTexture>,
    mesh: Mesh,
    /// The mesh's parts (a glTF file's primitives), for the bakes of
    /// `texture.map = "materials"`.
    parts: Arc<Vec<MeshPart>>,
    /// The mesh's parts left out (no UVs; with materials, no anisotropic
    /// material), each with why.
    warnings: Vec<String>,
    /// The coarser mesh drawn while the camera moves, and its coarseness.
    coarse_mesh: Option<(u32, Mesh)>,
    /// The coarseness of this frame's drawings (1: the scene's mesh).
    coarse: u32,
    /// This frame advanced a drawing by a band.
    banded: bool,
    bakes: HashMap<BakeKey, Arc<Baked>>,
    /// Each key's bakes uploaded, one per bake, in their layouts.
    gpu_bakes: HashMap<UploadKey, Vec<GpuBake>>,
    /// The bake drawn for each key asked for but not yet made.
    fallback: HashMap<BakeKey, BakeKey>,
    job: Option<Job>,
    last_bake: Option<(BakeKey, Duration)>,
    scene_pass: MeshRenderer,
    reference_pass: MeshRenderer,
    compositor: Compositor,
    reference: Option<Reference>,
    flip: Option<FlipMap>,
    exposure: Option<(String, f32)>,
    view: Option<wgpu::Texture>,
    /// The drawings shown, by what they show.
    drawn: HashMap<String, Drawn>,
    /// The drawing each part of the view shows.
    shown: HashMap<Slot, String>,
    /// Full-size drawings being made band by band, and the rows of each one's next band.
    pending: HashMap<String, (Banded, u32)>,
    /// The drawings this frame asked for.
    requested: Vec<String>,
    ms_per_pixel: f64,
    /// The key of the last full-resolution drawing of the left method.
    left_full: Option<String>,
    pub last: Option<Drew>,
}

/// What a drawing of `scene` depends on, less the method: the scene as
/// JSON with `render.method` cleared. When the view's changes, the
/// reference starts again.
fn scene_key(scene: &SceneFile) -> String {
    let mut s = scene.clone();
    s.render.method.clear();
    serde_json::to_string(&s).expect("a scene serialises")
}

/// The colour maps the composite reads and the panel's colour bars show:
/// ꟻLIP's magma, then turbo, [`LUT_SIZE`] entries each, made once.
pub fn colour_maps() -> &'static [[f32; 4]] {
    static MAPS: std::sync::OnceLock<Vec<[f32; 4]>> = std::sync::OnceLock::new();
    MAPS.get_or_init(|| {
        let magma = nv_flip::magma_lut().to_vec();
        let mut out: Vec<[f32; 4]> = magma
            .chunks_exact(3)
            .map(|c| [c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0, 1.0])
            .collect();
        out.extend((0..LUT_SIZE).map(|i| {
            let c = composite::turbo(i as f32 / (LUT_SIZE - 1) as f32);
            [c[0], c[1], c[2], 1.0]
        }));
        out
    })
}

impl Viewer {
    /// Loads `source`'s texture and mesh and bakes the scene's method.
    pub fn new(gpu: &Gpu, source: Source) -> Result<Viewer, String> {
        let scene = source.scene.clone();
        let texture = SceneTexture::load(&source.path, &scene)?;
        let loaded = scene.mesh_loaded(1).map_err(|e| format!("{}: mesh: {e}", source.path.display()))?;
        let mut settings = Settings::of(&scene);
        // A bake without second moments (vmf-paper's) cannot be shaded by vmf.
        if matches!(&texture, SceneTexture::Bake(b) if !b.has_covariance()) && settings.left.method == Method::Vmf {
            settings.left = Method::VmfPaper.into();
        }
        let e = |e: GpuError| e.to_string();
        let mut v = Viewer {
            orbit: Orbit::of(&scene.camera),
            scene,
            source,
            settings,
            texture: Arc::new(texture),
            mesh: loaded.mesh,
            parts: Arc::new(loaded.parts),
            warnings: loaded.skipped,
            coarse_mesh: None,
            coarse: 1,
            banded: false,
            bakes: HashMap::new(),
            gpu_bakes: HashMap::new(),
            fallback: HashMap::new(),
            job: None,
            last_bake: None,
            scene_pass: MeshRenderer::new(gpu).map_err(e)?,
            reference_pass: MeshRenderer::reference(gpu).map_err(e)?,
            compositor: Compositor::new(gpu, colour_maps()).map_err(e)?,
            reference: None,
            flip: None,
            exposure: None,
            view: None,
            drawn: HashMap::new(),
            shown: HashMap::new(),
            pending: HashMap::new(),
            requested: Vec::new(),
            ms_per_pixel: 0.0,
            left_full: None,
            last: None,
        };
        // The first bake is made before the window opens.
        let key = v.key_for(v.settings.left.method);
        let t0 = Instant::now();
        let baked = Baked::make(&v.texture, v.settings.left.method, &v.scene.texture, &v.parts)
            .map_err(|e| format!("{}: {e}", v.source.path.display()))?;
        v.last_bake = Some((key, t0.elapsed()));
        v.warnings.extend(baked.skipped.iter().cloned());
        v.bakes.insert(key, Arc::new(baked));
        Ok(v)
    }

    /// The parts of the mesh that are not drawn, each with why (a file's
    /// parts without UVs; with `texture.map = "materials"`, the primitives
    /// without an anisotropic material): `fiberlod view` prints each as a
    /// `warning:` line.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// With `texture.map = "materials"`, the materials the primitives are
    /// drawn with (`material 1 'Denim'`), in the order the mesh first
    /// meets them; else empty.
    pub fn materials(&self) -> Vec<String> {
        match *self.texture {
            SceneTexture::Materials(_) => self.bakes.values().next().map_or(Vec::new(), |b| b.labels.clone()),
            _ => Vec::new(),
        }
    }

    fn key_for(&self, method: Method) -> BakeKey {
        let o = method.bake_options(self.scene.texture.k, 1);
        BakeKey { k: o.k, mode: self.scene.texture.clusters.unwrap_or(o.mode), covariance: o.covariance }
    }

    /// A `.flbake` is shaded as baked: K and the cluster mode are its own.
    pub fn is_fixed_bake(&self) -> bool {
        matches!(*self.texture, SceneTexture::Bake(_))
    }

    /// The bake `method` is drawn with now: its own when made, else the
    /// one drawn before, while its own is made in the background.
    fn bake_key(&mut self, method: Method) -> BakeKey {
        let key = self.key_for(method);
        if self.is_fixed_bake() {
            return *self.bakes.keys().next().expect("the file's bake");
        }
        if self.bakes.contains_key(&key) {
            return key;
        }
        if self.job.is_none() {
            self.start_bake(key);
        }
        // The bake of the same kind (vmf-paper's or the others') drawn last, else any.
        let fallback = self.fallback.get(&key).copied().filter(|k| self.bakes.contains_key(k));
        let fallback = fallback.unwrap_or_else(|| {
            let same = self.bakes.keys().find(|k| k.covariance == key.covariance);
            *same.or_else(|| self.bakes.keys().next()).expect("one bake at least")
        });
        self.fallback.insert(key, fallback);
        fallback
    }

    fn start_bake(&mut self, key: BakeKey) {
        let (tx, rx) = mpsc::channel();
        let (texture, parts) = (Arc::clone(&self.texture), Arc::clone(&self.parts));
        let (method, mut tex) =
            (if key.covariance { Method::Vmf } else { Method::VmfPaper }, self.scene.texture.clone());
        tex.k = key.k;
        tex.clusters = Some(key.mode);
        let path = self.source.path.clone();
        std::thread::spawn(move || {
            let baked = Baked::make(&texture, method, &tex, &parts).map_err(|e| format!("{}: {e}", path.display()));
            let _ = tx.send(baked);
        });
        let expected = self.last_bake.map_or(Duration::from_secs(1), |(k, d)| d.mul_f64(key.k as f64 / k.k as f64));
        self.job = Some(Job { key, started: Instant::now(), expected, done: rx });
    }

    /// Takes a finished background bake; an error stops it and is returned
    /// for the panel to show (the old bake stays).
    pub fn poll_bake(&mut self) -> Result<bool, String> {
        let Some(job) = &self.job else { return Ok(false) };
        match job.done.try_recv() {
            Ok(r) => {
                let job = self.job.take().expect("a job");
                let bake = r?;
                self.last_bake = Some((job.key, job.started.elapsed()));
                self.bakes.insert(job.key, Arc::new(bake));
                Ok(true)
            }
            Err(mpsc::TryRecvError::Empty) => Ok(false),
            Err(mpsc::TryRecvError::Disconnected) => {
                self.job = None;
                Err("the background bake stopped without a result".into())
            }
        }
    }

    /// The background bake in progress, if any.
    pub fn baking(&self) -> Option<Baking> {
        self.job.as_ref().map(|j| Baking {
            k: j.key.k,
            mode: j.key.mode,
            elapsed: j.started.elapsed(),
            expected: j.expected,
        })
    }

    /// Waits for the background bake, if any (scripted runs and tests).
    pub fn finish_bake(&mut self) -> Result<(), String> {
        while self.job.is_some() {
            if !self.poll_bake()? {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        Ok(())
    }

    /// Uploads the bakes of `key`, each in `method`'s layout for it, once;
    /// the key of the upload, and the bakes.
    fn gpu_bake(&mut self, gpu: &Gpu, key: BakeKey, method: Method) -> Result<(UploadKey, Arc<Baked>), String> {
        let baked = Arc::clone(&self.bakes[&key]);
        let layouts: Vec<Layout> = baked.bakes.iter().map(|b| Layout::default_for(method, b)).collect();
        if let std::collections::hash_map::Entry::Vacant(e) = self.gpu_bakes.entry((key, layouts.clone())) {
            let up = baked
                .bakes
                .iter()
                .zip(&layouts)
                .map(|(b, &layout)| GpuBake::with_layout(gpu, b, Default::default(), layout))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| e.to_string())?;
            e.insert(up);
        }
        Ok(((key, layouts), baked))
    }

    /// The scene drawn now: the panel's, through the orbit's camera, at
    /// `size` pixels.
    pub fn scene_at(&self, size: (u32, u32)) -> SceneFile {
        let mut s = self.scene.clone();
        s.camera = self.orbit.camera();
        s.render.size = [size.0, size.1];
        s.render.method = self.settings.left.name().to_string();
        s
    }

    /// `method`'s radiance (or diagnostics) of `scene` (whose
    /// [`scene_key`] is `key_of_scene`) for `slot`: reused
    /// when the last frame drew it; drawn whole when `band_ms` is `None`,
    /// else the next rows of it that fit `band_ms` at the cost per pixel
    /// measured so far. Returns the key of the drawing `slot` shows now
    /// (this one once complete, else the last one shown there, if any),
    /// whether it is this one, and the milliseconds drawn.
    fn drawing(
        &mut self,
        gpu: &Gpu,
        (scene, key_of_scene): (&SceneFile, &str),
        (method, diagnostics): (Shading, bool),
        slot: Slot,
        band_ms: Option<f64>,
    ) -> Result<(Option<String>, bool, f64), String> {
        let bake_key = self.bake_key(method.method);
        let coarse = self.coarse;
        let key = format!("{key_of_scene}|{method}|{bake_key:?}|{diagnostics}|{coarse}");
        self.requested.push(key.clone());
        if self.drawn.contains_key(&key) {
            self.shown.insert(slot, key.clone());
            return Ok((Some(key), true, 0.0));
        }
        let (upload, baked) = self.gpu_bake(gpu, bake_key, method.method)?;
        // A file's mesh is its own stand-in (`mesh_coarse` would load it again, warnings and all), so the
        // indices of its parts hold for it.
        let procedural = !matches!(self.scene.mesh, MeshSpec::File { .. });
        if coarse > 1 && procedural && self.coarse_mesh.as_ref().is_none_or(|(c, _)| *c != coarse) {
            let m = self.scene.mesh_coarse(coarse).map_err(|e| format!("{}: mesh: {e}", self.source.path.display()))?;
            self.coarse_mesh = Some((coarse, m));
        }
        let mesh = match &self.coarse_mesh {
            Some((c, m)) if *c == coarse && procedural => m,
            _ => &self.mesh,
        };
        let size = (scene.render.size[0], scene.render.size[1]);
        let gpu_bakes = &self.gpu_bakes[&upload];
        let parts = baked.frame_parts(gpu_bakes);
        let frame = Frame { parts: &parts, ..Frame::new(scene, mesh, &gpu_bakes[0], size) };
        let e = |e: GpuError| e.to_string();
        let pixels = f64::from(size.0) * f64::from(size.1);
        let (drawn, ms) = match band_ms.filter(|_| self.ms_per_pixel > 0.0) {
            None => {
                let (d, ms) = self.scene_pass.render_texture_with(gpu, &frame, method, diagnostics).map_err(e)?;
                (Some(d), ms)
            }
            Some(budget) => {
                if !self.pending.contains_key(&key) {
                    let b = self.scene_pass.banded(gpu, &frame, method, diagnostics).map_err(e)?;
                    // The first band from the cost per pixel measured so far.
                    let row_ms = self.ms_per_pixel * f64::from(size.0);
                    let rows = (budget / row_ms).floor().clamp(1.0, f64::from(size.1)) as u32;
                    self.pending.insert(key.clone(), (b, rows));
                }
                self.banded = true;
                let (b, rows) = self.pending.get_mut(&key).expect("made above");
                let ms = b.step(gpu, &self.scene_pass, *rows).map_err(e)?;
                // The next band from this one's cost, but never from less than a full frame's mean row,
                // and at most twice as tall: rows of empty background cost little, and the cloth below
                // them much more.
                let per_row = (ms / f64::from(*rows)).max(self.ms_per_pixel * f64::from(size.0));
                *rows = ((budget / per_row.max(1e-6)).floor() as u32).clamp(1, 2 * *rows);
                let done = b.done();
                if done {
                    (Some(self.pending.remove(&key).expect("pending").0.finish()), ms)
                } else {
                    (None, ms)
                }
            }
        };
        // The cost per pixel of a whole drawing at full size (a reduced one costs more per pixel).
        if self.coarse == 1 && drawn.is_some() && !self.banded {
            self.measured(ms, pixels);
        }
        match drawn {
            Some(d) => {
                self.drawn.insert(key.clone(), d);
                self.shown.insert(slot, key.clone());
                Ok((Some(key), true, ms))
            }
            None => Ok((self.shown.get(&slot).filter(|k| self.drawn.contains_key(*k)).cloned(), false, ms)),
        }
    }

    /// Folds a drawing of `pixels` in `ms` into the cost per pixel.
    fn measured(&mut self, ms: f64, pixels: f64) {
        if ms > 0.0 && pixels > 0.0 {
            let x = ms / pixels;
            self.ms_per_pixel = if self.ms_per_pixel > 0.0 { 0.5 * (self.ms_per_pixel + x) } else { x };
        }
    }

    /// Draws the view at `size` pixels into the view texture. While the
    /// camera moves (`divisor` > 1) the methods are drawn whole at
    /// 1/`divisor` of the size per axis; at rest at full size, in bands of
    /// rows that fit `budget_ms` per drawing, the last drawings shown
    /// until they are complete; then, at rest, `reference_ms` of reference
    /// passes (one at least) when the reference is shown or the ꟻLIP
    /// overlay needs it. A drawing whose inputs did not change is reused,
    /// so a view at rest costs only its reference passes.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        size: (u32, u32),
        divisor: u32,
        budget_ms: f64,
        reference_ms: f64,
    ) -> Result<Drew, String> {
        let divisor = divisor.max(1);
        let small = (size.0.div_ceil(divisor).max(1), size.1.div_ceil(divisor).max(1));
        RenderSpec::check_size(size, self.scene.render.ssaa).map_err(|e| format!("the window: {e}"))?;
        let view_key = scene_key(&self.scene_at(size));
        let scene = self.scene_at(small);
        let small_key = scene_key(&scene);
        self.requested.clear();
        let mut t = Timings { clock: Some(Clock::of(gpu)), ..Default::default() };
        let band = (divisor == 1).then_some(budget_ms);
        // A moving view's stand-in mesh: a software rasterizer pays per triangle, whatever the pixels.
        self.coarse = divisor.min(MAX_COARSE);
        self.banded = false;
        let mut complete = true;

        let left_method = self.settings.left;
        let (left, fresh, ms) = self.drawing(gpu, (&scene, &small_key), (left_method, false), Slot::Left, band)?;
        t.left_ms = ms;
        complete &= fresh;
        if let Some(k) = left.as_ref().filter(|_| fresh && divisor == 1) {
            self.left_full = Some(k.clone());
        }
        let exposure = match self.settings.exposure {
            Some(e) => e,
            None => self.auto_exposure(gpu, &view_key)?,
        };
        let right = match self.settings.right {
            Side::Method(m) => {
                let (k, fresh, ms) = self.drawing(gpu, (&scene, &small_key), (m, false), Slot::Right, band)?;
                t.right_ms = ms;
                complete &= fresh;
                k
            }
            _ => None,
        };
        let wants_reference = self.settings.right == Side::Reference || self.settings.overlay == Overlay::Flip;
        if wants_reference && divisor == 1 && complete {
            t.reference_ms = self.accumulate(gpu, size, &view_key, reference_ms)?;
        }
        let reference_ready = self.reference.as_ref().is_some_and(|r| r.key == view_key && r.progressive.passes() > 0);
        let overlay = match self.settings.overlay {
            Overlay::Lod | Overlay::Clusters => {
                let (k, fresh, ms) =
                    self.drawing(gpu, (&scene, &small_key), (left_method, true), Slot::Overlay, band)?;
                t.overlay_ms = ms;
                complete &= fresh;
                let max =
                    if self.settings.overlay == Overlay::Lod { self.max_lod() } else { self.scene.texture.k as f32 };
                k.map(|k| (k, max))
            }
            Overlay::Flip if divisor == 1 && reference_ready && complete => {
                let t0 = Instant::now();
                if let Some(k) = &self.left_full.clone() {
                    self.update_flip(gpu, k, exposure)?;
                }
                t.overlay_ms = t0.elapsed().as_secs_f64() * 1e3;
                None
            }
            _ => None,
        };
        // The drawings shown are kept, and the ones still being drawn for this frame; the rest go.
        let shown: Vec<String> = self.shown.values().cloned().collect();
        self.drawn.retain(|k, _| shown.contains(k));
        let requested = std::mem::take(&mut self.requested);
        self.pending.retain(|k, _| requested.contains(k));
        self.requested = requested;

        let t0 = Instant::now();
        let view = self.view_texture(gpu, size);
        let Some(left) = left else {
            return Err("nothing to show yet".into());
        };
        let left_tex = self.drawn[&left].texture();
        let right = match (&right, self.settings.right) {
            (Some(k), _) => Some(Right::Method(self.drawn[k].texture())),
            (None, Side::Reference) if reference_ready && divisor == 1 => {
                Some(Right::Reference(self.reference.as_ref().expect("ready").progressive.buffers().0))
            }
            // Until the reference has a pass (or while moving), its side shows the method.
            (None, Side::Reference | Side::Method(_)) => Some(Right::Method(left_tex)),
            _ => None,
        };
        let flip = self
            .flip
            .as_ref()
            .filter(|f| Some(&f.key) == self.left_full.as_ref() && divisor == 1 && complete)
            .filter(|_| self.settings.overlay == Overlay::Flip);
        let overlay = match (&overlay, flip) {
            (Some((k, max)), _) => Some((self.settings.overlay, self.drawn[k].texture(), *max)),
            (None, Some(f)) => Some((Overlay::Flip, &f.texture, 1.0)),
            _ => None,
        };
        let inputs = Inputs { left: left_tex, right, split: self.settings.split * size.0 as f32, overlay, exposure };
        let mut enc = gpu.device.create_command_encoder(&Default::default());
        self.compositor.encode(gpu, &mut enc, &view, &inputs);
        gpu.queue.submit([enc.finish()]);
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| e.to_string())?;
        t.composite_ms = t0.elapsed().as_secs_f64() * 1e3;
        let drew = Drew { divisor, complete: complete && divisor == 1, banded: self.banded, timings: t };
        self.last = Some(drew.clone());
        Ok(drew)
    }

    /// The largest LoD of the bake the left method reads, for the LoD
    /// colour map; with `texture.map = "materials"` the largest over its
    /// materials' bakes (one colour bar serves every primitive, so a
    /// material baked from a smaller map never reaches its top).
    pub fn max_lod(&self) -> f32 {
        let key = self
            .fallback
            .get(&self.key_for(self.settings.left.method))
            .copied()
            .unwrap_or(self.key_for(self.settings.left.method));
        let baked = self.bakes.get(&key).or_else(|| self.bakes.values().next());
        baked.map_or(1.0, |b| b.bakes.iter().map(|b| b.max_lod()).fold(1.0, f32::max))
    }

    fn auto_exposure(&mut self, gpu: &Gpu, view_key: &str) -> Result<f32, String> {
        // One exposure per scene and panel setting, not per camera: moving must not pump the image.
        let settings_key = scene_key(&self.scene);
        if let Some((k, e)) = &self.exposure {
            if *k == settings_key {
                return Ok(*e);
            }
        }
        let Some(d) = self.left_full.as_ref().filter(|k| k.starts_with(view_key)).and_then(|k| self.drawn.get(k))
        else {
            return Ok(self.exposure.as_ref().map_or(1.0, |(_, e)| *e));
        };
        let img = d.read(gpu).map_err(|e| e.to_string())?;
        let e = fiberlod::metrics::exposure_for(&img);
        self.exposure = Some((settings_key, e));
        Ok(e)
    }

    /// The exposure in use (after the first frame).
    pub fn exposure(&self) -> f32 {
        self.settings.exposure.or(self.exposure.as_ref().map(|(_, e)| *e)).unwrap_or(1.0)
    }

    /// Reference passes for about `budget_ms` (one at least), restarted
    /// when the view changed; their drawing time.
    fn accumulate(&mut self, gpu: &Gpu, size: (u32, u32), view_key: &str, budget_ms: f64) -> Result<f64, String> {
        if self.reference.as_ref().is_none_or(|r| r.key != view_key) {
            self.reference = None;
            self.flip = None;
            let scene = self.scene_at(size);
            // The reference reads only level 0: the left method's bake will do.
            let key = self.bake_key(self.settings.left.method);
            let (upload, baked) = self.gpu_bake(gpu, key, Method::Naive)?;
            let gpu_bakes = &self.gpu_bakes[&upload];
            let parts = baked.frame_parts(gpu_bakes);
            let frame = Frame { parts: &parts, ..Frame::new(&scene, &self.mesh, &gpu_bakes[0], size) };
            let p =
                self.reference_pass.progressive(gpu, &frame, 1 << 16, 1, Kernel::Pixel).map_err(|e| e.to_string())?;
            self.reference = Some(Reference { key: view_key.to_string(), progressive: p });
        }
        let r = self.reference.as_mut().expect("made above");
        let t0 = Instant::now();
        let mut ms = 0.0;
        while r.progressive.passes() < 1 << 16 {
            ms += r.progressive.step_timed(gpu, &self.reference_pass, 1).map_err(|e| e.to_string())?;
            if t0.elapsed().as_secs_f64() * 1e3 >= budget_ms {
                break;
            }
        }
        Ok(ms)
    }

    /// The reference's passes so far (0 when none is being drawn).
    pub fn reference_spp(&self) -> u32 {
        self.reference.as_ref().map_or(0, |r| r.progressive.passes())
    }

    /// The reference's mean relative standard error over the pixels it
    /// covers, read back (call it now and then, not every frame).
    pub fn reference_error(&self, gpu: &Gpu) -> Result<Option<f64>, String> {
        let Some(r) = &self.reference else { return Ok(None) };
        if r.progressive.passes() < 2 {
            return Ok(None);
        }
        let (mean, se) = r.progressive.read(gpu).map_err(|e| e.to_string())?;
        let (mut s, mut n) = (0.0f64, 0usize);
        for (m, e) in mean.data.iter().zip(&se.data) {
            let l = m.element_sum() as f64;
            if l > 0.0 {
                s += e.element_sum() as f64 / l;
                n += 1;
            }
        }
        Ok((n > 0).then(|| s / n as f64))
    }

    /// Recomputes ꟻLIP of the left method against the reference when the
    /// reference has doubled its passes since the last time (at 4, 8, 16 …).
    fn update_flip(&mut self, gpu: &Gpu, left_key: &str, exposure: f32) -> Result<(), String> {
        let spp = self.reference_spp();
        let due = match &self.flip {
            Some(f) if f.key == left_key => spp >= 2 * f.spp,
            _ => spp >= 1,
        };
        if !due {
            return Ok(());
        }
        let test = self.drawn[left_key].read(gpu).map_err(|e| e.to_string())?;
        let (reference, _) =
            self.reference.as_ref().expect("ready").progressive.read(gpu).map_err(|e| e.to_string())?;
        let f = fiberlod_eval::metrics::flip(&test, &reference, exposure, fiberlod_eval::metrics::DEFAULT_PPD)
            .map_err(|e| e.to_string())?;
        let mask = fiberlod_eval::metrics::covered(&test, &reference);
        let texels: Vec<[f32; 4]> = f.error_map.iter().map(|&e| [e, 0.0, 0.0, 1.0]).collect();
        let texture = fiberlod_wgpu::pass::texture_with(gpu, (f.width, f.height), &texels, "overlay");
        self.flip = Some(FlipMap { key: left_key.to_string(), spp, texture, mean: f.mean_over(&mask) });
        Ok(())
    }

    /// The ꟻLIP overlay's mean over the cloth, and the reference spp it was taken at.
    pub fn flip_mean(&self) -> Option<(f32, u32)> {
        self.flip.as_ref().map(|f| (f.mean, f.spp))
    }

    fn view_texture(&mut self, gpu: &Gpu, size: (u32, u32)) -> wgpu::Texture {
        if self.view.as_ref().is_none_or(|v| (v.width(), v.height()) != size) {
            self.view = Some(gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("view"),
                size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: VIEW_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            }));
        }
        self.view.clone().expect("made above")
    }

    /// The composited view of the last [`Viewer::draw`].
    pub fn view(&self) -> Option<&wgpu::Texture> {
        self.view.as_ref()
    }

    /// Copies the view onto a window's surface texture.
    pub fn blit(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) {
        if let Some(v) = &self.view {
            self.compositor.blit(gpu, enc, v, target, format);
        }
    }

    /// The view's pixels, RGB8, top row first.
    pub fn read_view(&self, gpu: &Gpu) -> Result<(u32, u32, Vec<u8>), String> {
        let v = self.view.as_ref().ok_or("nothing drawn yet")?;
        let enc = gpu.device.create_command_encoder(&Default::default());
        let rgba = fiberlod_wgpu::pass::finish_and_read_bytes(gpu, enc, v, 4).map_err(|e| e.to_string())?;
        Ok((v.width(), v.height(), rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()))
    }

    /// The left method's last full-resolution radiance.
    pub fn read_left(&self, gpu: &Gpu) -> Result<Image, String> {
        let d = self.left_full.as_ref().and_then(|k| self.drawn.get(k)).ok_or("no full-resolution frame drawn yet")?;
        d.read(gpu).map_err(|e| e.to_string())
    }

    /// Opens another source in place, keeping the settings that still apply.
    pub fn open(&mut self, gpu: &Gpu, source: Source) -> Result<(), String> {
        let settings = self.settings.clone();
        *self = Viewer::new(gpu, source)?;
        self.settings = Settings { left: self.settings.left, exposure: None, ..settings };
        if matches!(self.settings.right, Side::Method(m) if !self.can_shade(m)) {
            self.settings.right = Side::None;
        }
        Ok(())
    }

    /// Whether `method` can shade this scene's bake: all can, but vmf
    /// (and `separate`) needs second moments, which a vmf-paper `.flbake`
    /// lacks.
    pub fn can_shade(&self, method: impl Into<Shading>) -> bool {
        method.into().method != Method::Vmf || !matches!(&*self.texture, SceneTexture::Bake(b) if !b.has_covariance())
    }
}

/// The largest divisor of the view's size a moving view is drawn at.
pub const MAX_DIVISOR: u32 = 8;

/// What a moving view's drawings cost at each divisor of its size, as
/// measured (an average of the last frames at that divisor).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DivisorCosts {
    ms: [Option<f64>; MAX_DIVISOR as usize],
}

impl DivisorCosts {
    /// Folds a frame's drawing time at `divisor` in.
    pub fn record(&mut self, divisor: u32, ms: f64) {
        if let Some(slot) = self.ms.get_mut(divisor.clamp(1, MAX_DIVISOR) as usize - 1) {
            if ms.is_finite() && ms > 0.0 {
                *slot = Some(slot.map_or(ms, |old| 0.5 * (old + ms)));
            }
        }
    }

    /// The cost at `divisor`: measured, or else scaled by pixel count from
    /// the nearest measured divisor; `None` before any measurement.
    pub fn predict(&self, divisor: u32) -> Option<f64> {
        let i = divisor as usize - 1;
        if let Some(ms) = self.ms[i] {
            return Some(ms);
        }
        let nearest = (0..self.ms.len()).filter(|&j| self.ms[j].is_some()).min_by_key(|&j| j.abs_diff(i))?;
        let scale = ((nearest + 1) as f64 / divisor as f64).powi(2);
        self.ms[nearest].map(|ms| ms * scale)
    }

    /// The divisor a moving view is drawn at: the smallest whose predicted
    /// cost fits `budget_ms`, else the one predicted cheapest (shrinking a
    /// view stops paying once the cost per pixel rises, as it does for vmf
    /// at coarse LoDs); 1 at rest or before any measurement.
    pub fn divisor(&self, moving: bool, budget_ms: f64) -> u32 {
        if !moving {
            return 1;
        }
        let predicted: Vec<(u32, f64)> = (1..=MAX_DIVISOR).filter_map(|d| self.predict(d).map(|ms| (d, ms))).collect();
        if predicted.is_empty() {
            return 1;
        }
        predicted
            .iter()
            .find(|(_, ms)| *ms <= budget_ms)
            .or_else(|| predicted.iter().min_by(|a, b| a.1.total_cmp(&b.1)))
            .map_or(1, |(d, _)| *d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At rest the view is drawn whole; moving, at the finest size predicted
    /// to fit the budget; where shrinking stops paying, at the cheapest
    /// size measured.
    #[test]
    fn the_view_shrinks_only_while_moving() {
        let mut c = DivisorCosts::default();
        assert_eq!(c.divisor(true, 50.0), 1, "nothing measured yet");
        c.record(1, 400.0);
        assert_eq!(c.divisor(false, 50.0), 1);
        // 400 ms whole: a ninth of the pixels is 44 ms.
        assert_eq!(c.divisor(true, 50.0), 3);
        // Measured at 3 it costs 90 ms: 4 is predicted at 51, 5 at 32.
        c.record(3, 90.0);
        assert_eq!(c.divisor(true, 50.0), 5);
        // Where no size fits, the cheapest measured one.
        c.record(5, 80.0);
        c.record(8, 85.0);
        c.record(6, 82.0);
        c.record(7, 84.0);
        c.record(4, 81.0);
        assert_eq!(c.divisor(true, 50.0), 5);
        let before = c.predict(2);
        c.record(2, f64::NAN);
        assert_eq!(c.predict(2), before, "a NaN is not recorded");
        assert_eq!(before, Some(400.0 / 4.0), "from the nearest measured divisor, the smaller on a tie");
    }

    /// Swapping exchanges two methods, and leaves a reference on the right.
    #[test]
    fn swapping_sides() {
        let mut s =
            Settings { left: Method::Vmf.into(), right: Side::Method(Method::Naive.into()), ..Settings::of(&plane()) };
        s.swap();
        assert_eq!((s.left, s.right), (Method::Naive.into(), Side::Method(Method::Vmf.into())));
        s.right = Side::Reference;
        s.swap();
        assert_eq!((s.left, s.right), (Method::Naive.into(), Side::Reference));
    }

    fn plane() -> SceneFile {
        SceneFile::parse(include_str!("../../../scenes/plane-persp.toml")).unwrap()
    }

    /// A scene whose `render.method` is `separate` opens with it on the
    /// left (the panel lists it after the five methods), and its view's
    /// sidecar names it again; an unknown name falls back to vmf.
    #[test]
    fn a_scene_naming_separate_opens_with_it() {
        let mut scene = plane();
        scene.render.method = "separate".into();
        let s = Settings::of(&scene);
        assert_eq!(s.left, Shading::SEPARATE);
        assert_eq!(s.left.name(), "separate");
        scene.render.method = "nonsense".into();
        assert_eq!(Settings::of(&scene).left, Method::Vmf.into());
    }

    fn gpu() -> Gpu {
        Gpu::new().unwrap_or_else(|e| panic!("the viewer's tests need a device: {e}"))
    }

    /// Draws until every part of the view is whole.
    fn settle(v: &mut Viewer, gpu: &Gpu, size: (u32, u32)) -> Drew {
        for _ in 0..200 {
            let d = v.draw(gpu, size, 1, 5.0, 5.0).unwrap();
            if d.complete {
                return d;
            }
        }
        panic!("the view never became whole");
    }

    /// Headless, the viewer's core: a settled view is `fiberlod render`'s
    /// image (the same pass, same bits); a settled view at rest draws
    /// nothing again; every panel change shows in the next frame; a new K
    /// is baked in the background while the old bake is drawn, and then
    /// drawn; another source opens in place.
    #[test]
    fn the_viewer_draws_the_scene_and_follows_the_panel() {
        let gpu = gpu();
        let size = (64, 36);
        let mut v = Viewer::new(&gpu, crate::source::open("builtin:knit", None).unwrap()).unwrap();
        let first = v.draw(&gpu, size, 1, 5.0, 5.0).unwrap();
        assert!(first.complete && first.timings.left_ms > 0.0, "the first frame is drawn whole: {first:?}");
        let left = v.read_left(&gpu).unwrap();
        let scene = v.scene_at(size);
        let bake = v.texture.bake_for(Method::Vmf, &scene.texture).unwrap();
        let gb =
            GpuBake::with_layout(&gpu, &bake, Default::default(), Layout::default_for(Method::Vmf, &bake)).unwrap();
        let frame = Frame::new(&scene, &v.mesh, &gb, size);
        let want = v.scene_pass.render(&gpu, &frame, Method::Vmf).unwrap();
        assert!(left.data == want.data, "the viewer's drawing is the renderer's");
        let again = v.draw(&gpu, size, 1, 5.0, 5.0).unwrap();
        assert_eq!(again.timings.left_ms, 0.0, "a view at rest is not drawn again");
        // A band at a time (a budget of one row): only this view's drawing is kept in progress.
        for _ in 0..3 {
            v.orbit.turn(0.1, 0.0);
            let d = v.draw(&gpu, size, 1, 1e-6, 5.0).unwrap();
            assert!(d.banded && !d.complete, "{d:?}");
            assert_eq!(v.pending.len(), 1, "a drawing of a view left behind is dropped");
        }
        v.orbit.reset();
        settle(&mut v, &gpu, size);

        let view = |v: &Viewer| v.read_view(&gpu).unwrap().2;
        let before = view(&v);
        v.settings.left = Method::Naive.into();
        settle(&mut v, &gpu, size);
        assert_ne!(view(&v), before, "a method change shows");
        v.scene.material.beta_r_deg = Some(20.0);
        let d = v.draw(&gpu, size, 4, 5.0, 5.0).unwrap();
        assert_eq!(d.divisor, 4);
        settle(&mut v, &gpu, size);
        let wide = view(&v);
        v.scene.lights[0] =
            fiberlod_scene::scene_file::Light::Directional { towards: [0.0, -0.6, 0.8], irradiance: 1.0 };
        settle(&mut v, &gpu, size);
        assert_ne!(view(&v), wide, "a light change shows");

        // A new K: the old bake is drawn at once, the new one once baked.
        v.settings.left = Method::Vmf.into();
        settle(&mut v, &gpu, size);
        let k16 = v.read_left(&gpu).unwrap();
        v.scene.texture.k = 4;
        let d = v.draw(&gpu, size, 1, 1e6, 5.0).unwrap();
        assert!(v.baking().is_some_and(|b| b.k == 4), "K = 4 is baked in the background");
        assert!(d.complete, "the old bake is drawn meanwhile");
        assert!(v.read_left(&gpu).unwrap().data == k16.data, "… and it is the K = 16 image");
        v.finish_bake().unwrap();
        settle(&mut v, &gpu, size);
        assert!(v.read_left(&gpu).unwrap().data != k16.data, "K = 4 is drawn once baked");

        let dir = std::env::temp_dir().join(format!("fiberlod-viewer-open-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let flbake = dir.join("k.flbake");
        let b = Bake::new(&fiberlod_scene::texture::load_map("builtin:plain").unwrap(), Method::Vmf.bake_options(8, 1))
            .unwrap();
        fiberlod::bake::file::save(&b, &flbake).unwrap();
        v.settings.right = Side::Method(Method::Vmf.into());
        v.open(&gpu, crate::source::open(&flbake.to_string_lossy(), None).unwrap()).unwrap();
        assert!(v.is_fixed_bake());
        settle(&mut v, &gpu, size);
        // A vmf-paper bake (no second moments) opens with vmf-paper, and vmf leaves the split.
        let paper = dir.join("paper.flbake");
        let b = Bake::new(
            &fiberlod_scene::texture::load_map("builtin:plain").unwrap(),
            Method::VmfPaper.bake_options(8, 1),
        )
        .unwrap();
        fiberlod::bake::file::save(&b, &paper).unwrap();
        v.open(&gpu, crate::source::open(&paper.to_string_lossy(), None).unwrap()).unwrap();
        assert_eq!((v.settings.left, v.settings.right), (Method::VmfPaper.into(), Side::None));
        assert!(!v.can_shade(Method::Vmf) && v.can_shade(Method::Moments));
        settle(&mut v, &gpu, size);
        v.settings.left = Method::Vmf.into();
        let e = v.draw(&gpu, size, 1, 5.0, 5.0).unwrap_err();
        assert!(e.contains("second moments"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Writes `dir/garment.gltf` and its `garment.bin`: a mesh 'Garment' of
    /// one primitive per `(x0, x1, material)`, the quad x0..x1 × −1..1 in
    /// the z = 0 plane with its UVs 0..1 across it, and `materials` (JSON).
    fn garment(dir: &std::path::Path, materials: &str, quads: &[(f32, f32, usize)]) -> std::path::PathBuf {
        let (mut bin, mut views, mut accessors, mut prims) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &(x0, x1, material) in quads {
            let pos = [x0, -1.0, 0.0, x1, -1.0, 0.0, x1, 1.0, 0.0, x0, 1.0, 0.0];
            let uv = [0.0f32, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
            let idx = [0u32, 1, 2, 0, 2, 3];
            let a = accessors.len();
            for (bytes, acc) in [
                (
                    pos.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
                    format!(r#""componentType":5126,"count":4,"type":"VEC3","min":[{x0},-1,0],"max":[{x1},1,0]"#),
                ),
                (
                    uv.iter().flat_map(|x| x.to_le_bytes()).collect(),
                    r#""componentType":5126,"count":4,"type":"VEC2""#.into(),
                ),
                (
                    idx.iter().flat_map(|x| x.to_le_bytes()).collect(),
                    r#""componentType":5125,"count":6,"type":"SCALAR""#.into(),
                ),
            ] {
                views.push(format!(r#"{{"buffer":0,"byteOffset":{},"byteLength":{}}}"#, bin.len(), bytes.len()));
                accessors.push(format!(r#"{{"bufferView":{},{acc}}}"#, views.len() - 1));
                bin.extend_from_slice(&bytes);
            }
            prims.push(format!(
                r#"{{"attributes":{{"POSITION":{a},"TEXCOORD_0":{}}},"indices":{},"material":{material}}}"#,
                a + 1,
                a + 2
            ));
        }
        std::fs::write(dir.join("garment.bin"), &bin).unwrap();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_materials_anisotropy"],"materials":{materials},
"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"name":"Garment","primitives":[{}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"uri":"garment.bin","byteLength":{}}}]}}"#,
            prims.join(","),
            accessors.join(","),
            views.join(","),
            bin.len()
        );
        let path = dir.join("garment.gltf");
        std::fs::write(&path, json).unwrap();
        path
    }

    /// The materials of [`garment`]'s quads: 'Buttons' without
    /// KHR_materials_anisotropy, a red 'Denim', and a green 'Silk' whose
    /// direction is turned 90° from Denim's.
    const GARMENT_MATERIALS: &str = r#"[{"name":"Buttons","pbrMetallicRoughness":{"baseColorFactor":[0.9,0.9,0.9,1]}},
{"name":"Denim","pbrMetallicRoughness":{"baseColorFactor":[0.8,0.05,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8}}},
{"name":"Silk","pbrMetallicRoughness":{"baseColorFactor":[0.05,0.8,0.05,1]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8,"anisotropyRotation":1.5707964}}}]"#;

    /// The mean radiance of third `t` of a 96 × 32 image (its columns
    /// 32t + 4 .. 32t + 28, clear of the quads' edges).
    fn third(img: &Image, t: usize) -> glam::Vec3 {
        let mut sum = glam::Vec3::ZERO;
        for y in 0..32 {
            for x in 32 * t + 4..32 * t + 28 {
                sum += img.data[y * 96 + x];
            }
        }
        sum / (24.0 * 32.0)
    }

    /// The garment's quads as `img` shows them: Buttons (skipped) black,
    /// Denim red and Silk green, each by 1.5× at least over the other's
    /// colour and its own other channel.
    fn each_in_its_own_colour(img: &Image, what: &str) {
        let (buttons, denim, silk) = (third(img, 0), third(img, 1), third(img, 2));
        assert_eq!(buttons, glam::Vec3::ZERO, "{what}: the skipped primitive is not drawn");
        assert!(denim.x > 1.5 * silk.x && silk.y > 1.5 * denim.y, "{what}: denim {denim}, silk {silk}");
        assert!(denim.x > 1.5 * denim.y && silk.y > 1.5 * silk.x, "{what}: denim {denim}, silk {silk}");
    }

    /// `texture.map = "materials"` in the viewer, on [`garment`]'s three
    /// quads: the Buttons quad is skipped and named in
    /// [`Viewer::warnings`], the other two are drawn each from its own
    /// material's bake, in its own colour, by every method and `separate`,
    /// and each drawing is `fiberlod render`'s (its frame: the scene's
    /// [`SceneTexture::part_bakes`] for the method, one upload per bake in
    /// its default layout, [`Frame::parts`]; the same bits); the split
    /// view's right method, the progressive reference, the LoD overlay and
    /// a moving view (whose stand-in is the file's mesh itself, so the
    /// parts' indices hold) draw them too; a new K rebakes every material
    /// in the background, and its bakes are then drawn.
    #[test]
    fn a_gltf_is_drawn_with_each_primitive_in_its_own_material() {
        let gpu = gpu();
        let size = (96, 32);
        let dir = std::env::temp_dir().join(format!("fiberlod-viewer-materials-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        garment(&dir, GARMENT_MATERIALS, &[(-3.0, -1.0, 0), (-1.0, 1.0, 1), (1.0, 3.0, 2)]);
        let toml = dir.join("garment.toml");
        std::fs::write(
            &toml,
            "[mesh]\nkind = \"file\"\npath = \"garment.gltf\"\n[camera]\nkind = \"orthographic\"\n\
eye = [0.0, -1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nheight = 2.6\n[[light]]\n\
kind = \"directional\"\ntowards = [0.3, 0.5, -0.8]\nirradiance = 1.0\n[material]\npreset = \"demo\"\n\
[texture]\nmap = \"materials\"\ntiles = 8\nk = 8\n[render]\nmethod = \"vmf\"\nsize = [96, 32]\n",
        )
        .unwrap();
        let mut v = Viewer::new(&gpu, crate::source::open(&toml.to_string_lossy(), None).unwrap()).unwrap();
        assert_eq!(v.scene.texture.map.as_deref(), Some("materials"), "`materials` is not resolved as a path");
        assert_eq!(
            v.warnings(),
            ["skipped mesh 0 'Garment' primitive 0: its material 0 'Buttons' has no KHR_materials_anisotropy, so \
no fibre direction"]
        );
        assert_eq!(v.materials(), ["material 1 'Denim'", "material 2 'Silk'"]);

        for s in Method::ALL.into_iter().map(Shading::from).chain([Shading::SEPARATE]) {
            v.settings.left = s;
            v.finish_bake().unwrap();
            settle(&mut v, &gpu, size);
            v.finish_bake().unwrap();
            settle(&mut v, &gpu, size);
            let left = v.read_left(&gpu).unwrap();
            each_in_its_own_colour(&left, s.name());
            // What `fiberlod render` draws of this scene with this method.
            let scene = v.scene_at(size);
            let loaded = scene.mesh_loaded(1).unwrap();
            let baked = v.texture.part_bakes(s.method, &scene.texture, &loaded.parts).unwrap();
            let gb: Vec<GpuBake> = baked
                .bakes
                .iter()
                .map(|b| GpuBake::with_layout(&gpu, b, Default::default(), Layout::default_for(s.method, b)).unwrap())
                .collect();
            let parts: Vec<Part> =
                baked.parts.iter().map(|(i, b)| Part { indices: i.clone(), bake: &gb[*b] }).collect();
            assert_eq!(parts.len(), 2, "{s}: Denim's and Silk's quads");
            let frame = Frame { parts: &parts, ..Frame::new(&scene, &loaded.mesh, &gb[0], size) };
            let want = v.scene_pass.render(&gpu, &frame, s).unwrap();
            assert!(left.data == want.data, "{s}: the viewer's drawing is the renderer's");
        }

        // The split view: a second method on the right, then the progressive reference.
        v.settings.left = Method::Vmf.into();
        v.settings.right = Side::Method(Method::Naive.into());
        settle(&mut v, &gpu, size);
        let right = v.shown[&Slot::Right].clone();
        each_in_its_own_colour(&v.drawn[&right].read(&gpu).unwrap(), "the right side");
        v.settings.right = Side::Reference;
        for _ in 0..4 {
            settle(&mut v, &gpu, size);
        }
        assert!(v.reference_spp() >= 2, "{} reference passes", v.reference_spp());
        let (mean, _) = v.reference.as_ref().unwrap().progressive.read(&gpu).unwrap();
        each_in_its_own_colour(&mean, "the reference");
        // The LoD overlay reads every material's bake.
        v.settings.right = Side::None;
        v.settings.overlay = Overlay::Lod;
        settle(&mut v, &gpu, size);
        assert!(v.max_lod() >= 1.0);
        v.settings.overlay = Overlay::None;
        // Moving: drawn smaller, on the file's own mesh.
        v.orbit.turn(0.05, 0.0);
        let d = v.draw(&gpu, size, 2, 5.0, 5.0).unwrap();
        assert_eq!(d.divisor, 2);
        assert!(v.coarse_mesh.is_none(), "a file's mesh is its own stand-in");
        v.orbit.reset();
        settle(&mut v, &gpu, size);

        // A new K: every material rebaked in the background, then drawn (a material without an anisotropy
        // texture has one direction everywhere, so its image is K's at any K).
        v.scene.texture.k = 2;
        v.draw(&gpu, size, 1, 1e6, 5.0).unwrap();
        assert!(v.baking().is_some_and(|b| b.k == 2), "K = 2 is baked in the background");
        v.finish_bake().unwrap();
        settle(&mut v, &gpu, size);
        let k2 = &v.bakes[&v.key_for(Method::Vmf)];
        assert_eq!(k2.labels, ["material 1 'Denim'", "material 2 'Silk'"]);
        assert!(k2.bakes.iter().all(|b| b.options.k == 2), "every material at K = 2");
        assert!(v.left_full.as_ref().is_some_and(|k| k.contains("k: 2")), "{:?}", v.left_full);
        each_in_its_own_colour(&v.read_left(&gpu).unwrap(), "K = 2");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
