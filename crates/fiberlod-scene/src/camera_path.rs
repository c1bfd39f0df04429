//! Camera paths for moving images (`fiberlod video`): a dolly out to eight
//! times the scene's distance and back, and a full orbit around its target.
//!
//! A path is a pure function of the time `t ∈ [0, 1)`; both paths are loops
//! (`t = 1` is the scene's own camera again), so that frame `i` of `n` is
//! `t = i / n` and the last frame steps to the first as any other does.

use crate::scene_file::{Camera, MeshSpec, SceneFile};
use glam::{Quat, Vec3};

/// The farthest distance factor of the dolly.
pub const DOLLY_MAX: f32 = 8.0;

/// A camera path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPath {
    /// The distance factor goes from 1 to [`DOLLY_MAX`] and back,
    /// geometrically (`8^(1 − |1 − 2t|)`), so that the LoD changes by the
    /// same amount every frame.
    Dolly,
    /// The eye turns once around the target, about the camera's up.
    Orbit,
}

impl CameraPath {
    /// Every path, by its CLI name.
    pub const ALL: [CameraPath; 2] = [CameraPath::Dolly, CameraPath::Orbit];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            CameraPath::Dolly => "dolly",
            CameraPath::Orbit => "orbit",
        }
    }

    /// The times of `frames` frames: `i / frames`.
    pub fn times(frames: u32) -> Vec<f32> {
        (0..frames).map(|i| i as f32 / frames as f32).collect()
    }

    /// The dolly's distance factor at `t` (1 for the orbit).
    pub fn distance(self, t: f32) -> f32 {
        match self {
            CameraPath::Dolly => DOLLY_MAX.powf(1.0 - (1.0 - 2.0 * t.rem_euclid(1.0)).abs()),
            CameraPath::Orbit => 1.0,
        }
    }

    /// `base` seen at time `t` of the path: [`at_distance`] by
    /// [`CameraPath::distance`] for the dolly; for the orbit, the eye
    /// rotated by `2πt` about the camera's up through the target.
    pub fn scene_at(self, base: &SceneFile, t: f32) -> SceneFile {
        match self {
            CameraPath::Dolly => at_distance(base, self.distance(t)),
            CameraPath::Orbit => {
                let mut s = base.clone();
                let turn = Quat::from_axis_angle(base.camera.frame().2.normalize(), std::f32::consts::TAU * t);
                match &mut s.camera {
                    Camera::Perspective { eye, target, .. } | Camera::Orthographic { eye, target, .. } => {
                        let (e, c) = (Vec3::from(*eye), Vec3::from(*target));
                        *eye = (c + turn * (e - c)).to_array();
                    }
                }
                s
            }
        }
    }
}

impl std::str::FromStr for CameraPath {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        CameraPath::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown camera path '{s}' (expected dolly or orbit)"))
    }
}

impl std::fmt::Display for CameraPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `base` seen from `factor` times its camera's distance to the target:
/// a perspective camera's eye moves along its line of sight, an
/// orthographic camera's view height grows by `factor`. A plane scales its
/// tiling by `factor` instead, which on an unbounded plane is the same
/// image as moving the camera (the world scaled about the eye) and keeps
/// the finite plane filling the view (the evaluation's distances do the
/// same, docs/EVALUATION.md).
pub fn at_distance(base: &SceneFile, factor: f32) -> SceneFile {
    let mut s = base.clone();
    if matches!(s.mesh, MeshSpec::Plane { .. }) {
        s.texture.tiles *= factor;
        return s;
    }
    match &mut s.camera {
        Camera::Perspective { eye, target, .. } => {
            let (e, t) = (Vec3::from(*eye), Vec3::from(*target));
            *eye = (t + (e - t) * factor).to_array();
        }
        Camera::Orthographic { height, .. } => *height *= factor,
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(name: &str) -> SceneFile {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name);
        SceneFile::load(&path).unwrap()
    }

    /// The dolly starts at the scene's distance, reaches ×8 halfway and
    /// comes back, by the same factor every frame.
    #[test]
    fn the_dolly_goes_out_eightfold_and_back_geometrically() {
        let p = CameraPath::Dolly;
        assert_eq!(p.distance(0.0), 1.0);
        assert!((p.distance(0.5) - 8.0).abs() < 1e-5);
        assert!((p.distance(0.25) - 8f32.sqrt()).abs() < 1e-5);
        let ts = CameraPath::times(16);
        let steps: Vec<f32> = ts.windows(2).map(|w| (p.distance(w[1]) / p.distance(w[0])).ln().abs()).collect();
        for s in &steps {
            assert!((s - steps[0]).abs() < 1e-5, "{steps:?}");
        }
        // The loop closes: the last frame is one step from the first.
        assert!((p.distance(ts[15]).ln() - steps[0]).abs() < 1e-5);
    }

    /// The dress's eye moves along its line of sight; the plane keeps its
    /// camera and scales its tiling.
    #[test]
    fn the_dolly_moves_the_eye_or_scales_the_plane() {
        let dress = scene("dress.toml");
        let far = CameraPath::Dolly.scene_at(&dress, 0.5);
        let (e0, t0, _) = dress.camera.frame();
        let (e1, t1, _) = far.camera.frame();
        assert_eq!(t0, t1);
        assert!(((e1 - t1).length() / (e0 - t0).length() - 8.0).abs() < 1e-4);
        assert!((e1 - t1).normalize().dot((e0 - t0).normalize()) > 0.99999);
        let plane = scene("plane-persp.toml");
        let far = CameraPath::Dolly.scene_at(&plane, 0.5);
        assert_eq!(far.camera, plane.camera);
        assert!((far.texture.tiles / plane.texture.tiles - 8.0).abs() < 1e-4);
    }

    /// The orbit keeps the eye's distance to the target and its height
    /// along up, turns a quarter at t = 1/4, and closes the loop.
    #[test]
    fn the_orbit_turns_once_around_the_target() {
        let dress = scene("dress.toml");
        let (e0, t0, up) = dress.camera.frame();
        let up = up.normalize();
        for t in [0.25f32, 0.5, 0.9] {
            let (e, c, _) = CameraPath::Orbit.scene_at(&dress, t).camera.frame();
            assert_eq!(c, t0);
            assert!(((e - c).length() - (e0 - t0).length()).abs() < 1e-5);
            assert!(((e - c).dot(up) - (e0 - t0).dot(up)).abs() < 1e-5);
            let flat = |v: Vec3| (v - up * v.dot(up)).normalize();
            let angle = flat(e0 - t0).dot(flat(e - c)).clamp(-1.0, 1.0).acos();
            let want = std::f32::consts::TAU * t.min(1.0 - t);
            assert!((angle - want).abs() < 1e-3, "t {t}: {angle} vs {want}");
        }
        let (e, _, _) = CameraPath::Orbit.scene_at(&dress, 1.0).camera.frame();
        assert!((e - e0).length() < 1e-5);
    }

    #[test]
    fn paths_parse_by_name() {
        assert_eq!("orbit".parse::<CameraPath>(), Ok(CameraPath::Orbit));
        assert!("spiral".parse::<CameraPath>().unwrap_err().contains("dolly or orbit"));
    }
}
