//! The viewer's input: what each key does, and scripted runs. A script
//! (`--script FILE`) injects events into the same handlers that the
//! window's events reach; a camera path (`--camera-path FILE`, or `dolly`
//! / `orbit`) places the camera at each frame.

use fiberlod::Method;
use fiberlod_scene::camera_path::CameraPath;
use fiberlod_scene::scene_file::{Camera, SceneFile};
use fiberlod_wgpu::passes::composite::Overlay;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// What a key press does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Back to the scene file's camera.
    Reset,
    /// Swap the split view's two sides.
    Swap,
    /// Split view on (method against the progressive reference) or off.
    ToggleSplit,
    /// The left side's method.
    Method(Method),
    /// The overlay on the left side (pressing the shown one turns it off).
    Overlay(Overlay),
    /// Write a screenshot (EXR, PNG and the JSON sidecar).
    Screenshot,
    /// Show or hide the panel.
    TogglePanel,
    Quit,
}

/// The keys and what they do, by the names scripts use: for help, the
/// panel and [`action_of`].
pub const KEYS: &[(&str, &str)] = &[
    ("R", "reset the camera"),
    ("Space", "swap the split view's sides"),
    ("S", "split view: the method against the progressive reference, on or off"),
    ("1-5", "method: naive, toksvig, moments, vmf-paper, vmf"),
    ("F", "FLIP against the reference (overlay)"),
    ("L", "LoD in false colour (overlay)"),
    ("C", "clusters read per pixel (overlay)"),
    ("P", "screenshot: EXR, PNG and JSON sidecar"),
    ("Tab", "show or hide the panel"),
    ("Arrows / WASD", "orbit"),
    ("Q / E, - / +", "zoom out / in"),
    ("Escape", "quit"),
];

/// The action of the key named `name` (a letter or digit in upper case,
/// or `Space`, `Tab`, `Escape`), if it has one.
pub fn action_of(name: &str) -> Option<Action> {
    Some(match name {
        "R" => Action::Reset,
        "Space" => Action::Swap,
        "S" => Action::ToggleSplit,
        "1" => Action::Method(Method::Naive),
        "2" => Action::Method(Method::Toksvig),
        "3" => Action::Method(Method::Moments),
        "4" => Action::Method(Method::VmfPaper),
        "5" => Action::Method(Method::Vmf),
        "F" => Action::Overlay(Overlay::Flip),
        "L" => Action::Overlay(Overlay::Lod),
        "C" => Action::Overlay(Overlay::Clusters),
        "P" => Action::Screenshot,
        "Tab" => Action::TogglePanel,
        "Escape" => Action::Quit,
        _ => return None,
    })
}

/// Held keys' motion: (yaw, pitch) turn and zoom directions of key `name`.
pub fn motion_of(name: &str) -> Option<((f32, f32), f32)> {
    Some(match name {
        "ArrowLeft" | "A" => ((-1.0, 0.0), 0.0),
        "ArrowRight" | "D" => ((1.0, 0.0), 0.0),
        "ArrowUp" | "W" => ((0.0, 1.0), 0.0),
        "ArrowDown" => ((0.0, -1.0), 0.0),
        "E" | "+" | "=" => ((0.0, 0.0), 1.0),
        "Q" | "-" => ((0.0, 0.0), -1.0),
        _ => return None,
    })
}

/// A mouse button of a scripted drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Button {
    /// Orbit (or move the divider, when the drag starts on it).
    Left,
    /// Pan.
    Right,
    /// Pan.
    Middle,
}

/// One scripted event, at a frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A drag in window pixels, from press to release, over one frame.
    Drag { from: [f32; 2], to: [f32; 2], button: Button },
    /// A key press.
    Key(Action),
    /// Wheel steps (positive: closer).
    Scroll(f32),
    /// The panel's method selector.
    Method(Method),
    /// A screenshot to this path (EXR, PNG, JSON beside it).
    Screenshot(PathBuf),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptFile {
    #[serde(default)]
    event: Vec<RawEvent>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrag {
    from: [f32; 2],
    to: [f32; 2],
    #[serde(default = "left")]
    button: Button,
}

fn left() -> Button {
    Button::Left
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvent {
    frame: u32,
    drag: Option<RawDrag>,
    key: Option<String>,
    scroll: Option<f32>,
    method: Option<String>,
    screenshot: Option<PathBuf>,
}

/// A script: events by frame, in file order within a frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    pub events: Vec<(u32, Event)>,
}

impl Script {
    /// Reads a script file; errors name the file and the event.
    pub fn load(path: &Path) -> Result<Script, String> {
        let text = fiberlod::fs::read_text(path, fiberlod::fs::MAX_TEXT).map_err(|e| e.to_string())?;
        Script::parse(&text, path.parent().unwrap_or(Path::new(""))).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Parses a script; relative screenshot paths are taken from `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Script, String> {
        let f: ScriptFile = toml::from_str(text).map_err(|e| e.to_string().trim_end().replace('\n', " "))?;
        let mut events = Vec::new();
        for (i, e) in f.event.into_iter().enumerate() {
            let at = |msg: String| format!("event[{i}] (frame {}): {msg}", e.frame);
            let given =
                [e.drag.is_some(), e.key.is_some(), e.scroll.is_some(), e.method.is_some(), e.screenshot.is_some()];
            if given.iter().filter(|&&g| g).count() != 1 {
                return Err(at("give exactly one of drag, key, scroll, method or screenshot".into()));
            }
            let ev = if let Some(d) = e.drag {
                if !d.from.iter().chain(&d.to).all(|v| v.is_finite()) {
                    return Err(at("drag.from and drag.to must be finite".into()));
                }
                Event::Drag { from: d.from, to: d.to, button: d.button }
            } else if let Some(k) = e.key {
                let names: Vec<&str> = KEYS.iter().map(|(n, _)| *n).collect();
                Event::Key(
                    action_of(&k)
                        .ok_or_else(|| at(format!("key '{k}' does nothing; the keys: {}", names.join(", "))))?,
                )
            } else if let Some(s) = e.scroll {
                if !s.is_finite() {
                    return Err(at("scroll must be finite".into()));
                }
                Event::Scroll(s)
            } else if let Some(m) = e.method {
                Event::Method(m.parse().map_err(|err: String| at(format!("method: {err}")))?)
            } else {
                let p = e.screenshot.expect("one was given");
                Event::Screenshot(if p.is_absolute() { p } else { base.join(p) })
            };
            events.push((e.frame, ev));
        }
        events.sort_by_key(|(f, _)| *f);
        Ok(Script { events })
    }

    /// The last frame an event is at.
    pub fn last_frame(&self) -> Option<u32> {
        self.events.last().map(|(f, _)| *f)
    }

    /// The events at `frame`.
    pub fn at(&self, frame: u32) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |(f, _)| *f == frame).map(|(_, e)| e)
    }
}

/// Where the camera is at each frame of a scripted run.
#[derive(Clone, Debug, PartialEq)]
pub enum Path3 {
    /// `fiberlod video`'s paths over the run's frames.
    Builtin(CameraPath),
    /// Key cameras (frame, eye, target), linear between them, held
    /// before the first and after the last.
    Keys(Vec<(u32, [f32; 3], [f32; 3])>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PathFile {
    camera: Vec<RawKey>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKey {
    frame: u32,
    eye: [f32; 3],
    target: [f32; 3],
}

impl Path3 {
    /// `dolly`, `orbit`, or a TOML file of `[[camera]]` keys.
    pub fn load(arg: &str) -> Result<Path3, String> {
        if let Ok(p) = arg.parse::<CameraPath>() {
            return Ok(Path3::Builtin(p));
        }
        let text = fiberlod::fs::read_text(Path::new(arg), fiberlod::fs::MAX_TEXT)
            .map_err(|e| format!("--camera-path {e} (give dolly, orbit or a TOML file of [[camera]] keys)"))?;
        Path3::parse(&text).map_err(|e| format!("{arg}: {e}"))
    }

    pub fn parse(text: &str) -> Result<Path3, String> {
        let f: PathFile = toml::from_str(text).map_err(|e| e.to_string().trim_end().replace('\n', " "))?;
        if f.camera.is_empty() {
            return Err("no [[camera]] keys".into());
        }
        let mut keys: Vec<(u32, [f32; 3], [f32; 3])> = Vec::new();
        let max = fiberlod_scene::scene_file::MAX_COORDINATE;
        for (i, k) in f.camera.into_iter().enumerate() {
            // Beyond ±1e6 f32 cannot place the scene's vertices relative to
            // the eye (a path at 1e20 drew a blank image).
            if !k.eye.iter().chain(&k.target).all(|v| v.is_finite() && v.abs() <= max) {
                return Err(format!("camera[{i}]: eye and target must be finite and within ±{max:e}"));
            }
            let (eye, target) = (glam::Vec3::from(k.eye), glam::Vec3::from(k.target));
            let min = Camera::min_separation(eye, target);
            if eye.distance(target) < min {
                return Err(format!("camera[{i}]: eye and target must be distinct points at least {min:.1e} apart"));
            }
            if keys.last().is_some_and(|&(f, _, _)| f >= k.frame) {
                return Err(format!("camera[{i}]: frame {} must come after the previous key's", k.frame));
            }
            // Between two keys the eye-to-target vector runs linearly from
            // u to v: its shortest length, where the eye would meet the
            // target and nothing could be drawn.
            if let Some(&(f0, e0, t0)) = keys.last() {
                let u = glam::Vec3::from(t0) - glam::Vec3::from(e0);
                let v = glam::Vec3::from(k.target) - glam::Vec3::from(k.eye);
                let dv = v - u;
                let s =
                    if dv.length_squared() > 0.0 { (-u.dot(dv) / dv.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
                if (u + s * dv).length() < min {
                    let frame = f0 as f32 + s * (k.frame - f0) as f32;
                    return Err(format!(
                        "camera[{}] → camera[{i}]: the eye meets the target at frame {frame:.1}, between the keys",
                        i - 1
                    ));
                }
            }
            keys.push((k.frame, k.eye, k.target));
        }
        Ok(Path3::Keys(keys))
    }

    /// The camera at `frame` of `frames`, from the scene's camera (its
    /// kind, lens and up).
    pub fn camera_at(&self, scene: &SceneFile, frame: u32, frames: u32) -> Camera {
        match self {
            // The dolly moves the camera, on the plane too (`fiberlod video` scales a plane's tiling instead, so
            // that its edge stays out of view; a viewer's camera is free to see it).
            Path3::Builtin(p) => {
                let t = CameraPath::times(frames.max(1))[frame.min(frames.max(1) - 1) as usize];
                let (eye, target, _) = scene.camera.frame();
                let eye = target + (eye - target) * p.distance(t);
                let cam = p.scene_at(scene, t).camera;
                let (turned, ..) = cam.frame();
                let eye = if *p == CameraPath::Dolly { eye } else { turned };
                with_eye_target(&scene.camera, eye.to_array(), target.to_array())
            }
            Path3::Keys(keys) => {
                let lerp =
                    |a: [f32; 3], b: [f32; 3], t: f32| glam::Vec3::from(a).lerp(glam::Vec3::from(b), t).to_array();
                let (eye, target) = match keys.iter().position(|&(f, _, _)| f > frame) {
                    None => (keys[keys.len() - 1].1, keys[keys.len() - 1].2),
                    Some(0) => (keys[0].1, keys[0].2),
                    Some(i) => {
                        let (a, b) = (keys[i - 1], keys[i]);
                        let t = (frame - a.0) as f32 / (b.0 - a.0) as f32;
                        (lerp(a.1, b.1, t), lerp(a.2, b.2, t))
                    }
                };
                with_eye_target(&scene.camera, eye, target)
            }
        }
    }
}

fn with_eye_target(c: &Camera, eye: [f32; 3], target: [f32; 3]) -> Camera {
    match *c {
        Camera::Perspective { up, fov_deg, .. } => Camera::Perspective { eye, target, up, fov_deg },
        Camera::Orthographic { up, height, .. } => Camera::Orthographic { eye, target, up, height },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A script's events come back in frame order, with screenshots
    /// relative to the script's folder.
    #[test]
    fn scripts_parse() {
        let s = Script::parse(
            r#"
[[event]]
frame = 3
method = "naive"
[[event]]
frame = 1
drag = { from = [10, 20], to = [200, 20] }
[[event]]
frame = 2
key = "R"
[[event]]
frame = 4
screenshot = "out.png"
"#,
            Path::new("/tmp/x"),
        )
        .unwrap();
        assert_eq!(s.events[0], (1, Event::Drag { from: [10.0, 20.0], to: [200.0, 20.0], button: Button::Left }));
        assert_eq!(s.events[1], (2, Event::Key(Action::Reset)));
        assert_eq!(s.events[2], (3, Event::Method(Method::Naive)));
        assert_eq!(s.events[3], (4, Event::Screenshot(PathBuf::from("/tmp/x/out.png"))));
        assert_eq!(s.last_frame(), Some(4));
    }

    /// Bad scripts are refused with the event and what is wrong.
    #[test]
    fn bad_scripts_say_which_event() {
        let bad = |t: &str| Script::parse(t, Path::new("")).unwrap_err();
        let e = bad("[[event]]\nframe = 2\nkey = \"Z\"\n");
        assert!(e.contains("event[0] (frame 2)") && e.contains("key 'Z' does nothing"), "{e}");
        let e = bad("[[event]]\nframe = 2\nkey = \"R\"\nscroll = 1.0\n");
        assert!(e.contains("exactly one"), "{e}");
        let e = bad("[[event]]\nframe = 2\nmethod = \"best\"\n");
        assert!(e.contains("method"), "{e}");
        let e = bad("[[event]]\nframe = 2\nwiggle = 1\n");
        assert!(e.contains("wiggle"), "{e}");
    }

    /// Key cameras interpolate linearly and hold at the ends.
    #[test]
    fn camera_keys_interpolate() {
        let p = Path3::parse(
            "[[camera]]\nframe = 2\neye = [0, -4, 1]\ntarget = [0, 0, 0]\n[[camera]]\nframe = 6\neye = [0, -8, 1]\ntarget = [0, 0, 0]\n",
        )
        .unwrap();
        let scene = SceneFile::parse(include_str!("../../../scenes/plane-persp.toml")).unwrap();
        let eye = |f| p.camera_at(&scene, f, 10).frame().0;
        assert_eq!(eye(0), glam::Vec3::new(0.0, -4.0, 1.0));
        assert_eq!(eye(4), glam::Vec3::new(0.0, -6.0, 1.0));
        assert_eq!(eye(9), glam::Vec3::new(0.0, -8.0, 1.0));
        assert!(Path3::parse("[[camera]]\nframe = 2\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n").is_err());
        let e = Path3::parse(
            "[[camera]]\nframe = 2\neye = [0, 1, 0]\ntarget = [0, 0, 0]\n[[camera]]\nframe = 2\neye = [0, 2, 0]\ntarget = [0, 0, 0]\n",
        )
        .unwrap_err();
        assert!(e.contains("camera[1]"), "{e}");
        assert_eq!(Path3::load("dolly").unwrap(), Path3::Builtin(CameraPath::Dolly));
    }

    /// A path that cannot be drawn is refused, naming the key: coordinates
    /// beyond ±1e6 (a path at 1e20 wrote a blank EXR, exit 0), and keys
    /// between which the eye passes through the target (there the camera
    /// has no direction).
    #[test]
    fn camera_keys_that_cannot_be_drawn_are_refused() {
        let e = Path3::parse("[[camera]]\nframe = 0\neye = [1e20, 0, 1]\ntarget = [0, 0, 0]\n").unwrap_err();
        assert!(e.contains("camera[0]") && e.contains("within ±1e6"), "{e}");
        let e = Path3::parse(
            "[[camera]]\nframe = 0\neye = [0, -1, 1]\ntarget = [0, 1, 1]\n[[camera]]\nframe = 10\neye = [0, 1, 1]\ntarget = [0, -1, 1]\n",
        )
        .unwrap_err();
        assert!(e.contains("camera[0] → camera[1]") && e.contains("frame 5.0"), "{e}");
        // Passing close by is fine.
        assert!(Path3::parse(
            "[[camera]]\nframe = 0\neye = [0, -1, 1]\ntarget = [0, 1, 1]\n[[camera]]\nframe = 10\neye = [0, 1, 1.5]\ntarget = [0, -1, 1]\n",
        )
        .is_ok());
    }
}
