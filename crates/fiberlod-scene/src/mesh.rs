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

impl Mesh {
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
}
