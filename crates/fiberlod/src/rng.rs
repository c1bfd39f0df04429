//! The project's one seeded random generator (the one hash is
//! [`crate::hash`]).
//!
//! - [`SplitMix64`] (Steele, Lea and Flood 2014) draws every random number
//!   fiberlod uses: k-means seeding, the references' jitter, the sweeps'
//!   angles and the tests' inputs. [`mix64`] is its output function, used
//!   as a keyed hash where a value must depend on coordinates rather than
//!   on a sequence (the patterns' per-yarn jitter).
//!
//! It is fixed forever: changing it changes every seeded output.

/// SplitMix64's increment (the golden ratio in 64-bit fixed point).
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output for the state `z`: the state advanced once and
/// mixed. A bijection of `u64`, so it also serves as a keyed hash.
pub fn mix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(GOLDEN);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seeded SplitMix64 sequence. The same seed gives the same numbers on
/// every platform.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The sequence that starts from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let out = mix64(self.state);
        self.state = self.state.wrapping_add(GOLDEN);
        out
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[0, 1)` with 24 random bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }

    /// A standard normal deviate (Box–Muller on two uniforms in `(0, 1)`).
    pub fn normal(&mut self) -> f32 {
        let mut open = || ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let (u1, u2) = (open(), open());
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
    }

    /// A direction uniform on the unit sphere.
    pub fn unit_vector(&mut self) -> glam::Vec3 {
        let z = self.range(-1.0, 1.0);
        let a = self.range(0.0, std::f32::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        glam::Vec3::new(r * a.cos(), r * a.sin(), z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference values of SplitMix64 from seed 1234567 (the test
    /// vector of Vigna's `splitmix64.c`).
    #[test]
    fn matches_published_test_vectors() {
        let mut r = SplitMix64::new(1234567);
        let want = [6457827717110365317u64, 3203168211198807973, 9817491932198370423, 4593380528125082431];
        for w in want {
            assert_eq!(r.next_u64(), w);
        }
    }

    /// Uniforms stay in their ranges and have the right mean; normals have
    /// mean 0 and variance 1 (10⁵ draws: the standard errors are 1e-3 and
    /// 4.5e-3, the bounds about 5 of them).
    #[test]
    fn uniforms_and_normals_have_their_moments() {
        let mut r = SplitMix64::new(7);
        let n = 100_000;
        let (mut s, mut zs, mut zz) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            let u = r.next_f32();
            assert!((0.0..1.0).contains(&u));
            s += f64::from(u);
            let z = f64::from(r.normal());
            zs += z;
            zz += z * z;
        }
        let n = n as f64;
        assert!((s / n - 0.5).abs() < 5e-3);
        assert!((zs / n).abs() < 1.6e-2);
        assert!((zz / n - 1.0).abs() < 2.5e-2);
    }
}
