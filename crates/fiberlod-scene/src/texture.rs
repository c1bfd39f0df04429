//! Where a scene's statistics come from: a tangent map (a file or a
//! built-in pattern), baked for each method on load, or a `.flbake` file,
//! which every method shades as baked.

use crate::scene_file::{SceneFile, Texture};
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

/// A scene's texture: its tangent map, or its bake file.
pub enum SceneTexture {
    /// `texture.map`: baked per method by [`SceneTexture::bake_for`].
    Map(TangentMap),
    /// `texture.bake`: shaded as baked by every method.
    Bake(Box<Bake>),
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
    pub fn bake_for(&self, method: Method, texture: &Texture) -> Result<Cow<'_, Bake>, String> {
        match self {
            SceneTexture::Bake(b) => Ok(Cow::Borrowed(b)),
            SceneTexture::Map(map) => {
                let mut options = method.bake_options(texture.k, 1);
                if let Some(mode) = texture.clusters {
                    options.mode = mode;
                }
                Bake::new(map, options).map(Cow::Owned).map_err(|e| format!("texture: {e}"))
            }
        }
    }
}
