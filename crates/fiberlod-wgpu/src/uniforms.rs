//! The uniform structs the passes share with their WGSL, each declared
//! once with [`fiberlod::gpu_struct!`] and emitted into the shaders as the
//! module `uniforms` (with the library's [`BcsdfParams`] from `contract`).
//! The test at the bottom reflects every declaration with naga.

use fiberlod::gpu_struct;
pub use fiberlod::shader::contract::BcsdfParams;
use fiberlod::shader::contract::GpuStruct;

gpu_struct! {
    /// One light (MATH.md §2.7), as the mesh pass and the exported
    /// library's `fiberlod_shade_lights` read it: the Rust twin of its
    /// shading is [`fiberlod::light::light_at`] (see [`FiberlodLight::raw`]).
    pub struct FiberlodLight {
        /// xyz: the direction towards the light (w = 0, directional) or its
        /// position (w = 1, point; w = 2, spot).
        pub pos_or_dir: [f32; 4],
        /// rgb: irradiance (directional) or intensity (point and spot, over d²).
        pub radiance: [f32; 4],
        /// A spot's unit axis (xyz), the direction it shines along.
        pub axis: [f32; 4],
        /// A spot's (cos θ_inner, cos θ_outer), θ_inner < θ_outer; zw unused.
        pub cone: [f32; 4],
    }
}

impl FiberlodLight {
    /// The light as [`fiberlod::light::light_at`] takes it.
    pub fn raw(&self) -> fiberlod::light::LightRaw {
        use glam::Vec4;
        fiberlod::light::LightRaw {
            pos_or_dir: Vec4::from(self.pos_or_dir),
            radiance: Vec4::from(self.radiance).truncate(),
            axis: Vec4::from(self.axis).truncate(),
            cone: [self.cone[0], self.cone[1]],
        }
    }
}

gpu_struct! {
    /// The lights of the exported library's example many-light fragment
    /// stage (`api_fragment.wgsl`'s `fiberlod_fragment_lights`, group 0
    /// binding 4): what an engine's own uniform holds for
    /// `fiberlod_shade_lights`.
    pub struct FiberlodLights {
        /// The lights; the first `count` are used.
        pub lights: [FiberlodLight; MAX_LIGHTS],
        /// How many lights are used (at most `MAX_LIGHTS`).
        pub count: u32,
        /// Padding.
        pub _pad0: u32,
        /// Padding.
        pub _pad1: u32,
        /// Padding.
        pub _pad2: u32,
    }
}

/// The most lights one shading call (a mesh scene, the exported
/// library's `fiberlod_shade_lights`) takes: the scene files' limit, one
/// constant, emitted into the WGSL as `MAX_LIGHTS`.
pub use fiberlod_scene::scene_file::MAX_LIGHTS;

gpu_struct! {
    /// The mesh pass's uniforms (`passes/mesh*.wgsl`).
    pub struct SceneUniforms {
        /// World to clip.
        pub view_proj: [[f32; 4]; 4],
        /// The camera position (xyz).
        pub eye: [f32; 4],
        /// The material.
        pub params: BcsdfParams,
        /// The lights; `n_lights` are used.
        pub lights: [FiberlodLight; MAX_LIGHTS],
        /// How many lights are used.
        pub n_lights: u32,
        /// `vmf`'s node floor for this bake's storage (`Storage::node_floor`).
        pub node_floor: f32,
        /// Padding.
        pub _pad1: u32,
        /// Padding.
        pub _pad2: u32,
        /// Sub-pixel offset of this pass in clip units (the reference jitters it).
        pub jitter: [f32; 2],
        /// Padding.
        pub _pad3: [f32; 2],
        /// The MIP-kernel reference's random numbers for this pass.
        pub xi: [f32; 4],
    }
}

gpu_struct! {
    /// The plane-ortho pass's uniforms (`passes/ortho.wgsl`).
    pub struct OrthoUniforms {
        /// The material.
        pub params: BcsdfParams,
        /// Towards the light, in the plane's frame (xyz).
        pub wi: [f32; 4],
        /// Towards the camera (xyz).
        pub wo: [f32; 4],
        /// The map's size in texels.
        pub map_size: f32,
        /// A pixel's side in level-0 texels.
        pub pixel_size: f32,
        /// The tiling offset in level-0 texels.
        pub offset: [f32; 2],
        /// `vmf`'s node floor for this bake's storage (`Storage::node_floor`).
        pub node_floor: f32,
        /// Padding.
        pub _pad0: f32,
        /// Padding.
        pub _pad1: [f32; 2],
    }
}

gpu_struct! {
    /// The tonemapping pass's uniforms (`passes/tonemap.wgsl`).
    pub struct ToneUniforms {
        /// The exposure that multiplies the linear values.
        pub exposure: f32,
        /// Padding.
        pub _pad0: f32,
        /// Padding.
        pub _pad1: f32,
        /// Padding.
        pub _pad2: f32,
    }
}

gpu_struct! {
    /// The SSAA resolve's uniforms (`passes/ssaa.wgsl`).
    pub struct SsaaUniforms {
        /// Shading points per pixel along each axis.
        pub factor: u32,
        /// The resolved frame's width.
        pub width: u32,
        /// Its height.
        pub height: u32,
        /// Padding.
        pub _pad: u32,
    }
}

gpu_struct! {
    /// The references' accumulation pass's uniforms (`passes/accumulate.wgsl`).
    pub struct AccUniforms {
        /// This sample's 1-based index.
        pub n: f32,
        /// The target's width.
        pub width: u32,
        /// Its height.
        pub height: u32,
        /// Padding.
        pub _pad: u32,
    }
}

gpu_struct! {
    /// The test harness's uniforms (`harness.wgsl`).
    pub struct HarnessUniforms {
        /// The material.
        pub params: BcsdfParams,
        /// Cases in the dispatch.
        pub n: u32,
        /// Clusters per case.
        pub k: u32,
        /// `vmf`'s node floor (`VmfOptions::node_floor`).
        pub node_floor: f32,
        /// Clusters this many major deviations from `±wi`, `±wo` take vmf's
        /// seven nodes (`filter::SWING_SIGMAS`; 0 turns them off).
        pub swing_sigmas: f32,
    }
}

gpu_struct! {
    /// The viewer's composite pass's uniforms (`passes/composite.wgsl`).
    pub struct CompositeUniforms {
        /// The exposure that multiplies the linear values.
        pub exposure: f32,
        /// The divider's x in view pixels (at or beyond the width: no split).
        pub split: f32,
        /// What the left side shows (`Overlay::id`).
        pub overlay: u32,
        /// What the right side shows: `RIGHT_METHOD` or `RIGHT_REFERENCE`.
        pub right_kind: u32,
        /// The view's size in pixels.
        pub view: [u32; 2],
        /// The left input's size.
        pub left_size: [u32; 2],
        /// The right input's size.
        pub right_size: [u32; 2],
        /// The overlay input's size.
        pub overlay_size: [u32; 2],
        /// The overlay value shown at the top of its colour map.
        pub overlay_max: f32,
        /// Padding.
        pub _pad0: f32,
        /// Padding.
        pub _pad1: [f32; 2],
    }
}

gpu_struct! {
    /// The exported shading library's uniforms (`passes/api.wgsl`,
    /// `fiberlod export`): the material and `vmf`'s node floor.
    pub struct FiberlodUniforms {
        /// The material.
        pub params: BcsdfParams,
        /// `vmf`'s node floor for the bake's storage (`Storage::node_floor`).
        pub node_floor: f32,
        /// Padding.
        pub _pad0: f32,
        /// Padding.
        pub _pad1: [f32; 2],
    }
}

/// The `shade_uniforms` module that `shade.wgsl` and the exported library
/// import: [`FiberlodUniforms`], [`FiberlodLight`], [`FiberlodLights`] and [`MAX_LIGHTS`], and nothing of the
/// passes', so that the export carries no uniform it does not use.
pub fn shade_wgsl() -> String {
    format!(
        "// #import contract\n\n// Emitted from Rust by `fiberlod_wgpu::uniforms`: edit the Rust definitions,\n// not this text.\n\n{}\n{}\n{}\n// The most lights one call shades.\nconst MAX_LIGHTS: u32 = {MAX_LIGHTS}u;\n",
        FiberlodUniforms::wgsl_declaration(),
        FiberlodLight::wgsl_declaration(),
        FiberlodLights::wgsl_declaration()
    )
}

/// The ids and sizes `composite.wgsl` shares with `passes::composite`.
pub const COMPOSITE_CONSTANTS: &[(&str, u32)] = &[
    ("OVERLAY_NONE", 0),
    ("OVERLAY_FLIP", 1),
    ("OVERLAY_LOD", 2),
    ("OVERLAY_CLUSTERS", 3),
    ("RIGHT_METHOD", 0),
    ("RIGHT_REFERENCE", 1),
    ("LUT_SIZE", crate::passes::composite::LUT_SIZE as u32),
    ("LUT_MAGMA", 0),
    ("LUT_TURBO", 1),
];

/// The value of composite constant `name`.
pub fn composite_constant(name: &str) -> u32 {
    COMPOSITE_CONSTANTS.iter().find(|(n, _)| *n == name).map(|(_, v)| *v).expect("a composite constant")
}

/// The `uniforms` module: every struct above, in dependency order.
pub fn wgsl() -> String {
    let mut s = String::from(
        "// #import contract\n// #import shade_uniforms\n\n// The passes' uniform structs, emitted from Rust by `fiberlod_wgpu::uniforms`:\n// edit the Rust definitions, not this text.\n\n",
    );
    for decl in [
        SceneUniforms::wgsl_declaration(),
        OrthoUniforms::wgsl_declaration(),
        ToneUniforms::wgsl_declaration(),
        SsaaUniforms::wgsl_declaration(),
        AccUniforms::wgsl_declaration(),
        HarnessUniforms::wgsl_declaration(),
        CompositeUniforms::wgsl_declaration(),
    ] {
        s += &decl;
        s += "\n";
    }
    for (name, v) in COMPOSITE_CONSTANTS {
        s += &format!("const {name}: u32 = {v}u;\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use fiberlod::shader::contract::check_layout;

    /// Every uniform struct of every pass, as the composed shaders declare
    /// it, has its Rust struct's layout.
    #[test]
    fn every_uniform_struct_has_its_rust_layout() {
        let src = crate::pass::compose("uniforms").unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        check_layout::<BcsdfParams>(&module).unwrap();
        check_layout::<SceneUniforms>(&module).unwrap();
        check_layout::<OrthoUniforms>(&module).unwrap();
        check_layout::<ToneUniforms>(&module).unwrap();
        check_layout::<SsaaUniforms>(&module).unwrap();
        check_layout::<AccUniforms>(&module).unwrap();
        check_layout::<HarnessUniforms>(&module).unwrap();
        check_layout::<CompositeUniforms>(&module).unwrap();
        let src = crate::pass::compose("shade_uniforms").unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        check_layout::<FiberlodUniforms>(&module).unwrap();
        check_layout::<FiberlodLight>(&module).unwrap();
        check_layout::<FiberlodLights>(&module).unwrap();
        let c = module.constants.iter().find(|(_, c)| c.name.as_deref() == Some("MAX_LIGHTS")).unwrap().1;
        assert!(matches!(module.global_expressions[c.init], naga::Expression::Literal(naga::Literal::U32(16))));
        assert_eq!(MAX_LIGHTS, 16);
    }

    /// The composite pass's ids are the Rust ones, as the shader reads them.
    #[test]
    fn composite_constants_reach_the_shader() {
        let src = crate::pass::compose("composite").unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
        for (name, v) in COMPOSITE_CONSTANTS {
            let c = module.constants.iter().find(|(_, c)| c.name.as_deref().is_some_and(|n| n.starts_with(name)));
            let (_, c) = c.unwrap_or_else(|| panic!("{name} is not declared"));
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(x)) => assert_eq!(x, *v, "{name}"),
                ref e => panic!("{name}: {e:?}"),
            }
        }
    }
}
