//! What one `fiberlod eval` run is asked for and computes: its options, the
//! checked specification written to `params.json`, and its groups (the
//! cells that share a reference).

use crate::metrics;
use fiberlod::filter::Method;
use fiberlod::ortho;
use fiberlod_scene::scene_file::{anisotropy_flag, one_of, RenderSpec};
use fiberlod_wgpu::passes::mesh::{Kernel, Shading};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The four scenes of EVALUATION.md, as shipped in `scenes/`, built into
/// the binary so a run does not depend on the working directory.
pub const SCENES: [(&str, &str); 6] = [
    ("plane-ortho", include_str!("../../../../scenes/plane-ortho.toml")),
    ("plane-persp", include_str!("../../../../scenes/plane-persp.toml")),
    ("dress", include_str!("../../../../scenes/dress.toml")),
    ("tablecloth", include_str!("../../../../scenes/tablecloth.toml")),
    ("shot-silk", include_str!("../../../../scenes/shot-silk.toml")),
    ("tartan", include_str!("../../../../scenes/tartan.toml")),
];

/// The supersampling kernels of the mesh scenes' references: the jittered
/// pixel box (what a camera sees; `rel_mse`), and the trilinear MIP lookup's
/// own kernel over level-0 texels (what the filters estimate; `rel_mse_mip`),
/// which takes the footprint approximation out of the error.
pub const REFERENCE_KERNELS: [Kernel; 2] = [Kernel::Pixel, Kernel::Mip];

/// Everything that determines a run's numbers. It is written to
/// `params.json`; a rerun into the same folder must match it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSpec {
    pub quick: bool,
    pub scenes: Vec<String>,
    pub methods: Vec<String>,
    /// plane-ortho's light/view configurations (EVALUATION.md's F1–F4, B1–B4).
    pub configs: Vec<String>,
    /// plane-ortho's LoDs: a pixel covers exactly 2^L × 2^L texels.
    pub lods: Vec<f32>,
    /// The perspective scenes' camera distances, as multiples of the scene
    /// file's (plane-persp: the tiling is multiplied instead, see [`variant`]).
    pub distances: Vec<f32>,
    pub size: [u32; 2],
    /// Samples per pixel of the supersampled reference.
    pub spp: u32,
    pub seed: u64,
    /// Timed frames per cell (after one warm-up frame); the median is kept.
    pub frames: usize,
    /// Footprint taps per pixel, or per anisotropic piece, on the
    /// perspective scenes (`render.taps`: 1 or 4), for every method and the
    /// `mip` reference alike.
    #[serde(default = "one")]
    pub taps: u32,
    /// Anisotropic filtering on the perspective scenes (`render.anisotropy`:
    /// 1, or up to that many pieces along each pixel's footprint, each
    /// taking `taps` lookups), for every method and the `mip` reference
    /// alike.
    #[serde(default = "anisotropy_off")]
    pub anisotropy: u16,
    /// Clusters per texel of every vMF bake (`texture.k`), when it
    /// overrides the scene files'.
    #[serde(default)]
    pub k: Option<usize>,
    /// Geometry samples per pixel on the mesh scenes (`render.msaa`: 1 or
    /// 4), for every method and the `mip` reference alike; the pixel
    /// reference jitters instead.
    #[serde(default = "one")]
    pub msaa: u32,
    /// Shading points per pixel along each axis on the perspective scenes
    /// (`render.ssaa`: 1 to 4), for every method and the `mip` reference
    /// alike; the pixel reference jitters instead.
    #[serde(default = "one")]
    pub ssaa: u32,
    /// Shading points per pixel along each axis of the `mip` reference
    /// (`render.ssaa` for its passes): the MIP kernel at each of
    /// `mip_ssaa²` points, each with its own surface point, frame, wi and
    /// wo, so that it holds the frame's variation over the pixel that
    /// frame-aware filtering estimates at one point.
    #[serde(default = "one")]
    pub mip_ssaa: u32,
    /// Frame-aware filtering on the mesh scenes (`render.frame_aware`), for
    /// every method alike.
    #[serde(default)]
    pub frame_aware: bool,
    /// vmf's swing nodes on the mesh scenes (`render.swing_nodes`).
    #[serde(default)]
    pub swing_nodes: bool,
    pub ppd: f32,
    /// The temporal section: frames of each camera path (dress and
    /// plane-persp × front and back × dolly and orbit; `fiberlod video`);
    /// 0 for none.
    #[serde(default)]
    pub temporal_frames: u32,
    /// The temporal section's frame size.
    #[serde(default)]
    pub temporal_size: [u32; 2],
    /// The temporal section's reference samples per pixel.
    #[serde(default)]
    pub temporal_spp: u32,
    pub reference_kernels: Vec<String>,
    /// `scene:FNV-1a 64 of its TOML`, so an edited scene file is noticed.
    pub scene_digests: Vec<String>,
    pub version: String,
    /// FNV-1a 64 of the sources that compute the cells (the core, the GPU
    /// crate and its shaders, `eval/run.rs`, `spec.rs`, `store.rs` and
    /// `metrics.rs`; `build.rs`), so that a folder
    /// begun by other code is not resumed with this one.
    #[serde(default)]
    pub code_digest: String,
}

/// What `fiberlod eval` was asked for: every option as given (`None`: the
/// default, which `quick` changes). [`EvalSpec::from_args`] checks them.
#[derive(Clone, Debug, Default)]
pub struct EvalArgs {
    /// The reduced sweep for CI.
    pub quick: bool,
    /// The output folder.
    pub output: PathBuf,
    /// Scene ids.
    pub scenes: Option<Vec<String>>,
    /// Method ids.
    pub methods: Option<Vec<String>>,
    /// plane-ortho configurations.
    pub configs: Option<Vec<String>>,
    /// plane-ortho LoDs.
    pub lods: Option<Vec<f32>>,
    /// Camera distance factors of the other scenes.
    pub distances: Option<Vec<f32>>,
    /// Samples per pixel of the supersampled reference.
    pub spp: Option<u32>,
    /// Image size.
    pub size: Option<(u32, u32)>,
    /// Seed of the bakes and the references' jitter.
    pub seed: u64,
    /// Timed frames per cell.
    pub frames: usize,
    /// Footprint taps per pixel or anisotropic piece.
    pub taps: u32,
    /// Anisotropic lookups along the footprint.
    pub anisotropy: Option<u16>,
    /// Clusters per texel of every vMF bake.
    pub k: Option<usize>,
    /// Geometry samples per pixel on the mesh scenes.
    pub msaa: u32,
    /// Shading points per pixel along each axis.
    pub ssaa: Option<u32>,
    /// Shading points per pixel along each axis of the `mip` reference.
    pub mip_ssaa: Option<u32>,
    /// Frame-aware filtering on the mesh scenes.
    pub frame_aware: bool,
    /// vmf's swing nodes on the mesh scenes.
    pub swing_nodes: bool,
    /// Frames of each temporal run (0: none).
    pub temporal_frames: Option<u32>,
    /// Frame size of the temporal runs.
    pub temporal_size: Option<(u32, u32)>,
    /// Reference samples per pixel of the temporal runs.
    pub temporal_spp: Option<u32>,
    /// index.html embeds images while their files total at most this many MB.
    pub embed_mb: f64,
    /// Discard the records in the output folder first.
    pub fresh: bool,
}

/// `--anisotropy`'s default: the most lookups along a footprint that
/// `render.anisotropy` allows.
pub const DEFAULT_ANISOTROPY: u16 = *RenderSpec::ANISOTROPY.end();

fn one() -> u32 {
    1
}

/// What a `params.json` from before `anisotropy` was recorded ran with.
fn anisotropy_off() -> u16 {
    1
}

/// Rejects what cannot run, naming the option.
impl EvalSpec {
    pub fn from_args(a: &EvalArgs) -> Result<EvalSpec, String> {
        let quick = a.quick;
        let all_scenes: Vec<String> = SCENES.iter().map(|s| s.0.to_string()).collect();
        let scenes = a.scenes.clone().unwrap_or(all_scenes);
        for s in &scenes {
            if !SCENES.iter().any(|(id, _)| id == s) {
                let ids: Vec<&str> = SCENES.iter().map(|s| s.0).collect();
                return Err(format!("--scenes: unknown scene '{s}' (expected some of {})", ids.join(", ")));
            }
        }
        let methods: Vec<String> = match &a.methods {
            Some(m) => m.clone(),
            None => {
                Method::ALL.iter().map(|m| m.name()).chain([fiberlod::filter::SEPARATE]).map(String::from).collect()
            }
        };
        for m in &methods {
            Shading::by_name(m).map_err(|e| format!("--methods: {e}"))?;
        }
        let configs: Vec<String> = match &a.configs {
            Some(c) => c.clone(),
            None if quick => ["F1", "F3", "B1", "B3"].map(String::from).to_vec(),
            None => ortho::CONFIGS.iter().map(|c| c.id.to_string()).collect(),
        };
        let configs: Vec<String> = configs
            .iter()
            .map(|c| ortho::config(c).map(|c| c.id.to_string()).map_err(|e| format!("--configs: {}", param_msg(e))))
            .collect::<Result<_, _>>()?;
        let lods = a.lods.clone().unwrap_or_else(|| {
            if quick {
                vec![0.0, 2.0, 4.0, 6.0]
            } else {
                (0..8).map(|l| l as f32).collect()
            }
        });
        // The built-in knit is 256², a pyramid of 9 levels.
        if let Some(l) = lods.iter().find(|l| !(0.0..=8.0).contains(*l)) {
            return Err(format!("--lods: LoD {l} is outside the 256² map's pyramid 0..=8"));
        }
        let distances =
            a.distances.clone().unwrap_or_else(|| if quick { vec![1.0, 2.0, 4.0] } else { vec![1.0, 2.0, 4.0, 8.0] });
        if let Some(d) = distances.iter().find(|d| !(d.is_finite() && **d >= 0.05 && **d <= 64.0)) {
            return Err(format!("--distances: {d} is outside 0.05..=64 (multiples of the scene's camera distance)"));
        }
        let size = a.size.unwrap_or(if quick { (128, 96) } else { (320, 240) });
        if size.0 > 4096 || size.1 > 4096 {
            return Err(format!("--size {}x{}: at most 4096 on a side", size.0, size.1));
        }
        let spp = a.spp.unwrap_or(if quick { 128 } else { 1024 });
        if !(2..=1 << 16).contains(&spp) {
            return Err(format!("--spp {spp}: use 2..=65536 (the standard error needs two samples)"));
        }
        let taps = one_of("--taps", a.taps, &RenderSpec::TAPS)?;
        let anisotropy = anisotropy_flag(a.anisotropy.unwrap_or(DEFAULT_ANISOTROPY))?;
        let msaa = one_of("--msaa", a.msaa, &RenderSpec::MSAA)?;
        let ssaa = one_of("--ssaa", a.ssaa.unwrap_or(1), &RenderSpec::SSAA)?;
        RenderSpec::check_size(size, ssaa).map_err(|e| format!("--{e}"))?;
        let mip_ssaa = one_of("--mip-ssaa", a.mip_ssaa.unwrap_or(if quick { 2 } else { 4 }), &RenderSpec::SSAA)?;
        RenderSpec::check_size(size, mip_ssaa).map_err(|e| format!("--mip-ssaa: {e}"))?;
        if let Some(k) = a.k.filter(|k| !(1..=fiberlod::bake::K_MAX).contains(k)) {
            return Err(format!("-k {k}: use 1..={} clusters per texel", fiberlod::bake::K_MAX));
        }
        let frames = a.frames;
        if frames == 0 || frames > 1000 {
            return Err(format!("--frames {frames}: use 1..=1000"));
        }
        let temporal_frames = a.temporal_frames.unwrap_or(if quick { 8 } else { 32 });
        if temporal_frames == 1 || temporal_frames > 10_000 {
            return Err(format!("--temporal-frames {temporal_frames}: use 0 (none) or 2..=10000"));
        }
        let temporal_size = a.temporal_size.unwrap_or(if quick { (96, 54) } else { (320, 180) });
        RenderSpec::check_size(temporal_size, ssaa).map_err(|e| format!("--temporal-{e}"))?;
        let temporal_spp = a.temporal_spp.unwrap_or(if quick { 32 } else { 256 });
        if !(2..=1 << 16).contains(&temporal_spp) {
            return Err(format!("--temporal-spp {temporal_spp}: use 2..=65536 (the standard error needs two samples)"));
        }
        let lists: [(&str, Vec<String>); 5] = [
            ("--scenes", scenes.clone()),
            ("--methods", methods.clone()),
            ("--configs", configs.clone()),
            ("--lods", lods.iter().map(|l| l.to_string()).collect()),
            ("--distances", distances.iter().map(|d| d.to_string()).collect()),
        ];
        for (flag, list) in &lists {
            if let Some((_, v)) = list.iter().enumerate().find(|(i, v)| list[..*i].contains(v)) {
                return Err(format!("{flag}: '{v}' is listed twice"));
            }
        }
        let empty = [("--scenes", scenes.is_empty()), ("--methods", methods.is_empty())];
        if let Some((flag, _)) = empty.iter().find(|(_, e)| *e) {
            return Err(format!("{flag}: needs at least one entry"));
        }
        let scene_digests = SCENES
            .iter()
            .filter(|(id, _)| scenes.iter().any(|s| s == id))
            .map(|(id, text)| format!("{id}:{:016x}", fiberlod::hash::fnv1a64(text.as_bytes())))
            .collect();
        Ok(EvalSpec {
            quick,
            scenes,
            methods,
            configs,
            lods,
            distances,
            size: [size.0, size.1],
            spp,
            seed: a.seed,
            frames,
            taps,
            anisotropy,
            k: a.k,
            msaa,
            ssaa,
            mip_ssaa,
            frame_aware: a.frame_aware,
            swing_nodes: a.swing_nodes,
            ppd: metrics::DEFAULT_PPD,
            temporal_frames,
            temporal_size: [temporal_size.0, temporal_size.1],
            temporal_spp,
            reference_kernels: REFERENCE_KERNELS.iter().map(|k| k.name().to_string()).collect(),
            scene_digests,
            version: env!("CARGO_PKG_VERSION").into(),
            code_digest: env!("FIBERLOD_CELLS_DIGEST").into(),
        })
    }

    /// The `mip` reference's passes: `spp` shading points per pixel in
    /// all, `mip_ssaa²` in each pass, and at least 2 passes (its standard
    /// error needs two).
    pub fn mip_passes(&self) -> u32 {
        (self.spp / (self.mip_ssaa * self.mip_ssaa)).max(2)
    }

    /// The compared columns: methods, and the `separate` baseline.
    pub fn method_list(&self) -> Vec<Shading> {
        self.methods.iter().map(|m| Shading::by_name(m).expect("validated in from_args")).collect()
    }

    /// The columns that are methods (the temporal section's).
    pub fn methods_only(&self) -> Vec<Method> {
        self.method_list().into_iter().filter(|s| !s.separate).map(|s| s.method).collect()
    }

    /// Every (scene, lighting, level) group in run order.
    pub fn groups(&self) -> Vec<Group> {
        let mut out = Vec::new();
        for s in &self.scenes {
            if s == "plane-ortho" {
                for c in &self.configs {
                    let back = ortho::config(c).expect("validated").is_back();
                    for &l in &self.lods {
                        out.push(Group { scene: s.clone(), config: c.clone(), back, level: l });
                    }
                }
            } else {
                for back in [false, true] {
                    for &d in &self.distances {
                        let config = if back { "back" } else { "front" }.to_string();
                        out.push(Group { scene: s.clone(), config, back, level: d });
                    }
                }
            }
        }
        out
    }
}

fn param_msg(e: fiberlod::Error) -> String {
    match e {
        fiberlod::Error::Param { msg, .. } => msg,
        other => other.to_string(),
    }
}

/// One (scene, lighting, level): the cells that share a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub scene: String,
    /// plane-ortho: F1–B4; the other scenes: `front` or `back`.
    pub config: String,
    pub back: bool,
    /// plane-ortho: the LoD; the other scenes: the camera distance factor.
    pub level: f32,
}

impl Group {
    pub fn lighting(&self) -> &'static str {
        if self.back {
            "back"
        } else {
            "front"
        }
    }

    pub fn is_ortho(&self) -> bool {
        self.scene == "plane-ortho"
    }

    pub fn id(&self) -> String {
        if self.is_ortho() {
            format!("{}_{}_lod{}", self.scene, self.config, self.level)
        } else {
            format!("{}_{}_d{}", self.scene, self.config, self.level)
        }
    }

    pub fn cell_id(&self, method: &str) -> String {
        format!("{}_{method}", self.id())
    }

    /// The x coordinate of plots: the LoD, or log2 of the distance factor
    /// (each doubling of distance adds one LoD).
    pub fn x(&self) -> f64 {
        if self.is_ortho() {
            self.level as f64
        } else {
            (self.level as f64).log2()
        }
    }
}
