//! The drawdown of a weave: which yarn is on top at each crossing of one
//! repeat (DESIGN.md, "Weave drafts (WIF)").
//!
//! A [`Drawdown`] of `width` warps × `height` wefts holds `warp_up[j][i]`:
//! whether warp `i` lies over weft `j`. It tiles: [`Drawdown::warp_up`]
//! wraps any integer index. The woven generator takes one; the built-in
//! weaves are drawdowns too ([`Drawdown::builtin`]), and a WIF draft gives
//! one ([`crate::texture::wif::Draft::drawdown`]).

use super::patterns::Pattern;
use crate::error::{Error, Result};

/// Most warps or wefts in one repeat (the WIF reader's bound on `Threads`).
pub const MAX_THREADS: u32 = 4096;

/// Which yarn is on top at each crossing of a `width × height` repeat.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Drawdown {
    width: u32,
    height: u32,
    /// Row-major: `bits[j·width + i]` is warp `i` over weft `j`.
    bits: Vec<bool>,
}

impl Drawdown {
    /// A drawdown from its row-major crossings (`warp_up[j·width + i]`).
    /// Refuses a size of 0 or above [`MAX_THREADS`], and a count of
    /// crossings other than `width·height`.
    pub fn new(width: u32, height: u32, warp_up: Vec<bool>) -> Result<Self> {
        for (name, n) in [("width", width), ("height", height)] {
            if !(1..=MAX_THREADS).contains(&n) {
                return Err(Error::param(format!("drawdown {name}"), format!("{n} is not in 1..={MAX_THREADS}")));
            }
        }
        if warp_up.len() as u64 != u64::from(width) * u64::from(height) {
            return Err(Error::param(
                "drawdown",
                format!("{width}×{height} needs {} crossings, got {}", width * height, warp_up.len()),
            ));
        }
        Ok(Self { width, height, bits: warp_up })
    }

    /// The drawdown whose crossing (i, j) is `f(i, j)`.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> bool) -> Result<Self> {
        let bits = (0..u64::from(height) * u64::from(width))
            .map(|k| f((k % u64::from(width.max(1))) as u32, (k / u64::from(width.max(1))) as u32))
            .collect();
        Self::new(width, height, bits)
    }

    /// The repeat of a built-in weave (None for the knit): plain 2×2 with
    /// the warp up where `i + j` is even, 2/2 twill 4×4 with the warp up
    /// where `(i − j) mod 4 < 2`, and 5-harness satin with move 2, the weft
    /// up only where `(i − 2j) mod 5 = 0` (warp-faced).
    pub fn builtin(pattern: Pattern) -> Option<Self> {
        let (n, up): (u32, fn(i64, i64) -> bool) = match pattern {
            Pattern::Knit => return None,
            Pattern::Plain => (2, |i, j| (i + j).rem_euclid(2) == 0),
            Pattern::Twill => (4, |i, j| (i - j).rem_euclid(4) < 2),
            Pattern::Satin => (5, |i, j| (i - 2 * j).rem_euclid(5) != 0),
        };
        Self::from_fn(n, n, |i, j| up(i64::from(i), i64::from(j))).ok()
    }

    /// Warps in the repeat.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Wefts in the repeat.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Whether warp `i` lies over weft `j`, the repeat tiled over all
    /// integers.
    pub fn warp_up(&self, i: i64, j: i64) -> bool {
        let i = i.rem_euclid(i64::from(self.width)) as usize;
        let j = j.rem_euclid(i64::from(self.height)) as usize;
        self.bits[j * self.width as usize + i]
    }

    /// The drawdown as text, one weft a line from the first, `#` where the
    /// warp is up and `.` where the weft is (for tests and messages).
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for j in 0..self.height {
            for i in 0..self.width {
                s.push(if self.warp_up(i64::from(i), i64::from(j)) { '#' } else { '.' });
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_drawdowns_are_the_weaves() {
        let text = |p| Drawdown::builtin(p).unwrap().to_text();
        assert_eq!(text(Pattern::Plain), "#.\n.#\n");
        assert_eq!(text(Pattern::Twill), "##..\n.##.\n..##\n#..#\n");
        // Satin: one weft float per warp and per weft, moving by 2.
        assert_eq!(text(Pattern::Satin), ".####\n##.##\n####.\n#.###\n###.#\n");
        assert!(Drawdown::builtin(Pattern::Knit).is_none());
    }

    #[test]
    fn drawdowns_tile() {
        let d = Drawdown::builtin(Pattern::Twill).unwrap();
        for (i, j) in [(0, 0), (1, 3), (3, 2)] {
            for (di, dj) in [(4, 0), (0, -4), (-8, 12)] {
                assert_eq!(d.warp_up(i, j), d.warp_up(i + di, j + dj));
            }
        }
        let d = Drawdown::from_fn(3, 2, |i, j| i == 2 && j == 1).unwrap();
        assert!(d.warp_up(2, 1) && d.warp_up(-1, -1) && !d.warp_up(2, 0));
        assert_eq!(d.to_text(), "...\n..#\n");
    }

    #[test]
    fn bad_sizes_are_refused() {
        assert!(Drawdown::new(0, 2, vec![]).is_err());
        assert!(Drawdown::new(MAX_THREADS + 1, 1, vec![true; MAX_THREADS as usize + 1]).is_err());
        let e = Drawdown::new(2, 2, vec![true; 3]).unwrap_err().to_string();
        assert!(e.contains("needs 4 crossings, got 3"), "{e}");
    }
}
