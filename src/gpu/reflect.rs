//! Bind-group layouts read from the WGSL itself (naga reflection, as vello does): the kind of
//! every binding (a uniform of its struct's size, read-only or read-write storage, texture,
//! sampler), the entry points that use it and its index. The Rust side names the shader's
//! globals and writes no binding number: a layout and the bind groups made for it come from
//! the same table, so reordering or renumbering the bindings of a WGSL file cannot make the
//! two sides disagree, and binding a name the layout lacks is caught.

use wgpu::naga;

use crate::error::{Error, Result};

/// A composed shader, parsed and validated, whose bind-group layouts are read from it.
pub(crate) struct ShaderInterface {
    module: naga::Module,
    info: naga::valid::ModuleInfo,
    layouter: naga::proc::Layouter,
}

/// One binding of a group as the shader declares it.
struct Binding<'a> {
    name: &'a str,
    index: u32,
    ty: wgpu::BindingType,
    stages: wgpu::ShaderStages,
}

/// A bind-group layout made from a shader, with the names of its bindings.
pub(crate) struct ReflectedLayout {
    pub(crate) layout: wgpu::BindGroupLayout,
    label: String,
    names: Vec<(String, u32)>,
}

/// Which stages a layout's bindings are visible to.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Visibility {
    /// The stages of the entry points that use each binding.
    Used,
    /// These stages for every binding: a group shared with pipelines of other shaders (the
    /// material, the surface window read by a vertex stage).
    All(wgpu::ShaderStages),
}

impl ShaderInterface {
    /// Parses and validates `source` (a failure is a defect of the crate's shaders, reported
    /// as [`Error::Gpu`] with naga's message).
    pub(crate) fn new(label: &str, source: &str) -> Result<ShaderInterface> {
        let module = naga::front::wgsl::parse_str(source)
            .map_err(|e| Error::Gpu(format!("{label}: {}", e.emit_to_string(source))))?;
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .map_err(|e| Error::Gpu(format!("{label}: {}", e.emit_to_string(source))))?;
        let mut layouter = naga::proc::Layouter::default();
        layouter
            .update(module.to_ctx())
            .map_err(|e| Error::Gpu(format!("{label}: {e}")))?;
        Ok(ShaderInterface {
            module,
            info,
            layouter,
        })
    }

    /// The bindings of `group` that `entry_points` use, with the stages that use them, in
    /// binding order; every binding of the group, and the stages of every entry point, when
    /// `entry_points` is empty (a group all of a module's pipelines share, or a library
    /// module with no entry point).
    fn bindings(&self, group: u32, entry_points: &[&str]) -> Vec<Binding<'_>> {
        let uses: Vec<(usize, wgpu::ShaderStages)> = self
            .module
            .entry_points
            .iter()
            .enumerate()
            .filter(|(_, e)| entry_points.is_empty() || entry_points.contains(&e.name.as_str()))
            .map(|(i, e)| (i, stage(e.stage)))
            .collect();
        assert!(
            entry_points.is_empty() || uses.len() == entry_points.len(),
            "unknown entry point in {entry_points:?}"
        );
        let mut bindings: Vec<Binding> = self
            .module
            .global_variables
            .iter()
            .filter_map(|(handle, var)| {
                let resource = var.binding.as_ref().filter(|b| b.group == group)?;
                let stages = uses
                    .iter()
                    .filter(|(i, _)| !self.info.get_entry_point(*i)[handle].is_empty())
                    .fold(wgpu::ShaderStages::NONE, |s, (_, stage)| s | *stage);
                if !entry_points.is_empty() && stages.is_empty() {
                    return None;
                }
                Some(Binding {
                    name: var.name.as_deref().unwrap_or(""),
                    index: resource.binding,
                    ty: self.binding_type(var),
                    stages,
                })
            })
            .collect();
        bindings.sort_by_key(|b| b.index);
        bindings
    }

    /// The wgpu binding type of a global.
    fn binding_type(&self, var: &naga::GlobalVariable) -> wgpu::BindingType {
        let buffer = |ty, size: Option<u64>| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: size.and_then(wgpu::BufferSize::new),
        };
        match var.space {
            naga::AddressSpace::Uniform => buffer(
                wgpu::BufferBindingType::Uniform,
                Some(self.layouter[var.ty].size.into()),
            ),
            naga::AddressSpace::Storage { access } => buffer(
                wgpu::BufferBindingType::Storage {
                    read_only: !access.contains(naga::StorageAccess::STORE),
                },
                None,
            ),
            _ => match &self.module.types[var.ty].inner {
                naga::TypeInner::Sampler { comparison: true } => {
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison)
                }
                naga::TypeInner::Sampler { comparison: false } => {
                    wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)
                }
                naga::TypeInner::Image {
                    dim,
                    arrayed,
                    class,
                } => {
                    let view_dimension = view_dimension(*dim, *arrayed);
                    match class {
                        naga::ImageClass::Sampled { kind, multi } => wgpu::BindingType::Texture {
                            sample_type: match kind {
                                naga::ScalarKind::Sint => wgpu::TextureSampleType::Sint,
                                naga::ScalarKind::Uint => wgpu::TextureSampleType::Uint,
                                _ => wgpu::TextureSampleType::Float { filterable: true },
                            },
                            view_dimension,
                            multisampled: *multi,
                        },
                        naga::ImageClass::Depth { multi } => wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Depth,
                            view_dimension,
                            multisampled: *multi,
                        },
                        // The crate's shaders bind no storage or external textures.
                        _ => unreachable!("unsupported image class {class:?}"),
                    }
                }
                other => unreachable!("unsupported binding type {other:?}"),
            },
        }
    }

    /// The layout of `group` for the one pipeline of `entry_point`: the bindings it uses,
    /// visible to its stage.
    pub(crate) fn entry_layout(
        &self,
        device: &wgpu::Device,
        group: u32,
        entry_point: &str,
    ) -> ReflectedLayout {
        let label = format!("gabornorm {entry_point}");
        self.layout(device, &label, group, &[entry_point], Visibility::Used)
    }

    /// The layout of `group` for the pipelines of `entry_points` (see [`Self::bindings`]).
    pub(crate) fn layout(
        &self,
        device: &wgpu::Device,
        label: &str,
        group: u32,
        entry_points: &[&str],
        visibility: Visibility,
    ) -> ReflectedLayout {
        let bindings = self.bindings(group, entry_points);
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .map(|b| wgpu::BindGroupLayoutEntry {
                binding: b.index,
                visibility: match visibility {
                    Visibility::Used => b.stages,
                    Visibility::All(stages) => stages,
                },
                ty: b.ty,
                count: None,
            })
            .collect();
        ReflectedLayout {
            layout: device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            }),
            label: label.to_string(),
            names: bindings
                .iter()
                .map(|b| (b.name.to_string(), b.index))
                .collect(),
        }
    }
}

impl ReflectedLayout {
    /// A bind group of this layout over `(global name, resource)` pairs, each binding of the
    /// layout given once. Anything else is a defect of the crate (a Rust side that no longer
    /// matches its WGSL), which panics here, in every test that builds the pass.
    pub(crate) fn bind(
        &self,
        device: &wgpu::Device,
        resources: &[(&str, wgpu::BindingResource<'_>)],
    ) -> wgpu::BindGroup {
        let given: Vec<&str> = resources.iter().map(|(name, _)| *name).collect();
        assert!(
            given.len() == self.names.len()
                && self
                    .names
                    .iter()
                    .all(|(name, _)| given.contains(&name.as_str())),
            "{}: the shader binds {:?}, the bind group gives {given:?}",
            self.label,
            self.names
        );
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .map(|(name, resource)| wgpu::BindGroupEntry {
                binding: self
                    .names
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or(0, |b| b.1),
                resource: resource.clone(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&self.label),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// [`Self::bind`] over whole buffers.
    pub(crate) fn bind_buffers(
        &self,
        device: &wgpu::Device,
        buffers: &[(&str, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let resources: Vec<(&str, wgpu::BindingResource)> = buffers
            .iter()
            .map(|(name, buffer)| (*name, buffer.as_entire_binding()))
            .collect();
        self.bind(device, &resources)
    }
}

fn stage(stage: naga::ShaderStage) -> wgpu::ShaderStages {
    match stage {
        naga::ShaderStage::Vertex => wgpu::ShaderStages::VERTEX,
        naga::ShaderStage::Fragment => wgpu::ShaderStages::FRAGMENT,
        naga::ShaderStage::Compute => wgpu::ShaderStages::COMPUTE,
        _ => wgpu::ShaderStages::NONE,
    }
}

fn view_dimension(dim: naga::ImageDimension, arrayed: bool) -> wgpu::TextureViewDimension {
    match (dim, arrayed) {
        (naga::ImageDimension::D1, _) => wgpu::TextureViewDimension::D1,
        (naga::ImageDimension::D2, false) => wgpu::TextureViewDimension::D2,
        (naga::ImageDimension::D2, true) => wgpu::TextureViewDimension::D2Array,
        (naga::ImageDimension::D3, _) => wgpu::TextureViewDimension::D3,
        (naga::ImageDimension::Cube, false) => wgpu::TextureViewDimension::Cube,
        (naga::ImageDimension::Cube, true) => wgpu::TextureViewDimension::CubeArray,
    }
}
