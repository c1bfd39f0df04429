//! Importing meshes: Wavefront OBJ and glTF 2.0 (`.gltf`/`.glb`), with UVs.
//! Files without tangents get MikkTSpace tangents; files without normals get
//! area-weighted vertex normals. Every error names the file.

use crate::mesh::{frame_about_normal, rotate_uv, vertex_uv_gradients, Mesh, Vertex};
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::path::Path;

/// How a scene maps its texture onto a mesh's UVs: `tiles · R(θ) · uv`
/// ([`rotate_uv`], about the UV origin), applied before the frames are
/// built, so that a turned map turns the fibres with it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvMap {
    /// Map tiles across the mesh's UV range (`texture.tiles`).
    pub tiles: f32,
    /// The map's turn in degrees (`texture.rotation_deg`).
    pub rotation_deg: f32,
}

impl UvMap {
    /// The file's UVs as they are.
    pub const IDENTITY: UvMap = UvMap { tiles: 1.0, rotation_deg: 0.0 };
}

/// A loaded mesh, and what of the file was left out of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    pub mesh: Mesh,
    /// One line for each object, group or primitive skipped because it
    /// has no texture coordinates, naming the file and it: the caller
    /// prints them as warnings.
    pub skipped: Vec<String>,
    /// The drawn triangles by the part of the file they came from, in
    /// index order, covering every index once: a glTF file's primitives
    /// each with its material; one part for an OBJ file or a procedural
    /// mesh.
    pub parts: Vec<MeshPart>,
}

/// A run of a mesh's indices from one part of its file.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshPart {
    /// The part, e.g. `mesh 0 'Shirt' primitive 1`.
    pub label: String,
    /// Its glTF material's index (`None`: the file gives none).
    pub material: Option<usize>,
    /// That material, named: `material 0 'Buttons'`, or `no material`.
    pub material_label: String,
    /// Its indices in [`Mesh::indices`].
    pub indices: std::ops::Range<u32>,
}

impl MeshPart {
    /// The one part of a mesh drawn whole.
    pub fn whole(mesh: &Mesh) -> MeshPart {
        MeshPart {
            label: "the mesh".into(),
            material: None,
            material_label: "no material".into(),
            indices: 0..mesh.indices.len() as u32,
        }
    }
}

/// Loads `.obj`, `.gltf` or `.glb` (by extension) with the UVs as the
/// file gives them, printing a `warning:` line on stderr for each part
/// skipped ([`load_mapped`]).
pub fn load(path: &Path) -> Result<Mesh, String> {
    let loaded = load_mapped(path, UvMap::IDENTITY)?;
    for w in &loaded.skipped {
        eprintln!("warning: {w}");
    }
    Ok(loaded.mesh)
}

/// Loads `.obj`, `.gltf` or `.glb` (by extension), its UVs mapped by `map`
/// before the frames are built. Objects, groups and primitives without
/// texture coordinates are left out and named in [`Loaded::skipped`]; a
/// file none of whose parts has them is refused.
pub fn load_mapped(path: &Path, map: UvMap) -> Result<Loaded, String> {
    let name = path.display();
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let mut raw = match ext.as_str() {
        "obj" => load_obj(path),
        "gltf" | "glb" => load_gltf(path),
        _ => Err(format!("unknown mesh format '.{ext}' (expected .obj, .gltf or .glb)")),
    }
    // The file readers' errors name the file already.
    .map_err(|e| if e.starts_with(&format!("{name}: ")) { e } else { format!("{name}: {e}") })?;
    if map != UvMap::IDENTITY {
        for uv in &mut raw.uvs {
            *uv = map.tiles * rotate_uv(*uv, map.rotation_deg);
        }
        // The file's tangents follow its own UVs' dP/du: a turned map
        // needs MikkTSpace's for the turned ones.
        if map.rotation_deg != 0.0 {
            raw.tangents.clear();
        }
    }
    // An OBJ object split by `usemtl` comes as several parts of one name.
    raw.skipped.dedup();
    let skipped = std::mem::take(&mut raw.skipped).into_iter().map(|s| format!("{name}: skipped {s}")).collect();
    let mut parts = std::mem::take(&mut raw.parts);
    let mesh = raw.into_mesh().map_err(|e| format!("{name}: {e}"))?;
    if parts.is_empty() {
        parts.push(MeshPart::whole(&mesh));
    }
    Ok(Loaded { mesh, skipped, parts })
}

/// Triangles with optional normals and tangents, before frames are built.
#[derive(Default)]
struct Raw {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    /// xyz and handedness, as glTF stores them.
    tangents: Vec<Vec4>,
    indices: Vec<u32>,
    /// The parts left out for want of UVs, each with why.
    skipped: Vec<String>,
    /// The parts drawn (glTF primitives; none for OBJ: one whole part).
    parts: Vec<MeshPart>,
}

/// The largest mesh file read (OBJ, glTF, GLB, or a glTF buffer): 4 GiB.
const MAX_MESH: u64 = fiberlod::fs::MAX_INPUT;

/// The bytes of `path`, a bounded regular file ([`fiberlod::fs::read_regular`]).
pub(crate) fn read_bounded(path: &Path) -> Result<Vec<u8>, String> {
    fiberlod::fs::read_regular(path, MAX_MESH).map_err(|e| e.to_string())
}

/// The triangles of one face of `n` corners, as offsets into the face, in
/// a zigzag strip (0, 1, n−1), (1, n−2, n−1), (1, 2, n−2), …: the same
/// surface as a fan for a convex face, but no corner is shared by more
/// than four triangles. A fan gives its first corner n − 2 of them, which
/// makes MikkTSpace's tangent generation quadratic in n (an OBJ face of
/// 200,000 corners ran past 120 s).
fn strip(n: usize, out: &mut Vec<[usize; 3]>) {
    let (mut lo, mut hi) = (0usize, n - 1);
    let mut left = true;
    while hi - lo >= 2 {
        if left {
            out.push([lo, lo + 1, hi]);
            lo += 1;
        } else {
            out.push([lo, hi - 1, hi]);
            hi -= 1;
        }
        left = !left;
    }
}

/// An OBJ's triangles. Faces of any size are split by [`strip`]; the
/// material library (`mtllib`) is not read: fiberlod takes its material
/// from the scene file.
fn load_obj(path: &Path) -> Result<Raw, String> {
    let bytes = read_bounded(path)?;
    let opts = tobj::LoadOptions { single_index: true, triangulate: false, ..Default::default() };
    let no_materials = |_: &Path| -> tobj::MTLLoadResult { Ok(Default::default()) };
    let (models, _) =
        tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes[..]), &opts, no_materials).map_err(|e| e.to_string())?;
    let mut raw = Raw::default();
    let mut all_normals = true;
    let mut tris = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        if m.indices.is_empty() {
            continue;
        }
        if m.texcoords.len() != 2 * n {
            raw.skipped.push(format!("object '{}': it has no texture coordinates (vt)", model.name));
            continue;
        }
        all_normals &= m.normals.len() == 3 * n;
        let base = raw.positions.len() as u32;
        raw.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        raw.normals.extend(m.normals.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        // OBJ's v points up; the tangent map's rows (and glTF's v) point down.
        raw.uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])));
        // Without face arities every face is a triangle.
        let arities: Vec<usize> = if m.face_arities.is_empty() {
            vec![3; m.indices.len() / 3]
        } else {
            m.face_arities.iter().map(|&a| a as usize).collect()
        };
        let mut at = 0;
        for a in arities {
            let face = m.indices.get(at..at + a).ok_or("a face runs past the mesh's indices")?;
            tris.clear();
            if a >= 3 {
                strip(a, &mut tris);
            }
            raw.indices.extend(tris.iter().flat_map(|t| t.map(|k| face[k] + base)));
            at += a;
        }
    }
    if raw.positions.is_empty() && !raw.skipped.is_empty() {
        let mut names: Vec<String> = models.iter().map(|m| format!("'{}'", m.name)).collect();
        names.dedup();
        return Err(format!(
            "no object has texture coordinates (vt) ({}); fiberlod maps tangents through UVs: unwrap the mesh \
and export it with UVs",
            names.join(", ")
        ));
    }
    if !all_normals {
        raw.normals.clear();
    }
    Ok(raw)
}

/// Standard base64 (RFC 4648 §4, padding optional), as glTF's `data:` URIs
/// hold buffers.
fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let body = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    for chunk in body.chunks(4) {
        if chunk.len() == 1 {
            return Err("the base64 data ends in a lone character".into());
        }
        let mut v = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            let d = value(c).ok_or_else(|| format!("'{}' is not a base64 character", c as char))?;
            v |= d << (18 - 6 * i);
        }
        out.extend_from_slice(&v.to_be_bytes()[1..chunk.len()]);
    }
    Ok(out)
}

/// A relative URI with its `%XX` escapes decoded (glTF's URIs are RFC 3986).
fn percent_decode(uri: &str) -> Result<String, String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = uri.get(i + 1..i + 3).and_then(|h| u8::from_str_radix(h, 16).ok());
            out.push(hex.ok_or_else(|| format!("uri '{uri}': a '%' not followed by two hex digits"))?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("uri '{uri}' is not UTF-8 once decoded"))
}

/// The bytes a glTF URI names: a base64 `data:` URI, or a file beside the
/// glTF (`base` is its folder; a bounded regular file).
pub(crate) fn uri_bytes(uri: &str, base: &Path) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest.split_once(";base64,").ok_or("a data URI that is not base64")?;
        base64_decode(data)
    } else if uri.contains("://") {
        Err(format!("uri '{uri}': only files beside the glTF and data URIs are read"))
    } else {
        read_bounded(&base.join(percent_decode(uri)?))
    }
}

/// Every buffer of `doc`: the GLB's binary chunk, a `data:` URI, or a file
/// beside the glTF (a bounded regular file). Images are not read here.
pub(crate) fn gltf_buffers(doc: &gltf::Document, blob: Option<Vec<u8>>, base: &Path) -> Result<Vec<Vec<u8>>, String> {
    let mut blob = blob;
    let mut out = Vec::new();
    for b in doc.buffers() {
        let at = format!("buffer {}", b.index());
        let data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or(format!("{at}: the file has no binary chunk"))?,
            gltf::buffer::Source::Uri(uri) => uri_bytes(uri, base).map_err(|e| format!("{at}: {e}"))?,
        };
        if data.len() < b.length() {
            return Err(format!("{at}: byteLength is {}, but its data has {} bytes", b.length(), data.len()));
        }
        out.push(data);
    }
    Ok(out)
}

/// Refuses an accessor whose elements run past its buffer view, or a view
/// that runs past its buffer: the reader would otherwise read nothing and
/// the primitive be drawn as if the attribute (or its indices) were absent.
fn check_accessor(a: &gltf::Accessor, buffers: &[Vec<u8>], at: &str, what: &str) -> Result<(), String> {
    let Some(view) = a.view() else {
        return Err(format!(
            "{at}: the {what} accessor {} has no buffer view (sparse-only accessors are not read)",
            a.index()
        ));
    };
    let buffer = view.buffer();
    let data = buffers.get(buffer.index()).map_or(0, |d| d.len()) as u64;
    let view_end = view.offset() as u64 + view.length() as u64;
    if view_end > (buffer.length() as u64).min(data) {
        return Err(format!(
            "{at}: buffer view {} (bytes {}..{view_end}) runs past buffer {} ({} bytes)",
            view.index(),
            view.offset(),
            buffer.index(),
            (buffer.length() as u64).min(data)
        ));
    }
    let elem = a.size() as u64;
    let stride = view.stride().map_or(elem, |s| s as u64);
    let count = a.count() as u64;
    let need = if count == 0 { 0 } else { a.offset() as u64 + stride * (count - 1) + elem };
    if need > view.length() as u64 {
        return Err(format!(
            "{at}: the {what} accessor {} ({count} elements of {elem} bytes from offset {}) needs {need} bytes of \
buffer view {}, which has {}",
            a.index(),
            a.offset(),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// The glTF extensions the loader honours when a file requires them.
const HONOURED: &[&str] = &["KHR_texture_transform"];

/// Draco mesh compression, which the loader cannot decode.
const DRACO: &str = "KHR_draco_mesh_compression";

/// Why a Draco-compressed file is refused, and what to do.
fn draco_refusal() -> String {
    format!(
        "its meshes are compressed with {DRACO} (Draco), which fiberlod cannot decode: decompress it first \
(`npx @gltf-transform/cli copy in.glb out.glb` writes it uncompressed) or re-export it without Draco compression"
    )
}

/// Refuses, in one line, a file that requires an extension the loader
/// cannot honour: Draco with what to do, any other naming it.
fn check_required_extensions(doc: &gltf::Document) -> Result<(), String> {
    if doc.extensions_required().any(|e| e == DRACO) {
        return Err(draco_refusal());
    }
    let unknown: Vec<&str> = doc.extensions_required().filter(|e| !HONOURED.contains(e)).collect();
    if !unknown.is_empty() {
        return Err(format!(
            "it requires the glTF extension{} {}, which fiberlod cannot read (of the required ones it honours {}): \
re-export the file without {}",
            if unknown.len() > 1 { "s" } else { "" },
            unknown.join(", "),
            HONOURED.join(", "),
            if unknown.len() > 1 { "them" } else { "it" }
        ));
    }
    Ok(())
}

/// `what` with its name after it where it has one, e.g. `mesh 0 'Belt'`.
fn named(what: String, name: Option<&str>) -> String {
    match name {
        Some(n) if !n.is_empty() => format!("{what} '{n}'"),
        _ => what,
    }
}

/// The UV set a primitive's map follows and how to transform it: its
/// material's base colour texture's `texCoord` (0 without one) and that
/// texture's `KHR_texture_transform`, as `(matrix, offset)` with
/// `uv' = matrix · uv + offset` (the extension's `T · R · S`).
fn material_uv(prim: &gltf::Primitive, at: &str) -> Result<(u32, Option<(glam::Mat2, Vec2)>), String> {
    let material = prim.material();
    let Some(info) = material.pbr_metallic_roughness().base_color_texture() else { return Ok((0, None)) };
    let Some(t) = info.texture_transform() else { return Ok((info.tex_coord(), None)) };
    let (offset, rotation, scale) = (Vec2::from(t.offset()), t.rotation(), Vec2::from(t.scale()));
    let (s, c) = rotation.sin_cos();
    // Columns: R·S's images of (1, 0) and (0, 1), R = [[c, s], [−s, c]].
    let m = glam::Mat2::from_cols(Vec2::new(c, -s) * scale.x, Vec2::new(s, c) * scale.y);
    let material =
        named(format!("material {}", material.index().map_or("default".into(), |i| i.to_string())), material.name());
    if !(m.is_finite() && offset.is_finite()) {
        return Err(format!("{at}: {material}: its KHR_texture_transform is not finite"));
    }
    if m.determinant().abs() < 1e-12 {
        return Err(format!(
            "{at}: {material}: its KHR_texture_transform's scale {:?} collapses the UVs",
            scale.to_array()
        ));
    }
    Ok((t.tex_coord().unwrap_or(info.tex_coord()), Some((m, offset))))
}

fn load_gltf(path: &Path) -> Result<Raw, String> {
    let bytes = read_bounded(path)?;
    let gltf::Gltf { document: doc, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| e.to_string())?;
    drop(bytes);
    // The extensions first: a required one the glTF crate does not know
    // would otherwise be one of many validation errors.
    check_required_extensions(&doc)?;
    // Used but not required, Draco may come with uncompressed accessors to
    // fall back on; an accessor without a view has its data only in the
    // compressed buffer (and fails validation, once per accessor).
    if doc.extensions_used().any(|e| e == DRACO) && doc.accessors().any(|a| a.view().is_none()) {
        return Err(draco_refusal());
    }
    let doc = gltf::Document::from_json(doc.into_json()).map_err(|e| e.to_string())?;
    let buffers = gltf_buffers(&doc, blob, path.parent().unwrap_or(Path::new("")))?;
    let mut raw = Raw::default();
    let mut missing_normals = false;
    let mut missing_tangents = false;
    let mut triangle_prims = 0usize;
    let scene = doc.default_scene().or_else(|| doc.scenes().next()).ok_or("the file has no scene")?;
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    // glTF's nodes form trees: a node met twice is its own ancestor, or has
    // two parents, and would be walked forever or twice.
    let mut seen = vec![false; doc.nodes().len()];
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(format!(
                "node {} is reached twice (it is its own ancestor, or has two parents): glTF nodes must form trees",
                node.index()
            ));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(format!("node {}: its transform is not finite", node.index()));
        }
        stack.extend(node.children().map(|c| (c, world)));
        let Some(mesh) = node.mesh() else { continue };
        let normal_m = Mat3::from_mat4(world).inverse().transpose();
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            triangle_prims += 1;
            let at = format!("{} primitive {}", named(format!("mesh {}", mesh.index()), mesh.name()), prim.index());
            let (set, transform) = material_uv(&prim, &at)?;
            if prim.get(&gltf::Semantic::TexCoords(set)).is_none() {
                raw.skipped.push(format!("{at}: it has no TEXCOORD_{set}"));
                continue;
            }
            // Every accessor read is checked against its view and buffer
            // first: the reader returns nothing for one that runs past them.
            let mut accessors: Vec<(gltf::Accessor, String)> = Vec::new();
            for (semantic, a) in prim.attributes() {
                let what = match semantic {
                    gltf::Semantic::Positions => "POSITION".to_string(),
                    gltf::Semantic::Normals => "NORMAL".to_string(),
                    gltf::Semantic::Tangents => "TANGENT".to_string(),
                    gltf::Semantic::TexCoords(n) if n == set => format!("TEXCOORD_{n}"),
                    _ => continue,
                };
                accessors.push((a, what));
            }
            accessors.extend(prim.indices().map(|a| (a, "index".to_string())));
            for (a, what) in &accessors {
                check_accessor(a, &buffers, &at, what)?;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let pos: Vec<Vec3> =
                reader.read_positions().ok_or(format!("{at} has no POSITION"))?.map(Vec3::from).collect();
            let count = |what: &str, n: usize| {
                if n == pos.len() {
                    Ok(())
                } else {
                    Err(format!("{at}: {what} has {n} elements but POSITION has {}", pos.len()))
                }
            };
            let mut uv: Vec<Vec2> = reader
                .read_tex_coords(set)
                .ok_or(format!("{at}: its TEXCOORD_{set} could not be read"))?
                .into_f32()
                .map(Vec2::from)
                .collect();
            count(&format!("TEXCOORD_{set}"), uv.len())?;
            if let Some((m, offset)) = transform {
                uv.iter_mut().for_each(|t| *t = m * *t + offset);
                // The file's tangents follow the untransformed UVs: only a
                // uniform positive scale (and an offset) keeps dP/du's
                // direction.
                let uniform = (m.x_axis.x - m.y_axis.y).abs() <= 1e-6 * m.x_axis.x.abs()
                    && m.x_axis.x > 0.0
                    && m.x_axis.y == 0.0
                    && m.y_axis.x == 0.0;
                missing_tangents |= !uniform;
            }
            let base = raw.positions.len() as u32;
            raw.positions.extend(pos.iter().map(|p| world.transform_point3(*p)));
            raw.uvs.extend(uv);
            match reader.read_normals() {
                Some(n) => {
                    let n: Vec<Vec3> = n.map(|n| normal_m * Vec3::from(n)).collect();
                    count("NORMAL", n.len())?;
                    raw.normals.extend(n);
                }
                None => missing_normals = true,
            }
            match reader.read_tangents() {
                Some(t) => {
                    let t: Vec<Vec4> =
                        t.map(|t| (Mat3::from_mat4(world) * Vec3::new(t[0], t[1], t[2])).extend(t[3])).collect();
                    count("TANGENT", t.len())?;
                    raw.tangents.extend(t);
                }
                None => missing_tangents = true,
            }
            let first = raw.indices.len() as u32;
            match reader.read_indices() {
                Some(i) => {
                    let i: Vec<u32> = i.into_u32().collect();
                    if let Some(bad) = i.iter().find(|&&i| i as usize >= pos.len()) {
                        return Err(format!("{at}: index {bad} is out of range ({} vertices)", pos.len()));
                    }
                    raw.indices.extend(i.iter().map(|i| i + base));
                }
                None if prim.indices().is_some() => return Err(format!("{at}: its indices could not be read")),
                None => raw.indices.extend(base..base + pos.len() as u32),
            }
            // A trailing incomplete triangle is not drawn.
            raw.indices.truncate(first as usize + (raw.indices.len() - first as usize) / 3 * 3);
            raw.parts.push(MeshPart {
                label: at.clone(),
                material: prim.material().index(),
                material_label: match prim.material().index() {
                    Some(i) => named(format!("material {i}"), prim.material().name()),
                    None => "no material".into(),
                },
                indices: first..raw.indices.len() as u32,
            });
        }
    }
    if raw.positions.is_empty() && triangle_prims > 0 && raw.skipped.len() == triangle_prims {
        return Err(format!(
            "no primitive has texture coordinates ({} skipped); fiberlod maps tangents through UVs: unwrap the \
mesh and export it with UVs",
            raw.skipped.join("; ")
        ));
    }
    if missing_normals {
        raw.normals.clear();
    }
    if missing_tangents || missing_normals {
        raw.tangents.clear();
    }
    Ok(raw)
}

/// Area-weighted vertex normals.
fn vertex_normals(p: &[Vec3], idx: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; p.len()];
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
        let f = (p[b] - p[a]).cross(p[c] - p[a]);
        for i in [a, b, c] {
            n[i] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Z)).collect()
}

struct Mikk<'a> {
    raw: &'a Raw,
    out: Vec<Vec4>,
}

impl bevy_mikktspace::Geometry for Mikk<'_> {
    fn num_faces(&self) -> usize {
        self.raw.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _: usize) -> usize {
        3
    }
    fn position(&self, f: usize, v: usize) -> [f32; 3] {
        self.raw.positions[self.raw.indices[3 * f + v] as usize].to_array()
    }
    fn normal(&self, f: usize, v: usize) -> [f32; 3] {
        self.raw.normals[self.raw.indices[3 * f + v] as usize].to_array()
    }
    fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
        self.raw.uvs[self.raw.indices[3 * f + v] as usize].to_array()
    }
    fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, f: usize, v: usize) {
        if let Some(t) = t {
            self.out[self.raw.indices[3 * f + v] as usize] = Vec4::from(t.tangent_encoded());
        }
    }
}

impl Raw {
    fn into_mesh(mut self) -> Result<Mesh, String> {
        let n = self.positions.len();
        if n == 0 || self.indices.is_empty() {
            return Err("the file holds no triangles".into());
        }
        if let Some(&i) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {i} is out of range ({n} vertices)"));
        }
        if self.uvs.len() != n {
            return Err(format!("{} texture coordinates for {n} vertices", self.uvs.len()));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(format!("vertex {i}: position is not finite"));
        }
        if let Some(i) = self.uvs.iter().position(|t| !t.is_finite()) {
            return Err(format!("vertex {i}: texture coordinate is not finite"));
        }
        if let Some(i) = self.normals.iter().position(|v| !v.is_finite() || v.length_squared() < 1e-12) {
            return Err(format!("vertex {i}: the file's normal {} is zero or not finite", self.normals[i]));
        }
        if let Some(i) = self.tangents.iter().position(|v| !v.is_finite() || v.truncate().length_squared() < 1e-12) {
            return Err(format!("vertex {i}: the file's tangent {} is zero or not finite", self.tangents[i]));
        }
        self.normals.iter_mut().for_each(|v| *v = v.normalize());
        let area = |t: &[u32]| {
            let p = |k: usize| self.positions[t[k] as usize];
            (p(1) - p(0)).cross(p(2) - p(0)).length()
        };
        let extent = self.positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
        if !self.indices.chunks_exact(3).any(|t| area(t) > 1e-12 * extent.max(1e-30).powi(2)) {
            return Err("every triangle has zero area".into());
        }
        if self.normals.len() != n {
            self.normals = vertex_normals(&self.positions, &self.indices);
        }
        if self.tangents.len() != n {
            // MikkTSpace works per face corner; vertices shared by faces get
            // one consistent tangent because the file already shares them.
            let mut m = Mikk { raw: &self, out: vec![Vec4::new(1.0, 0.0, 0.0, 1.0); n] };
            bevy_mikktspace::generate_tangents(&mut m).map_err(|e| format!("MikkTSpace failed: {e:?}"))?;
            self.tangents = m.out;
        }
        // dP/dv fixes which side B points to, whatever sign convention the
        // file's or MikkTSpace's tangents follow.
        let grads = vertex_uv_gradients(&self.positions, &self.uvs, &self.indices);
        let vertices = (0..n)
            .map(|i| {
                // T from the tangent, N from the file, B ⊥ both on dP/dv's side.
                let (tn, bn, nrm) = frame_about_normal(self.tangents[i].truncate(), self.normals[i], grads[i].1);
                Vertex {
                    position: self.positions[i].to_array(),
                    uv: self.uvs[i].to_array(),
                    tangent: tn.to_array(),
                    bitangent: bn.to_array(),
                    normal: nrm.to_array(),
                }
            })
            .collect();
        Ok(Mesh { vertices, indices: self.indices })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("fiberlod-mesh-{}-{name}", std::process::id()))
    }

    /// A unit quad in the z = 0 plane whose OBJ v runs along +y: after the
    /// flip to our v-down convention, MikkTSpace's frame must be T = +x,
    /// B = dP/dv = −y, and N = +z from the file's normals.
    #[test]
    fn obj_quad_gets_mikktspace_frames() {
        let p = tmp("quad.obj");
        std::fs::write(
            &p,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
        )
        .unwrap();
        let m = load(&p).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(m.indices.len(), 6);
        for v in &m.vertices {
            let (t, b, n) = (Vec3::from(v.tangent), Vec3::from(v.bitangent), Vec3::from(v.normal));
            assert!((t - Vec3::X).length() < 1e-4, "T {t}");
            assert!((n - Vec3::Z).length() < 1e-4, "N {n}");
            assert!((b + Vec3::Y).length() < 1e-4, "B {b}");
            assert!(t.dot(b).abs() < 1e-5);
        }
    }

    /// Writes `name.gltf` and `name.bin` into a fresh folder: a quad's
    /// POSITION (4), TEXCOORD_0 (`uvs`), NORMAL (`normals`, optional) and six
    /// u16 indices, with `nodes` as the node array (the scene holds node 0).
    /// Returns the .gltf's path.
    fn write_gltf(name: &str, uvs: &[[f32; 2]], normals: Option<&[[f32; 3]]>, nodes: &str) -> std::path::PathBuf {
        let dir = tmp(name);
        std::fs::create_dir_all(&dir).unwrap();
        let mut bin = Vec::new();
        let mut push = |vals: &[f32]| vals.iter().for_each(|c| bin.extend_from_slice(&c.to_le_bytes()));
        for p in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
            push(&p);
        }
        let uv_at = 48;
        uvs.iter().for_each(|t| push(t));
        let n_at = uv_at + 8 * uvs.len();
        normals.unwrap_or(&[]).iter().for_each(|n| push(n));
        let i_at = n_at + 12 * normals.map_or(0, |n| n.len());
        for i in [0u16, 1, 2, 0, 2, 3] {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
        let (normal_attr, normal_view, normal_acc, idx) = match normals {
            Some(n) => (
                r#","NORMAL":3"#.to_string(),
                format!(r#",{{"buffer":0,"byteOffset":{n_at},"byteLength":{}}}"#, 12 * n.len()),
                format!(r#",{{"bufferView":3,"componentType":5126,"count":{},"type":"VEC3"}}"#, n.len()),
                2,
            ),
            None => (String::new(), String::new(), String::new(), 2),
        };
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":{nodes},
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1{normal_attr}}},"indices":{idx}}}]}}],
"buffers":[{{"byteLength":{},"uri":"{name}.bin"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":{uv_at},"byteLength":{}}},{{"buffer":0,"byteOffset":{i_at},"byteLength":12}}{normal_view}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5126,"count":{},"type":"VEC2"}},{{"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}}{normal_acc}]}}"#,
            bin.len(),
            8 * uvs.len(),
            uvs.len()
        );
        let p = dir.join(format!("{name}.gltf"));
        std::fs::write(&p, json).unwrap();
        p
    }

    const QUAD_UVS: [[f32; 2]; 4] = [[0., 1.], [1., 1.], [1., 0.], [0., 0.]];

    #[test]
    fn gltf_quad_with_a_node_transform() {
        let p = write_gltf("quad", &QUAD_UVS, None, r#"[{"mesh":0,"translation":[5,0,0]}]"#);
        let m = load(&p).unwrap();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert_eq!(m.indices.len(), 6);
        // The node's translation is applied; normals come from the faces.
        assert!((m.vertices[0].position[0] - 5.0).abs() < 1e-6);
        for v in &m.vertices {
            assert!((Vec3::from(v.normal) - Vec3::Z).length() < 1e-4);
            assert!((Vec3::from(v.tangent) - Vec3::X).length() < 1e-4, "{:?}", v.tangent);
            // v decreases along +y in this file, so dP/dv = −y.
            assert!((Vec3::from(v.bitangent) + Vec3::Y).length() < 1e-4, "{:?}", v.bitangent);
        }
    }

    /// An accessor with fewer elements than POSITION is an error naming the
    /// file, the primitive and both counts (it used to index out of bounds).
    #[test]
    fn gltf_accessor_counts_must_match() {
        let p = write_gltf("short", &QUAD_UVS[..3], None, r#"[{"mesh":0}]"#);
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(
            e.contains("short.gltf") && e.contains("mesh 0 primitive 0: TEXCOORD_0 has 3 elements but POSITION has 4"),
            "{e}"
        );
        let p = write_gltf("short_n", &QUAD_UVS, Some(&[[0., 0., 1.]; 2]), r#"[{"mesh":0}]"#);
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("NORMAL has 2 elements but POSITION has 4"), "{e}");
    }

    /// A node that lists itself or an ancestor as a child is refused at
    /// once (it used to loop while memory grew).
    #[test]
    fn gltf_node_cycles_are_refused() {
        for (name, nodes) in
            [("self", r#"[{"mesh":0,"children":[0]}]"#), ("ring", r#"[{"children":[1]},{"mesh":0,"children":[0]}]"#)]
        {
            let p = write_gltf(name, &QUAD_UVS, None, nodes);
            let e = load(&p).unwrap_err();
            std::fs::remove_dir_all(p.parent().unwrap()).ok();
            assert!(e.contains(&format!("{name}.gltf")) && e.contains("reached twice"), "{e}");
        }
    }

    /// Zero normals in the file would shade black; they are an error naming
    /// the vertex.
    #[test]
    fn zero_normals_are_refused() {
        let p = write_gltf(
            "zeron",
            &QUAD_UVS,
            Some(&[[0., 0., 1.], [0., 0., 0.], [0., 0., 1.], [0., 0., 1.]]),
            r#"[{"mesh":0}]"#,
        );
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("zeron.gltf") && e.contains("vertex 1: the file's normal"), "{e}");
        let obj = tmp("flat.obj");
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n").unwrap();
        let e = load(&obj).unwrap_err();
        std::fs::remove_file(&obj).ok();
        assert!(e.contains("flat.obj") && e.contains("zero area"), "{e}");
    }

    /// An accessor that runs past its buffer view is refused naming it (an
    /// index accessor used to be read as "no indices" and drawn), and so is
    /// a view past its buffer.
    #[test]
    fn gltf_accessors_past_their_views_are_refused() {
        let p = write_gltf("longidx", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let json = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, json.replace(r#""componentType":5123,"count":6"#, r#""componentType":5123,"count":12"#))
            .unwrap();
        let e = load(&p).unwrap_err();
        assert!(
            e.contains("longidx.gltf")
                && e.contains("mesh 0 primitive 0: the index accessor 2 (12 elements of 2 bytes from offset 0) needs 24 bytes of buffer view 2, which has 12"),
            "{e}"
        );
        std::fs::write(&p, json.replace(r#""byteOffset":0,"byteLength":48"#, r#""byteOffset":0,"byteLength":4800"#))
            .unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("buffer view 0 (bytes 0..4800) runs past buffer 0"), "{e}");
    }

    /// Buffers are bounded regular files beside the glTF, or data URIs:
    /// one that is a link to a device is refused, not read until memory
    /// runs out; a data URI holds the same bytes as a file.
    #[cfg(unix)]
    #[test]
    fn gltf_buffers_are_bounded_files_or_data_uris() {
        let p = write_gltf("devbuf", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let bin = p.with_extension("bin");
        let bytes = std::fs::read(&bin).unwrap();
        let good = load(&p).unwrap();
        let json = std::fs::read_to_string(&p).unwrap();
        // The same bytes as base64 in a data URI.
        let b64: String = bytes
            .chunks(3)
            .flat_map(|c| {
                const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
                let v = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
                (0..4).map(move |i| if i <= c.len() { A[(v >> (18 - 6 * i) & 63) as usize] as char } else { '=' })
            })
            .collect();
        let data =
            json.replace(r#""uri":"devbuf.bin""#, &format!(r#""uri":"data:application/octet-stream;base64,{b64}""#));
        std::fs::write(&p, &data).unwrap();
        assert_eq!(load(&p).unwrap(), good, "a data URI reads as the file does");
        std::fs::write(&p, &json).unwrap();
        std::fs::remove_file(&bin).unwrap();
        std::os::unix::fs::symlink("/dev/zero", &bin).unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("devbuf.gltf: buffer 0: ") && e.contains("devbuf.bin: is a character device"), "{e}");
    }

    /// The mesh file itself must be a regular file; an OBJ's `mtllib` is not
    /// read at all (fiberlod's material comes from the scene), so one that
    /// names a FIFO or `/dev/zero` neither hangs nor eats memory.
    #[cfg(unix)]
    #[test]
    fn special_mesh_files_are_refused_and_mtllib_is_not_read() {
        let dir = tmp("special");
        std::fs::create_dir_all(&dir).unwrap();
        let obj = dir.join("m.obj");
        std::fs::write(&obj, "mtllib zero.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n")
            .unwrap();
        std::os::unix::fs::symlink("/dev/zero", dir.join("zero.mtl")).unwrap();
        assert_eq!(load(&obj).unwrap().indices.len(), 3);
        let link = dir.join("z.obj");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = load(&link).unwrap_err();
        assert!(e.contains("z.obj") && e.contains("character device"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// A face of n corners becomes n − 2 triangles covering the same area,
    /// no corner in more than four of them (a fan puts the first corner in
    /// all n − 2, and MikkTSpace's cost grows with the square of that:
    /// 200,000 corners ran past 120 s). The 200,000-corner disc loads.
    #[test]
    fn large_faces_are_split_into_strips() {
        for n in [3usize, 4, 5, 6, 7, 100, 2001] {
            let mut tris = Vec::new();
            strip(n, &mut tris);
            assert_eq!(tris.len(), n - 2, "n = {n}");
            let mut uses = vec![0; n];
            tris.iter().flatten().for_each(|&k| uses[k] += 1);
            assert!(uses.iter().all(|&u| (1..=4).contains(&u)), "n = {n}: {uses:?}");
            // The triangles of a regular n-gon keep its orientation and area.
            let corner = |k: usize| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                (a.cos(), a.sin())
            };
            let area: f64 = tris
                .iter()
                .map(|t| {
                    let (a, b, c) = (corner(t[0]), corner(t[1]), corner(t[2]));
                    let signed = ((b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1)) / 2.0;
                    assert!(signed > 0.0, "n = {n}: triangle {t:?} is flipped");
                    signed
                })
                .sum();
            let want = n as f64 / 2.0 * (std::f64::consts::TAU / n as f64).sin();
            assert!((area - want).abs() < 1e-9 * want, "n = {n}: area {area}, the polygon's {want}");
        }
        let n = 200_000;
        let mut text = String::new();
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            text += &format!("v {} {} 0\nvt {} {}\n", a.cos(), a.sin(), 0.5 + 0.5 * a.cos(), 0.5 + 0.5 * a.sin());
        }
        text += "f";
        for k in 1..=n {
            text += &format!(" {k}/{k}");
        }
        text.push('\n');
        let p = tmp("disc.obj");
        std::fs::write(&p, text).unwrap();
        let m = load(&p).unwrap();
        std::fs::remove_file(&p).ok();
        assert_eq!(m.indices.len(), 3 * (n - 2));
    }

    /// `json` (a glTF from [`write_gltf`]) with `top` added to its root
    /// object and `prim` to its primitive.
    fn with(json: &str, top: &str, prim: &str) -> String {
        json.replacen(r#"{"asset":{"version":"2.0"},"#, &format!(r#"{{"asset":{{"version":"2.0"}},{top},"#), 1)
            .replacen(r#""indices":2}"#, &format!(r#""indices":2{prim}}}"#), 1)
    }

    /// A material whose base colour texture carries `transform` (a
    /// KHR_texture_transform object), the extension required.
    fn transformed(json: &str, transform: &str) -> String {
        with(
            json,
            &format!(
                r#""extensionsUsed":["KHR_texture_transform"],"extensionsRequired":["KHR_texture_transform"],
"materials":[{{"name":"Denim","pbrMetallicRoughness":{{"baseColorTexture":{{"index":0,
"extensions":{{"KHR_texture_transform":{transform}}}}}}}}}],"textures":[{{"source":0}}],"images":[{{"uri":"unread.png"}}]"#
            ),
            r#","material":0"#,
        )
    }

    /// A file that requires KHR_texture_transform loads, its UVs mapped
    /// as the spec's `T · R · S` says, and its frames built from the mapped
    /// UVs: with a quarter turn, T follows the old dP/dv.
    #[test]
    fn gltf_texture_transform_is_honoured() {
        let p = write_gltf("ktt", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let json = std::fs::read_to_string(&p).unwrap();
        let quarter = std::f32::consts::FRAC_PI_2;
        std::fs::write(
            &p,
            transformed(&json, &format!(r#"{{"offset":[0.5,0.25],"rotation":{quarter},"scale":[2,3]}}"#)),
        )
        .unwrap();
        let m = load(&p).unwrap();
        for (v, uv) in m.vertices.iter().zip(QUAD_UVS) {
            // u' = 2u cos r + 3v sin r + 0.5, v' = −2u sin r + 3v cos r + 0.25.
            let want = Vec2::new(3.0 * uv[1] + 0.5, -2.0 * uv[0] + 0.25);
            assert!((Vec2::from(v.uv) - want).length() < 1e-5, "{:?} for {uv:?}, want {want}", v.uv);
            // u' grows along −y, v' along −x.
            assert!((Vec3::from(v.tangent) + Vec3::Y).length() < 1e-4, "T {:?}", v.tangent);
            assert!((Vec3::from(v.bitangent) + Vec3::X).length() < 1e-4, "B {:?}", v.bitangent);
        }
        // An offset alone moves the UVs and keeps the frame.
        std::fs::write(&p, transformed(&json, r#"{"offset":[0.5,0.25]}"#)).unwrap();
        let m = load(&p).unwrap();
        for (v, uv) in m.vertices.iter().zip(QUAD_UVS) {
            assert!((Vec2::from(v.uv) - Vec2::new(uv[0] + 0.5, uv[1] + 0.25)).length() < 1e-6);
            assert!((Vec3::from(v.tangent) - Vec3::X).length() < 1e-4);
        }
        // A scale of zero would collapse the UVs: refused, naming the material.
        std::fs::write(&p, transformed(&json, r#"{"scale":[0,1]}"#)).unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("ktt.gltf: mesh 0 primitive 0: material 0 'Denim'") && e.contains("collapses"), "{e}");
    }

    /// Any other required extension is refused in one line naming it (and
    /// the file); Draco, required or used, in one line saying what to do.
    #[test]
    fn unreadable_gltf_extensions_are_refused_in_one_line() {
        let p = write_gltf("ext", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let json = std::fs::read_to_string(&p).unwrap();
        let required =
            |exts: &str| with(&json, &format!(r#""extensionsUsed":[{exts}],"extensionsRequired":[{exts}]"#), "");
        std::fs::write(&p, required(r#""KHR_mesh_quantization""#)).unwrap();
        let e = load(&p).unwrap_err();
        assert!(e.contains("ext.gltf: it requires the glTF extension KHR_mesh_quantization,"), "{e}");
        assert!(!e.contains('\n'), "{e}");
        std::fs::write(&p, required(r#""KHR_texture_transform","EXT_meshopt_compression","KHR_mesh_quantization""#))
            .unwrap();
        let e = load(&p).unwrap_err();
        assert!(e.contains("extensions EXT_meshopt_compression, KHR_mesh_quantization,"), "{e}");
        for draco in [required(r#""KHR_draco_mesh_compression""#), {
            // Used but not required, its accessors without views: the
            // data is only in Draco's buffer.
            let j = with(
                &json,
                r#""extensionsUsed":["KHR_draco_mesh_compression"]"#,
                r#","extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0,"TEXCOORD_0":1}}}"#,
            );
            j.replace(r#"{"bufferView":0,"componentType":5126,"count":4"#, r#"{"componentType":5126,"count":4"#)
        }] {
            std::fs::write(&p, draco).unwrap();
            let e = load(&p).unwrap_err();
            assert!(
                e.starts_with(&format!("{}: ", p.display()))
                    && e.contains("KHR_draco_mesh_compression")
                    && e.contains("gltf-transform")
                    && !e.contains('\n'),
                "{e}"
            );
        }
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
    }

    /// An OBJ whose hanger and belt have no UVs draws the cloth and names
    /// the two it skipped; with no UVs anywhere it is refused, naming the
    /// file and its objects.
    #[test]
    fn obj_objects_without_uvs_are_skipped_by_name() {
        let p = tmp("garment.obj");
        let text = "o cloth\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 1/1 2/2 3/3 4/4\no hanger\nv 0 2 0\nv 1 2 0\nv 1 3 0\nf 5 6 7\ng belt\nv 0 -1 0\nv 1 -1 0\nv 1 -2 0\nf 8 9 10\n\
usemtl leather\nf 8 10 9\n";
        std::fs::write(&p, text).unwrap();
        let loaded = load_mapped(&p, UvMap::IDENTITY).unwrap();
        assert_eq!(loaded.mesh.vertices.len(), 4);
        assert_eq!(loaded.mesh.indices.len(), 6);
        assert!(loaded.mesh.vertices.iter().all(|v| (0.0..=1.0).contains(&v.position[1])));
        let name = p.display();
        assert_eq!(
            loaded.skipped,
            [
                format!("{name}: skipped object 'hanger': it has no texture coordinates (vt)"),
                format!("{name}: skipped object 'belt': it has no texture coordinates (vt)")
            ]
        );
        std::fs::write(
            &p,
            "o hanger\nv 0 2 0\nv 1 2 0\nv 1 3 0\nf 1 2 3\ng belt\nv 0 -1 0\nv 1 -1 0\nv 1 -2 0\nf 4 5 6\n",
        )
        .unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_file(&p).ok();
        assert!(e.contains("garment.obj: no object has texture coordinates (vt) ('hanger', 'belt')"), "{e}");
        assert!(!e.contains('\n'));
    }

    /// A glTF primitive without TEXCOORD_0 beside one with it is skipped,
    /// named by its mesh's name and index; with none left, the file is
    /// refused.
    #[test]
    fn gltf_primitives_without_uvs_are_skipped_by_name() {
        let p = write_gltf("prims", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let json = std::fs::read_to_string(&p).unwrap();
        let two = json.replacen(
            r#""meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2}]}]"#,
            r#""meshes":[{"name":"Coat","primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2},
{"attributes":{"POSITION":0},"indices":2}]}]"#,
            1,
        );
        assert_ne!(two, json);
        std::fs::write(&p, &two).unwrap();
        let loaded = load_mapped(&p, UvMap::IDENTITY).unwrap();
        assert_eq!(loaded.mesh.indices.len(), 6);
        assert_eq!(
            loaded.skipped,
            [format!("{}: skipped mesh 0 'Coat' primitive 1: it has no TEXCOORD_0", p.display())]
        );
        std::fs::write(&p, two.replace(r#""POSITION":0,"TEXCOORD_0":1"#, r#""POSITION":0"#)).unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert!(e.contains("prims.gltf: no primitive has texture coordinates (mesh 0 'Coat' primitive 0"), "{e}");
    }

    /// Each glTF primitive drawn is a part: its run of indices (in order,
    /// covering every index once, after the skipped ones are left out) and
    /// its material, named; an OBJ file or procedural mesh is one part.
    #[test]
    fn gltf_primitives_are_parts_with_their_materials() {
        let p = write_gltf("parts", &QUAD_UVS, None, r#"[{"mesh":0}]"#);
        let json = std::fs::read_to_string(&p).unwrap();
        let prim = r#"{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2}"#;
        let with = |m: usize| prim.replace(r#""indices":2}"#, &format!(r#""indices":2,"material":{m}}}"#));
        let no_uv = r#"{"attributes":{"POSITION":0},"indices":2}"#;
        let three = json.replacen(
            &format!(r#""meshes":[{{"primitives":[{prim}]}}]"#),
            &format!(
                r#""materials":[{{"name":"Lining"}},{{}}],"meshes":[{{"name":"Coat","primitives":[{},{no_uv},{},{prim}]}}]"#,
                with(1),
                with(0)
            ),
            1,
        );
        assert_ne!(three, json);
        std::fs::write(&p, &three).unwrap();
        let loaded = load_mapped(&p, UvMap::IDENTITY).unwrap();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        let parts: Vec<(&str, Option<usize>, &str, std::ops::Range<u32>)> = loaded
            .parts
            .iter()
            .map(|q| (q.label.as_str(), q.material, q.material_label.as_str(), q.indices.clone()))
            .collect();
        assert_eq!(
            parts,
            [
                ("mesh 0 'Coat' primitive 0", Some(1), "material 1", 0..6),
                ("mesh 0 'Coat' primitive 2", Some(0), "material 0 'Lining'", 6..12),
                ("mesh 0 'Coat' primitive 3", None, "no material", 12..18),
            ]
        );
        assert_eq!(loaded.mesh.indices.len(), 18);
        let plane = crate::mesh::Mesh::plane(2.0, 1.0);
        assert_eq!(MeshPart::whole(&plane).indices, 0..plane.indices.len() as u32);
    }

    /// A scene's map turned by θ turns a file mesh's frames with it: the
    /// fibre of a tangent (1, 0) lies θ from the old T towards the old B,
    /// whatever the file's tangents said; tiles multiply the turned UVs.
    #[test]
    fn turned_maps_turn_file_frames() {
        let p = tmp("turn.obj");
        std::fs::write(
            &p,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
        )
        .unwrap();
        let flat = load(&p).unwrap();
        for deg in [30.0f32, 90.0, -120.0] {
            let m = load_mapped(&p, UvMap { tiles: 2.0, rotation_deg: deg }).unwrap().mesh;
            let (s, c) = deg.to_radians().sin_cos();
            for (v, w) in m.vertices.iter().zip(&flat.vertices) {
                let (t0, b0) = (Vec3::from(w.tangent), Vec3::from(w.bitangent));
                let t = Vec3::from(v.tangent);
                assert!((t - (c * t0 + s * b0)).length() < 1e-4, "{deg}°: T {t}, from {t0} and {b0}");
                let turned = t0.cross(t).dot(t0.cross(b0).normalize()).atan2(t0.dot(t)).to_degrees();
                assert!((turned - deg).abs() < 1e-2, "{deg}°: turned by {turned}°");
                let uv = 2.0 * rotate_uv(Vec2::from(w.uv), deg);
                assert!((Vec2::from(v.uv) - uv).length() < 1e-5);
            }
        }
        std::fs::remove_file(&p).ok();
    }

    #[test]
    fn bad_meshes_name_the_file_and_the_fault() {
        let p = tmp("nouv.obj");
        std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n").unwrap();
        let e = load(&p).unwrap_err();
        std::fs::remove_file(&p).ok();
        assert!(e.contains("nouv.obj") && e.contains("texture coordinates"), "{e}");
        let e = load(Path::new("/nonexistent/m.obj")).unwrap_err();
        assert!(e.contains("/nonexistent/m.obj"), "{e}");
        let e = load(Path::new("m.stl")).unwrap_err();
        assert!(e.contains("m.stl") && e.contains(".stl"), "{e}");
    }
}
