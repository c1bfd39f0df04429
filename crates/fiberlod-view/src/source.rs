//! What the viewer opens: a scene file, a screenshot's JSON sidecar, a
//! tangent map or built-in pattern, a `.flbake`, or a mesh (OBJ/glTF) with
//! a map. Everything but a scene file is placed in a default scene: the
//! plane-persp scene for a map or bake, and for a mesh a camera framing
//! its bounds. Paths are made absolute, so a screenshot's sidecar
//! reopens from anywhere; the map `materials` (a glTF mesh's primitives
//! each with its own material, [`MATERIALS`]) is no path and stays as it is.

use fiberlod_scene::scene_file::{Camera, MeshSpec, SceneFile, Texture};
use fiberlod_scene::texture::MATERIALS;
use std::path::{Path, PathBuf};

/// The scene a map or bake is shown in (scenes/plane-persp.toml).
const PLANE_SCENE: &str = include_str!("../../../scenes/plane-persp.toml");

/// The map a mesh opened on its own is shown with.
pub const DEFAULT_MAP: &str = "builtin:knit";

/// What was opened.
#[derive(Clone, Debug)]
pub struct Source {
    /// The scene, paths in it absolute (`base` is the scene file's folder).
    pub scene: SceneFile,
    /// The file named for errors about the scene's texture and mesh.
    pub path: PathBuf,
    /// A line for the window's title and the panel.
    pub label: String,
}

/// The kinds of file the viewer opens, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Scene,
    Sidecar,
    Map,
    Bake,
    Mesh,
}

impl Kind {
    /// The kind of `path` by its extension, or an error naming the ones
    /// the viewer opens.
    pub fn of(path: &str) -> Result<Kind, String> {
        if path.starts_with("builtin:") {
            return Ok(Kind::Map);
        }
        let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        Ok(match ext.as_str() {
            "toml" => Kind::Scene,
            "json" => Kind::Sidecar,
            "png" | "exr" => Kind::Map,
            "flbake" => Kind::Bake,
            "obj" | "gltf" | "glb" => Kind::Mesh,
            _ => {
                return Err(format!(
                    "{path}: cannot open a '.{ext}' file: give a scene (.toml), a screenshot's sidecar (.json), a \
                     tangent map (.png, .exr or builtin:knit|plain|twill|satin), a bake (.flbake) or a mesh (.obj, \
                     .gltf, .glb)"
                ))
            }
        })
    }
}

/// `path` made absolute; a built-in pattern, and [`MATERIALS`], as they are.
fn absolute(path: &str) -> Result<String, String> {
    if path.starts_with("builtin:") || path == MATERIALS {
        return Ok(path.to_string());
    }
    let p = Path::new(path);
    if !p.exists() {
        return Err(format!("{path}: no such file"));
    }
    Ok(std::fs::canonicalize(p).map_err(|e| format!("{path}: {e}"))?.to_string_lossy().into_owned())
}

/// Opens `path`; `map` is the tangent map for a mesh ([`DEFAULT_MAP`]
/// unless given), refused with anything else; `materials` (only for a
/// `.gltf` or `.glb`) draws each primitive with its own material's
/// `KHR_materials_anisotropy` and base colour.
pub fn open(path: &str, map: Option<&str>) -> Result<Source, String> {
    let kind = Kind::of(path)?;
    if let Some(m) = map.filter(|_| kind != Kind::Mesh) {
        return Err(format!("--map {m}: only a mesh (.obj, .gltf, .glb) takes a map; {path} has its own"));
    }
    let ext = Path::new(path).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if map == Some(MATERIALS) && !matches!(ext.as_str(), "gltf" | "glb") {
        return Err(format!(
            "--map {MATERIALS}: reads a glTF file's materials (KHR_materials_anisotropy), and {path} is not .gltf or .glb"
        ));
    }
    let mut scene = match kind {
        Kind::Scene | Kind::Sidecar => SceneFile::load(Path::new(path))?,
        _ => SceneFile::parse(PLANE_SCENE).expect("the plane scene parses"),
    };
    match kind {
        Kind::Scene | Kind::Sidecar => make_paths_absolute(&mut scene)?,
        Kind::Map => {
            scene.texture.map = Some(absolute(path)?);
            scene.texture.bake = None;
        }
        Kind::Bake => {
            scene.texture.map = None;
            scene.texture.bake = Some(absolute(path)?);
        }
        Kind::Mesh => {
            scene.mesh = MeshSpec::File { path: absolute(path)? };
            scene.texture.map = Some(absolute(map.unwrap_or(DEFAULT_MAP))?);
            scene.texture.bake = None;
            frame_the_mesh(&mut scene).map_err(|e| format!("{path}: {e}"))?;
        }
    }
    let name = Path::new(path).file_name().map_or(path.to_string(), |n| n.to_string_lossy().into_owned());
    let label = match kind {
        Kind::Scene | Kind::Sidecar => name,
        Kind::Map | Kind::Bake => format!("{name} on the plane-persp scene"),
        Kind::Mesh => format!("{name} with {}", map.unwrap_or(DEFAULT_MAP)),
    };
    Ok(Source { scene, path: PathBuf::from(path), label })
}

impl Source {
    /// The source with its map tiled `tiles` times and turned by `rotate`
    /// degrees where given (`--tiles`, `--rotate`), replacing the scene's
    /// `texture.tiles` and `texture.rotation_deg`; a bad value is refused
    /// naming the flag.
    pub fn with_map(mut self, tiles: Option<f32>, rotate: Option<f32>) -> Result<Source, String> {
        if let Some(t) = tiles {
            self.scene.texture.tiles = Texture::check_tiles("--tiles", t)?;
        }
        if let Some(d) = rotate {
            self.scene.texture.rotation_deg = Texture::check_rotation("--rotate", d)?;
        }
        Ok(self)
    }
}

/// The scene's mesh and texture paths, resolved against its folder and
/// made absolute (`texture.map = "materials"` is no path: kept); `base`
/// is then irrelevant but kept.
fn make_paths_absolute(scene: &mut SceneFile) -> Result<(), String> {
    let resolve = |scene: &SceneFile, p: &str| absolute(&scene.resolve(p).to_string_lossy());
    if let MeshSpec::File { path } = &scene.mesh {
        scene.mesh = MeshSpec::File { path: resolve(scene, path)? };
    }
    if let Some(m) = scene.texture.map.clone().filter(|m| m != MATERIALS) {
        scene.texture.map = Some(resolve(scene, &m)?);
    }
    if let Some(b) = scene.texture.bake.clone() {
        scene.texture.bake = Some(resolve(scene, &b)?);
    }
    Ok(())
}

/// A perspective camera at 2.5 bounding radii from the mesh's centre,
/// above and in front (+y up, as glTF and most OBJ exporters have it).
fn frame_the_mesh(scene: &mut SceneFile) -> Result<(), String> {
    // The parts skipped are named when the viewer loads the mesh to draw it.
    let mesh = scene.mesh_loaded(1)?.mesh;
    if mesh.vertices.is_empty() {
        return Err("the mesh has no vertices".into());
    }
    let (lo, hi) =
        mesh.vertices.iter().fold((glam::Vec3::splat(f32::MAX), glam::Vec3::splat(f32::MIN)), |(a, b), v| {
            let p = glam::Vec3::from(v.position);
            (a.min(p), b.max(p))
        });
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let eye = centre + glam::Vec3::new(0.0, 0.5, 1.0).normalize() * 2.5 * radius;
    scene.camera =
        Camera::Perspective { eye: eye.to_array(), target: centre.to_array(), up: [0.0, 1.0, 0.0], fov_deg: 45.0 };
    // A light over the viewer's shoulder.
    if let Some(fiberlod_scene::scene_file::Light::Directional { towards, .. }) = scene.lights.first_mut() {
        *towards = glam::Vec3::new(0.3, 0.8, 0.5).normalize().to_array();
    }
    // The texture tiles as the mesh's own UVs say.
    scene.texture.tiles = 1.0;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo(p: &str) -> String {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p).to_string_lossy().into_owned()
    }

    /// Each kind of file opens into a scene whose paths are absolute.
    #[test]
    fn each_kind_opens() {
        let s = open(&repo("scenes/dress.toml"), None).unwrap();
        assert_eq!(s.scene.texture.map.as_deref(), Some("builtin:knit"));
        let s = open("builtin:twill", None).unwrap();
        assert_eq!(s.scene.texture.map.as_deref(), Some("builtin:twill"));
        assert!(matches!(s.scene.mesh, MeshSpec::Plane { .. }));
        let dir = std::env::temp_dir().join(format!("fiberlod-view-source-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let obj = dir.join("quad.obj");
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n").unwrap();
        let s = open(&obj.to_string_lossy(), Some("builtin:plain")).unwrap();
        match &s.scene.mesh {
            MeshSpec::File { path } => assert!(Path::new(path).is_absolute()),
            m => panic!("{m:?}"),
        }
        let (eye, target, _) = s.scene.camera.frame();
        assert!((target - glam::Vec3::new(0.5, 0.5, 0.0)).length() < 1e-5 && eye.z > 0.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `--map materials` on a glTF mesh, and `texture.map = "materials"`
    /// in a scene file, stay the literal `materials` (no file of that
    /// name is looked for), while the mesh's path is made absolute; on a
    /// mesh that is not glTF it is refused naming the mesh.
    #[test]
    fn materials_is_no_path() {
        let dir = std::env::temp_dir().join(format!("fiberlod-view-materials-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("quad.gltf");
        // A quad (two triangles, UVs) in an embedded buffer.
        let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mut bin = f(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
        bin.extend(f(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]));
        std::fs::write(dir.join("quad.bin"), &bin).unwrap();
        std::fs::write(
            &gltf,
            r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1}}]}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32}],
"buffers":[{"uri":"quad.bin","byteLength":80}]}"#,
        )
        .unwrap();
        let s = open(&gltf.to_string_lossy(), Some(MATERIALS)).unwrap();
        assert_eq!(s.scene.texture.map.as_deref(), Some(MATERIALS));
        assert!(matches!(&s.scene.mesh, MeshSpec::File { path } if Path::new(path).is_absolute()));
        assert!(s.label.ends_with("with materials"), "{}", s.label);
        let toml = dir.join("quad.toml");
        // The plane scene, on the glTF with its materials.
        let scene = PLANE_SCENE
            .replace("kind = \"plane\"\nsize = 40.0", "kind = \"file\"\npath = \"quad.gltf\"")
            .replace("map = \"builtin:knit\"", "map = \"materials\"");
        assert!(scene.contains("quad.gltf") && scene.contains("\"materials\""));
        std::fs::write(&toml, scene).unwrap();
        let s = open(&toml.to_string_lossy(), None).unwrap();
        assert_eq!(s.scene.texture.map.as_deref(), Some(MATERIALS));
        assert!(matches!(&s.scene.mesh, MeshSpec::File { path } if Path::new(path).is_absolute()));
        let obj = dir.join("quad.obj");
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n").unwrap();
        let e = open(&obj.to_string_lossy(), Some(MATERIALS)).unwrap_err();
        assert!(e.contains("--map materials") && e.contains("quad.obj") && e.contains(".glb"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Bad input is refused with the file and what would do.
    #[test]
    fn bad_input_says_what_is_wrong() {
        let e = open("cloth.xyz", None).unwrap_err();
        assert!(e.contains("cloth.xyz") && e.contains(".flbake"), "{e}");
        let e = open("missing.png", None).unwrap_err();
        assert!(e.contains("missing.png: no such file"), "{e}");
        let e = open(&repo("scenes/dress.toml"), Some("builtin:knit")).unwrap_err();
        assert!(e.contains("only a mesh"), "{e}");
        let e = open("builtin:knit", None).map(|_| ()).and_then(|_| open(&repo("scenes/none.toml"), None).map(|_| ()));
        assert!(e.unwrap_err().contains("none.toml"));
    }
}
