//! `fiberlod eval`: the paper-style evaluation of EVALUATION.md. Every
//! scene × lighting × level × method cell is rendered on the GPU and scored
//! against its reference: the exact CPU reference on plane-ortho, the GPU
//! supersampled one elsewhere. Each finished cell is recorded on disk
//! (`cells/<id>.json` + `images/<id>.*`) so an interrupted run resumes;
//! `report` turns the records into tables, sheets, plots and `index.html`.

pub mod report;
mod run;
pub mod spec;
pub mod store;

pub use crate::record::Record as Row;
pub use run::{eval_light, run, variant};
pub use spec::{EvalArgs, EvalSpec, Group, DEFAULT_ANISOTROPY, REFERENCE_KERNELS, SCENES};
pub use store::{reference_seed, spec_diff, Layout, RefRecord};
