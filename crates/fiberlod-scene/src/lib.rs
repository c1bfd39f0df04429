//! fiberlod's scenes, with no GPU dependency: TOML scene files (mesh,
//! camera, lights, material, texture, render settings), the procedural
//! meshes of the evaluation (a plane, a flared skirt, a draped tablecloth),
//! OBJ / glTF 2.0 import with MikkTSpace tangents, a glTF material's
//! anisotropy as a tangent map, and camera paths for moving images.

pub mod camera_path;
pub mod gltf_material;
pub mod mesh;
pub mod mesh_io;
pub mod scene_file;
pub mod texture;

pub use mesh::{Mesh, Vertex};
pub use scene_file::SceneFile;
