//! The one GPU contract: what the shaders share with Rust, defined once,
//! here, and emitted into the WGSL at composition as the module `contract`.
//!
//! - **Constants**: the named numbers of the BCSDF, the vMF helpers, the
//!   filters and the footprint ([`CONSTANTS`]), each taken from its Rust
//!   definition.
//! - **Method ids**: `METHOD_NAIVE` … `METHOD_VMF`, [`Method::index`].
//! - **The bake's layer layout**: [`crate::bake::gpu_layout`]'s layer
//!   constants and the WGSL twins of its functions.
//! - **Uniform structs**: [`BcsdfParams`] here, the passes' own in
//!   `fiberlod-wgpu`, all declared with [`crate::gpu_struct!`], which writes
//!   the Rust `Pod` struct and its WGSL declaration from one definition. A
//!   test reflects every declaration with naga and compares its size and
//!   member offsets with the Rust struct's.
//!
//! What it cannot do: check that a shader *uses* the contract's names, or
//! that a formula written twice (a Rust function and its WGSL twin) agrees;
//! the GPU tests compare those on random inputs.

use crate::bake::gpu_layout::{self, LayerLayout};
use crate::bsdf::Params;
use crate::filter::Method;

/// A Rust type with a WGSL spelling, for [`GpuStruct`] members.
pub trait WgslType {
    /// The type as WGSL writes it.
    fn wgsl() -> String;
}

macro_rules! wgsl_types {
    ($($t:ty => $w:literal),* $(,)?) => {
        $(impl WgslType for $t {
            fn wgsl() -> String {
                $w.into()
            }
        })*
    };
}

wgsl_types! {
    f32 => "f32",
    u32 => "u32",
    i32 => "i32",
    [f32; 2] => "vec2<f32>",
    [f32; 4] => "vec4<f32>",
    [u32; 2] => "vec2<u32>",
    [u32; 4] => "vec4<u32>",
    [[f32; 4]; 4] => "mat4x4<f32>",
}

impl<T: GpuStruct, const N: usize> WgslType for [T; N] {
    fn wgsl() -> String {
        format!("array<{}, {N}>", T::NAME)
    }
}

/// One member of a [`GpuStruct`]: its name, WGSL type and Rust offset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Member {
    /// The field's name, the same in Rust and WGSL.
    pub name: &'static str,
    /// Its WGSL type.
    pub wgsl: String,
    /// Its byte offset in the Rust `#[repr(C)]` struct.
    pub offset: usize,
}

/// A uniform struct shared by Rust and WGSL; implemented by
/// [`crate::gpu_struct!`].
pub trait GpuStruct: bytemuck::Pod {
    /// The struct's name, the same in Rust and WGSL.
    const NAME: &'static str;

    /// Its members, in order.
    fn members() -> Vec<Member>;

    /// The WGSL declaration.
    fn wgsl_declaration() -> String {
        let mut s = format!("struct {} {{\n", Self::NAME);
        for m in Self::members() {
            s += &format!("    {}: {},\n", m.name, m.wgsl);
        }
        s + "};\n"
    }
}

/// Declares a `#[repr(C)]`, `Pod` struct and its WGSL twin from one
/// definition: `gpu_struct! { /// docs  pub struct Name { /// docs  pub field: Type, … } }`.
/// Every member is public and of a [`WgslType`]; WGSL's alignment rules
/// (16 bytes for `vec4`, `mat4x4` and structs) must be met with explicit
/// padding members, which the reflection test checks.
#[macro_export]
macro_rules! gpu_struct {
    ($(#[doc = $doc:literal])* pub struct $name:ident { $($(#[doc = $fdoc:literal])* pub $field:ident : $ty:ty),* $(,)? }) => {
        $(#[doc = $doc])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name {
            $($(#[doc = $fdoc])* pub $field: $ty),*
        }

        impl $crate::shader::contract::GpuStruct for $name {
            const NAME: &'static str = stringify!($name);

            fn members() -> Vec<$crate::shader::contract::Member> {
                vec![$($crate::shader::contract::Member {
                    name: stringify!($field),
                    wgsl: <$ty as $crate::shader::contract::WgslType>::wgsl(),
                    offset: ::core::mem::offset_of!($name, $field),
                }),*]
            }
        }

        impl $crate::shader::contract::WgslType for $name {
            fn wgsl() -> String {
                stringify!($name).into()
            }
        }
    };
}

gpu_struct! {
    /// [`Params`] as the shaders read it. RGB albedos are `vec4` so that
    /// the struct has no implicit padding.
    pub struct BcsdfParams {
        /// β_R (radians).
        pub beta_r: f32,
        /// α_R (radians).
        pub alpha_r: f32,
        /// β_TT (radians).
        pub beta_tt: f32,
        /// α_TT (radians).
        pub alpha_tt: f32,
        /// γ_TT (radians).
        pub gamma_tt: f32,
        /// Padding.
        pub _pad0: f32,
        /// Padding.
        pub _pad1: f32,
        /// Padding.
        pub _pad2: f32,
        /// A_R (RGB, w unused).
        pub a_r: [f32; 4],
        /// A_TT.
        pub a_tt: [f32; 4],
        /// A_D.
        pub a_d: [f32; 4],
    }
}

impl From<&Params> for BcsdfParams {
    fn from(p: &Params) -> Self {
        let v4 = |v: glam::Vec3| [v.x, v.y, v.z, 0.0];
        BcsdfParams {
            beta_r: p.beta_r,
            alpha_r: p.alpha_r,
            beta_tt: p.beta_tt,
            alpha_tt: p.alpha_tt,
            gamma_tt: p.gamma_tt,
            _pad0: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
            a_r: v4(p.a_r),
            a_tt: v4(p.a_tt),
            a_d: v4(p.a_d),
        }
    }
}

/// A constant's value: WGSL `f32` or `u32`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// An `f32` constant.
    F32(f32),
    /// A `u32` constant.
    U32(u32),
}

/// Every named constant the shaders share with Rust, by its WGSL name.
pub const CONSTANTS: &[(&str, Value)] = &[
    ("PI", Value::F32(std::f32::consts::PI)),
    ("INV_SQRT_2PI", Value::F32(crate::bsdf::INV_SQRT_2PI)),
    ("COS2_THETA_D_MIN", Value::F32(crate::bsdf::COS2_THETA_D_MIN)),
    ("AZIMUTH_DEN_MIN", Value::F32(crate::bsdf::AZIMUTH_DEN_MIN)),
    ("R_EPS", Value::F32(crate::vmf::R_EPS)),
    ("TILT_MAX_SIGMA", Value::F32(crate::filter::TILT_MAX_SIGMA)),
    ("NODE_VAR_FLOOR", Value::F32(crate::filter::NODE_VAR_FLOOR)),
    ("FRAME_GL_NODE", Value::F32(crate::frame::FRAME_GL_NODE)),
    ("FRAME_SPREAD_MAX", Value::F32(crate::frame::FRAME_SPREAD_MAX)),
    ("ANISO_LOD_BIAS", Value::F32(crate::footprint::ANISO_LOD_BIAS)),
    ("GRID_LOD_BIAS", Value::F32(crate::footprint::GRID_LOD_BIAS)),
    ("FIBERLOD_LIGHT_DIRECTIONAL", Value::F32(crate::light::LIGHT_DIRECTIONAL)),
    ("FIBERLOD_LIGHT_POINT", Value::F32(crate::light::LIGHT_POINT)),
    ("FIBERLOD_LIGHT_SPOT", Value::F32(crate::light::LIGHT_SPOT)),
    ("LIGHT_D2_FLOOR", Value::F32(crate::light::D2_FLOOR)),
    ("K_MAX", Value::U32(crate::bake::K_MAX as u32)),
    ("LAYER_MEAN", Value::U32(gpu_layout::LAYER_MEAN)),
    ("LAYER_M2A", Value::U32(gpu_layout::LAYER_M2A)),
    ("LAYER_M2B", Value::U32(gpu_layout::LAYER_M2B)),
    ("LAYER_CLUSTERS", Value::U32(gpu_layout::LAYER_CLUSTERS)),
    ("DENSE_FROM", Value::U32(crate::bake::DENSE_FROM as u32)),
];

/// The WGSL name of a method's id constant: `METHOD_VMF_PAPER`.
pub fn method_constant(m: Method) -> String {
    format!("METHOD_{}", m.name().to_ascii_uppercase().replace('-', "_"))
}

/// A WGSL literal of `v` that parses back to the same value: Rust prints
/// the shortest decimal that round-trips.
fn literal(v: Value) -> String {
    match v {
        Value::F32(x) => {
            let s = format!("{x:?}");
            if s.contains(['.', 'e']) {
                s
            } else {
                format!("{s}.0")
            }
        }
        Value::U32(x) => format!("{x}u"),
    }
}

/// `vmf`'s seven-node rule ([`crate::filter::HEX_RULE`], `(x, y, weight)`)
/// as a WGSL array constant.
fn hex_rule_wgsl() -> String {
    let node = |(x, y, w): (f32, f32, f32)| {
        format!("vec3<f32>({}, {}, {})", literal(Value::F32(x)), literal(Value::F32(y)), literal(Value::F32(w)))
    };
    let nodes: Vec<String> = crate::filter::HEX_RULE.into_iter().map(node).collect();
    format!("const HEX_RULE = array<vec3<f32>, 7>({});\n", nodes.join(", "))
}

/// The `contract` module: the constants, the method ids, the layer layout's
/// functions and [`BcsdfParams`].
pub fn wgsl() -> String {
    let mut s = String::from(
        "// The GPU contract, emitted from Rust by `fiberlod::shader::contract`:\n// edit the Rust definitions, not this text.\n\n",
    );
    for (name, v) in CONSTANTS {
        s += &format!("const {name}: {} = {};\n", if matches!(v, Value::F32(_)) { "f32" } else { "u32" }, literal(*v));
    }
    for m in Method::ALL {
        s += &format!("const {}: u32 = {}u;\n", method_constant(m), m.index());
    }
    s += &hex_rule_wgsl();
    s += "\n";
    s += LayerLayout::WGSL;
    s += gpu_layout::BASE_WGSL;
    s += "\n";
    s += &BcsdfParams::wgsl_declaration();
    s
}

/// Whether `T`'s WGSL declaration in `module`, reflected by naga, has the
/// Rust struct's size and the same offset for every member: the layout
/// test of the contract, which every crate runs over its own structs
/// (feature `reflect`).
#[cfg(any(test, feature = "reflect"))]
pub fn check_layout<T: GpuStruct>(module: &naga::Module) -> Result<(), String> {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(T::NAME))
        .ok_or_else(|| format!("struct {} is not declared", T::NAME))?;
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        return Err(format!("{} is not a struct", T::NAME));
    };
    if *span as usize != std::mem::size_of::<T>() {
        return Err(format!("{}: WGSL size {span}, Rust {}", T::NAME, std::mem::size_of::<T>()));
    }
    let rust = T::members();
    if members.len() != rust.len() {
        return Err(format!("{}: {} WGSL members, {} Rust", T::NAME, members.len(), rust.len()));
    }
    for (w, r) in members.iter().zip(&rust) {
        if w.name.as_deref() != Some(r.name) || w.offset as usize != r.offset {
            return Err(format!(
                "{}: WGSL member {:?} at {}, Rust {} at {}",
                T::NAME,
                w.name,
                w.offset,
                r.name,
                r.offset
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Parses `src` with naga's WGSL front end (panics with the error).
    pub fn parse(src: &str) -> naga::Module {
        naga::front::wgsl::parse_str(src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(src)))
    }

    #[test]
    fn bcsdf_params_layout_matches_wgsl() {
        check_layout::<BcsdfParams>(&parse(&wgsl())).unwrap();
    }

    /// Every emitted constant reads back from the WGSL as the Rust value,
    /// bit for bit, and every method id is its index.
    #[test]
    fn constants_read_back_exactly() {
        let module = parse(&wgsl());
        let value = |name: &str| -> Value {
            let (_, c) = module
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("{name} is not emitted"));
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::F32(x)) => Value::F32(x),
                naga::Expression::Literal(naga::Literal::U32(x)) => Value::U32(x),
                ref e => panic!("{name}: {e:?}"),
            }
        };
        for (name, v) in CONSTANTS {
            match (value(name), v) {
                (Value::F32(a), Value::F32(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{name}: {a} vs {b}"),
                (a, b) => assert_eq!(a, *b, "{name}"),
            }
        }
        for m in Method::ALL {
            assert_eq!(value(&method_constant(m)), Value::U32(m.index() as u32));
        }
        // The seven-node rule: every component reads back bit for bit.
        let (_, c) = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some("HEX_RULE")).unwrap();
        let naga::Expression::Compose { components, .. } = &module.global_expressions[c.init] else {
            panic!("HEX_RULE is not an array")
        };
        assert_eq!(components.len(), crate::filter::HEX_RULE.len());
        for (&node, &(x, y, w)) in components.iter().zip(&crate::filter::HEX_RULE) {
            let naga::Expression::Compose { components: xyz, .. } = &module.global_expressions[node] else {
                panic!("a HEX_RULE node is not a vec3")
            };
            for (&e, want) in xyz.iter().zip([x, y, w]) {
                match module.global_expressions[e] {
                    naga::Expression::Literal(naga::Literal::F32(got)) => assert_eq!(got.to_bits(), want.to_bits()),
                    ref e => panic!("HEX_RULE: {e:?}"),
                }
            }
        }
    }
}
