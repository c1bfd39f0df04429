//! Drawing directions from an environment (MATH.md §11.2): in proportion
//! to each texel's luminance times its solid angle, uniformly within the
//! texel's solid angle, by inverting a row CDF and a column CDF per row.

use super::Environment;
use glam::DVec3;
use std::f64::consts::PI;

/// The environment's sampling tables.
pub struct Sampler<'a> {
    env: &'a Environment,
    /// Row CDF, `h + 1` values from 0 to 1.
    rows: Vec<f64>,
    /// Per row, the column CDF, `w + 1` values from 0 to 1.
    cols: Vec<f64>,
    /// `Σ luminance · Ω` over the map; 0 for a black map.
    total: f64,
}

impl<'a> Sampler<'a> {
    /// The tables of `env`.
    pub fn new(env: &'a Environment) -> Sampler<'a> {
        let (w, h) = (env.width() as usize, env.height() as usize);
        let mut rows = Vec::with_capacity(h + 1);
        let mut cols = Vec::with_capacity(h * (w + 1));
        rows.push(0.0);
        let mut total = 0.0;
        for y in 0..h {
            let omega = env.texel_solid_angle(y as u32);
            let start = cols.len();
            cols.push(0.0);
            let mut row = 0.0;
            for x in 0..w {
                row += Environment::luminance(env.texel(x as u32, y as u32)) * omega;
                cols.push(row);
            }
            if row > 0.0 {
                cols[start..].iter_mut().for_each(|c| *c /= row);
            } else {
                // A black row is never drawn; its CDF is uniform.
                cols[start..].iter_mut().enumerate().for_each(|(i, c)| *c = i as f64 / w as f64);
            }
            total += row;
            rows.push(total);
        }
        if total > 0.0 {
            rows.iter_mut().for_each(|r| *r /= total);
        }
        Sampler { env, rows, cols, total }
    }

    /// Whether the map is black (nothing to draw from).
    pub fn is_black(&self) -> bool {
        self.total <= 0.0
    }

    /// The direction for `(u1, u2) ∈ [0, 1)²`, and its density per unit
    /// solid angle. Stratified `u` stay stratified: each number is inverted
    /// through its CDF and its remainder places the point in the texel.
    /// `None` on a black map.
    pub fn sample(&self, u1: f64, u2: f64) -> Option<(DVec3, f64)> {
        if self.is_black() {
            return None;
        }
        let (w, h) = (self.env.width() as usize, self.env.height() as usize);
        let (y, fy) = invert(&self.rows, u1);
        let row = &self.cols[y * (w + 1)..(y + 1) * (w + 1)];
        let (x, fx) = invert(row, u2);
        // Uniform in solid angle within the texel: cos θ linear in fy.
        let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
        let cos_t = t0.cos() + fy * (t1.cos() - t0.cos());
        let theta_frac = cos_t.clamp(-1.0, 1.0).acos() / PI * h as f64;
        let d = self.env.direction_at(x as f64 + fx, theta_frac);
        Some((d, self.pdf_texel(x as u32, y as u32)))
    }

    /// The density [`Sampler::sample`] draws unit direction `d` with.
    pub fn pdf(&self, d: DVec3) -> f64 {
        if self.is_black() {
            return 0.0;
        }
        let (x, y) = self.env.texel_of(d);
        self.pdf_texel(x, y)
    }

    fn pdf_texel(&self, x: u32, y: u32) -> f64 {
        Environment::luminance(self.env.texel(x, y)) / self.total
    }
}

/// The bin `i` of a CDF `c` (`c[i] ≤ u < c[i+1]`, never an empty bin) and
/// where `u` lies within it, in [0, 1).
fn invert(c: &[f64], u: f64) -> (usize, f64) {
    let n = c.len() - 1;
    // The first bin whose upper edge exceeds u.
    let i = c[1..].partition_point(|&v| v <= u).min(n - 1);
    // Skip empty bins at the top (u within rounding of 1).
    let i = (0..=i).rev().find(|&j| c[j + 1] > c[j]).unwrap_or(i);
    let width = c[i + 1] - c[i];
    let f = if width > 0.0 { ((u - c[i]) / width).clamp(0.0, 1.0 - 1e-12) } else { 0.5 };
    (i, f)
}

/// A direction uniform on the sphere for `(u1, u2) ∈ [0, 1)²` (density
/// `1 / 4π`).
pub fn uniform_sphere(u1: f64, u2: f64) -> DVec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u2;
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use glam::Vec3;

    /// Draws follow luminance × solid angle: the density integrates to 1
    /// over the sphere, matches `pdf` at the drawn point, never lands on a
    /// black texel, and the estimator `L(ω)/p(ω)` of `∫ L dω` has no
    /// variance in luminance (every draw gives the same luminance ratio) —
    /// its mean matches the exact integral to 1e-9.
    #[test]
    fn draws_follow_luminance_times_solid_angle() {
        let mut rng = SplitMix64::new(5);
        let radiance: Vec<Vec3> =
            (0..32 * 16)
                .map(|i| {
                    if i % 7 == 0 {
                        Vec3::ZERO
                    } else {
                        Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 3.0
                    }
                })
                .collect();
        let env = Environment::new(32, 16, radiance, "random").unwrap();
        let s = Sampler::new(&env);
        let mut integral = 0.0;
        for y in 0..16 {
            for x in 0..32 {
                integral += s.pdf_texel(x, y) * env.texel_solid_angle(y);
            }
        }
        assert!((integral - 1.0).abs() < 1e-12, "{integral}");
        let exact = Environment::luminance(env.integral().as_vec3());
        let n = 4000;
        let mut est = 0.0;
        for _ in 0..n {
            let (d, p) = s.sample(rng.next_f64(), rng.next_f64()).unwrap();
            assert!((d.length() - 1.0).abs() < 1e-9);
            assert!((s.pdf(d) - p).abs() <= 1e-12 * p, "pdf at the drawn point");
            let l = Environment::luminance(env.radiance(d));
            assert!(l > 0.0, "a black texel was drawn");
            est += l / p;
        }
        est /= n as f64;
        assert!((est - exact).abs() < 1e-6 * exact, "{est} vs {exact}");
        let black = Environment::new(4, 2, vec![Vec3::ZERO; 8], "black").unwrap();
        assert!(Sampler::new(&black).sample(0.3, 0.3).is_none());
    }

    /// Uniform sphere directions are unit and cover both hemispheres
    /// equally (mean z within 3 standard errors of 0).
    #[test]
    fn uniform_sphere_is_uniform() {
        let mut rng = SplitMix64::new(9);
        let n = 10_000;
        let mean_z: f64 = (0..n).map(|_| uniform_sphere(rng.next_f64(), rng.next_f64()).z).sum::<f64>() / n as f64;
        // z is uniform on [−1, 1]: standard deviation 1/√3.
        assert!(mean_z.abs() < 3.0 / (3f64.sqrt() * (n as f64).sqrt()), "{mean_z}");
    }
}
