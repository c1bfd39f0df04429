//! What real GPU compilers make of fiberlod's shaders, without a GPU.
//!
//! Mesa's RADV driver creates a *null device* for the AMD chip named by
//! `RADV_FORCE_FAMILY` (`gfx1100`, `navi21`, `navi10`, `vega10`,
//! `polaris10`, …): it compiles pipelines with ACO, the production compiler
//! of Linux and the Steam Deck, but cannot run them. With
//! `VK_KHR_pipeline_executable_properties` and a pipeline created with
//! `VK_PIPELINE_CREATE_CAPTURE_STATISTICS_BIT_KHR` it reports, per shader
//! stage, the instruction count, the registers, the spills, the scratch
//! memory, the waves each SIMD holds and ACO's own latency and
//! inverse-throughput estimates ([`Stats`]).
//!
//! [`Compiler::new`] opens one chip's null device (through `ash`, not
//! wgpu: the statistics are not in wgpu's API); [`Compiler::compile`]
//! builds a graphics pipeline from a vertex and a fragment module
//! ([`ShaderPair`]) and returns the fragment stage's figures. The pairs are
//! the renderer's own mesh pass ([`mesh_pass`], specialised for a method as
//! `fiberlod render` specialises it) and the exported `fiberlod_fragment`
//! ([`exported`], the `fiberlod.spv` of `fiberlod export`).
//!
//! What it cannot do: say what a chip's clocks, caches or other waves make
//! of the code; ACO's estimates are its scheduler's model (docs/DESIGN.md,
//! "Cost on real GPU compilers"). NVIDIA, Intel, Apple and mobile compilers
//! are not here.

use crate::export::shaders::{self, Overrides};
use crate::pass;
use crate::passes::mesh::Taps;
use ash::vk;
use std::collections::BTreeMap;
use std::ffi::CStr;

/// The chips `fiberlod bench --isa` compiles for: RDNA3, RDNA2, RDNA1,
/// GCN5 and GCN4 (`RADV_FORCE_FAMILY` names).
pub const CHIPS: [&str; 5] = ["gfx1100", "navi21", "navi10", "vega10", "polaris10"];

/// Why a compilation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum IsaError {
    /// No RADV null device could be opened.
    #[error("{0}")]
    NoRadv(String),
    /// A shader could not be generated.
    #[error("{0}")]
    Shader(String),
    /// A Vulkan call failed.
    #[error("{call}: {result}")]
    Vulkan {
        /// The call.
        call: &'static str,
        /// Its result.
        result: vk::Result,
    },
}

fn vkerr(call: &'static str) -> impl FnOnce(vk::Result) -> IsaError {
    move |result| IsaError::Vulkan { call, result }
}

/// One stage's figures, as RADV reports them (`VK_KHR_pipeline_executable_properties`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// ACO's instruction count.
    pub instructions: f64,
    /// Vector registers per lane.
    pub vgprs: f64,
    /// Scalar registers.
    pub sgprs: f64,
    /// Vector registers spilled to scratch memory.
    pub spilled_vgprs: f64,
    /// Scalar registers spilled.
    pub spilled_sgprs: f64,
    /// Scratch memory per lane, bytes.
    pub scratch_bytes: f64,
    /// Waves one SIMD holds at once ("Subgroups per SIMD"): what hides
    /// memory latency.
    pub waves_per_simd: f64,
    /// ACO's latency estimate of one wave, cycles.
    pub latency: f64,
    /// ACO's inverse throughput estimate: cycles per wave64 with the
    /// SIMD's other waves overlapping.
    pub inverse_throughput: f64,
    /// Every statistic RADV gave, by its name.
    pub all: BTreeMap<String, f64>,
}

impl Stats {
    fn from_map(all: BTreeMap<String, f64>) -> Stats {
        let get = |k: &str| all.get(k).copied().unwrap_or(0.0);
        Stats {
            instructions: get("Instructions"),
            vgprs: get("VGPRs"),
            sgprs: get("SGPRs"),
            spilled_vgprs: get("Spilled VGPRs"),
            spilled_sgprs: get("Spilled SGPRs"),
            scratch_bytes: get("Scratch size"),
            waves_per_simd: get("Subgroups per SIMD"),
            latency: get("Latency"),
            inverse_throughput: get("Inverse Throughput"),
            all,
        }
    }
}

/// A vertex and a fragment module (SPIR-V words) with what the pipeline
/// around them must declare.
#[derive(Clone, Debug)]
pub struct ShaderPair {
    /// The vertex stage's module.
    pub vertex: Vec<u32>,
    /// Its entry point.
    pub vertex_entry: String,
    /// The fragment stage's module.
    pub fragment: Vec<u32>,
    /// Its entry point.
    pub fragment_entry: String,
    /// Group 0's bindings: `(binding, descriptor type)`.
    pub bindings: Vec<(u32, vk::DescriptorType)>,
    /// The vertex inputs: `(location, format, bytes)`.
    pub inputs: Vec<(u32, vk::Format, u32)>,
    /// Colour attachments the fragment stage writes.
    pub colour_targets: u32,
}

/// Parses and validates WGSL, and sets its overrides.
fn specialise(src: &str, overrides: &[(&str, f64)]) -> Result<(naga::Module, naga::valid::ModuleInfo), IsaError> {
    let module = naga::front::wgsl::parse_str(src).map_err(|e| IsaError::Shader(e.emit_to_string(src)))?;
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .map_err(|e| IsaError::Shader(format!("{e:?}")))?;
    let constants: naga::back::PipelineConstants = overrides.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let (m, i) = naga::back::pipeline_constants::process_overrides(&module, &info, None, &constants)
        .map_err(|e| IsaError::Shader(format!("{e:?}")))?;
    Ok((m.into_owned(), i.into_owned()))
}

/// The SPIR-V of one entry point of a specialised module.
fn spirv(
    m: &naga::Module,
    i: &naga::valid::ModuleInfo,
    stage: naga::ShaderStage,
    entry: &str,
) -> Result<Vec<u32>, IsaError> {
    let po = naga::back::spv::PipelineOptions { shader_stage: stage, entry_point: entry.into() };
    let options = naga::back::spv::Options { flags: naga::back::spv::WriterFlags::empty(), ..Default::default() };
    naga::back::spv::write_vec(m, i, &options, Some(&po)).map_err(|e| IsaError::Shader(e.to_string()))
}

/// The descriptor type of each bound global of `m` in group 0.
fn bindings(m: &naga::Module) -> Vec<(u32, vk::DescriptorType)> {
    let mut out: Vec<(u32, vk::DescriptorType)> = m
        .global_variables
        .iter()
        .filter_map(|(_, g)| {
            let rb = g.binding.as_ref().filter(|rb| rb.group == 0)?;
            let ty = match (&g.space, &m.types[g.ty].inner) {
                (naga::AddressSpace::Uniform, _) => vk::DescriptorType::UNIFORM_BUFFER,
                (naga::AddressSpace::Storage { .. }, _) => vk::DescriptorType::STORAGE_BUFFER,
                (_, naga::TypeInner::Sampler { .. }) => vk::DescriptorType::SAMPLER,
                (_, naga::TypeInner::Image { class: naga::ImageClass::Storage { .. }, .. }) => {
                    vk::DescriptorType::STORAGE_IMAGE
                }
                (_, naga::TypeInner::Image { .. }) => vk::DescriptorType::SAMPLED_IMAGE,
                _ => return None,
            };
            Some((rb.binding, ty))
        })
        .collect();
    out.sort_by_key(|b| b.0);
    out
}

/// The vertex inputs of entry point `entry`: location, format and size.
fn vertex_inputs(m: &naga::Module, entry: &str) -> Result<Vec<(u32, vk::Format, u32)>, IsaError> {
    let ep = m
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .ok_or_else(|| IsaError::Shader(format!("no entry point {entry}")))?;
    let mut out = Vec::new();
    for arg in &ep.function.arguments {
        let Some(naga::Binding::Location { location, .. }) = arg.binding else { continue };
        let (format, bytes) = match m.types[arg.ty].inner {
            naga::TypeInner::Scalar(_) => (vk::Format::R32_SFLOAT, 4),
            naga::TypeInner::Vector { size: naga::VectorSize::Bi, .. } => (vk::Format::R32G32_SFLOAT, 8),
            naga::TypeInner::Vector { size: naga::VectorSize::Tri, .. } => (vk::Format::R32G32B32_SFLOAT, 12),
            naga::TypeInner::Vector { size: naga::VectorSize::Quad, .. } => (vk::Format::R32G32B32A32_SFLOAT, 16),
            ref t => return Err(IsaError::Shader(format!("vertex input {location} has type {t:?}"))),
        };
        out.push((location, format, bytes));
    }
    Ok(out)
}

/// The renderer's mesh pass (`passes/mesh.wgsl`) as `fiberlod render`
/// specialises it for method `method` (its id), `k` clusters, `taps` and
/// `lights` lights.
pub fn mesh_pass(method: u32, k: u32, taps: &Taps, lights: u32) -> Result<ShaderPair, IsaError> {
    let src = pass::compose("scene").map_err(|e| IsaError::Shader(e.to_string()))?;
    let (m, i) = specialise(&src, &crate::passes::mesh::scene_overrides(taps, method, k, lights))?;
    Ok(ShaderPair {
        vertex: spirv(&m, &i, naga::ShaderStage::Vertex, "vs_main")?,
        vertex_entry: "vs_main".into(),
        fragment: spirv(&m, &i, naga::ShaderStage::Fragment, "fs_main")?,
        fragment_entry: "fs_main".into(),
        bindings: bindings(&m),
        inputs: vertex_inputs(&m, "vs_main")?,
        colour_targets: 1,
    })
}

/// A vertex stage that feeds `fiberlod_fragment` its seven varyings.
const EXPORT_VERTEX: &str = "
struct V {
    @builtin(position) pos: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) t: vec3<f32>,
    @location(2) b: vec3<f32>,
    @location(3) n: vec3<f32>,
    @location(4) wi: vec3<f32>,
    @location(5) wo: vec3<f32>,
    @location(6) light: vec3<f32>,
}
@vertex
fn main(@location(0) p: vec3<f32>, @location(1) uv: vec2<f32>) -> V {
    return V(vec4<f32>(p, 1.0), uv, vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0),
        vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0));
}
";

/// The exported `fiberlod_fragment` (`fiberlod.spv` of `fiberlod export`
/// with `overrides`), behind a vertex stage that feeds its varyings.
pub fn exported(overrides: &Overrides) -> Result<ShaderPair, IsaError> {
    let sh = shaders::generate(overrides).map_err(|e| IsaError::Shader(e.to_string()))?;
    let fragment: Vec<u32> = sh.spv.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    let (vm, vi) = specialise(EXPORT_VERTEX, &[])?;
    let src = pass::compose("api_fragment").map_err(|e| IsaError::Shader(e.to_string()))?;
    let (fm, _) = specialise(&src, overrides)?;
    Ok(ShaderPair {
        vertex: spirv(&vm, &vi, naga::ShaderStage::Vertex, "main")?,
        vertex_entry: "main".into(),
        fragment,
        fragment_entry: shaders::FRAGMENT_ENTRY.into(),
        bindings: bindings(&fm),
        inputs: vertex_inputs(&vm, "main")?,
        colour_targets: 1,
    })
}

/// One chip's RADV null device, open for compiling.
pub struct Compiler {
    _entry: ash::Entry,
    instance: ash::Instance,
    device: ash::Device,
    executables: ash::khr::pipeline_executable_properties::Device,
    /// The device's name, as RADV gives it (`Null hardware (RADV NAVI21)`).
    pub name: String,
    /// The driver and its version (`radv Mesa 22.3.6`).
    pub driver: String,
}

impl Compiler {
    /// Opens the RADV null device of `chip` (a `RADV_FORCE_FAMILY` name).
    /// Sets `RADV_FORCE_FAMILY` in this process's environment while the
    /// instance enumerates its devices, and restores it after: call it
    /// where no other thread opens a Vulkan device meanwhile (one that did
    /// would get the null device, which cannot render).
    pub fn new(chip: &str) -> Result<Compiler, IsaError> {
        let before = std::env::var_os("RADV_FORCE_FAMILY");
        std::env::set_var("RADV_FORCE_FAMILY", chip);
        let restore = || match &before {
            Some(v) => std::env::set_var("RADV_FORCE_FAMILY", v),
            None => std::env::remove_var("RADV_FORCE_FAMILY"),
        };
        let opened = Compiler::open(chip);
        restore();
        opened
    }

    fn open(chip: &str) -> Result<Compiler, IsaError> {
        let missing = |why: &str| {
            IsaError::NoRadv(format!(
                "no RADV null device for {chip}: {why} (install Mesa's Vulkan drivers: apt-get install mesa-vulkan-drivers)"
            ))
        };
        // SAFETY: loading the system's Vulkan loader; every handle made
        // below is destroyed in `Drop` (or on the error paths) in reverse order.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| missing(&format!("no Vulkan loader ({e})")))?;
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let instance =
            unsafe { entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None) }
                .map_err(|e| missing(&format!("vkCreateInstance: {e}")))?;
        let close = |why: String| {
            unsafe { instance.destroy_instance(None) };
            missing(&why)
        };
        let devices = match unsafe { instance.enumerate_physical_devices() } {
            Ok(d) => d,
            Err(e) => return Err(close(format!("vkEnumeratePhysicalDevices: {e}"))),
        };
        let want = format!("RADV {}", chip.to_ascii_uppercase());
        let found = devices.into_iter().find_map(|pd| {
            let props = unsafe { instance.get_physical_device_properties(pd) };
            let name = props.device_name_as_c_str().ok()?.to_string_lossy().into_owned();
            name.contains("RADV").then_some((pd, name))
        });
        let Some((pd, name)) = found else {
            return Err(close("no RADV device among the Vulkan devices".into()));
        };
        if !name.to_ascii_uppercase().contains(&want) {
            return Err(close(format!("RADV opened '{name}', not {want}: this Mesa does not know the chip")));
        }
        let has_ext = unsafe { instance.enumerate_device_extension_properties(pd) }
            .unwrap_or_default()
            .iter()
            .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == ash::khr::pipeline_executable_properties::NAME));
        if !has_ext {
            return Err(close(format!("{name} lacks VK_KHR_pipeline_executable_properties")));
        }
        let priorities = [1.0f32];
        let queue = vk::DeviceQueueCreateInfo::default().queue_family_index(0).queue_priorities(&priorities);
        let exts = [ash::khr::pipeline_executable_properties::NAME.as_ptr()];
        let mut exec =
            vk::PhysicalDevicePipelineExecutablePropertiesFeaturesKHR::default().pipeline_executable_info(true);
        let mut v13 = vk::PhysicalDeviceVulkan13Features::default().dynamic_rendering(true);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(std::slice::from_ref(&queue))
            .enabled_extension_names(&exts)
            .push_next(&mut exec)
            .push_next(&mut v13);
        let device = match unsafe { instance.create_device(pd, &info, None) } {
            Ok(d) => d,
            Err(e) => return Err(close(format!("vkCreateDevice on {name}: {e}"))),
        };
        let executables = ash::khr::pipeline_executable_properties::Device::new(&instance, &device);
        let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver_props);
        unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
        let text = |c: Result<&CStr, _>| c.map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
        let driver =
            format!("{} {}", text(driver_props.driver_name_as_c_str()), text(driver_props.driver_info_as_c_str()));
        Ok(Compiler { _entry: entry, instance, device, executables, name, driver })
    }

    /// Compiles `pair` into a graphics pipeline (one `rgba32float` target
    /// per colour output, `depth32float`, triangles) and returns its
    /// fragment stage's figures.
    pub fn compile(&self, pair: &ShaderPair) -> Result<Stats, IsaError> {
        let d = &self.device;
        let mut made = Made { device: d, modules: vec![], set_layout: None, layout: None, pipeline: None };
        let module = |made: &mut Made, words: &[u32]| -> Result<vk::ShaderModule, IsaError> {
            let m = unsafe { d.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(words), None) }
                .map_err(vkerr("vkCreateShaderModule"))?;
            made.modules.push(m);
            Ok(m)
        };
        let vs = module(&mut made, &pair.vertex)?;
        let fs = module(&mut made, &pair.fragment)?;
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = pair
            .bindings
            .iter()
            .map(|&(b, ty)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b)
                    .descriptor_type(ty)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::ALL_GRAPHICS)
            })
            .collect();
        let set_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            )
        }
        .map_err(vkerr("vkCreateDescriptorSetLayout"))?;
        made.set_layout = Some(set_layout);
        let layout = unsafe {
            d.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default().set_layouts(std::slice::from_ref(&set_layout)),
                None,
            )
        }
        .map_err(vkerr("vkCreatePipelineLayout"))?;
        made.layout = Some(layout);
        let vs_name = std::ffi::CString::new(pair.vertex_entry.as_str()).expect("an entry point name");
        let fs_name = std::ffi::CString::new(pair.fragment_entry.as_str()).expect("an entry point name");
        let stages = [
            vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(vs).name(&vs_name),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fs)
                .name(&fs_name),
        ];
        let stride: u32 = pair.inputs.iter().map(|i| i.2).sum();
        let mut offset = 0;
        let attributes: Vec<vk::VertexInputAttributeDescription> = pair
            .inputs
            .iter()
            .map(|&(location, format, bytes)| {
                let a = vk::VertexInputAttributeDescription::default()
                    .location(location)
                    .binding(0)
                    .format(format)
                    .offset(offset);
                offset += bytes;
                a
            })
            .collect();
        let vbinding = vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(stride)
            .input_rate(vk::VertexInputRate::VERTEX);
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(std::slice::from_ref(&vbinding))
            .vertex_attribute_descriptions(&attributes);
        let assembly =
            vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(vk::CullModeFlags::NONE)
            .line_width(1.0);
        let multisample =
            vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(true)
            .depth_compare_op(vk::CompareOp::LESS);
        let blend_one =
            vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA);
        let blends = vec![blend_one; pair.colour_targets as usize];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blends);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let formats = vec![vk::Format::R32G32B32A32_SFLOAT; pair.colour_targets as usize];
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&formats)
            .depth_attachment_format(vk::Format::D32_SFLOAT);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .flags(vk::PipelineCreateFlags::CAPTURE_STATISTICS_KHR)
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout)
            .push_next(&mut rendering);
        let pipeline =
            unsafe { d.create_graphics_pipelines(vk::PipelineCache::null(), std::slice::from_ref(&info), None) }
                .map_err(|(_, e)| IsaError::Vulkan { call: "vkCreateGraphicsPipelines", result: e })?[0];
        made.pipeline = Some(pipeline);
        let props = unsafe {
            self.executables.get_pipeline_executable_properties(&vk::PipelineInfoKHR::default().pipeline(pipeline))
        }
        .map_err(vkerr("vkGetPipelineExecutablePropertiesKHR"))?;
        let index = props
            .iter()
            .position(|p| p.stages.contains(vk::ShaderStageFlags::FRAGMENT))
            .ok_or_else(|| IsaError::Shader("the pipeline has no fragment executable".into()))?;
        let stats = unsafe {
            self.executables.get_pipeline_executable_statistics(
                &vk::PipelineExecutableInfoKHR::default().pipeline(pipeline).executable_index(index as u32),
            )
        }
        .map_err(vkerr("vkGetPipelineExecutableStatisticsKHR"))?;
        let mut all = BTreeMap::new();
        for s in &stats {
            let name = s.name_as_c_str().map(CStr::to_string_lossy).unwrap_or_default().into_owned();
            // SAFETY: `format` says which member of the union is set.
            let value = unsafe {
                match s.format {
                    vk::PipelineExecutableStatisticFormatKHR::BOOL32 => f64::from(s.value.b32),
                    vk::PipelineExecutableStatisticFormatKHR::INT64 => s.value.i64 as f64,
                    vk::PipelineExecutableStatisticFormatKHR::UINT64 => s.value.u64 as f64,
                    vk::PipelineExecutableStatisticFormatKHR::FLOAT64 => s.value.f64,
                    _ => continue,
                }
            };
            all.insert(name, value);
        }
        Ok(Stats::from_map(all))
    }
}

/// The objects one compilation made, destroyed when it ends.
struct Made<'a> {
    device: &'a ash::Device,
    modules: Vec<vk::ShaderModule>,
    set_layout: Option<vk::DescriptorSetLayout>,
    layout: Option<vk::PipelineLayout>,
    pipeline: Option<vk::Pipeline>,
}

impl Drop for Made<'_> {
    fn drop(&mut self) {
        // SAFETY: each handle was made on `device` and is used no more.
        unsafe {
            if let Some(p) = self.pipeline {
                self.device.destroy_pipeline(p, None);
            }
            if let Some(l) = self.layout {
                self.device.destroy_pipeline_layout(l, None);
            }
            if let Some(l) = self.set_layout {
                self.device.destroy_descriptor_set_layout(l, None);
            }
            for &m in &self.modules {
                self.device.destroy_shader_module(m, None);
            }
        }
    }
}

impl Drop for Compiler {
    fn drop(&mut self) {
        // SAFETY: nothing made on the device outlives it (`Made` is dropped
        // at the end of each compilation).
        unsafe {
            self.device.destroy_device(None);
            self.instance.destroy_instance(None);
        }
    }
}

/// The five methods' ids and names, in `fiberlod::filter::Method`'s order.
pub fn methods() -> Vec<(u32, &'static str)> {
    fiberlod::filter::Method::ALL.iter().map(|m| (m.index() as u32, m.name())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pipeline around the mesh pass is what its shader declares:
    /// group 0's uniform buffer, the statistics array, the sampler and the
    /// packed base (the references' level 0 at binding 4 is not in the
    /// specialised pass), and the five vertex attributes
    /// (position, UV, T, B, N); the exported fragment module binds the
    /// export's four (`manifest.json`'s bindings) and the many-light
    /// example stage's `FiberlodLights` at 4. Opening a null device is tested
    /// through the binary (`bench_isa_compiles_every_method_on_five_chips`),
    /// in a process of its own: the device follows an environment variable.
    #[test]
    fn pipelines_declare_what_the_shaders_bind() {
        let taps = Taps {
            taps: 1,
            aniso: 1,
            frame: true,
            swing: false,
            count: false,
            compact: true,
            colour: false,
            separate: false,
        };
        let m = mesh_pass(4, 16, &taps, 1).unwrap();
        use vk::DescriptorType as D;
        assert_eq!(m.bindings, [(0, D::UNIFORM_BUFFER), (1, D::SAMPLED_IMAGE), (2, D::SAMPLER), (3, D::SAMPLED_IMAGE)]);
        let inputs: Vec<(u32, u32)> = m.inputs.iter().map(|&(l, _, b)| (l, b)).collect();
        assert_eq!(inputs, [(0, 12), (1, 8), (2, 12), (3, 12), (4, 12)]);
        assert_eq!(&m.fragment[..1], &[0x0723_0203], "SPIR-V magic");
        let e = exported(&taps.overrides(4, 16).to_vec()).unwrap();
        assert_eq!(
            e.bindings,
            [
                (0, D::UNIFORM_BUFFER),
                (1, D::SAMPLED_IMAGE),
                (2, D::SAMPLER),
                (3, D::SAMPLED_IMAGE),
                (4, D::UNIFORM_BUFFER)
            ]
        );
        assert_eq!(e.fragment_entry, shaders::FRAGMENT_ENTRY);
        assert_eq!(methods().len(), 5);
    }
}
