//! Triangle meshes with UVs and a per-vertex shading frame, and the
//! procedural ones the scenes use (EVALUATION.md): a plane, a flared skirt
//! with folds, and a cloth draped over a round table.

use glam::{Vec2, Vec3};

/// A vertex: position, UV (one tile of the tangent map = 1), and the
/// orthonormal shading frame `(T, B, N)` with `T ∥ dP/du`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub uv: [f32; 2],
    pub tangent: [f32; 3],
    pub bitangent: [f32; 3],
    pub normal: [f32; 3],
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

/// `(T, B, N)` from the surface derivatives: T = dP/du, N ∥ dP/du × dP/dv,
/// B = N × T (so B is dP/dv made orthogonal to T, and the frame stays
/// orthonormal even where the derivatives are nearly parallel).
pub fn frame(dpdu: Vec3, dpdv: Vec3) -> (Vec3, Vec3, Vec3) {
    let t = dpdu.normalize_or(Vec3::X);
    let n = t.cross(dpdv).normalize_or(t.any_orthonormal_vector());
    (t, n.cross(t), n)
}

/// Per-vertex `dP/du` and `dP/dv` (v down, our convention), summed over
/// the faces from their UV gradients (faces whose UVs are degenerate add
/// nothing).
pub(crate) fn vertex_uv_gradients(p: &[Vec3], uv: &[Vec2], idx: &[u32]) -> Vec<(Vec3, Vec3)> {
    let mut out = vec![(Vec3::ZERO, Vec3::ZERO); p.len()];
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
        let (e1, e2) = (p[b] - p[a], p[c] - p[a]);
        let (d1, d2) = (uv[b] - uv[a], uv[c] - uv[a]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-20 {
            continue;
        }
        let dpdu = (e1 * d2.y - e2 * d1.y) / det;
        let dpdv = (e2 * d1.x - e1 * d2.x) / det;
        for i in [a, b, c] {
            out[i].0 += dpdu;
            out[i].1 += dpdv;
        }
    }
    out
}

/// The orthonormal `(T, B, N)` of a vertex whose normal is `n` (unit):
/// T is `t` made orthogonal to N, B ⊥ both on `dpdv`'s side.
pub(crate) fn frame_about_normal(t: Vec3, n: Vec3, dpdv: Vec3) -> (Vec3, Vec3, Vec3) {
    let (tn, _, _) = frame(t - n * t.dot(n), n.cross(t));
    let nrm = (n - tn * n.dot(tn)).normalize_or(n);
    let b = nrm.cross(tn);
    let bn = if b.dot(dpdv) < 0.0 { -b } else { b };
    (tn, bn, nrm)
}

/// `uv` turned by `deg` degrees: `u' = u cos θ + v sin θ`,
/// `v' = −u sin θ + v cos θ` (KHR_texture_transform's rotation), so that
/// the map's +u, a tangent (1, 0), lies along `cos θ·dP/du + sin θ·dP/dv`
/// on the surface: turned by θ from dP/du towards dP/dv.
pub fn rotate_uv(uv: Vec2, deg: f32) -> Vec2 {
    let (s, c) = deg.to_radians().sin_cos();
    Vec2::new(c * uv.x + s * uv.y, -s * uv.x + c * uv.y)
}

impl Mesh {
    /// Turns the map on the surface by `deg` degrees ([`rotate_uv`] on
    /// every UV, about the UV origin), and rebuilds each vertex's T and B
    /// from the new UVs' `dP/du` and `dP/dv` (the faces' UV gradients,
    /// summed), its normal kept: the frame turns with the map, so the
    /// fibres a tangent map gives turn with the pattern. A vertex whose
    /// faces all have degenerate UVs keeps its frame turned by the angle.
    /// `deg = 0` changes nothing.
    pub fn rotate_map(&mut self, deg: f32) {
        if deg == 0.0 {
            return;
        }
        let (s, c) = deg.to_radians().sin_cos();
        for v in &mut self.vertices {
            v.uv = rotate_uv(Vec2::from(v.uv), deg).to_array();
        }
        let p: Vec<Vec3> = self.vertices.iter().map(|v| Vec3::from(v.position)).collect();
        let uv: Vec<Vec2> = self.vertices.iter().map(|v| Vec2::from(v.uv)).collect();
        let grads = vertex_uv_gradients(&p, &uv, &self.indices);
        for (v, (dpdu, dpdv)) in self.vertices.iter_mut().zip(grads) {
            let (t, b, n) = (Vec3::from(v.tangent), Vec3::from(v.bitangent), Vec3::from(v.normal));
            let (dpdu, dpdv) = if dpdu.length_squared() > 0.0 && dpdv.length_squared() > 0.0 {
                (dpdu, dpdv)
            } else {
                (c * t + s * b, -s * t + c * b)
            };
            let (tn, bn, nn) = frame_about_normal(dpdu, n, dpdv);
            v.tangent = tn.to_array();
            v.bitangent = bn.to_array();
            v.normal = nn.to_array();
        }
    }

    /// A sphere holding every vertex: the centre of their bounding box and
    /// the distance to its farthest corner; `(0, 0)` for no vertices.
    pub fn bounds(&self) -> (Vec3, f32) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.min(Vec3::from(v.position));
            hi = hi.max(Vec3::from(v.position));
        }
        if self.vertices.is_empty() {
            return (Vec3::ZERO, 0.0);
        }
        let c = 0.5 * (lo + hi);
        (c, (hi - c).length())
    }

    /// A grid over `(s, t) ∈ [0,1]²` of `nu × nv` quads: `p(s, t)` gives the
    /// position, and the UV is `(s·u_scale, t·v_scale)`. The frame comes from
    /// central differences of `p`.
    pub fn grid(nu: u32, nv: u32, u_scale: f32, v_scale: f32, p: impl Fn(f32, f32) -> Vec3) -> Mesh {
        let h = 1e-3;
        let mut vertices = Vec::with_capacity(((nu + 1) * (nv + 1)) as usize);
        for j in 0..=nv {
            for i in 0..=nu {
                let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
                let dpdu = (p(s + h, t) - p(s - h, t)) / (2.0 * h * u_scale);
                let dpdv = (p(s, t + h) - p(s, t - h)) / (2.0 * h * v_scale);
                let (tn, bn, nn) = frame(dpdu, dpdv);
                vertices.push(Vertex {
                    position: p(s, t).to_array(),
                    uv: (Vec2::new(s * u_scale, t * v_scale)).to_array(),
                    tangent: tn.to_array(),
                    bitangent: bn.to_array(),
                    normal: nn.to_array(),
                });
            }
        }
        let mut indices = Vec::with_capacity((6 * nu * nv) as usize);
        for j in 0..nv {
            for i in 0..nu {
                let a = j * (nu + 1) + i;
                let (b, c, d) = (a + 1, a + nu + 1, a + nu + 2);
                indices.extend([a, c, b, b, c, d]);
            }
        }
        Mesh { vertices, indices }
    }

    /// A `size × size` plane at z = 0 facing +z, `tiles` map tiles across:
    /// x is u, y is v, as in the plane-ortho scene.
    pub fn plane(size: f32, tiles: f32) -> Mesh {
        Mesh::plane_quads(size, tiles, 1)
    }

    /// [`Mesh::plane`] in `quads × quads` quads: the same surface and the
    /// same (affine) UVs, in smaller triangles.
    pub fn plane_quads(size: f32, tiles: f32, quads: u32) -> Mesh {
        Mesh::grid(quads, quads, tiles, tiles, |s, t| Vec3::new((s - 0.5) * size, (t - 0.5) * size, 0.0))
    }

    /// A flared skirt hanging along −z from a waist of radius `r0` to a hem
    /// of radius `r1` over `length`, with `folds` sinusoidal folds whose
    /// depth grows towards the hem. `tiles` map tiles around the hem.
    pub fn skirt(r0: f32, r1: f32, length: f32, folds: u32, tiles: f32) -> Mesh {
        Mesh::skirt_coarse(r0, r1, length, folds, tiles, 1)
    }

    /// [`Mesh::skirt`] with `coarse` times fewer quads along each side (a
    /// viewer's stand-in while its camera moves).
    pub fn skirt_coarse(r0: f32, r1: f32, length: f32, folds: u32, tiles: f32, coarse: u32) -> Mesh {
        let circumference = std::f32::consts::TAU * r1;
        let v_tiles = tiles * length / circumference;
        let c = coarse.max(1);
        Mesh::grid((256 / c).max(8), (64 / c).max(4), tiles, v_tiles, move |s, t| {
            let a = std::f32::consts::TAU * s;
            let fold = 0.12 * r1 * t * t * (folds as f32 * a).sin();
            let r = r0 + (r1 - r0) * t.powf(0.8) + fold;
            Vec3::new(r * a.cos(), r * a.sin(), -length * t)
        })
    }

    /// A round cloth of radius `cloth_r` over a table of radius `table_r`:
    /// flat on top, then hanging along −z with `folds` folds. UVs are
    /// planar (the cloth is cut from a flat sheet), `tiles` across.
    pub fn tablecloth(table_r: f32, cloth_r: f32, folds: u32, tiles: f32) -> Mesh {
        Mesh::tablecloth_coarse(table_r, cloth_r, folds, tiles, 1)
    }

    /// [`Mesh::tablecloth`] with `coarse` times fewer quads along each side.
    pub fn tablecloth_coarse(table_r: f32, cloth_r: f32, folds: u32, tiles: f32, coarse: u32) -> Mesh {
        let drop = cloth_r - table_r;
        let c = coarse.max(1);
        Mesh::grid((256 / c).max(8), (96 / c).max(4), tiles, tiles, move |s, t| {
            // (s, t) is a point of the flat sheet; polar coordinates on it.
            let (x, y) = ((s - 0.5) * 2.0 * cloth_r, (t - 0.5) * 2.0 * cloth_r);
            let rho = (x * x + y * y).sqrt().min(cloth_r * 1.5);
            let a = y.atan2(x);
            if rho <= table_r {
                return Vec3::new(x, y, 0.0);
            }
            let hang = (rho - table_r).min(drop.max(1e-3) * 1.5);
            let f = hang / drop.max(1e-3);
            let out = table_r + 0.08 * drop * f * (folds as f32 * a).sin();
            Vec3::new(out * a.cos(), out * a.sin(), -hang)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_follow_u() {
        for m in [Mesh::plane(2.0, 4.0), Mesh::skirt(0.3, 0.8, 1.0, 9, 12.0), Mesh::tablecloth(0.6, 1.0, 11, 8.0)] {
            assert!(!m.indices.is_empty() && m.indices.iter().all(|&i| (i as usize) < m.vertices.len()));
            for v in &m.vertices {
                let (t, b, n) = (Vec3::from(v.tangent), Vec3::from(v.bitangent), Vec3::from(v.normal));
                for x in [t, b, n] {
                    assert!((x.length() - 1.0).abs() < 1e-4);
                }
                assert!(t.dot(b).abs() < 1e-4 && t.dot(n).abs() < 1e-4 && b.dot(n).abs() < 1e-4, "{v:?}");
                assert!(v.position.iter().chain(&v.uv).all(|x| x.is_finite()));
            }
        }
        let p = Mesh::plane(2.0, 4.0);
        let v = p.vertices[0];
        assert_eq!((v.tangent, v.bitangent, v.normal), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]));
    }

    /// Turning the map by θ turns the frame's T (the fibre of a tangent
    /// (1, 0)) by θ on the surface, from dP/du towards dP/dv, and B with
    /// it; the normal stays; 0° changes nothing; the UVs turn as
    /// [`rotate_uv`] says. On the skirt, too, T stays within the tangent
    /// plane and the frame orthonormal.
    #[test]
    fn rotating_the_map_turns_the_fibres_by_the_angle() {
        let flat = Mesh::plane_quads(2.0, 4.0, 3);
        let mut same = flat.clone();
        same.rotate_map(0.0);
        assert_eq!(same, flat);
        for deg in [30.0f32, 90.0, -45.0, 200.0] {
            let mut m = flat.clone();
            m.rotate_map(deg);
            let (s, c) = deg.to_radians().sin_cos();
            for (v, w) in m.vertices.iter().zip(&flat.vertices) {
                let (t, b, n) = (Vec3::from(v.tangent), Vec3::from(v.bitangent), Vec3::from(v.normal));
                // T was +x, B +y (dP/dv): T turns by θ from +x towards +y.
                assert!((t - Vec3::new(c, s, 0.0)).length() < 1e-5, "{deg}°: T {t}");
                assert!((b - Vec3::new(-s, c, 0.0)).length() < 1e-5, "{deg}°: B {b}");
                assert!((n - Vec3::Z).length() < 1e-6);
                let angle = Vec3::from(w.tangent).cross(t).z.atan2(Vec3::from(w.tangent).dot(t)).to_degrees();
                let want = (deg + 180.0).rem_euclid(360.0) - 180.0;
                assert!((angle - want).abs() < 1e-3, "{deg}°: turned by {angle}°");
                let uv = rotate_uv(Vec2::from(w.uv), deg);
                assert!((Vec2::from(v.uv) - uv).length() < 1e-6);
            }
        }
        let mut skirt = Mesh::skirt(0.3, 0.8, 1.0, 9, 12.0);
        let before = skirt.clone();
        skirt.rotate_map(60.0);
        for (v, w) in skirt.vertices.iter().zip(&before.vertices) {
            let (t, b, n) = (Vec3::from(v.tangent), Vec3::from(v.bitangent), Vec3::from(v.normal));
            assert!(t.dot(b).abs() < 1e-4 && t.dot(n).abs() < 1e-4 && (t.length() - 1.0).abs() < 1e-4);
            assert!((n - Vec3::from(w.normal)).length() < 1e-5);
        }
    }

    #[test]
    fn plane_frame_is_the_axes() {
        let p = Mesh::plane(2.0, 4.0);
        let v = p.vertices[0];
        assert_eq!((v.tangent, v.bitangent, v.normal), ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]));
    }
}
