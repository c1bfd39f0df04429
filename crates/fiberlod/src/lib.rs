//! fiberlod: far-field fiber BCSDF filtering for knitted and woven cloth,
//! after "Real-Time Far-Field BCSDF Filtering" (Wei & Song 2025).
//!
//! The modules read as the pipeline, each one stage:
//!
//! | stage | module | what |
//! |---|---|---|
//! | fiber model | [`bsdf`] | the per-texel BCSDF: R, TT and D lobes, presets |
//! | | [`vmf`] | von Mises–Fisher lobes and their closed-form integrals |
//! | texture | [`texture`] | tangent maps: validation, PNG/EXR, procedural patterns |
//! | bake | [`bake`] | clusters, linear MIP pyramids, the `.flbake` file, the GPU layer layout |
//! | filter | [`filter`] | the five filters of a footprint's statistics |
//! | | [`footprint`] | the footprint of a pixel: LoD, anisotropic lookups, the MIP kernel |
//! | | [`frame`] | frame-aware filtering: the shading frame's turn across a pixel |
//! | | [`light`] | directional, point and spot lights: each one's wi and irradiance at a point |
//! | render | [`ortho`] | the plane-ortho scene on the CPU and its standard configurations |
//! | evaluate | [`reference`], [`metrics`] | the exact reference; MSE and relative MSE |
//!
//! [`image`] holds linear images and their files, [`shader`] the WGSL twins
//! of the GPU functions with the one contract the shaders share with Rust,
//! [`rng`] and [`hash`] the one seeded generator and the one hash. The mathematics is in
//! `docs/MATH.md`; each module cites the section it implements.
//!
//! # The main path
//!
//! A tangent map is baked once; a filter then estimates the effective BCSDF
//! of any footprint from the bake's linear statistics alone. At LoD 0 a
//! footprint is one texel, and every filter reproduces that texel's exact
//! response:
//!
//! ```
//! use fiberlod::{bsdf, Bake, BakeOptions, Method, Params, TangentMap};
//! use fiberlod::texture::{generate, Pattern, PatternParams};
//! use glam::Vec3;
//!
//! let map: TangentMap = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit))?;
//! let bake = Bake::new(&map, BakeOptions::default())?;
//! let params = Params::default();
//! let (wi, wo) = (bsdf::dir_from_deg(150.0, 0.0), bsdf::dir_from_deg(25.0, 180.0));
//!
//! // Texel (37, 80) of the 256² map, sampled at its centre.
//! let (x, y) = (37, 80);
//! let texel = map.at(x, y);
//! let exact = bsdf::response(&params, texel.t, texel.c, wi, wo);
//! let filter = Method::Vmf.filter(params);
//! let stats = bake.stats_at((x as f32 + 0.5) / 256.0, (y as f32 + 0.5) / 256.0, 0.0, filter.channels())?;
//! let estimate = filter.eval(&stats, wi, wo);
//! assert!((estimate - exact).abs().max_element() <= 1e-4 * exact.max_element().max(1e-3));
//! # Ok::<(), fiberlod::Error>(())
//! ```
//!
//! Over a coarser footprint the filters differ; [`reference`] gives the
//! exact answer, the mean of the texel responses:
//!
//! ```
//! use fiberlod::{bsdf, reference, Bake, BakeOptions, Method, Params};
//! use fiberlod::ortho::OrthoView;
//! use fiberlod::texture::{generate, Pattern, PatternParams};
//!
//! let map = generate(Pattern::Knit, &PatternParams::default_for(Pattern::Knit))?;
//! let bake = Bake::new(&map, BakeOptions::default())?;
//! let params = Params::default();
//! let (wi, wo) = (bsdf::dir_from_deg(150.0, 0.0), bsdf::dir_from_deg(25.0, 180.0));
//! // 16 × 16 pixels, each covering 2⁴ × 2⁴ texels.
//! let view = OrthoView { width: 16, height: 16, lod: 4.0, offset: (0.0, 0.0) };
//! let exact = reference::render(&map, &params, &view, wi, wo);
//! let vmf = fiberlod::ortho::render(&bake, Method::Vmf.filter(params).as_ref(), &view, wi, wo)?;
//! let naive = fiberlod::ortho::render(&bake, Method::Naive.filter(params).as_ref(), &view, wi, wo)?;
//! let (e_vmf, e_naive) = (fiberlod::metrics::rel_mse(&vmf, &exact)?, fiberlod::metrics::rel_mse(&naive, &exact)?);
//! assert!(e_vmf < 1e-3 && e_naive > 100.0 * e_vmf, "vmf {e_vmf:e}, naive {e_naive:e}");
//! # Ok::<(), fiberlod::Error>(())
//! ```

#![warn(missing_docs)]

pub mod bake;
pub mod bsdf;
pub mod environment;
pub mod error;
pub mod filter;
pub mod footprint;
pub mod frame;
pub mod fs;
pub mod hash;
pub mod image;
pub mod light;
pub mod metrics;
pub mod ortho;
pub mod reference;
pub mod rng;
pub mod shader;
pub mod texture;
pub mod vmf;

pub use bake::{Bake, BakeOptions, ClusterMode};
pub use bsdf::{Params, Preset};
pub use error::{Error, Result};
pub use filter::{Filter, Method};
pub use image::Image;
pub use texture::TangentMap;
