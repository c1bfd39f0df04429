//! A glTF material's `KHR_materials_anisotropy` as a tangent map, and its
//! base colour as a colour map (`fiberlod pattern --gltf`).
//!
//! The extension gives, per texel of its `anisotropyTexture`, a direction
//! in tangent space (red, green: `2·rg − 1`) turned by
//! `anisotropyRotation` (radians, counter-clockwise), and a strength (blue,
//! times `anisotropyStrength`); without the texture the direction is
//! (1, 0) turned by the rotation, everywhere. That direction is the one
//! along which the surface is rough, across the grooves, so the fibre is
//! it turned by a further +90°. glTF's tangent space has its bitangent up
//! the image (towards smaller v, as its normal textures have it), a tangent
//! map's B runs down it (along v), so the fibre's y is negated. The map has
//! no strength channel: a texel whose direction is shorter than
//! [`ZERO_LENGTH`] (mid-grey red and green: no direction) is a gap
//! (coverage 0), every other has coverage 1, and the mean strength is
//! reported.

use crate::mesh_io::{gltf_buffers, read_bounded, uri_bytes};
use fiberlod::image::{linear_to_srgb, srgb_to_linear};
use fiberlod::texture::{ColourMap, TangentMap, Texel, ZERO_LENGTH};
use glam::{Vec2, Vec3};
use std::path::Path;

/// The extension read.
pub const ANISOTROPY: &str = "KHR_materials_anisotropy";

/// A material's maps.
#[derive(Clone, Debug)]
pub struct MaterialMaps {
    /// The fibre directions.
    pub map: TangentMap,
    /// The base colour at each of the map's texels (8-bit sRGB).
    pub colour: ColourMap,
    /// The material read, e.g. `material 1 'Velvet'`.
    pub material: String,
    /// Whether the directions came from an `anisotropyTexture` (else the
    /// rotation's constant direction).
    pub textured: bool,
    /// The mean strength over the map (blue × `anisotropyStrength`), which
    /// the map does not carry.
    pub strength_mean: f32,
}

/// Reads material `material` of the glTF at `path` (the first with
/// [`ANISOTROPY`] when `None`) into a tangent map and colour map: the
/// anisotropy texture's size, or `resolution²` texels for a constant
/// direction. Errors are one line naming the file.
pub fn material_maps(path: &Path, material: Option<usize>, resolution: u32) -> Result<MaterialMaps, String> {
    let name = format!("{}: ", path.display());
    // The file readers' errors name the file already.
    read(path, material, resolution).map_err(|e| if e.starts_with(&name) { e } else { format!("{name}{e}") })
}

/// `what` with its name after it where it has one.
fn named(what: String, name: Option<&str>) -> String {
    match name {
        Some(n) if !n.is_empty() => format!("{what} '{n}'"),
        _ => what,
    }
}

/// The file's materials, textures and images, parsed once.
struct Opened {
    doc: gltf::Document,
    buffers: Vec<Vec<u8>>,
    base: std::path::PathBuf,
}

fn open(path: &Path, resolution: u32) -> Result<Opened, String> {
    if !(resolution >= 1 && resolution.is_power_of_two() && resolution <= 8192) {
        return Err(format!("resolution {resolution}: use a power of two up to 8192"));
    }
    let bytes = read_bounded(path)?;
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| e.to_string())?;
    drop(bytes);
    // Only materials, textures and images are read: an extension the file
    // requires for its meshes (Draco, quantisation) does not matter here,
    // and an image only an extension could give fails to decode by name.
    let mut root = document.into_json();
    root.extensions_required.clear();
    let doc = gltf::Document::from_json(root).map_err(|e| e.to_string())?;
    let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let buffers = gltf_buffers(&doc, blob, &base)?;
    Ok(Opened { doc, buffers, base })
}

fn read(path: &Path, material: Option<usize>, resolution: u32) -> Result<MaterialMaps, String> {
    let o = open(path, resolution)?;
    let count = o.doc.materials().len();
    let m =
        match material {
            Some(n) => o.doc.materials().nth(n).ok_or_else(|| {
                format!("material {n}: the file has {count} material{}", if count == 1 { "" } else { "s" })
            })?,
            None => o.doc.materials().find(|m| m.extension_value(ANISOTROPY).is_some()).ok_or_else(|| {
                format!("no material has {ANISOTROPY} ({count} materials): it gives no fibre direction")
            })?,
        };
    read_material(&o, &m, resolution)
}

/// Every material of the glTF at `path` that has [`ANISOTROPY`], by
/// index, read as [`material_maps`] reads one (the file parsed once): what
/// a scene whose `texture.map` is `materials` draws each primitive with.
/// A file with none is refused, naming how many materials it has.
pub fn anisotropic_materials(path: &Path, resolution: u32) -> Result<Vec<(usize, MaterialMaps)>, String> {
    let name = format!("{}: ", path.display());
    let read_all = || {
        let o = open(path, resolution)?;
        let out = o
            .doc
            .materials()
            .filter(|m| m.extension_value(ANISOTROPY).is_some())
            .map(|m| Ok((m.index().expect("a listed material has an index"), read_material(&o, &m, resolution)?)))
            .collect::<Result<Vec<_>, String>>()?;
        if out.is_empty() {
            let count = o.doc.materials().len();
            return Err(format!("no material has {ANISOTROPY} ({count} materials): it gives no fibre direction"));
        }
        Ok(out)
    };
    read_all().map_err(|e: String| if e.starts_with(&name) { e } else { format!("{name}{e}") })
}

fn read_material(o: &Opened, m: &gltf::Material, resolution: u32) -> Result<MaterialMaps, String> {
    let (doc, buffers, base) = (&o.doc, &o.buffers[..], o.base.as_path());
    let label = named(format!("material {}", m.index().map_or("default".into(), |i| i.to_string())), m.name());
    let ext = m.extension_value(ANISOTROPY).ok_or_else(|| format!("{label} has no {ANISOTROPY}"))?;
    let number = |key: &str, default: f32| -> Result<f32, String> {
        match ext.get(key) {
            None => Ok(default),
            Some(v) => v
                .as_f64()
                .map(|x| x as f32)
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{label}: {ANISOTROPY}.{key} = {v} is not a finite number")),
        }
    };
    let strength = number("anisotropyStrength", 0.0)?;
    if !(0.0..=1.0).contains(&strength) {
        return Err(format!("{label}: {ANISOTROPY}.anisotropyStrength = {strength} must be within [0, 1]"));
    }
    let rotation = number("anisotropyRotation", 0.0)?;
    let (s, c) = rotation.sin_cos();
    // glTF tangent-space direction → the fibre in the tangent map's frame.
    let fibre = |d: Vec2| {
        let d = Vec2::new(c * d.x - s * d.y, s * d.x + c * d.y);
        let f = d.perp(); // turned +90°: along the grooves
        Vec3::new(f.x, -f.y, 0.0)
    };
    let constant = fibre(Vec2::X).normalize();
    let (map, textured, strength_mean) = match ext.get("anisotropyTexture") {
        None => {
            let n = resolution as usize;
            let map = TangentMap::new(resolution, resolution, vec![Texel { t: constant, c: 1.0 }; n * n])
                .map_err(|e| e.to_string())?;
            (map, false, strength)
        }
        Some(info) => {
            let at = format!("{label}: {ANISOTROPY}.anisotropyTexture");
            let img = texture_image(doc, info.get("index").and_then(|i| i.as_u64()), buffers, base, &at)?;
            let rgb = img.to_rgb32f();
            let (w, h) = rgb.dimensions();
            if w != h || !w.is_power_of_two() {
                return Err(format!(
                    "{at} is {w}×{h}: a tangent map is square with a power-of-two side; resize the texture to one"
                ));
            }
            let mut sum = 0.0f64;
            let texels = rgb
                .pixels()
                .map(|p| {
                    let d = Vec2::new(2.0 * p.0[0] - 1.0, 2.0 * p.0[1] - 1.0);
                    sum += f64::from(p.0[2] * strength);
                    if d.length() < ZERO_LENGTH {
                        Texel { t: constant, c: 0.0 }
                    } else {
                        Texel { t: fibre(d).normalize(), c: 1.0 }
                    }
                })
                .collect();
            let map = TangentMap::new(w, h, texels).map_err(|e| format!("{at}: {e}"))?;
            (map, true, (sum / (f64::from(w) * f64::from(h))) as f32)
        }
    };
    let colour = base_colour(doc, m, buffers, base, &label, map.width())?;
    Ok(MaterialMaps { map, colour, material: label, textured, strength_mean })
}

/// The decoded image of texture `index` (`at` names it in errors).
fn texture_image(
    doc: &gltf::Document,
    index: Option<u64>,
    buffers: &[Vec<u8>],
    base: &Path,
    at: &str,
) -> Result<image::DynamicImage, String> {
    let index = index.ok_or_else(|| format!("{at} has no texture index"))?;
    let texture = doc
        .textures()
        .nth(index as usize)
        .ok_or_else(|| format!("{at}: texture {index} does not exist ({} textures)", doc.textures().len()))?;
    let image = texture.source();
    let what = format!("{at}: image {}", image.index());
    let bytes = match image.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).map_or(&[][..], |d| &d[..]);
            let range = view.offset()..view.offset() + view.length();
            data.get(range)
                .ok_or_else(|| format!("{what}: buffer view {} runs past its buffer", view.index()))?
                .to_vec()
        }
        gltf::image::Source::Uri { uri, .. } => uri_bytes(uri, base).map_err(|e| format!("{what}: {e}"))?,
    };
    image::load_from_memory(&bytes).map_err(|e| format!("{what}: cannot decode it (PNG and JPEG are read): {e}"))
}

/// The base colour at each texel of a `size²` map: `baseColorFactor` times
/// `baseColorTexture` (in linear, as glTF says; the texture is sRGB),
/// nearest texel, as 8-bit sRGB; the factor alone without a texture.
fn base_colour(
    doc: &gltf::Document,
    m: &gltf::Material,
    buffers: &[Vec<u8>],
    base: &Path,
    label: &str,
    size: u32,
) -> Result<ColourMap, String> {
    let pbr = m.pbr_metallic_roughness();
    let f = pbr.base_color_factor();
    if !f.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) {
        return Err(format!("{label}: baseColorFactor {f:?} must be four numbers within [0, 1]"));
    }
    let to_byte = |linear: f32| (linear_to_srgb(linear.clamp(0.0, 1.0)) * 255.0).round() as u8;
    let n = size as usize;
    let rgb = match pbr.base_color_texture() {
        None => vec![[to_byte(f[0]), to_byte(f[1]), to_byte(f[2])]; n * n],
        Some(info) => {
            let at = format!("{label}: baseColorTexture");
            let img = texture_image(doc, Some(info.texture().index() as u64), buffers, base, &at)?.to_rgb8();
            let (w, h) = img.dimensions();
            let mut out = Vec::with_capacity(n * n);
            for y in 0..size {
                for x in 0..size {
                    // The nearest source texel to this texel's centre.
                    let sx = ((2 * u64::from(x) + 1) * u64::from(w) / (2 * u64::from(size))) as u32;
                    let sy = ((2 * u64::from(y) + 1) * u64::from(h) / (2 * u64::from(size))) as u32;
                    let p = img.get_pixel(sx, sy).0;
                    out.push(std::array::from_fn(|k| {
                        if f[k] == 1.0 {
                            p[k]
                        } else {
                            to_byte(srgb_to_linear(f32::from(p[k]) / 255.0) * f[k])
                        }
                    }));
                }
            }
            out
        }
    };
    ColourMap::from_rgb(size, rgb).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Standard base64 with padding, as a test writes data URIs.
    fn base64(bytes: &[u8]) -> String {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for c in bytes.chunks(3) {
            let v = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            for i in 0..4 {
                out.push(if i <= c.len() { A[(v >> (18 - 6 * i) & 63) as usize] as char } else { '=' });
            }
        }
        out
    }

    /// A data URI of an 8-bit RGB PNG of `w × h` row-major pixels.
    fn png_uri(w: u32, h: u32, px: &[[u8; 3]]) -> String {
        let img = image::RgbImage::from_raw(w, h, px.concat()).unwrap();
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
        format!("data:image/png;base64,{}", base64(&bytes.into_inner()))
    }

    /// Writes `name.gltf` in a fresh folder with `materials` (JSON) and
    /// `images` (data URIs), texture i showing image i.
    fn write(name: &str, materials: &str, images: &[String]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("fiberlod-gltf-material-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let textures: Vec<String> = (0..images.len()).map(|i| format!(r#"{{"source":{i}}}"#)).collect();
        let images: Vec<String> = images.iter().map(|u| format!(r#"{{"uri":"{u}"}}"#)).collect();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_materials_anisotropy"],
"materials":{materials},"textures":[{}],"images":[{}]}}"#,
            textures.join(","),
            images.join(",")
        );
        let p = dir.join(format!("{name}.gltf"));
        std::fs::write(&p, json).unwrap();
        p
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-2
    }

    /// The anisotropy texture's directions, turned across-the-grooves to
    /// along them (+90°) and into the map's v-down frame; mid-grey is a gap;
    /// anisotropyRotation turns them all; the base colour texture (times its
    /// factor, in linear) fills the colour map at the map's size.
    #[test]
    fn anisotropy_texture_becomes_fibres_and_base_colour_the_colour_map() {
        // d = (1, 0), (0, 1); none; (−1, 0). Blue is the strength.
        let aniso = png_uri(2, 2, &[[255, 128, 255], [128, 255, 255], [128, 128, 0], [0, 128, 255]]);
        let colour = png_uri(1, 1, &[[200, 100, 50]]);
        let mat = |rotation: f32, factor: &str| {
            format!(
                r#"[{{"name":"Plain"}},{{"name":"Velvet","pbrMetallicRoughness":{{"baseColorTexture":{{"index":1}},
"baseColorFactor":{factor}}},"extensions":{{"KHR_materials_anisotropy":{{"anisotropyStrength":0.5,
"anisotropyRotation":{rotation},"anisotropyTexture":{{"index":0}}}}}}}}]"#
            )
        };
        let p = write("tex", &mat(0.0, "[1,1,1,1]"), &[aniso.clone(), colour.clone()]);
        let m = material_maps(&p, None, 256).unwrap();
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        assert_eq!(m.material, "material 1 'Velvet'");
        assert!(m.textured);
        assert_eq!((m.map.width(), m.map.height()), (2, 2));
        let t = |x, y| *m.map.at(x, y);
        // Across (1, 0) → along (0, 1) in glTF's frame, bitangent up → (0, −1) here.
        assert!(close(t(0, 0).t, Vec3::new(0.0, -1.0, 0.0)) && t(0, 0).c == 1.0, "{:?}", t(0, 0));
        assert!(close(t(1, 0).t, Vec3::new(-1.0, 0.0, 0.0)), "{:?}", t(1, 0));
        assert_eq!(t(0, 1).c, 0.0, "mid-grey has no direction: a gap");
        assert!(close(t(1, 1).t, Vec3::new(0.0, 1.0, 0.0)), "{:?}", t(1, 1));
        assert!((m.strength_mean - 0.5 * 0.75).abs() < 1e-6, "{}", m.strength_mean);
        assert_eq!(m.colour.size(), 2);
        assert!((0..2).all(|y| (0..2).all(|x| m.colour.at(x, y) == [200, 100, 50])));
        // A quarter turn: (1, 0) becomes (0, 1), whose fibre is (−1, 0).
        let p = write("turned", &mat(std::f32::consts::FRAC_PI_2, "[0.5,1,1,1]"), &[aniso, colour]);
        let m = material_maps(&p, Some(1), 256).unwrap();
        assert!(close(m.map.at(0, 0).t, Vec3::new(-1.0, 0.0, 0.0)), "{:?}", m.map.at(0, 0));
        assert!(close(m.map.at(1, 1).t, Vec3::new(1.0, 0.0, 0.0)), "{:?}", m.map.at(1, 1));
        let half_red = (linear_to_srgb(srgb_to_linear(200.0 / 255.0) * 0.5) * 255.0).round() as u8;
        assert_eq!(m.colour.at(1, 0), [half_red, 100, 50]);
        assert!(half_red < 200 && half_red > 100, "{half_red}");
        // The material without the extension is refused by name.
        let e = material_maps(&p, Some(0), 256).unwrap_err();
        assert!(e.contains("turned.gltf: material 0 'Plain' has no KHR_materials_anisotropy"), "{e}");
        let e = material_maps(&p, Some(7), 256).unwrap_err();
        assert!(e.contains("material 7: the file has 2 materials"), "{e}");
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
    }

    /// Without a texture the rotation's direction fills `resolution²`
    /// texels and the factor the colour map; a texture that is not a
    /// power-of-two square is refused naming it; with no anisotropic
    /// material the file is refused.
    #[test]
    fn constant_directions_and_refusals() {
        let p = write(
            "const",
            r#"[{"pbrMetallicRoughness":{"baseColorFactor":[0.2,0.5,1.0,1.0]},
"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.8,"anisotropyRotation":1.5707964}}}]"#,
            &[],
        );
        let m = material_maps(&p, None, 8).unwrap();
        assert!(!m.textured && (m.map.width(), m.map.height()) == (8, 8));
        assert!(m.map.texels().iter().all(|t| close(t.t, Vec3::new(-1.0, 0.0, 0.0)) && t.c == 1.0));
        assert_eq!(m.strength_mean, 0.8);
        let want = [0.2f32, 0.5, 1.0].map(|c| (linear_to_srgb(c) * 255.0).round() as u8);
        assert_eq!(m.colour.at(7, 3), want);
        let e = material_maps(&p, None, 12).unwrap_err();
        assert!(e.contains("resolution 12"), "{e}");
        std::fs::remove_dir_all(p.parent().unwrap()).ok();

        let p = write(
            "oblong",
            r#"[{"extensions":{"KHR_materials_anisotropy":{"anisotropyTexture":{"index":0}}}}]"#,
            &[png_uri(2, 1, &[[255, 128, 255]; 2])],
        );
        let e = material_maps(&p, None, 8).unwrap_err();
        assert!(e.contains("oblong.gltf: material 0: KHR_materials_anisotropy.anisotropyTexture is 2×1"), "{e}");
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
        let p = write("none", r#"[{"name":"Cotton"}]"#, &[]);
        let e = material_maps(&p, None, 8).unwrap_err();
        assert!(e.contains("none.gltf: no material has KHR_materials_anisotropy"), "{e}");
        std::fs::remove_dir_all(p.parent().unwrap()).ok();
    }
}
