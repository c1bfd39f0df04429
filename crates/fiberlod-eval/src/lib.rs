//! fiberlod's evaluation: everything that scores the filters rather than
//! computes them.
//!
//! | module | what |
//! |---|---|
//! | [`metrics`] | ꟻLIP (NVIDIA's), with the library's MSE and relative MSE |
//! | [`record`] | the one record type of every sweep, its summary, CSV and Markdown |
//! | [`sweep`] | the plane-ortho sweep of `compare`, `demo` and `ablate` |
//! | [`lobes`] | the per-cluster integral F(μ, κ) against brute force (`check-lobes`) |
//! | [`bench`] | GPU frame times, fetches, memory and texture-rate floors (`bench`) |
//! | [`isa`] | every method's shaders compiled by ACO on RADV null devices (`bench --isa`) |
//! | [`tiers`] | the budget ladder's accuracy and cost (`tiers`) |
//! | [`eval`] | the paper-style study (`eval`): records, run, report |
//! | [`temporal`] | per-frame error and flicker of moving images (`video`) |
//! | [`video`] | MP4 (ffmpeg) or APNG videos, side-by-side grids |
//! | [`video_study`] | a camera path for every method, scored and written (`video`) |
//! | [`plot`], [`output`] | SVG/PNG plots; result files, sheets and progress bars |

pub mod bench;
pub mod eval;
pub mod isa;
pub mod lobes;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod record;
pub mod sweep;
pub mod temporal;
pub mod tiers;
pub mod video;
pub mod video_study;
