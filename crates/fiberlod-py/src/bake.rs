//! `fiberlod.Bake`: a baked tangent map (`fiberlod::Bake`), its `.flbake`
//! file, what `fiberlod inspect` says of it, and the five filters read from
//! it at any texture coordinate and level of detail.

use std::path::PathBuf;
use std::sync::Arc;

use fiberlod::bake::gpu_layout::LayerLayout;
use fiberlod::bake::{file as bakefile, Bake, BakeOptions, ClusterMode, Stats};
use fiberlod::filter::{self, Method};
use fiberlod::texture::Texel;
use fiberlod::TangentMap;
use glam::Vec3;
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::args::{colour_to_numpy, dirs_arg, map_arg_coloured, map_to_numpy, seed_arg, shape_str, to_numpy, F32Array};
use crate::errors::{value_err, OrPy};
use crate::material::material_arg;

/// A baked tangent map: K cluster directions, level 0's texels and the
/// linear MIP pyramids of their statistics (``fiberlod.bake.Bake``).
///
/// Make one with ``fiberlod.bake(tangents, ...)`` or
/// ``fiberlod.load_bake(path)``; write it with ``Bake.save(path)``.
#[pyclass(name = "Bake", module = "fiberlod", frozen)]
pub struct PyBake {
    /// The bake, shared (it never changes).
    pub bake: Arc<Bake>,
}

impl PyBake {
    /// Level 0 as a [`TangentMap`]: the map the bake was made from.
    pub fn map(&self) -> PyResult<TangentMap> {
        let n = self.bake.size();
        let texels = self.bake.base.iter().map(|b| Texel { t: Vec3::new(b[0], b[1], b[2]), c: b[3] }).collect();
        let map = TangentMap::new(n, n, texels).py()?;
        if !self.bake.has_colour() {
            return Ok(map);
        }
        map.with_colour(self.bake.base_colour.iter().map(|&c| Vec3::from_array(c)).collect()).py()
    }
}

/// A method argument: a [`Method`] id or one of vmf's variants
/// ([`filter::by_name`]), its error worded as `--method`'s.
pub fn filter_arg(method: &str, params: fiberlod::Params) -> PyResult<Box<dyn fiberlod::Filter>> {
    filter::by_name(method, params).py()
}

/// A method whose bake is asked for (`bake_options`, `suits`): a
/// [`Method`] id, or the baseline `separate`, which runs on vmf's bake
/// (it is vmf with the footprint's mean colour).
fn bake_method_arg(method: &str) -> PyResult<Method> {
    if method == filter::SEPARATE {
        return Ok(Method::Vmf);
    }
    method.parse().map_err(|e: String| value_err(format!("method: {e}, or the baseline {}", filter::SEPARATE)))
}

/// The cluster mode argument, worded as `--clusters`'s error.
fn clusters_arg(s: &str) -> PyResult<ClusterMode> {
    s.parse::<ClusterMode>().map_err(|e| value_err(format!("clusters: {e}")))
}

/// The bake options of `k`, `clusters`, `covariance` and `seed`, checked
/// as `fiberlod bake` checks them (`BakeOptions::validate`, its `-k`
/// message as `k: …`).
pub fn bake_options_arg(
    k: &Bound<'_, PyAny>,
    clusters: &str,
    covariance: bool,
    seed: Option<&Bound<'_, PyAny>>,
) -> PyResult<BakeOptions> {
    let k = k_arg(k)?;
    let opts = BakeOptions {
        k,
        mode: clusters_arg(clusters)?,
        covariance,
        seed: seed.map(seed_arg).transpose()?.unwrap_or(1),
    };
    opts.validate().py()?;
    Ok(opts)
}

/// `k` as a cluster count, with `BakeOptions::validate`'s message for
/// any integer out of range (negative ones included).
pub fn k_arg(k: &Bound<'_, PyAny>) -> PyResult<usize> {
    let v: i64 = k.extract().map_err(|_| {
        value_err(format!("k: {} is not an integer", k.repr().map(|r| r.to_string()).unwrap_or_default()))
    })?;
    if !(1..=fiberlod::bake::K_MAX as i64).contains(&v) {
        return Err(value_err(format!(
            "k: K = {v} is out of range: fiberlod supports 1..={} clusters",
            fiberlod::bake::K_MAX
        )));
    }
    Ok(v as usize)
}

/// Bakes a tangent map (``fiberlod bake``, ``fiberlod.bake.Bake::new``):
/// ``k`` clusters (1..=64), ``clusters`` "adaptive" (seeded spherical
/// k-means, ours) or "fixed" (spherical Fibonacci, the paper's),
/// ``covariance`` whether each cluster's second moment is stored (vmf then
/// uses anisotropic spreads), ``seed`` seeds k-means. ``tangents`` is an
/// array ((H, W, 3), or (H, W, 4) with coverage), a .png/.exr path or
/// ``"builtin:<pattern>"``, and must be square with a power-of-two side.
///
/// ``colour`` is the yarn's linear RGB per texel, (H, W, 3) in [0, 1]:
/// the bake then stores colour statistics (``Bake.has_colour``) and every
/// filter colours TT and D. It replaces any colour the source brought (a
/// map file's ``<stem>.colour.png``, a ``builtin:`` fabric's yarns, a
/// ``Bake``'s colour).
///
/// ``fiberlod.bake_options(method)`` gives the options each method is
/// defined on (vmf-paper: fixed clusters without covariance).
#[pyfunction]
#[pyo3(signature = (tangents, k = None, clusters = "adaptive", seed = None, *, covariance = true, colour = None))]
#[pyo3(text_signature = "(tangents, k=16, clusters='adaptive', seed=1, *, covariance=True, colour=None)")]
#[allow(clippy::too_many_arguments)]
pub fn bake(
    py: Python<'_>,
    tangents: &Bound<'_, PyAny>,
    k: Option<&Bound<'_, PyAny>>,
    clusters: &str,
    seed: Option<&Bound<'_, PyAny>>,
    covariance: bool,
    colour: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyBake> {
    // `fiberlod bake`'s order (commands/bake.rs): the map, the options, its size.
    let (map, label) = map_arg_coloured(tangents, "tangents", colour)?;
    let k_default = 16usize.into_pyobject(py)?.into_any();
    let opts = bake_options_arg(k.unwrap_or(&k_default), clusters, covariance, seed)?;
    map.require_pow2_square(std::path::Path::new(&label)).py()?;
    let b = py.detach(|| Bake::new(&map, opts)).py()?;
    Ok(PyBake { bake: Arc::new(b) })
}

/// The bake ``method`` is defined on (``fiberlod.Method::bake_options``),
/// as keyword arguments of ``bake``: fixed clusters without covariance for
/// vmf-paper (as in the paper), adaptive clusters with covariance for the
/// others. ``fiberlod render-ortho`` bakes so when it bakes on the fly.
/// Returns ``{"k", "clusters", "seed", "covariance"}``.
#[pyfunction]
#[pyo3(signature = (method, k = None, seed = None))]
#[pyo3(text_signature = "(method, k=16, seed=1)")]
pub fn bake_options<'py>(
    py: Python<'py>,
    method: &str,
    k: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = bake_method_arg(method)?;
    let k = k.map(k_arg).transpose()?.unwrap_or(16);
    let o = m.bake_options(k, seed.map(seed_arg).transpose()?.unwrap_or(1));
    options_dict(py, &o)
}

fn options_dict<'py>(py: Python<'py>, o: &BakeOptions) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("k", o.k)?;
    d.set_item("clusters", o.mode.name())?;
    d.set_item("seed", o.seed)?;
    d.set_item("covariance", o.covariance)?;
    Ok(d)
}

/// Reads and validates a ``.flbake`` file (``fiberlod.bake.file::load``).
/// ``OSError`` when it cannot be read, ``ValueError`` naming the file and
/// what is wrong when it is not a valid bake.
#[pyfunction]
pub fn load_bake(py: Python<'_>, path: PathBuf) -> PyResult<PyBake> {
    let b = py.detach(|| bakefile::load(&path)).py()?;
    Ok(PyBake { bake: Arc::new(b) })
}

#[pymethods]
impl PyBake {
    /// Writes the ``.flbake`` file, whole or not at all
    /// (``fiberlod.bake.file::save``). Folders are not created.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| bakefile::save(&self.bake, &path)).py()
    }

    /// Level 0's side in texels (the map's).
    #[getter]
    fn size(&self) -> u32 {
        self.bake.size()
    }

    /// How many MIP levels (level 0 is the map; the last is 1×1).
    #[getter]
    fn levels(&self) -> usize {
        self.bake.levels.len()
    }

    /// The coarsest LoD, ``levels - 1``.
    #[getter]
    fn max_lod(&self) -> f32 {
        self.bake.max_lod()
    }

    /// Clusters per texel K.
    #[getter]
    fn k(&self) -> usize {
        self.bake.k()
    }

    /// How the cluster directions were chosen: "adaptive" or "fixed".
    #[getter]
    fn clusters(&self) -> &'static str {
        self.bake.options.mode.name()
    }

    /// Whether each cluster's second moment is stored.
    #[getter]
    fn covariance(&self) -> bool {
        self.bake.has_covariance()
    }

    /// The k-means seed it was baked with.
    #[getter]
    fn seed(&self) -> u64 {
        self.bake.options.seed
    }

    /// The options it was baked with, as ``bake``'s keyword arguments.
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        options_dict(py, &self.bake.options)
    }

    /// The K unit cluster directions, float32 of shape (K, 3).
    #[getter]
    fn directions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let data = self.bake.dirs.iter().flat_map(|d| d.to_array()).collect();
        to_numpy(py, data, &[self.bake.dirs.len(), 3])
    }

    /// The map it was baked from (level 0): (H, W, 3) tangents, or
    /// (H, W, 4) with coverage when ``coverage=True``.
    #[pyo3(signature = (*, coverage = false))]
    fn tangents<'py>(&self, py: Python<'py>, coverage: bool) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        map_to_numpy(py, &self.map()?, coverage)
    }

    /// Whether the bake carries yarn colour (``fiberlod.bake.Bake::has_colour``):
    /// it was baked from a coloured map, and every filter colours TT and D.
    #[getter]
    fn has_colour(&self) -> bool {
        self.bake.has_colour()
    }

    /// The linear RGB yarn colour of level 0, (H, W, 3) float32 in [0, 1]:
    /// the colour it was baked with; ``None`` for an uncoloured bake.
    fn colour<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArrayDyn<f32>>>> {
        colour_to_numpy(py, &self.map()?)
    }

    /// Whether this bake is the one ``method`` is defined on
    /// (``bake_options(method)``'s cluster mode and covariance; separate's
    /// are vmf's). Every
    /// method runs on every bake, as in the library: vmf without
    /// covariance uses isotropic spreads, vmf-paper reads any clusters.
    fn suits(&self, method: &str) -> PyResult<bool> {
        let m = bake_method_arg(method)?;
        let want = m.bake_options(self.bake.k(), self.bake.options.seed);
        Ok(want.mode == self.bake.options.mode && want.covariance == self.bake.has_covariance())
    }

    /// What ``fiberlod inspect FILE.flbake`` prints, as numbers: ``size``,
    /// ``levels``, ``k``, ``clusters`` (the mode), ``seed``,
    /// ``covariance``, ``colour`` (``has_colour``), ``coverage_mean`` (the 1×1 level's mean coverage),
    /// ``format_version``, ``bytes`` (in memory and on disk, less the
    /// header) and ``full_bytes`` (the full pyramid), the GPU layout
    /// (``gpu_layers``, ``gpu_bytes_rgba16f``, ``gpu_bytes_rgba32f``,
    /// ``gpu_method_bytes``: rgba16float bytes of the layers each method
    /// reads), and per cluster, in order: ``directions`` (x, y, z),
    /// ``occupancy`` (its share of the coverage, a fraction),
    /// ``mean_resultant_length`` (|r̄|) and ``kappa`` (κ of its vMF).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        // `fiberlod inspect`'s inspect_bake and print_layouts (commands/inspect.rs).
        let b = &*self.bake;
        let top = b.dense_level(b.levels.len() - 1);
        let d = PyDict::new(py);
        d.set_item("size", b.size())?;
        d.set_item("levels", b.levels.len())?;
        d.set_item("k", b.k())?;
        d.set_item("clusters", b.options.mode.name())?;
        d.set_item("seed", b.options.seed)?;
        d.set_item("covariance", b.has_covariance())?;
        d.set_item("colour", b.has_colour())?;
        d.set_item("coverage_mean", top.mean[0][3])?;
        d.set_item("format_version", bakefile::VERSION)?;
        d.set_item("bytes", b.bytes())?;
        d.set_item("full_bytes", b.full_bytes())?;
        let layout = LayerLayout::of(b);
        let texels: u64 = b.levels.iter().map(|l| u64::from(l.width * l.height)).sum();
        let layer_bytes = |layers: u32, texel: u64| u64::from(layers) * texels * texel;
        d.set_item("gpu_layers", layout.count())?;
        d.set_item("gpu_bytes_rgba16f", layer_bytes(layout.count(), 8))?;
        d.set_item("gpu_bytes_rgba32f", layer_bytes(layout.count(), 16))?;
        let per = PyDict::new(py);
        for m in Method::ALL {
            per.set_item(m.name(), layer_bytes(layout.method_layers(m), 8))?;
        }
        d.set_item("gpu_method_bytes", per)?;
        let total = top.mean[0][3].max(1e-30);
        let (mut dirs, mut occ, mut rlen, mut kappa) = (vec![], vec![], vec![], vec![]);
        for (j, dir) in b.dirs.iter().enumerate() {
            let cl = top.clusters[j];
            let (r, k) = if cl[3] > 0.0 {
                let r = Vec3::new(cl[0], cl[1], cl[2]).length() / cl[3];
                (r, fiberlod::vmf::kappa_from_r(r))
            } else {
                (0.0, 0.0)
            };
            dirs.push((dir.x, dir.y, dir.z));
            occ.push(cl[3] / total);
            rlen.push(r);
            kappa.push(k);
        }
        d.set_item("directions", dirs)?;
        d.set_item("occupancy", occ)?;
        d.set_item("mean_resultant_length", rlen)?;
        d.set_item("kappa", kappa)?;
        Ok(d)
    }

    /// The filtered BCSDF response of footprints, vectorised: each row of
    /// ``uv`` (shape (..., 2), texture coordinates, one tile = [0, 1)²,
    /// wrapping) is looked up at its ``lod`` (a scalar or shape (...)),
    /// trilinearly as a GPU sampler would (``Bake::sample``), and shaded by
    /// ``method`` (naive, toksvig, moments, vmf-paper, vmf, the baseline
    /// separate, or a vmf variant such as vmf:near; ``FILTERS``) for ``wi`` and ``wo`` (unit directions, (3,)
    /// for all rows or (..., 3) per row). Returns float32 radiance under
    /// unit irradiance, shape (..., 3). At the plane-ortho pixel centres this
    /// is ``render_ortho``, value for value.
    ///
    /// Any bake serves any method, as in the library (``suits`` says
    /// whether it is the method's own); ``lod`` must lie in 0..=max_lod.
    #[pyo3(signature = (method, uv, lod, wi, wo, material = None))]
    #[pyo3(text_signature = "(self, method, uv, lod, wi, wo, material='demo')")]
    #[allow(clippy::too_many_arguments)]
    fn filter<'py>(
        &self,
        py: Python<'py>,
        method: &str,
        uv: &Bound<'py, PyAny>,
        lod: &Bound<'py, PyAny>,
        wi: &Bound<'py, PyAny>,
        wo: &Bound<'py, PyAny>,
        material: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let params = material.map(material_arg).transpose()?.unwrap_or_default();
        let f = filter_arg(method, params)?;
        let uv = F32Array::new(uv, "uv")?;
        if uv.shape.last() != Some(&2) {
            return Err(value_err(format!("uv: expected shape (N, 2), got shape {}", uv.shape_str())));
        }
        let lead = uv.shape[..uv.shape.len() - 1].to_vec();
        let n: usize = lead.iter().product();
        if let Some(i) = uv.data.iter().position(|v| !v.is_finite()) {
            let row = i / 2;
            return Err(value_err(format!(
                "uv: row {row}: ({}, {}) is not finite",
                uv.data[2 * row],
                uv.data[2 * row + 1]
            )));
        }
        let lods = F32Array::new(lod, "lod")?;
        let lods = if lods.shape.is_empty() {
            vec![lods.data[0]; n]
        } else if lods.shape == lead {
            lods.data
        } else {
            return Err(value_err(format!(
                "lod: shape {} does not match uv's {} (give one LoD, or one per row)",
                lods.shape_str(),
                shape_str(&lead)
            )));
        };
        for &l in &lods {
            self.bake.check_lod(l).py()?;
        }
        let per_row = |name: &str, obj: &Bound<'py, PyAny>| -> PyResult<Vec<Vec3>> {
            let (d, shape) = dirs_arg(obj, name)?;
            if shape.is_empty() {
                Ok(vec![d[0]; n])
            } else if shape == lead {
                Ok(d)
            } else {
                Err(value_err(format!(
                    "{name}: shape {} does not match uv's {} (give one direction (3,), or one per row)",
                    shape_str(&[&shape[..], &[3]].concat()),
                    shape_str(&lead)
                )))
            }
        };
        let (wi, wo) = (per_row("wi", wi)?, per_row("wo", wo)?);
        let bake = &*self.bake;
        let f: &dyn fiberlod::Filter = f.as_ref();
        let out: Vec<f32> = py.detach(|| {
            let channels = f.channels();
            let mut out = vec![0f32; 3 * n];
            out.par_chunks_mut(3).enumerate().for_each_init(Stats::default, |stats, (i, px)| {
                bake.sample(uv.data[2 * i], uv.data[2 * i + 1], lods[i], channels, stats);
                px.copy_from_slice(&f.eval(stats, wi[i], wo[i]).to_array());
            });
            out
        });
        to_numpy(py, out, &[&lead[..], &[3]].concat())
    }

    fn __repr__(&self) -> String {
        let b = &self.bake;
        format!(
            "<fiberlod.Bake {n}×{n}, {} levels, K = {}, {} clusters (seed {}), covariance {}, colour {}>",
            b.levels.len(),
            b.k(),
            b.options.mode.name(),
            b.options.seed,
            if b.has_covariance() { "yes" } else { "no" },
            if b.has_colour() { "yes" } else { "no" },
            n = b.size()
        )
    }
}
