//! Where a scene's statistics come from: a tangent map (a file or a
//! built-in pattern), baked for each method on load, or a `.flbake` file,
//! which every method shades as baked.

use crate::scene_file::{MeshSpec, SceneFile, Texture};
use fiberlod::bake::file as bakefile;
use fiberlod::texture::load_source;
use fiberlod::{Bake, Method, TangentMap};
use std::borrow::Cow;
use std::path::Path;

/// Loads `builtin:<pattern>` or a .png/.exr file
/// ([`fiberlod::texture::load_source`]), warning on stderr about tangents
/// that were renormalised by more than quantisation explains.
pub fn load_map(source: &str) -> Result<TangentMap, String> {
    let (map, warning) = load_source(source).map_err(|e| e.to_string())?;
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    Ok(map)
}

/// `texture.map`'s value that takes each glTF primitive's tangent map
/// and colour from its own material ([`SceneTexture::Materials`]).
pub const MATERIALS: &str = "materials";

/// The side of a material's map when its `KHR_materials_anisotropy` has no
/// texture (one direction everywhere; the base colour texture is sampled
/// at this many texels a side).
pub const MATERIAL_RESOLUTION: u32 = 256;

/// A scene's texture: its tangent map, its bake file, or its mesh's
/// materials.
pub enum SceneTexture {
    /// `texture.map`: baked per method by [`SceneTexture::bake_for`].
    Map(TangentMap),
    /// `texture.bake`: shaded as baked by every method.
    Bake(Box<Bake>),
    /// `texture.map = "materials"`: each glTF material with
    /// `KHR_materials_anisotropy`, by material index, its direction as the
    /// tangent map and its base colour as the yarn colour
    /// ([`crate::gltf_material`]); each primitive draws with its
    /// material's ([`SceneTexture::part_bakes`]).
    Materials(Vec<MaterialTexture>),
}

/// One glTF material's map ([`SceneTexture::Materials`]).
pub struct MaterialTexture {
    /// The material's index in the file.
    pub index: usize,
    /// It, named, e.g. `material 1 'Velvet'`.
    pub label: String,
    /// Its direction and base colour.
    pub map: TangentMap,
}

/// Which bake each drawn part of a mesh shades with
/// ([`SceneTexture::part_bakes`]).
pub struct PartBakes<'a> {
    /// One bake per material used, in the order first met.
    pub bakes: Vec<Cow<'a, Bake>>,
    /// What each of `bakes` is of: its material (`material 1 'Velvet'`),
    /// or `texture.map` / `texture.bake`.
    pub labels: Vec<String>,
    /// The drawn parts: their indices and their bake's place in `bakes`.
    pub parts: Vec<(std::ops::Range<u32>, usize)>,
    /// The parts not drawn, each with why (`warning:` lines).
    pub skipped: Vec<String>,
}

impl SceneTexture {
    /// Loads `scene.texture`; errors name the scene file and the field.
    pub fn load(scene_path: &Path, scene: &SceneFile) -> Result<SceneTexture, String> {
        let at = |field: &str, e: String| format!("{}: {field}: {e}", scene_path.display());
        match (&scene.texture.map, &scene.texture.bake) {
            (_, Some(b)) => {
                let path = scene.resolve(b);
                let bake = bakefile::load(&path).map_err(|e| at("texture.bake", e.to_string()))?;
                Ok(SceneTexture::Bake(Box::new(bake)))
            }
            (Some(m), None) if m == MATERIALS => {
                let MeshSpec::File { path } = &scene.mesh else {
                    return Err(at(
                        "texture.map",
                        format!("'{MATERIALS}' reads a glTF mesh file's materials, and the mesh is procedural"),
                    ));
                };
                let path = scene.base.join(path);
                if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb")) {
                    return Err(at(
                        "texture.map",
                        format!(
                            "'{MATERIALS}' reads a glTF mesh file's materials, and {} is not .gltf or .glb",
                            path.display()
                        ),
                    ));
                }
                let read = crate::gltf_material::anisotropic_materials(&path, MATERIAL_RESOLUTION)
                    .map_err(|e| at("texture.map", e))?;
                let mut out = Vec::with_capacity(read.len());
                for (index, m) in read {
                    let map = m
                        .map
                        .with_colour(m.colour.to_linear())
                        .map_err(|e| at("texture.map", format!("{}: {}: {e}", path.display(), m.material)))?;
                    out.push(MaterialTexture { index, label: m.material, map });
                }
                Ok(SceneTexture::Materials(out))
            }
            (Some(m), None) => {
                let source = scene.resolve(m);
                let source = source.to_string_lossy();
                let map = load_map(&source).map_err(|e| at("texture.map", e))?;
                map.require_pow2_square(Path::new(source.as_ref())).map_err(|e| at("texture.map", e.to_string()))?;
                Ok(SceneTexture::Map(map))
            }
            (None, None) => Err(at("texture", "give texture.map or texture.bake".into())),
        }
    }

    /// The bake `method` shades: the map baked with the method's options
    /// ([`Method::bake_options`]) at K = `texture.k`, clustered as
    /// `texture.clusters` says where it says, or the file's bake (borrowed,
    /// not copied).
    /// One map's bake only: a scene whose `texture.map` is `materials`
    /// has one per material, which only [`SceneTexture::part_bakes`] gives.
    pub fn bake_for(&self, method: Method, texture: &Texture) -> Result<Cow<'_, Bake>, String> {
        match self {
            SceneTexture::Bake(b) => Ok(Cow::Borrowed(b)),
            SceneTexture::Map(map) => bake_map(map, method, texture).map_err(|e| format!("texture: {e}")),
            SceneTexture::Materials(m) => Err(format!(
                "texture.map = '{MATERIALS}' gives one map per material ({}); this command shades one map: give texture.map a map (`fiberlod pattern --gltf FILE --material N` writes a material's)",
                m.len()
            )),
        }
    }

    /// The bake each of `parts` (the mesh's, [`crate::mesh_io::Loaded::parts`])
    /// shades with for `method`: [`SceneTexture::bake_for`]'s for every part,
    /// or with [`SceneTexture::Materials`] its material's, each material
    /// baked once. A part whose material has no `KHR_materials_anisotropy`
    /// (or that has no material) is not cloth to fiberlod: it is skipped
    /// and named; a mesh none of whose parts has one is refused.
    pub fn part_bakes(
        &self,
        method: Method,
        texture: &Texture,
        parts: &[crate::mesh_io::MeshPart],
    ) -> Result<PartBakes<'_>, String> {
        let SceneTexture::Materials(materials) = self else {
            let bake = self.bake_for(method, texture)?;
            let label = if matches!(self, SceneTexture::Bake(_)) { "texture.bake" } else { "texture.map" };
            return Ok(PartBakes {
                bakes: vec![bake],
                labels: vec![label.into()],
                parts: parts.iter().map(|p| (p.indices.clone(), 0)).collect(),
                skipped: Vec::new(),
            });
        };
        let mut out = PartBakes { bakes: Vec::new(), labels: Vec::new(), parts: Vec::new(), skipped: Vec::new() };
        let mut baked: Vec<(usize, usize)> = Vec::new();
        for p in parts {
            let Some(m) = p.material.and_then(|i| materials.iter().find(|m| m.index == i)) else {
                let why = match p.material {
                    Some(_) => format!("its {} has no {}", p.material_label, crate::gltf_material::ANISOTROPY),
                    None => "it has no material".into(),
                };
                out.skipped.push(format!("skipped {}: {why}, so no fibre direction", p.label));
                continue;
            };
            let slot = match baked.iter().find(|(i, _)| *i == m.index) {
                Some(&(_, slot)) => slot,
                None => {
                    let b = bake_map(&m.map, method, texture).map_err(|e| format!("texture: {}: {e}", m.label))?;
                    out.bakes.push(b);
                    out.labels.push(m.label.clone());
                    baked.push((m.index, out.bakes.len() - 1));
                    out.bakes.len() - 1
                }
            };
            out.parts.push((p.indices.clone(), slot));
        }
        if out.parts.is_empty() {
            return Err(format!(
                "texture.map = '{MATERIALS}': no drawn primitive's material has {} ({})",
                crate::gltf_material::ANISOTROPY,
                out.skipped.join("; ")
            ));
        }
        Ok(out)
    }
}

/// `map` baked with `method`'s options at K = `texture.k`, clustered as
/// `texture.clusters` says where it says.
fn bake_map<'a>(map: &TangentMap, method: Method, texture: &Texture) -> fiberlod::Result<Cow<'a, Bake>> {
    let mut options = method.bake_options(texture.k, 1);
    if let Some(mode) = texture.clusters {
        options.mode = mode;
    }
    Bake::new(map, options).map(Cow::Owned)
}
