//! Scene files (TOML): mesh, camera, lights, material, tangent map and
//! method. Unknown keys are refused, and every error names the file and
//! the field.

use fiberlod::bsdf::{Params, Preset};
use glam::Vec3;
use serde::{Deserialize, Deserializer, Serialize};
use std::path::Path;

/// The largest coordinate, length or light strength a scene may give: far
/// beyond any cloth (in metres or millimetres), and far enough below
/// `f32::MAX` that the camera's matrices cannot overflow.
pub const MAX_COORDINATE: f32 = 1e6;

/// A fixed-size array from TOML, refusing any other length (serde's own
/// `[T; N]` ignores extra elements).
fn exact<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<[T; N], D::Error> {
    let v: Vec<T> = Vec::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| serde::de::Error::custom(format!("expected {N} values, found {n}")))
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub mesh: MeshSpec,
    pub camera: Camera,
    #[serde(rename = "light")]
    pub lights: Vec<Light>,
    #[serde(default)]
    pub material: Material,
    pub texture: Texture,
    #[serde(default)]
    pub render: RenderSpec,
    /// The folder mesh paths are relative to (the scene file's).
    #[serde(skip)]
    pub base: std::path::PathBuf,
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MeshSpec {
    /// A `size × size` plane facing +z.
    Plane { size: f32 },
    /// A flared skirt (the `dress` scene).
    Skirt { waist_radius: f32, hem_radius: f32, length: f32, folds: u32 },
    /// A round cloth over a round table.
    Tablecloth { table_radius: f32, cloth_radius: f32, folds: u32 },
    /// A `.obj`, `.gltf` or `.glb` file, relative to the scene file; its
    /// UVs are multiplied by `texture.tiles`.
    File { path: String },
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Camera {
    Perspective {
        #[serde(deserialize_with = "exact")]
        eye: [f32; 3],
        #[serde(deserialize_with = "exact")]
        target: [f32; 3],
        #[serde(deserialize_with = "exact")]
        up: [f32; 3],
        fov_deg: f32,
    },
    Orthographic {
        #[serde(deserialize_with = "exact")]
        eye: [f32; 3],
        #[serde(deserialize_with = "exact")]
        target: [f32; 3],
        #[serde(deserialize_with = "exact")]
        up: [f32; 3],
        height: f32,
    },
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Light {
    /// `towards`: the direction towards the light (wi).
    Directional {
        #[serde(deserialize_with = "exact")]
        towards: [f32; 3],
        irradiance: f32,
    },
    /// `intensity` over the squared distance (MATH.md §2.7).
    Point {
        #[serde(deserialize_with = "exact")]
        position: [f32; 3],
        intensity: f32,
    },
    /// A point light at `position` aimed at the point `towards` (its axis
    /// runs from `position` to `towards`), lit fully within `inner_deg` of
    /// the axis and not at all beyond `outer_deg`, with a smooth step
    /// between (MATH.md §2.7).
    Spot {
        #[serde(deserialize_with = "exact")]
        position: [f32; 3],
        #[serde(deserialize_with = "exact")]
        towards: [f32; 3],
        intensity: f32,
        inner_deg: f32,
        outer_deg: f32,
    },
}

/// The most `[[light]]` tables a scene may have, and the most lights one
/// shading call takes: `fiberlod_wgpu::uniforms` emits it into the WGSL.
pub const MAX_LIGHTS: usize = 16;

/// A preset, optionally with some of its parameters replaced (angles in
/// degrees, albedos as one grey value or RGB).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    #[serde(default)]
    pub preset: Preset,
    pub beta_r_deg: Option<f32>,
    pub alpha_r_deg: Option<f32>,
    pub beta_tt_deg: Option<f32>,
    pub alpha_tt_deg: Option<f32>,
    pub gamma_tt_deg: Option<f32>,
    pub a_r: Option<Albedo>,
    pub a_tt: Option<Albedo>,
    pub a_d: Option<Albedo>,
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Albedo {
    Grey(f32),
    Rgb(#[serde(deserialize_with = "exact")] [f32; 3]),
}

impl Albedo {
    fn rgb(self) -> Vec3 {
        match self {
            Albedo::Grey(g) => Vec3::splat(g),
            Albedo::Rgb(c) => Vec3::from(c),
        }
    }
}

impl Material {
    pub fn params(&self) -> Params {
        let mut p = self.preset.params();
        let rad = |d: Option<f32>, v: &mut f32| {
            if let Some(d) = d {
                *v = d.to_radians();
            }
        };
        rad(self.beta_r_deg, &mut p.beta_r);
        rad(self.alpha_r_deg, &mut p.alpha_r);
        rad(self.beta_tt_deg, &mut p.beta_tt);
        rad(self.alpha_tt_deg, &mut p.alpha_tt);
        rad(self.gamma_tt_deg, &mut p.gamma_tt);
        for (a, v) in [(self.a_r, &mut p.a_r), (self.a_tt, &mut p.a_tt), (self.a_d, &mut p.a_d)] {
            if let Some(a) = a {
                *v = a.rgb();
            }
        }
        p
    }

    fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("material.beta_r_deg", self.beta_r_deg),
            ("material.beta_tt_deg", self.beta_tt_deg),
            ("material.gamma_tt_deg", self.gamma_tt_deg),
        ] {
            if let Some(v) = v {
                fiberlod::bsdf::width_from_deg(name, v)?;
            }
        }
        for (name, v) in [("material.alpha_r_deg", self.alpha_r_deg), ("material.alpha_tt_deg", self.alpha_tt_deg)] {
            if let Some(v) = v {
                fiberlod::bsdf::tilt_from_deg(name, v)?;
            }
        }
        for (name, a) in [("material.a_r", self.a_r), ("material.a_tt", self.a_tt), ("material.a_d", self.a_d)] {
            if let Some(a) = a {
                fiberlod::bsdf::check_albedo(name, a.rgb())?;
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Texture {
    /// A .png/.exr tangent map, a `.wif` draft or `builtin:NAME`, baked
    /// for each method when the scene loads; or `materials`: a glTF mesh's
    /// primitives each shaded with its own material's
    /// `KHR_materials_anisotropy` and base colour
    /// ([`crate::texture::SceneTexture::Materials`]).
    #[serde(default)]
    pub map: Option<String>,
    /// Or a `.flbake` file from `fiberlod bake` (relative to the scene
    /// file), which every method then shades as it was baked.
    #[serde(default)]
    pub bake: Option<String>,
    /// Map tiles across the mesh's UV range: UVs are multiplied by it.
    pub tiles: f32,
    /// The map's turn on the surface in degrees (the wale or warp
    /// direction), within ±360: UVs are turned about their origin
    /// ([`crate::mesh::rotate_uv`]) before the shading frames are built, so
    /// positive angles turn the map's +u from dP/du towards dP/dv, and the
    /// fibres with it. 0 unless given.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rotation_deg: f32,
    #[serde(default = "default_k")]
    pub k: usize,
    /// How a map is clustered when baked: `adaptive` (k-means directions)
    /// or `fixed` (Fibonacci cells); unset, each method's own
    /// (`Method::bake_options`: fixed for vmf-paper, adaptive otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clusters: Option<fiberlod::bake::ClusterMode>,
}

fn default_k() -> usize {
    16
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

impl Texture {
    /// The largest `tiles` a scene or flag may give.
    pub const MAX_TILES: f32 = MAX_COORDINATE;
    /// The largest turn, either way, that `rotation_deg` may give.
    pub const MAX_ROTATION_DEG: f32 = 360.0;

    /// `tiles` if it is a positive number up to [`Texture::MAX_TILES`],
    /// else the error naming `name` (`texture.tiles`, `--tiles`).
    pub fn check_tiles(name: &str, tiles: f32) -> Result<f32, String> {
        if tiles.is_finite() && tiles > 0.0 && tiles <= Self::MAX_TILES {
            Ok(tiles)
        } else {
            Err(format!("{name} = {tiles} must be a positive number of map tiles up to {:e}", Self::MAX_TILES))
        }
    }

    /// `deg` if it is finite and within ±[`Texture::MAX_ROTATION_DEG`],
    /// else the error naming `name` (`texture.rotation_deg`, `--rotate`).
    pub fn check_rotation(name: &str, deg: f32) -> Result<f32, String> {
        if deg.is_finite() && deg.abs() <= Self::MAX_ROTATION_DEG {
            Ok(deg)
        } else {
            Err(format!("{name} = {deg} must be an angle in degrees within ±{}", Self::MAX_ROTATION_DEG))
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSpec {
    pub method: String,
    #[serde(deserialize_with = "exact")]
    pub size: [u32; 2],
    /// 1: one trilinear lookup (or `taps` of them); 2..=16: anisotropic
    /// filtering, up to that many pieces along each pixel's footprint (as
    /// many as its length over its width), each taking `taps` lookups, done
    /// in the shader so that the `mip` reference takes the same ones. See
    /// `fiberlod::footprint::aniso_tap`.
    #[serde(default = "default_anisotropy")]
    pub anisotropy: u16,
    /// Footprint taps per pixel, or per anisotropic piece: 1, or 4 (its 2×2
    /// quarters, each filtered at its own finer LoD; four times the cost,
    /// closer to the pixel's box). See `fiberlod::footprint::tap` and
    /// `aniso_tap`.
    #[serde(default = "default_taps")]
    pub taps: u32,
    /// Geometry samples per pixel: 1, or 4 (4× MSAA: edges and triangles
    /// cover their share of the pixel's box; each covered triangle is still
    /// shaded once per pixel, with the pixel's footprint).
    #[serde(default = "default_taps")]
    pub msaa: u32,
    /// Shading points per pixel along each axis: 1 to 4. The frame is drawn
    /// at `ssaa` times its size and box-averaged (`crate::ssaa`), so each
    /// of a pixel's `ssaa²` points is shaded at its own surface point, with
    /// a footprint `1/ssaa` as wide: what a pixel spanning a fold needs,
    /// which no filter of one footprint can give. `ssaa²` times the cost.
    #[serde(default = "default_taps")]
    pub ssaa: u32,
    /// Frame-aware filtering (docs/MATH.md §10): fold the shading frame's
    /// turn across each pixel, from its screen derivatives, into every
    /// method's statistics, so that one shading point gives the mean over
    /// the pixel's frames. On by default; `false` shades every statistic
    /// in the frame of the pixel's centre. See `fiberlod::frame`.
    #[serde(default = "default_frame_aware")]
    pub frame_aware: bool,
    /// vmf's seven lobe-conditioned nodes for the clusters near the fibre
    /// azimuth's swing (docs/MATH.md §5.6; the CPU's `vmf:near`). Off by
    /// default: on lavapipe the extra code costs vmf's frame about +65 % even
    /// where no cluster takes it (`fiberlod bench` times both).
    #[serde(default)]
    pub swing_nodes: bool,
}

fn default_frame_aware() -> bool {
    true
}

/// Also `render.msaa`'s and `render.ssaa`'s default.
fn default_taps() -> u32 {
    1
}

fn default_anisotropy() -> u16 {
    1
}

impl RenderSpec {
    /// The values `taps` may take.
    pub const TAPS: [u32; 2] = [1, 4];
    /// The values `msaa` may take (4 is the sample count WebGPU guarantees).
    pub const MSAA: [u32; 2] = [1, 4];
    /// The values `anisotropy` may take: 1 (off) up to the 16 lookups along
    /// a footprint that engines expose.
    pub const ANISOTROPY: std::ops::RangeInclusive<u16> = 1..=16;
    /// The values `ssaa` may take.
    pub const SSAA: [u32; 4] = [1, 2, 3, 4];
    /// The largest side, in pixels, of a drawn frame (`size × ssaa`): the
    /// texture size every WebGPU device allows.
    pub const MAX_SIDE: u32 = 8192;

    /// Why `size` pixels at `ssaa` points per axis cannot be drawn, if so.
    pub fn check_size(size: (u32, u32), ssaa: u32) -> Result<(), String> {
        let (w, h) = size;
        if w == 0 || h == 0 || w.max(h).saturating_mul(ssaa) > Self::MAX_SIDE {
            let by = if ssaa > 1 { format!(" × ssaa {ssaa}") } else { String::new() };
            return Err(format!("size {w}x{h}{by} must be within 1..={} pixels a side", Self::MAX_SIDE));
        }
        Ok(())
    }
}

impl Default for RenderSpec {
    fn default() -> Self {
        RenderSpec {
            method: "vmf".into(),
            size: [960, 540],
            anisotropy: 1,
            taps: 1,
            msaa: 1,
            ssaa: 1,
            frame_aware: default_frame_aware(),
            swing_nodes: false,
        }
    }
}

impl SceneFile {
    /// A scene file (TOML), or the JSON sidecar of a `fiberlod view`
    /// screenshot, whose `scene` object is a scene file's tables.
    pub fn load(path: &Path) -> Result<SceneFile, String> {
        let text = fiberlod::fs::read_text(path, fiberlod::fs::MAX_TEXT).map_err(|e| e.to_string())?;
        let json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let parsed = if json { Self::parse_sidecar(&text) } else { Self::parse(&text) };
        let mut s = parsed.map_err(|e| format!("{}: {e}", path.display()))?;
        s.base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(s)
    }

    /// The scene of a screenshot's JSON sidecar (its `scene` object).
    pub fn parse_sidecar(text: &str) -> Result<SceneFile, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        let scene = v.get("scene").ok_or("no `scene` object: not a fiberlod view screenshot's sidecar")?;
        let s: SceneFile = serde_json::from_value(scene.clone()).map_err(|e| format!("scene: {e}"))?;
        s.validate().map_err(|e| format!("scene: {e}"))?;
        Ok(s)
    }

    /// The scene as a scene file's TOML text (what [`SceneFile::parse`]
    /// reads back to the same scene, `base` aside).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene file serialises")
    }

    /// Parses and checks ranges; errors name the field.
    pub fn parse(text: &str) -> Result<SceneFile, String> {
        let s: SceneFile = toml::from_str(text).map_err(|e| e.to_string().trim_end().replace('\n', " "))?;
        s.validate()?;
        Ok(s)
    }

    fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 && v <= MAX_COORDINATE {
                Ok(())
            } else {
                Err(format!("{name} = {v} must be a positive number up to {MAX_COORDINATE:e}"))
            }
        };
        let point = |name: &str, p: [f32; 3]| {
            if p.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE) {
                Ok(Vec3::from(p))
            } else {
                Err(format!("{name} = {p:?} must be three finite numbers within ±{MAX_COORDINATE:e}"))
            }
        };
        let direction = |name: &str, d: [f32; 3]| {
            let v = point(name, d)?;
            if v.length() < 1e-6 {
                return Err(format!("{name} = {d:?} must not be zero"));
            }
            Ok(v)
        };
        match &self.mesh {
            MeshSpec::Plane { size } => pos("mesh.size", *size)?,
            MeshSpec::Skirt { waist_radius, hem_radius, length, folds } => {
                pos("mesh.waist_radius", *waist_radius)?;
                pos("mesh.hem_radius", *hem_radius)?;
                pos("mesh.length", *length)?;
                if *folds > 1000 {
                    return Err(format!("mesh.folds = {folds} must be at most 1000"));
                }
            }
            MeshSpec::File { path } if path.is_empty() => return Err("mesh.path must name a mesh file".into()),
            MeshSpec::File { .. } => {}
            MeshSpec::Tablecloth { table_radius, cloth_radius, folds } => {
                pos("mesh.table_radius", *table_radius)?;
                pos("mesh.cloth_radius", *cloth_radius)?;
                if *cloth_radius <= *table_radius {
                    return Err(format!("mesh.cloth_radius = {cloth_radius} must exceed mesh.table_radius"));
                }
                if *folds > 1000 {
                    return Err(format!("mesh.folds = {folds} must be at most 1000"));
                }
            }
        }
        self.camera.validate()?;
        match self.camera {
            Camera::Perspective { fov_deg, .. } if !(fov_deg > 0.5 && fov_deg < 170.0) => {
                return Err(format!("camera.fov_deg = {fov_deg} is outside (0.5, 170)"))
            }
            Camera::Orthographic { height, .. } => pos("camera.height", height)?,
            _ => {}
        }
        if self.lights.is_empty() || self.lights.len() > MAX_LIGHTS {
            return Err(format!("a scene needs 1 to {MAX_LIGHTS} [[light]] tables, found {}", self.lights.len()));
        }
        for (i, l) in self.lights.iter().enumerate() {
            match l {
                Light::Directional { towards, irradiance } => {
                    direction(&format!("light[{i}].towards"), *towards)?;
                    pos(&format!("light[{i}].irradiance"), *irradiance)?;
                }
                Light::Point { position, intensity } => {
                    point(&format!("light[{i}].position"), *position)?;
                    pos(&format!("light[{i}].intensity"), *intensity)?;
                }
                Light::Spot { position, towards, intensity, inner_deg, outer_deg } => {
                    let p = point(&format!("light[{i}].position"), *position)?;
                    let t = point(&format!("light[{i}].towards"), *towards)?;
                    if (t - p).length() < 1e-6 * p.abs().max_element().max(1.0) {
                        return Err(format!(
                            "light[{i}].towards = {towards:?} must differ from light[{i}].position (the spot aims at it)"
                        ));
                    }
                    pos(&format!("light[{i}].intensity"), *intensity)?;
                    if !(*outer_deg > 0.0 && *outer_deg <= 180.0) {
                        return Err(format!("light[{i}].outer_deg = {outer_deg} must be within (0, 180]"));
                    }
                    if !(*inner_deg >= 0.0 && *inner_deg < *outer_deg) {
                        return Err(format!(
                            "light[{i}].inner_deg = {inner_deg} must be within [0, light[{i}].outer_deg = {outer_deg})"
                        ));
                    }
                }
            }
        }
        self.material.validate()?;
        match (&self.texture.map, &self.texture.bake) {
            (Some(_), Some(_)) => return Err("texture: give either texture.map or texture.bake, not both".into()),
            (None, None) => return Err("texture: give texture.map (a tangent map) or texture.bake (a .flbake)".into()),
            _ => {}
        }
        Texture::check_tiles("texture.tiles", self.texture.tiles)?;
        Texture::check_rotation("texture.rotation_deg", self.texture.rotation_deg)?;
        if !(1..=fiberlod::bake::K_MAX).contains(&self.texture.k) {
            return Err(format!("texture.k = {} must be within 1..={}", self.texture.k, fiberlod::bake::K_MAX));
        }
        if !RenderSpec::ANISOTROPY.contains(&self.render.anisotropy) {
            return Err(format!(
                "render.anisotropy = {} must be within {:?}",
                self.render.anisotropy,
                RenderSpec::ANISOTROPY
            ));
        }
        if !RenderSpec::TAPS.contains(&self.render.taps) {
            return Err(format!("render.taps = {} must be 1 or 4", self.render.taps));
        }
        if !RenderSpec::MSAA.contains(&self.render.msaa) {
            return Err(format!("render.msaa = {} must be 1 or 4", self.render.msaa));
        }
        if !RenderSpec::SSAA.contains(&self.render.ssaa) {
            return Err(format!("render.ssaa = {} must be 1, 2, 3 or 4", self.render.ssaa));
        }
        let [w, h] = self.render.size;
        RenderSpec::check_size((w, h), self.render.ssaa).map_err(|e| format!("render.{e}"))?;
        Ok(())
    }

    pub fn params(&self) -> Params {
        self.material.params()
    }

    /// A path in the scene file, relative to the file's folder; `builtin:`
    /// names pass through.
    pub fn resolve(&self, path: &str) -> std::path::PathBuf {
        if path.starts_with("builtin:") {
            return path.into();
        }
        self.base.join(path)
    }

    /// The scene's mesh, with the texture's tiling and rotation; a mesh
    /// file's parts skipped for want of UVs are named in `warning:` lines
    /// on stderr.
    pub fn mesh(&self) -> Result<crate::mesh::Mesh, String> {
        self.mesh_coarse(1)
    }

    /// How the texture maps onto the mesh's UVs (`texture.tiles` and
    /// `texture.rotation_deg`).
    pub fn uv_map(&self) -> crate::mesh_io::UvMap {
        crate::mesh_io::UvMap { tiles: self.texture.tiles, rotation_deg: self.texture.rotation_deg }
    }

    /// [`SceneFile::mesh`], a procedural one with `coarse` times fewer
    /// quads along each side (a file's mesh as it is): what a viewer draws
    /// while its camera moves, where a software rasterizer's cost per
    /// triangle would otherwise outweigh its pixels'.
    pub fn mesh_coarse(&self, coarse: u32) -> Result<crate::mesh::Mesh, String> {
        let loaded = self.mesh_loaded(coarse)?;
        for w in &loaded.skipped {
            eprintln!("warning: {w}");
        }
        Ok(loaded.mesh)
    }

    /// [`SceneFile::mesh_coarse`], with the parts of a mesh file that were
    /// skipped returned rather than printed.
    pub fn mesh_loaded(&self, coarse: u32) -> Result<crate::mesh_io::Loaded, String> {
        use crate::mesh::Mesh;
        let tiles = self.texture.tiles;
        let mut mesh = match &self.mesh {
            MeshSpec::Plane { size } => Mesh::plane(*size, tiles),
            MeshSpec::Skirt { waist_radius, hem_radius, length, folds } => {
                Mesh::skirt_coarse(*waist_radius, *hem_radius, *length, *folds, tiles, coarse)
            }
            MeshSpec::Tablecloth { table_radius, cloth_radius, folds } => {
                Mesh::tablecloth_coarse(*table_radius, *cloth_radius, *folds, tiles, coarse)
            }
            // The file's UVs are tiled and turned before its frames are built.
            MeshSpec::File { path } => return crate::mesh_io::load_mapped(&self.base.join(path), self.uv_map()),
        };
        mesh.rotate_map(self.texture.rotation_deg);
        let parts = vec![crate::mesh_io::MeshPart::whole(&mesh)];
        Ok(crate::mesh_io::Loaded { mesh, skipped: Vec::new(), parts })
    }
}

impl Camera {
    /// Refuses a camera that cannot be drawn, naming the field: eye and
    /// target finite and within ±[`MAX_COORDINATE`] (farther, `f32` cannot
    /// place the scene's vertices relative to the eye), apart by at least
    /// [`Camera::min_separation`] (closer, `f32` rounding turns the view's
    /// direction by more than a third of a degree: a target 2.5 µm from an
    /// eye 6 units from the origin turned it by about 11°), and an up
    /// direction not parallel to the view.
    pub fn validate(&self) -> Result<(), String> {
        let (eye, target, up) = self.frame();
        for (name, p) in [("camera.eye", eye), ("camera.target", target), ("camera.up", up)] {
            if !p.is_finite() || p.abs().max_element() > MAX_COORDINATE {
                return Err(format!(
                    "{name} = {:?} must be three finite numbers within ±{MAX_COORDINATE:e}",
                    p.to_array()
                ));
            }
        }
        if up.length() < 1e-6 {
            return Err(format!("camera.up = {:?} must not be zero", up.to_array()));
        }
        let (d, min) = ((target - eye).length(), Camera::min_separation(eye, target));
        if d < min {
            return Err(format!(
                "camera.eye and camera.target must be distinct points at least {min:.1e} apart (they are {d:.1e}): \
closer, f32 cannot give the view's direction"
            ));
        }
        if up.normalize().cross((target - eye).normalize()).length() < 1e-3 {
            return Err("camera.up must not be parallel to the view direction".into());
        }
        Ok(())
    }

    /// The least distance between an eye and a target for `f32` to give
    /// the view's direction within 0.35°: 1e-5 of their largest coordinate,
    /// and at least 1e-5.
    pub fn min_separation(eye: Vec3, target: Vec3) -> f32 {
        1e-5 * eye.abs().max_element().max(target.abs().max_element()).max(1.0)
    }

    pub fn frame(&self) -> (Vec3, Vec3, Vec3) {
        match *self {
            Camera::Perspective { eye, target, up, .. } | Camera::Orthographic { eye, target, up, .. } => {
                (Vec3::from(eye), Vec3::from(target), Vec3::from(up))
            }
        }
    }

    /// The view-projection matrix (wgpu clip space, depth in [0, 1]), with
    /// its near and far planes at 0.01 and 100 times the eye's distance to
    /// the target.
    pub fn view_proj(&self, aspect: f32) -> glam::Mat4 {
        self.view_proj_bounded(aspect, None)
    }

    /// [`Camera::view_proj`], its depth range moved where it cannot show
    /// the scene whose bounding sphere is `bounds` (centre, radius): the
    /// default planes follow the distance to the target, which may be
    /// anything (a target 2.5 µm from the eye gave a far plane at 0.25 mm
    /// and a blank image). When the far plane falls short of 1 % of the
    /// scene's farthest distance, or the near plane lies beyond all of it,
    /// or the scene lies wholly beyond the far plane, the planes are set
    /// to hold the sphere instead, the near one no nearer than 1e-5 of the
    /// far one (depth precision). Otherwise, and for every shipped scene,
    /// the matrix is [`Camera::view_proj`]'s exactly.
    pub fn view_proj_bounded(&self, aspect: f32, bounds: Option<(Vec3, f32)>) -> glam::Mat4 {
        let (eye, target, up) = self.frame();
        let view = glam::Mat4::look_at_rh(eye, target, up);
        let d = (target - eye).length();
        let (mut near, mut far) = (0.01 * d, 100.0 * d);
        if let Some((centre, radius)) = bounds {
            let dist = (centre - eye).length();
            let (closest, farthest) = ((dist - radius).max(0.0), dist + radius);
            if far < 0.01 * farthest || near > farthest || closest > far {
                far = farthest * 1.01;
                near = (closest * 0.99).max(far * 1e-5);
            }
        }
        let proj = match *self {
            Camera::Perspective { fov_deg, .. } => glam::Mat4::perspective_rh(fov_deg.to_radians(), aspect, near, far),
            Camera::Orthographic { height, .. } => {
                let (h, w) = (0.5 * height, 0.5 * height * aspect);
                glam::Mat4::orthographic_rh(-w, w, -h, h, near, far)
            }
        };
        proj * view
    }
}

/// `value` of the option `flag` if it is one of `allowed`, else the error
/// that names both ("--taps 3: use 1 or 4", "--ssaa 5: use 1, 2, 3 or 4").
pub fn one_of(flag: &str, value: u32, allowed: &[u32]) -> Result<u32, String> {
    if allowed.contains(&value) {
        return Ok(value);
    }
    let names: Vec<String> = allowed.iter().map(u32::to_string).collect();
    let list = match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.join(""),
    };
    Err(format!("{flag} {value}: use {list}"))
}

/// `--anisotropy n` if `render.anisotropy` allows it, else the error.
pub fn anisotropy_flag(n: u16) -> Result<u16, String> {
    if RenderSpec::ANISOTROPY.contains(&n) {
        Ok(n)
    } else {
        Err(format!("--anisotropy {n}: use {:?} (lookups along the footprint)", RenderSpec::ANISOTROPY))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[mesh]
kind = "plane"
size = 4.0
[camera]
kind = "perspective"
eye = [0.0, -5.0, 2.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
fov_deg = 40.0
[[light]]
kind = "directional"
towards = [0.2, 0.3, -0.9]
irradiance = 1.0
[texture]
map = "builtin:knit"
tiles = 16
"#;

    /// Every shipped scene, written back as TOML or inside a screenshot's
    /// JSON sidecar, reads back as the same scene; a sidecar without a
    /// scene, or with a bad field, is refused by name.
    #[test]
    fn scenes_round_trip_through_toml_and_sidecars() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        for name in ["dress", "plane-ortho", "plane-persp", "plane-lights", "tablecloth"] {
            let mut s = SceneFile::load(&dir.join(format!("{name}.toml"))).unwrap();
            s.texture.clusters = Some(fiberlod::bake::ClusterMode::Fixed);
            s.base = Default::default();
            assert_eq!(SceneFile::parse(&s.to_toml()).unwrap(), s, "{name} through TOML");
            let sidecar = serde_json::json!({ "scene": s, "method": "vmf" }).to_string();
            assert_eq!(SceneFile::parse_sidecar(&sidecar).unwrap(), s, "{name} through JSON");
        }
        let e = SceneFile::parse_sidecar(r#"{"method": "vmf"}"#).unwrap_err();
        assert!(e.contains("no `scene` object"), "{e}");
        let mut v: serde_json::Value = serde_json::json!({ "scene": SceneFile::parse(GOOD).unwrap() });
        v["scene"]["texture"]["k"] = serde_json::json!(0);
        let e = SceneFile::parse_sidecar(&v.to_string()).unwrap_err();
        assert!(e.contains("texture.k = 0"), "{e}");
    }

    /// The scene files shipped in `scenes/` parse and validate.
    #[test]
    fn shipped_scenes_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
        for name in ["plane-ortho", "plane-persp", "plane-lights", "dress", "tablecloth", "shot-silk", "tartan"] {
            let s = SceneFile::load(&dir.join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.mesh().unwrap().indices.is_empty());
        }
    }

    #[test]
    fn parses_and_defaults() {
        let s = SceneFile::parse(GOOD).unwrap();
        assert_eq!(s.render.method, "vmf");
        assert_eq!(s.texture.k, 16);
        assert_eq!(s.material.preset, Preset::Demo);
        assert_eq!(s.params(), Preset::Demo.params());
        let s =
            SceneFile::parse(&format!("{GOOD}[material]\npreset = \"silk\"\nbeta_r_deg = 4.0\na_d = 0.2\n")).unwrap();
        let p = s.params();
        assert_eq!((p.beta_r, p.a_d), (4f32.to_radians(), Vec3::splat(0.2)));
        assert_eq!(p.beta_tt, Preset::Silk.params().beta_tt);
        // Taps and anisotropy compose: 2 × 2 lookups per piece.
        let s =
            SceneFile::parse(&format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\ntaps = 4\nanisotropy = 8\n"))
                .unwrap();
        assert_eq!((s.render.taps, s.render.anisotropy, s.render.ssaa), (4, 8, 1));
        let s = SceneFile::parse(&format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nssaa = 3\n")).unwrap();
        assert_eq!(s.render.ssaa, 3);
        // Frame-aware filtering is on unless the file turns it off.
        assert!(s.render.frame_aware && SceneFile::parse(GOOD).unwrap().render.frame_aware);
        let off = format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nframe_aware = false\n");
        assert!(!SceneFile::parse(&off).unwrap().render.frame_aware);
        // The swing nodes are off unless the file turns them on.
        assert!(!s.render.swing_nodes);
        let on = format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nswing_nodes = true\n");
        assert!(SceneFile::parse(&on).unwrap().render.swing_nodes);
        let bad = format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nframe_aware = 1\n");
        assert!(SceneFile::parse(&bad).unwrap_err().contains("frame_aware"));
    }

    #[test]
    fn bad_scenes_name_the_field() {
        let cases = [
            (GOOD.replace("size = 4.0", "size = -1.0"), "mesh.size"),
            (GOOD.replace("fov_deg = 40.0", "fov_deg = 400.0"), "camera.fov_deg"),
            (GOOD.replace("towards = [0.2, 0.3, -0.9]", "towards = [0.0, 0.0, 0.0]"), "light[0].towards"),
            (GOOD.replace("tiles = 16", "tiles = 0"), "texture.tiles"),
            (GOOD.replace("map = \"builtin:knit\"\n", ""), "texture.map"),
            (format!("{GOOD}[material]\nalpha_r_deg = 45.0\n"), "material.alpha_r_deg"),
            (format!("{GOOD}[material]\na_tt = [0.5, -0.1, 0.5]\n"), "material.a_tt"),
            (format!("{GOOD}[material]\nbeta_tt = 10.0\n"), "beta_tt"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nanisotropy = 17\n"), "render.anisotropy"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\ntaps = 2\n"), "render.taps"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nmsaa = 8\n"), "render.msaa"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [8, 8]\nssaa = 5\n"), "render.ssaa"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [4096, 8]\nssaa = 3\n"), "render.size 4096x8 × ssaa 3"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [0, 8]\n"), "render.size"),
            (GOOD.replace("kind = \"plane\"", "kind = \"sphere\""), "sphere"),
            (GOOD.replace("irradiance = 1.0", "irradiance = 1.0\ncolour = 3"), "colour"),
            (GOOD.replace("up = [0.0, 0.0, 1.0]", "up = [0.0, 1.0, -0.4]"), "camera.up"),
            (
                GOOD.replace("[[light]]\nkind = \"directional\"\ntowards = [0.2, 0.3, -0.9]\nirradiance = 1.0\n", ""),
                "light",
            ),
        ];
        for (text, field) in cases {
            let e = SceneFile::parse(&text).unwrap_err();
            assert!(e.contains(field), "expected '{field}' in: {e}");
            assert!(!e.contains('\n'), "one line: {e}");
        }
        let e = SceneFile::load(Path::new("/nonexistent/scene.toml")).unwrap_err();
        assert!(e.contains("/nonexistent/scene.toml"), "{e}");
    }

    /// A spot light parses, and each of its fields is checked by name:
    /// the aim point, the cone's angles and their order, and its intensity;
    /// 16 lights are allowed and 17 refused.
    #[test]
    fn spot_lights_parse_and_bad_ones_name_the_field() {
        let spot = "[[light]]\nkind = \"spot\"\nposition = [0.0, 0.0, 3.0]\ntowards = [0.0, 0.0, 0.0]\nintensity = 9.0\ninner_deg = 20.0\nouter_deg = 30.0\n";
        let with = |l: &str| GOOD.replace("[texture]", &format!("{l}[texture]"));
        let s = SceneFile::parse(&with(spot)).unwrap();
        assert_eq!(
            s.lights[1],
            Light::Spot {
                position: [0.0, 0.0, 3.0],
                towards: [0.0, 0.0, 0.0],
                intensity: 9.0,
                inner_deg: 20.0,
                outer_deg: 30.0
            }
        );
        let cases = [
            (spot.replace("towards = [0.0, 0.0, 0.0]", "towards = [0.0, 0.0, 3.0]"), "light[1].towards"),
            (spot.replace("towards = [0.0, 0.0, 0.0]", "towards = [0.0, nan, 0.0]"), "light[1].towards"),
            (spot.replace("position = [0.0, 0.0, 3.0]", "position = [0.0, 3.0]"), "expected 3 values"),
            (spot.replace("intensity = 9.0", "intensity = -1.0"), "light[1].intensity"),
            (spot.replace("outer_deg = 30.0", "outer_deg = 190.0"), "light[1].outer_deg"),
            (spot.replace("inner_deg = 20.0", "inner_deg = 30.0"), "light[1].inner_deg"),
            (spot.replace("inner_deg = 20.0", "inner_deg = -1.0"), "light[1].inner_deg"),
            (spot.replace("inner_deg = 20.0\n", ""), "inner_deg"),
        ];
        for (l, field) in cases {
            let e = SceneFile::parse(&with(&l)).unwrap_err();
            assert!(e.contains(field), "expected '{field}' in: {e}");
            assert!(!e.contains('\n'), "one line: {e}");
        }
        let sixteen = with(&spot.repeat(MAX_LIGHTS - 1));
        assert_eq!(SceneFile::parse(&sixteen).unwrap().lights.len(), MAX_LIGHTS);
        let e = SceneFile::parse(&with(&spot.repeat(MAX_LIGHTS))).unwrap_err();
        assert!(e.contains("1 to 16 [[light]]") && e.contains("found 17"), "{e}");
    }

    /// `texture.rotation_deg` turns the map (0 unless given, and then not
    /// written back), finite and within ±360, named when it is not; the
    /// plane's frames turn by it; a mesh file's UVs are tiled and turned
    /// and its skipped parts come back with the mesh.
    #[test]
    fn map_rotation_turns_the_mesh_and_is_checked() {
        let s = SceneFile::parse(GOOD).unwrap();
        assert_eq!(s.texture.rotation_deg, 0.0);
        assert!(!s.to_toml().contains("rotation_deg"));
        let turned = SceneFile::parse(&GOOD.replace("tiles = 16", "tiles = 16\nrotation_deg = 90")).unwrap();
        assert_eq!(turned.texture.rotation_deg, 90.0);
        assert_eq!(SceneFile::parse(&turned.to_toml()).unwrap(), turned);
        let v = turned.mesh().unwrap().vertices[0];
        // The plane's T was +x and B +y: a quarter turn puts T on +y.
        assert!((Vec3::from(v.tangent) - Vec3::Y).length() < 1e-5, "{:?}", v.tangent);
        for bad in ["rotation_deg = nan", "rotation_deg = inf", "rotation_deg = 400", "rotation_deg = -361"] {
            let e = SceneFile::parse(&GOOD.replace("tiles = 16", &format!("tiles = 16\n{bad}"))).unwrap_err();
            assert!(e.contains("texture.rotation_deg") && e.contains("±360"), "{bad}: {e}");
        }
        assert!(Texture::check_tiles("--tiles", -2.0).unwrap_err().contains("--tiles = -2"));
        assert!(Texture::check_rotation("--rotate", f32::NAN).unwrap_err().contains("--rotate = NaN"));

        let dir = std::env::temp_dir().join(format!("fiberlod-scene-rot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("m.obj"),
            "o cloth\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\no belt\nv 0 -1 0\nv 1 -1 0\nv 1 -2 0\nf 4 5 6\n",
        )
        .unwrap();
        let text = GOOD
            .replace("kind = \"plane\"\nsize = 4.0", "kind = \"file\"\npath = \"m.obj\"")
            .replace("tiles = 16", "tiles = 2\nrotation_deg = 90");
        let mut s = SceneFile::parse(&text).unwrap();
        s.base = dir.clone();
        let loaded = s.mesh_loaded(1).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(loaded.skipped.len(), 1);
        assert!(loaded.skipped[0].ends_with("skipped object 'belt': it has no texture coordinates (vt)"));
        // OBJ (1, 1) is our (1, 0); turned a quarter, (0, −1); tiled, (0, −2).
        let uv = glam::Vec2::from(loaded.mesh.vertices[2].uv);
        assert!((uv - glam::Vec2::new(0.0, -2.0)).length() < 1e-5, "{uv}");
    }

    /// Every value is checked: NaN and infinite numbers (TOML writes them
    /// `nan` and `inf`), coordinates beyond [`MAX_COORDINATE`], arrays of
    /// the wrong length, and a point light anywhere but at a finite point.
    /// Each of these used to render silently wrong.
    #[test]
    fn non_finite_huge_and_misshapen_values_are_refused() {
        let point_light = GOOD.replace(
            "kind = \"directional\"\ntowards = [0.2, 0.3, -0.9]\nirradiance = 1.0",
            "kind = \"point\"\nposition = [0.0, 0.0, nan]\nintensity = 1.0",
        );
        let cases = [
            (GOOD.replace("up = [0.0, 0.0, 1.0]", "up = [0.0, 0.0, nan]"), "camera.up"),
            (GOOD.replace("eye = [0.0, -5.0, 2.0]", "eye = [0.0, -5.0, inf]"), "camera.eye"),
            (GOOD.replace("eye = [0.0, -5.0, 2.0]", "eye = [1e38, -5.0, 2.0]"), "camera.eye"),
            (GOOD.replace("target = [0.0, 0.0, 0.0]", "target = [0.0, -1e38, 0.0]"), "camera.target"),
            (GOOD.replace("towards = [0.2, 0.3, -0.9]", "towards = [nan, 0.3, -0.9]"), "light[0].towards"),
            (GOOD.replace("irradiance = 1.0", "irradiance = inf"), "light[0].irradiance"),
            (GOOD.replace("fov_deg = 40.0", "fov_deg = nan"), "camera.fov_deg"),
            (GOOD.replace("size = 4.0", "size = 1e38"), "mesh.size"),
            (GOOD.replace("tiles = 16", "tiles = nan"), "texture.tiles"),
            (point_light, "light[0].position"),
            (GOOD.replace("eye = [0.0, -5.0, 2.0]", "eye = [0.0, -5.0]"), "expected 3 values, found 2"),
            (GOOD.replace("up = [0.0, 0.0, 1.0]", "up = [0.0, 0.0, 1.0, 5.0]"), "expected 3 values, found 4"),
            (format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [64, 36, 999]\n"), "expected 2 values, found 3"),
            (format!("{GOOD}[material]\na_r = [0.5, 0.5, 0.5, 0.5]\n"), "a_r"),
            (format!("{GOOD}[material]\nbeta_r_deg = nan\n"), "material.beta_r_deg"),
            (GOOD.replace("tiles = 16", "tiles = 16\nk = 0"), "texture.k"),
        ];
        for (text, field) in cases {
            let e = SceneFile::parse(&text).unwrap_err();
            assert!(e.contains(field), "expected '{field}' in: {e}");
        }
    }

    /// Seeded mutation fuzzing of the parser: 5000 edits of a valid scene
    /// (characters replaced by ones TOML and numbers are made of, deleted or
    /// repeated, lines dropped or doubled). None may panic; every scene
    /// accepted has finite matrices and builds its mesh.
    #[test]
    fn mutated_scene_files_never_panic() {
        use fiberlod::rng::SplitMix64;
        let base = format!("{GOOD}[render]\nmethod = \"vmf\"\nsize = [16, 8]\n[material]\na_r = [0.1, 0.2, 0.3]\n");
        let alphabet: Vec<char> = "0123456789.-+e[],=\"nainf \n#kxyz_".chars().collect();
        let mut rng = SplitMix64::new(0x5CE1E);
        let mut accepted = 0;
        for case in 0..5000 {
            let mut chars: Vec<char> = base.chars().collect();
            for _ in 0..1 + rng.next_u64() % 3 {
                let i = (rng.next_u64() % chars.len() as u64) as usize;
                match rng.next_u64() % 4 {
                    0 => chars[i] = alphabet[(rng.next_u64() % alphabet.len() as u64) as usize],
                    1 => {
                        chars.remove(i);
                    }
                    2 => chars.insert(i, chars[i]),
                    _ => chars.insert(i, alphabet[(rng.next_u64() % alphabet.len() as u64) as usize]),
                }
            }
            let mut lines: Vec<String> = chars.into_iter().collect::<String>().lines().map(String::from).collect();
            if rng.next_u64().is_multiple_of(4) && !lines.is_empty() {
                let i = (rng.next_u64() % lines.len() as u64) as usize;
                if rng.next_u64().is_multiple_of(2) {
                    lines.remove(i);
                } else {
                    let l = lines[i].clone();
                    lines.insert(i, l);
                }
            }
            let text = lines.join("\n");
            if let Ok(s) = SceneFile::parse(&text) {
                accepted += 1;
                let m = s.camera.view_proj(16.0 / 9.0);
                assert!(m.is_finite(), "case {case}: {text}");
                let mesh = s.mesh().unwrap();
                assert!(mesh.vertices.iter().all(|v| v.position.iter().all(|c| c.is_finite())), "case {case}");
                assert!(s.params().a_r.is_finite());
            }
        }
        assert!(accepted > 100, "{accepted} of 5000 edits accepted");
    }

    /// The shipped scenes keep the default depth range exactly; a target
    /// 1 mm from the eye (its default far plane at 0.1, the plane 6 away)
    /// gets planes that hold the whole mesh, so the image is not blank; a
    /// target 2.5 µm from it is refused (f32 cannot give its direction).
    #[test]
    fn depth_planes_hold_the_scene() {
        for text in [
            include_str!("../../../scenes/plane-ortho.toml"),
            include_str!("../../../scenes/plane-persp.toml"),
            include_str!("../../../scenes/dress.toml"),
            include_str!("../../../scenes/tablecloth.toml"),
        ] {
            let s = SceneFile::parse(text).unwrap();
            let bounds = s.mesh().unwrap().bounds();
            assert_eq!(s.camera.view_proj_bounded(1.5, Some(bounds)), s.camera.view_proj(1.5));
        }
        let mut s = SceneFile::parse(include_str!("../../../scenes/plane-persp.toml")).unwrap();
        let (eye, target, _) = s.camera.frame();
        if let Camera::Perspective { target: t, .. } = &mut s.camera {
            *t = (eye + (target - eye).normalize() * 2.5e-6).to_array();
        }
        let e = s.validate().unwrap_err();
        assert!(e.contains("at least 6.0e-5 apart"), "{e}");
        if let Camera::Perspective { target: t, .. } = &mut s.camera {
            *t = (eye + (target - eye).normalize() * 1e-3).to_array();
        }
        s.validate().unwrap();
        let mesh = s.mesh().unwrap();
        let m = s.camera.view_proj_bounded(1.5, Some(mesh.bounds()));
        let depth = |p: [f32; 3]| {
            let c = m * Vec3::from(p).extend(1.0);
            c.z / c.w
        };
        let in_front: Vec<[f32; 3]> =
            mesh.vertices.iter().map(|v| v.position).filter(|&p| (m * Vec3::from(p).extend(1.0)).w > 0.0).collect();
        assert!(!in_front.is_empty());
        for p in in_front {
            assert!((0.0..=1.0).contains(&depth(p)), "{p:?} in front of the camera lies between the planes");
        }
        let old = s.camera.view_proj(1.5);
        let c = old * Vec3::new(0.0, 0.0, 0.0).extend(1.0);
        assert!(c.z / c.w > 1.0, "the default far plane cuts the scene away");
    }
}
