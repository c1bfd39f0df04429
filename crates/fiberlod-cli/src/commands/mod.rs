//! One file per subcommand, each owning its arguments.

pub mod bake;
pub mod bench;
pub mod check_lobes;
pub mod common;
pub mod diff;
pub mod eval;
pub mod export;
pub mod inspect;
pub mod pattern;
pub mod render;
pub mod render_ortho;
pub mod sweep;
pub mod tiers;
pub mod video;
pub mod view;
