//! The exported shading library in five languages, all from the WGSL the
//! renderer runs (`passes/api.wgsl` over `passes/shade.wgsl`):
//!
//! - **WGSL**: the composed text itself, its overrides' defaults set to the
//!   export's values (a WebGPU or wgpu pipeline may still override them).
//! - **GLSL 450**, **HLSL (Shader Model 6)**: naga's translation of the
//!   library specialised to those values, cut down to an include: the
//!   example entry points (`passes/api_fragment.wgsl`), their varyings and
//!   the many-light one's uniform are removed and the resources get readable names.
//! - **MSL**: naga's translation, whole. Metal has no global resources, so
//!   naga passes the textures, the sampler, the uniforms and the shader's
//!   private variables to every function as arguments; the kept entry
//!   point `fiberlod_fragment` shows the call.
//! - **SPIR-V**: the whole fragment module with entry points
//!   `fiberlod_fragment` (one light) and `fiberlod_fragment_lights` (the
//!   lights in a `FiberlodLights` uniform at binding 4), their inputs
//!   varyings (a SPIR-V module cannot be included).
//!
//! Three rewrites keep the HLSL within glslang's HLSL front end (the test's
//! compiler; DXC accepts both spellings): array zero-initialisers
//! `(T[N])0` become `{ (T)0, … }`, the array constructor of a
//! `static const` becomes an initialiser list, and naga's sampler heap
//! becomes one `SamplerState samp : register(s2)`.
//!
//! What it cannot do: prove the GLSL, HLSL and MSL render what the WGSL
//! renders. The tests compile the GLSL and HLSL and validate the SPIR-V;
//! only the WGSL is rendered and compared with `fiberlod render`. No Metal
//! compiler runs here.

use super::ExportError;
use crate::pass;

/// The pipeline-overridable constants of the library and their values.
pub type Overrides = Vec<(&'static str, f64)>;

/// The name of the library's one-light function.
pub const ENTRY: &str = "fiberlod_shade";

/// The name of its many-light function (MATH.md §2.7).
pub const ENTRY_LIGHTS: &str = "fiberlod_shade_lights";

/// The example fragment entry point of the MSL and SPIR-V files.
pub const FRAGMENT_ENTRY: &str = "fiberlod_fragment";

/// Their many-light example fragment entry point (lights in a
/// `FiberlodLights` uniform at group 0 binding 4).
pub const FRAGMENT_ENTRY_LIGHTS: &str = "fiberlod_fragment_lights";

/// `fiberlod_shade`'s signature, as WGSL writes it.
pub const SIGNATURE: &str = "fn fiberlod_shade(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, wi: vec3<f32>, wo: vec3<f32>, light_radiance: vec3<f32>) -> vec3<f32>";

/// `fiberlod_shade_lights`'s signature, as WGSL writes it (`MAX_LIGHTS` is
/// the library's constant, [`crate::uniforms::MAX_LIGHTS`]).
pub const SIGNATURE_LIGHTS: &str = "fn fiberlod_shade_lights(uv: vec2<f32>, duv_dx: vec2<f32>, duv_dy: vec2<f32>, t: vec3<f32>, b: vec3<f32>, n: vec3<f32>, wo: vec3<f32>, p: vec3<f32>, lights: array<FiberlodLight, MAX_LIGHTS>, count: u32) -> vec3<f32>";

/// The library in every language.
#[derive(Clone, Debug)]
pub struct Shaders {
    /// `fiberlod.wgsl`.
    pub wgsl: String,
    /// `fiberlod.glsl`.
    pub glsl: String,
    /// `fiberlod.hlsl`.
    pub hlsl: String,
    /// `fiberlod.metal`.
    pub msl: String,
    /// `fiberlod.spv`.
    pub spv: Vec<u8>,
}

fn shader_err(language: &'static str, msg: impl std::fmt::Display) -> ExportError {
    ExportError::Shader { language, msg: msg.to_string() }
}

/// Sets the default of `override NAME: T = …;` in `src` to `value`.
fn set_override(src: &str, name: &str, value: f64) -> Result<String, ExportError> {
    let prefix = format!("override {name}: ");
    let mut found = false;
    let out: Vec<String> = src
        .lines()
        .map(|l| match l.strip_prefix(&prefix) {
            Some(rest) => {
                found = true;
                let ty = rest.split(' ').next().unwrap_or("u32").trim_end_matches(':');
                let v = match ty {
                    "f32" => format!("{value:?}"),
                    "i32" => format!("{}i", value as i64),
                    _ => format!("{}u", value as u64),
                };
                format!("{prefix}{ty} = {v};")
            }
            None => l.to_string(),
        })
        .collect();
    if !found {
        return Err(shader_err("WGSL", format!("the library declares no override {name}")));
    }
    Ok(out.join("\n") + "\n")
}

/// The header comment every file starts with, in `//` comments.
fn header(language: &str, bind: &str, call: &str, overrides: &Overrides) -> String {
    let values: Vec<String> = overrides.iter().map(|(n, v)| format!("{n} = {v}")).collect();
    let mut s = format!(
        "fiberlod shading library ({language}), written by `fiberlod export` from the WGSL\n\
         that `fiberlod render` runs. Do not edit: re-export instead.\n\n\
         Settings compiled in: {}.\n\
         The bake is `fiberlod.ktx2` (and in the compact layout `fiberlod_base.ktx2`);\n\
         `manifest.json` gives the layers, the uniform values and the sampler.\n\n",
        values.join(", ")
    );
    s += bind;
    s += "\n\n";
    s += call;
    s.lines().map(|l| if l.is_empty() { "//\n".to_string() } else { format!("// {l}\n") }).collect::<String>() + "\n"
}

const CALL: &str = "Call, per light, in a fragment shader (uniform control flow: it takes the\n\
    screen derivatives of T, B and N):\n\
    rgb = fiberlod_shade(uv, duv_dx, duv_dy, T, B, N, wi, wo, light_radiance)\n\
    uv: texture coordinates; duv_dx, duv_dy: their change per pixel along screen\n\
    x and y (fine derivatives, per pixel, as the renderer takes them); T, B, N: the tangent frame (the map's +u, +v and the normal) in world\n\
    space; wi, wo: unit directions towards the light and the eye, world space;\n\
    light_radiance: a directional light's radiance, or a point light's intensity\n\
    over distance squared. Returns the reflected radiance (linear RGB).\n\n\
    Or, for up to MAX_LIGHTS (16) lights at once, the footprint's statistics read once:\n\
    rgb = fiberlod_shade_lights(uv, duv_dx, duv_dy, T, B, N, wo, p, lights, count)\n\
    p: the surface point (world space); lights: an array of MAX_LIGHTS FiberlodLight\n\
    (by value; the first count are used), each pos_or_dir (xyz, w = 0 directional:\n\
    the direction towards it; 1 point, 2 spot: its position), radiance (rgb: irradiance\n\
    or intensity), axis (a spot's unit axis, the way it shines), cone (a spot's\n\
    cos inner, cos outer half-angle); docs/MATH.md §2.7 gives the falloffs.";

/// The WGSL library: `api` composed, its overrides' defaults set.
pub fn wgsl(overrides: &Overrides) -> Result<String, ExportError> {
    let mut src = pass::compose("api").map_err(|e| shader_err("WGSL", e))?;
    for (name, v) in overrides {
        src = set_override(&src, name, *v)?;
    }
    let bind = "Bind, group 0: @binding(0) fiberlod: uniform FiberlodUniforms; @binding(1)\n\
        stats: texture_2d_array<f32>; @binding(2) samp: sampler; @binding(3) base:\n\
        texture_2d<u32>. The overrides below are set to the export's values; a\n\
        pipeline may override METHOD (0 naive … 4 vmf) and the others.";
    Ok(header("WGSL", bind, CALL, overrides) + &src)
}

/// The example fragment module, parsed, validated and specialised.
fn specialised(overrides: &Overrides) -> Result<(naga::Module, naga::valid::ModuleInfo), ExportError> {
    let src = pass::compose("api_fragment").map_err(|e| shader_err("WGSL", e))?;
    let module = naga::front::wgsl::parse_str(&src).map_err(|e| shader_err("WGSL", e.emit_to_string(&src)))?;
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .map_err(|e| shader_err("WGSL", format!("{e:?}")))?;
    let constants: naga::back::PipelineConstants = overrides.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    // Both example entry points are kept: naga drops what no entry point
    // reaches, and `fiberlod_shade_lights` is reached from the second.
    let (m, i) = naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
        .map_err(|e| shader_err("WGSL", format!("{e:?}")))?;
    Ok((m.into_owned(), i.into_owned()))
}

/// Drops lines from the one starting with `from` to the end.
fn cut_from(src: &str, from: &str) -> Result<String, String> {
    let at = src.find(from).ok_or_else(|| format!("naga's output has no '{from}'"))?;
    Ok(src[..at].trim_end().to_string() + "\n")
}

fn glsl(m: &naga::Module, i: &naga::valid::ModuleInfo, overrides: &Overrides) -> Result<String, ExportError> {
    use naga::back::glsl;
    let rb = |binding| naga::ResourceBinding { group: 0, binding };
    let options = glsl::Options {
        version: glsl::Version::Desktop(450),
        binding_map: [(rb(0), 0), (rb(1), 1), (rb(3), 3)].into_iter().collect(),
        ..Default::default()
    };
    let po = glsl::PipelineOptions {
        shader_stage: naga::ShaderStage::Fragment,
        entry_point: FRAGMENT_ENTRY.into(),
        multiview: None,
    };
    let mut out = String::new();
    glsl::Writer::new(&mut out, m, i, &options, &po, Default::default())
        .and_then(|mut w| w.write().map(|_| ()))
        .map_err(|e| shader_err("GLSL", e))?;
    let out = cut_from(&out, "void main()").map_err(|e| shader_err("GLSL", e))?;
    let mut lib: String = out
        .lines()
        .filter(|l| !l.starts_with("#version") && !l.contains("_vs2fs_location") && !l.contains("_fs2p_location"))
        .map(|l| l.to_string() + "\n")
        .collect();
    for (from, to) in [
        ("FiberlodUniforms_block_0Fragment", "FiberlodUniformsBlock"),
        ("_group_0_binding_0_fs", "fiberlod"),
        ("_group_0_binding_1_fs", "fiberlod_stats"),
        ("_group_0_binding_3_fs", "fiberlod_base"),
    ] {
        if !lib.contains(from) {
            return Err(shader_err("GLSL", format!("naga's output has no '{from}'")));
        }
        lib = lib.replace(from, to);
    }
    let bind = "Include after `#version 450` (OpenGL 4.5, or Vulkan through glslang/shaderc).\n\
        Bind: layout(binding = 0) uniform FiberlodUniformsBlock { FiberlodUniforms fiberlod; };\n\
        layout(binding = 1) sampler2DArray fiberlod_stats (the bake, with the manifest's\n\
        sampler state); layout(binding = 3) usampler2D fiberlod_base. In Vulkan all are\n\
        in descriptor set 0.";
    Ok(header("GLSL 450", bind, CALL, overrides) + &lib)
}

/// `(T[N])0` → `{ (T)0, … }`; a `static const` array constructor → an
/// initialiser list; naga's sampler heap → `SamplerState samp`.
fn hlsl_for_glslang(src: &str) -> Result<String, String> {
    let mut out = String::with_capacity(src.len());
    let mut heap = false;
    for line in src.lines() {
        let mut l = line.to_string();
        if l.starts_with("SamplerState nagaSamplerHeap") {
            heap = true;
            out += "SamplerState samp : register(s2);\n";
            continue;
        }
        if l.starts_with("SamplerComparisonState nagaComparisonSamplerHeap")
            || l.starts_with("StructuredBuffer<uint> nagaGroup0SamplerIndexArray")
            || l.starts_with("static const SamplerState samp = ")
        {
            continue;
        }
        while let Some(at) = l.find(")0;").and_then(|end| l[..end].rfind("= (").map(|s| (s, end))) {
            let (s, end) = at;
            let ty = &l[s + 3..end];
            let Some((elem, n)) = ty.strip_suffix(']').and_then(|t| t.split_once('[')) else { break };
            let n: usize = n.parse().map_err(|_| format!("cannot read the array size in '{line}'"))?;
            let init = vec![format!("({elem})0"); n].join(", ");
            l = format!("{}= {{ {init} }};{}", &l[..s], &l[end + 3..]);
        }
        if l.starts_with("static const ") {
            if let Some(at) = l.find("= Constructarray") {
                let open = at + l[at..].find('(').ok_or("a constructor without arguments")?;
                let args = l[open + 1..].strip_suffix(");").ok_or("a constructor that does not end the line")?;
                l = format!("{}= {{ {args} }};", &l[..at]);
            }
        }
        out += &l;
        out.push('\n');
    }
    if !heap {
        return Err("naga's output has no sampler heap to replace".into());
    }
    Ok(out)
}

fn hlsl(m: &naga::Module, i: &naga::valid::ModuleInfo, overrides: &Overrides) -> Result<String, ExportError> {
    use naga::back::hlsl;
    let options =
        hlsl::Options { shader_model: hlsl::ShaderModel::V6_0, fake_missing_bindings: true, ..Default::default() };
    let po = hlsl::PipelineOptions { entry_point: Some((naga::ShaderStage::Fragment, FRAGMENT_ENTRY.into())) };
    let mut out = String::new();
    hlsl::Writer::new(&mut out, &options, &po).write(m, i, None).map_err(|e| shader_err("HLSL", e))?;
    let entry_input = format!("struct FragmentInput_{FRAGMENT_ENTRY} {{");
    let cut = |s: &str| -> Result<String, String> {
        let s = cut_from(s, &format!("float4 {FRAGMENT_ENTRY}("))?;
        // The entry point's input struct, declared among the globals.
        let start = s.find(&entry_input).ok_or_else(|| format!("naga's output has no '{entry_input}'"))?;
        let end = start + s[start..].find("};\n").ok_or("an unterminated input struct")? + 3;
        Ok(format!("{}{}", &s[..start], s[end..].trim_start_matches('\n')))
    };
    // The many-light example stage's uniform is the example's, not the library's.
    let lights_uniform = "cbuffer fiberlod_lights : register(b4)";
    if !out.contains(lights_uniform) {
        return Err(shader_err("HLSL", format!("naga's output has no '{lights_uniform}'")));
    }
    let out: String = out.lines().filter(|l| !l.starts_with(lights_uniform)).map(|l| l.to_string() + "\n").collect();
    let lib = cut(&out).and_then(|s| hlsl_for_glslang(&s)).map_err(|e| shader_err("HLSL", e))?;
    let bind = "Shader Model 6 (DXC), or glslangValidator -D. Bind: cbuffer fiberlod :\n\
        register(b0) (FiberlodUniforms); Texture2DArray<float4> stats : register(t1);\n\
        SamplerState samp : register(s2); Texture2D<uint4> base : register(t3); all in\n\
        space 0.";
    Ok(header("HLSL", bind, CALL, overrides) + &lib)
}

fn msl(m: &naga::Module, i: &naga::valid::ModuleInfo, overrides: &Overrides) -> Result<String, ExportError> {
    use naga::back::msl;
    let options = msl::Options { fake_missing_bindings: true, ..Default::default() };
    let po = msl::PipelineOptions { entry_point: None, ..Default::default() };
    let (out, _) = msl::write_string(m, i, &options, &po).map_err(|e| shader_err("MSL", e))?;
    let bind = "Metal Shading Language. Metal has no global resources: naga passes the\n\
        uniforms (`constant FiberlodUniforms& fiberlod`), the textures `stats` and `base`,\n\
        the sampler `samp` and the shader's private variables to fiberlod_shade and\n\
        fiberlod_shade_lights as arguments. The fragment functions fiberlod_fragment and\n\
        fiberlod_fragment_lights (its lights in a FiberlodLights buffer) at the end declare\n\
        them all and show the calls; bind their buffers and textures/sampler by index.";
    Ok(header("MSL", bind, CALL, overrides) + &out)
}

/// Both example fragment stages, [`FRAGMENT_ENTRY`] and [`FRAGMENT_ENTRY_LIGHTS`].
fn spv(m: &naga::Module, i: &naga::valid::ModuleInfo) -> Result<Vec<u8>, ExportError> {
    // naga's default flags add debug names only in debug builds; name them
    // always, so that the file does not depend on how fiberlod was built
    // and a reflecting engine or debugger sees the WGSL's names.
    use naga::back::spv::WriterFlags;
    let flags = WriterFlags::ADJUST_COORDINATE_SPACE
        | WriterFlags::LABEL_VARYINGS
        | WriterFlags::CLAMP_FRAG_DEPTH
        | WriterFlags::DEBUG;
    let options = naga::back::spv::Options { flags, ..Default::default() };
    let words = naga::back::spv::write_vec(m, i, &options, None).map_err(|e| shader_err("SPIR-V", e))?;
    Ok(bytemuck::cast_slice(&words).to_vec())
}

/// The library in every language, for `overrides`.
pub fn generate(overrides: &Overrides) -> Result<Shaders, ExportError> {
    let (m, i) = specialised(overrides)?;
    Ok(Shaders {
        wgsl: wgsl(overrides)?,
        glsl: glsl(&m, &i, overrides)?,
        hlsl: hlsl(&m, &i, overrides)?,
        msl: msl(&m, &i, overrides)?,
        spv: spv(&m, &i)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    fn defaults() -> Overrides {
        vec![
            ("METHOD", 4.0),
            ("K", 8.0),
            ("COMPACT", 1.0),
            ("FRAME", 1.0),
            ("SWING", 0.0),
            ("TAPS", 1.0),
            ("ANISO", 1.0),
            ("COUNT", 0.0),
        ]
    }

    /// Runs `tool` (a Debian package's, which `.ci/run` installs) or fails
    /// naming the package.
    fn run(tool: &str, package: &str, args: &[&str]) -> String {
        let out = Command::new(tool)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("{tool} ({package}) cannot be run: {e}; install it: apt-get install {package}"));
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{tool} {args:?} failed:\n{text}");
        text
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("fiberlod-export-shaders-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The WGSL library's override defaults are the export's, and it
    /// validates on its own.
    #[test]
    fn the_wgsl_library_carries_the_export_settings() {
        let src = wgsl(&defaults()).unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap();
        for (name, v) in defaults() {
            let (_, o) = module.overrides.iter().find(|(_, o)| o.name.as_deref() == Some(name)).unwrap();
            let got = match module.global_expressions[o.init.unwrap()] {
                naga::Expression::Literal(naga::Literal::U32(x)) => x as f64,
                naga::Expression::Literal(naga::Literal::F32(x)) => x as f64,
                ref e => panic!("{name}: {e:?}"),
            };
            assert_eq!(got, v, "{name}");
        }
        assert!(src.contains(SIGNATURE), "the documented signature is the function's");
        assert!(src.contains(SIGNATURE_LIGHTS), "the documented many-light signature is the function's");
        assert!(set_override(&src, "NOPE", 1.0).unwrap_err().to_string().contains("NOPE"));
    }

    /// The GLSL include, wrapped in a minimal fragment shader that calls
    /// `fiberlod_shade` and `fiberlod_shade_lights` (two lights, one a
    /// spot), compiles with glslangValidator for OpenGL and for
    /// Vulkan, in both layouts.
    #[test]
    fn glsl_compiles_with_glslang() {
        for compact in [0.0, 1.0] {
            let mut o = defaults();
            o[2].1 = compact;
            let s = generate(&o).unwrap();
            let d = scratch(&format!("glsl{compact}"));
            let wrapper = format!(
                "#version 450\n{}\nlayout(location = 0) in vec2 v_uv;\nlayout(location = 1) in vec3 v_t;\n\
                 layout(location = 2) in vec3 v_b;\nlayout(location = 3) in vec3 v_n;\nlayout(location = 0) out vec4 colour;\n\
                 void main() {{\n    vec3 wi = normalize(vec3(0.3, 0.2, 1.0));\n    vec3 wo = vec3(0.0, 0.0, 1.0);\n\
                 FiberlodLight ls[MAX_LIGHTS];\n    for (uint i = 0u; i < MAX_LIGHTS; i++) {{\n\
                 ls[i] = FiberlodLight(vec4(wi, 0.0), vec4(1.0), vec4(0.0), vec4(0.0));\n    }}\n\
                 ls[1] = FiberlodLight(vec4(0.0, 0.0, 2.0, 2.0), vec4(3.0), vec4(0.0, 0.0, -1.0, 0.0), vec4(0.9, 0.8, 0.0, 0.0));\n\
                 vec3 one = fiberlod_shade(v_uv, dFdx(v_uv), dFdy(v_uv), v_t, v_b, v_n, wi, wo, vec3(1.0));\n\
                 vec3 many = fiberlod_shade_lights(v_uv, dFdx(v_uv), dFdy(v_uv), v_t, v_b, v_n, wo, vec3(v_uv, 0.0), ls, 2u);\n\
                 colour = vec4(one + many, 1.0);\n}}\n",
                s.glsl
            );
            let f = d.join("wrapper.frag");
            std::fs::write(&f, wrapper).unwrap();
            let f = f.to_str().unwrap();
            run("glslangValidator", "glslang-tools", &[f]);
            let spv = d.join("glsl.spv");
            run("glslangValidator", "glslang-tools", &["-V", f, "-o", spv.to_str().unwrap()]);
            run("spirv-val", "spirv-tools", &[spv.to_str().unwrap()]);
            assert!(
                !s.glsl.lines().any(|l| l.starts_with("void main") || l.starts_with("#version")),
                "an include, not a shader"
            );
        }
    }

    /// The HLSL include, wrapped the same way, compiles with glslang's HLSL
    /// front end to SPIR-V that spirv-val accepts.
    #[test]
    fn hlsl_compiles_with_glslang() {
        let s = generate(&defaults()).unwrap();
        let d = scratch("hlsl");
        let wrapper = format!(
            "{}\nfloat4 main(float2 uv : TEXCOORD0, float3 t : TEXCOORD1, float3 b : TEXCOORD2, float3 n : TEXCOORD3) : SV_Target0\n{{\n\
             float3 wi = normalize(float3(0.3, 0.2, 1.0));\n    float3 wo = float3(0.0, 0.0, 1.0);\n\
             FiberlodLight ls[MAX_LIGHTS];\n    for (uint i = 0u; i < MAX_LIGHTS; i++) {{\n\
             ls[i].pos_or_dir = float4(wi, 0.0); ls[i].radiance = float4(1.0, 1.0, 1.0, 1.0);\n\
             ls[i].axis = float4(0.0, 0.0, -1.0, 0.0); ls[i].cone = float4(0.9, 0.8, 0.0, 0.0);\n    }}\n\
             ls[1].pos_or_dir = float4(0.0, 0.0, 2.0, 2.0);\n\
             float3 one = fiberlod_shade(uv, ddx(uv), ddy(uv), t, b, n, wi, wo, float3(1.0, 1.0, 1.0));\n\
             float3 many = fiberlod_shade_lights(uv, ddx(uv), ddy(uv), t, b, n, wo, float3(uv, 0.0), ls, 2u);\n\
             return float4(one + many, 1.0);\n}}\n",
            s.hlsl
        );
        let f = d.join("wrapper.hlsl");
        std::fs::write(&f, wrapper).unwrap();
        let spv = d.join("hlsl.spv");
        run(
            "glslangValidator",
            "glslang-tools",
            &["-D", "-V", "-S", "frag", "-e", "main", f.to_str().unwrap(), "-o", spv.to_str().unwrap()],
        );
        run("spirv-val", "spirv-tools", &[spv.to_str().unwrap()]);
        assert!(!s.hlsl.contains(FRAGMENT_ENTRY), "an include, not a shader");
        assert!(!s.hlsl.contains("fiberlod_lights") && !s.glsl.contains("fiberlod_lights"), "no example uniform");
    }

    /// The SPIR-V module validates, with its fragment entry point; the MSL
    /// holds the function and the entry point that shows its arguments.
    #[test]
    fn spirv_validates_and_msl_holds_the_function() {
        let s = generate(&defaults()).unwrap();
        let d = scratch("spv");
        let f = d.join("fiberlod.spv");
        std::fs::write(&f, &s.spv).unwrap();
        run("spirv-val", "spirv-tools", &[f.to_str().unwrap()]);
        let dis = run("spirv-dis", "spirv-tools", &[f.to_str().unwrap()]);
        assert!(
            dis.contains(&format!("OpEntryPoint Fragment %{FRAGMENT_ENTRY}"))
                || dis.contains(&format!("\"{FRAGMENT_ENTRY}\"")),
            "{}",
            &dis[..400]
        );
        assert!(dis.contains(&format!("OpEntryPoint Fragment %{FRAGMENT_ENTRY_LIGHTS}")), "{}", &dis[..600]);
        assert!(dis.contains("OpName %fiberlod_shade \"fiberlod_shade\""), "the SPIR-V carries the WGSL's names");
        assert!(
            dis.contains("OpName %fiberlod_shade_lights \"fiberlod_shade_lights\""),
            "the SPIR-V module carries the many-light function"
        );
        assert!(
            s.msl.contains(&format!("{ENTRY}("))
                && s.msl.contains(&format!("{ENTRY_LIGHTS}("))
                && s.msl.contains(&format!("fragment {FRAGMENT_ENTRY}Output {FRAGMENT_ENTRY}("))
                && s.msl.contains(&format!("fragment {FRAGMENT_ENTRY_LIGHTS}Output {FRAGMENT_ENTRY_LIGHTS}("))
        );
        for text in [&s.wgsl, &s.glsl, &s.hlsl, &s.msl] {
            assert!(
                text.starts_with("// fiberlod shading library")
                    && text.contains("Settings compiled in: METHOD = 4, K = 8")
            );
        }
    }

    #[test]
    fn the_hlsl_rewrites_are_the_ones_named() {
        let src = "static float4 g[2] = (float4[2])0;\nSamplerState nagaSamplerHeap[2048]: register(s0, space0);\n\
                   static const SamplerState samp = nagaSamplerHeap[x[2]];\nstatic const float3 H[2] = Constructarray2_float3_(float3(0.0, 1.0, 2.0), float3(1.0, 1.0, 1.0));\n";
        let out = hlsl_for_glslang(src).unwrap();
        assert_eq!(
            out,
            "static float4 g[2] = { (float4)0, (float4)0 };\nSamplerState samp : register(s2);\nstatic const float3 H[2] = { float3(0.0, 1.0, 2.0), float3(1.0, 1.0, 1.0) };\n"
        );
    }
}
