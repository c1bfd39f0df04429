// The camera: matrices as glam writes them (right-handed, WebGPU's depth
// range [0, 1], column-major), and an orbit about the scene's target that
// starts at the scene file's eye exactly.

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const normalize = (a) => { const l = Math.hypot(a[0], a[1], a[2]); return [a[0] / l, a[1] / l, a[2] / l]; };

// glam's Mat4::look_at_rh.
export function lookAt(eye, target, up) {
  const f = normalize(sub(target, eye));
  const s = normalize(cross(f, up));
  const u = cross(s, f);
  return [s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0, -dot(s, eye), -dot(u, eye), dot(f, eye), 1];
}

// glam's Mat4::perspective_rh (depth in [0, 1]).
export function perspective(fovY, aspect, near, far) {
  const f = 1 / Math.tan(0.5 * fovY);
  const r = far / (near - far);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, r, -1, 0, 0, r * near, 0];
}

export function multiply(a, b) {
  const out = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) out[4 * c + r] += a[4 * k + r] * b[4 * c + k];
  return out;
}

// An orbit about `camera.target`: yaw about the up axis (z), pitch, and
// the distance; `eye()` is the scene's eye until the first move.
export class Orbit {
  constructor(camera) {
    this.setCamera(camera);
  }

  // Orbits about `camera` (a scene's), from its eye.
  setCamera(camera) {
    this.camera = camera;
    this.reset();
  }

  reset() {
    const d = sub(this.camera.eye, this.camera.target);
    this.distance = Math.hypot(d[0], d[1], d[2]);
    this.yaw = Math.atan2(d[1], d[0]);
    this.pitch = Math.asin(d[2] / this.distance);
    this.moved = false;
  }

  turn(dx, dy) {
    this.yaw -= dx;
    this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + dy));
    this.moved = true;
  }

  zoom(factor) {
    this.distance = Math.max(0.05, this.distance * factor);
    this.moved = true;
  }

  eye() {
    if (!this.moved) return this.camera.eye;
    const t = this.camera.target, c = Math.cos(this.pitch);
    return [t[0] + this.distance * c * Math.cos(this.yaw), t[1] + this.distance * c * Math.sin(this.yaw), t[2] + this.distance * Math.sin(this.pitch)];
  }

  // As fiberlod_scene's Camera::view_proj: near and far at 1/100 and 100
  // times the distance to the target.
  viewProj(aspect) {
    const eye = this.eye(), t = this.camera.target;
    const dist = Math.hypot(...sub(t, eye));
    const proj = perspective(this.camera.fov_deg * Math.PI / 180, aspect, 0.01 * dist, 100 * dist);
    return multiply(proj, lookAt(eye, t, this.camera.up));
  }

  // Left drag turns, the wheel zooms, R resets; `changed` is called after each.
  attach(element, changed, ignore = () => false) {
    let last = null;
    element.addEventListener('pointerdown', (e) => {
      if (e.button !== 0 || ignore(e)) return;
      last = [e.clientX, e.clientY];
      element.setPointerCapture(e.pointerId);
    });
    element.addEventListener('pointermove', (e) => {
      if (!last) return;
      this.turn(0.005 * (e.clientX - last[0]), 0.005 * (e.clientY - last[1]));
      last = [e.clientX, e.clientY];
      changed();
    });
    element.addEventListener('pointerup', () => { last = null; });
    element.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.zoom(Math.exp(0.001 * e.deltaY));
      changed();
    }, { passive: false });
    window.addEventListener('keydown', (e) => {
      if (e.key === 'r' || e.key === 'R') { this.reset(); changed(); }
    });
  }
}
