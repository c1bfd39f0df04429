//! The viewer's camera: an orbit about a target, from a scene file's
//! camera, moved by the mouse and the keyboard. Motion from held keys is
//! a rate times the frame's duration, so it is the same at any frame rate.

use fiberlod_scene::scene_file::{Camera, MAX_COORDINATE};
use glam::Vec3;

/// The steepest elevation the orbit reaches, short of the pole where the
/// view direction would meet the up axis.
const MAX_PITCH: f32 = 89.0 * std::f32::consts::PI / 180.0;

/// Held keys turn the view at this many radians per second.
pub const KEY_TURN_RATE: f32 = std::f32::consts::FRAC_PI_2;
/// Held keys zoom by this factor per second.
pub const KEY_ZOOM_RATE: f32 = 2.0;
/// A mouse drag across the view's height turns the view by this angle.
pub const DRAG_TURN: f32 = std::f32::consts::PI;
/// One wheel step zooms by this factor.
pub const WHEEL_ZOOM: f32 = 1.1;

/// An orbit: the eye at `distance` from `target`, at `yaw` about `up`
/// and `pitch` above the plane through the target perpendicular to `up`,
/// both measured from the scene camera's own direction (yaw 0). An
/// orthographic camera keeps its view height as `distance` changes by
/// the same factor, so zooming works alike for both.
#[derive(Clone, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
    /// The up axis and the horizontal direction of yaw 0 (unit, orthogonal).
    up: Vec3,
    front: Vec3,
    /// The scene camera, for its kind, field of view or height.
    base: Camera,
    base_distance: f32,
}

impl Orbit {
    /// The orbit through `camera`'s eye, target and up.
    pub fn of(camera: &Camera) -> Orbit {
        let (eye, target, up) = camera.frame();
        let up = up.normalize();
        let d = eye - target;
        let distance = d.length();
        let dir = d / distance;
        let horizontal = dir - up * dir.dot(up);
        // A view along the up axis has no horizontal part; any perpendicular will do.
        let front = if horizontal.length() > 1e-6 { horizontal.normalize() } else { up.any_orthonormal_vector() };
        let pitch = dir.dot(up).clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
        Orbit { target, distance, yaw: 0.0, pitch, up, front, base: camera.clone(), base_distance: distance }
    }

    /// The eye's direction from the target.
    pub fn direction(&self) -> Vec3 {
        let side = self.up.cross(self.front);
        let h = self.front * self.yaw.cos() + side * self.yaw.sin();
        h * self.pitch.cos() + self.up * self.pitch.sin()
    }

    pub fn eye(&self) -> Vec3 {
        self.target + self.direction() * self.distance
    }

    /// The view's right and up directions on the screen.
    fn screen_axes(&self) -> (Vec3, Vec3) {
        let forward = -self.direction();
        let right = forward.cross(self.up).normalize();
        (right, right.cross(forward))
    }

    /// Turns the view by `yaw` about the up axis and `pitch` in elevation
    /// (radians), the elevation held short of the poles.
    pub fn turn(&mut self, yaw: f32, pitch: f32) {
        self.yaw = (self.yaw + yaw).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + pitch).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target (and the eye with it) by `dx`, `dy` view heights
    /// across the screen: a drag across the whole view moves the scene
    /// with the cursor at the target's depth.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let (right, up) = self.screen_axes();
        let height = self.view_height();
        let t = self.target + (right * -dx + up * dy) * height;
        if t.is_finite() && t.abs().max_element() <= MAX_COORDINATE {
            self.target = t;
        }
    }

    /// The view's height at the target's depth, in scene units.
    fn view_height(&self) -> f32 {
        match self.base {
            Camera::Perspective { fov_deg, .. } => 2.0 * self.distance * (fov_deg.to_radians() * 0.5).tan(),
            Camera::Orthographic { height, .. } => height * self.distance / self.base_distance,
        }
    }

    /// Moves the eye `factor` times as far from the target (below 1:
    /// closer), kept within a millionth and a million times the scene's
    /// own distance.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            let lo = self.base_distance * 1e-6;
            let hi = (self.base_distance * 1e6).min(MAX_COORDINATE);
            self.distance = (self.distance * factor).clamp(lo, hi);
        }
    }

    /// The orbit through `camera` (a camera path's), keeping the scene
    /// camera that [`Orbit::reset`] returns to.
    pub fn place(&mut self, camera: &Camera) {
        let (base, base_distance) = (self.base.clone(), self.base_distance);
        *self = Orbit { base, base_distance, ..Orbit::of(camera) };
    }

    /// The direction towards the camera, and the screen's right and up
    /// directions, in the world (the panel's light sphere is drawn in them).
    pub fn view_axes(&self) -> (Vec3, Vec3, Vec3) {
        let (right, up) = self.screen_axes();
        (self.direction(), right, up)
    }

    /// Back to the scene file's camera.
    pub fn reset(&mut self) {
        *self = Orbit::of(&self.base);
    }

    /// The motion of held keys over `dt` seconds: `turn` (yaw, pitch) and
    /// `zoom` (positive: closer) in units of the rates above.
    pub fn hold(&mut self, turn: (f32, f32), zoom: f32, dt: f32) {
        self.turn(turn.0 * KEY_TURN_RATE * dt, turn.1 * KEY_TURN_RATE * dt);
        self.zoom(KEY_ZOOM_RATE.powf(-zoom * dt));
    }

    /// The scene camera at this orbit: its kind and lens, this eye,
    /// target and up.
    pub fn camera(&self) -> Camera {
        let (eye, target, up) = (self.eye().to_array(), self.target.to_array(), self.up.to_array());
        match self.base {
            Camera::Perspective { fov_deg, .. } => Camera::Perspective { eye, target, up, fov_deg },
            Camera::Orthographic { height, .. } => {
                Camera::Orthographic { eye, target, up, height: height * self.distance / self.base_distance }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn persp() -> Camera {
        Camera::Perspective { eye: [0.0, -6.0, 1.5], target: [0.0, 6.0, 0.0], up: [0.0, 0.0, 1.0], fov_deg: 50.0 }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4 * (1.0 + b.length())
    }

    /// At rest the orbit gives back the scene's own camera.
    #[test]
    fn the_orbit_starts_at_the_scene_camera() {
        for cam in
            [persp(), Camera::Orthographic { eye: [0.0, 0.0, 5.0], target: [0.0; 3], up: [0.0, 1.0, 0.0], height: 2.0 }]
        {
            let o = Orbit::of(&cam);
            let (eye, target, _) = cam.frame();
            assert!(close(o.eye(), eye), "{:?} vs {eye:?}", o.eye());
            assert!(close(o.target, target));
            let (e2, t2, _) = o.camera().frame();
            assert!(close(e2, eye) && close(t2, target));
        }
    }

    /// A full turn comes back; the target and the distance never move
    /// while turning; the elevation stops short of the pole; reset undoes
    /// everything.
    #[test]
    fn turning_keeps_the_target_and_the_distance() {
        let mut o = Orbit::of(&persp());
        let start = o.eye();
        for _ in 0..8 {
            o.turn(std::f32::consts::TAU / 8.0, 0.0);
            assert!(((o.eye() - o.target).length() - o.distance).abs() < 1e-4);
        }
        assert!(close(o.eye(), start));
        o.turn(0.0, 10.0);
        assert!(o.pitch <= MAX_PITCH && o.direction().dot(Vec3::Z) < 1.0 - 1e-5);
        o.pan(0.3, -0.2);
        o.zoom(3.0);
        o.reset();
        assert!(close(o.eye(), start));
    }

    /// A drag across the whole view's height moves the target by the
    /// view's height at its depth, sideways on the screen.
    #[test]
    fn panning_follows_the_cursor() {
        let mut o = Orbit::of(&persp());
        let before = o.target;
        let h = o.view_height();
        o.pan(1.0, 0.0);
        let moved = o.target - before;
        assert!((moved.length() - h).abs() < 1e-3 * h, "{} vs {h}", moved.length());
        assert!(moved.dot(o.direction()).abs() < 1e-4, "the pan stays in the screen's plane");
    }

    /// Held keys move the camera by rate × time: one 1 s step and a hundred
    /// 10 ms steps end at the same place.
    #[test]
    fn key_motion_does_not_depend_on_the_frame_rate() {
        let (mut a, mut b) = (Orbit::of(&persp()), Orbit::of(&persp()));
        a.hold((1.0, 0.5), 1.0, 1.0);
        for _ in 0..100 {
            b.hold((1.0, 0.5), 1.0, 0.01);
        }
        assert!(close(a.eye(), b.eye()), "{:?} vs {:?}", a.eye(), b.eye());
        assert!((a.distance - o_distance_after_zoom()).abs() < 1e-3);
    }

    fn o_distance_after_zoom() -> f32 {
        let o = Orbit::of(&persp());
        o.distance / KEY_ZOOM_RATE
    }

    /// Zoom refuses nonsense and stays within its bounds; an orthographic
    /// view's height scales with the distance.
    #[test]
    fn zoom_is_bounded() {
        let mut o = Orbit::of(&persp());
        let d = o.distance;
        o.zoom(f32::NAN);
        o.zoom(-1.0);
        assert_eq!(o.distance, d);
        o.zoom(1e-30);
        assert!(o.distance >= d * 1e-6 * 0.999);
        let ortho = Camera::Orthographic { eye: [0.0, 0.0, 5.0], target: [0.0; 3], up: [0.0, 1.0, 0.0], height: 2.0 };
        let mut o = Orbit::of(&ortho);
        o.zoom(0.5);
        match o.camera() {
            Camera::Orthographic { height, .. } => assert!((height - 1.0).abs() < 1e-5),
            c => panic!("{c:?}"),
        }
    }
}
