//! fiberlod's interactive viewer (`fiberlod view`): a scene, map, bake or
//! mesh drawn live in a window with any method, a split view against a
//! second method or the progressive reference, overlays, a panel of the
//! material and render settings, screenshots that `fiberlod render`
//! reproduces, and scripted runs for tests.
//!
//! The pipeline: [`source`] opens what was given as a scene, [`orbit`]
//! moves its camera, [`viewer`] draws it on the GPU (the passes are
//! `fiberlod_wgpu`'s: the mesh pass, the progressive reference and the
//! composite), [`shot`] writes screenshots, [`input`] maps keys and
//! scripts, and [`app`] is the window with its egui panel.

pub mod app;
pub mod input;
pub mod orbit;
pub mod panel;
pub mod shot;
pub mod source;
pub mod viewer;

pub use app::{run, Options};
