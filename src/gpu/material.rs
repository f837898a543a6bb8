//! [`NoiseMaterial`]: a [`GaborNoise`] on the GPU for the caller's own pipelines: the WGSL
//! library their shaders include ([`NoiseMaterial::wgsl`]), the bind group layout and bind
//! group that feed it (the `material.wgsl` layout: the [`GpuParams`] uniform, the sampling
//! table, the tangent window's pattern), and cheap updates of the parameters between frames.
//!
//! ```text
//! let material = NoiseMaterial::new(&context, &noise, &contrast)?;
//! let source = NoiseMaterial::wgsl(0) + MY_SHADER;         // the library at group 0
//! // pipeline layout: [material.layout(), ...]; pass: set_bind_group(0, material.bind_group())
//! material.set_tone(&tone, Normalization::Vertex);           // any frame: 16 bytes
//! ```

use wgpu::util::DeviceExt;

use super::context::{ErrorScopes, GpuContext};
use super::params::{
    GpuContrastParams, GpuParams, GpuToneParams, MaterialData, pattern_data, table_data,
};
use super::reflect::{ReflectedLayout, Visibility};
use super::shaders;
use crate::contrast::ContrastConfig;
use crate::error::{Error, Result};
use crate::noise::GaborNoise;
use crate::shading::{Normalization, ToneParams};

/// A noise and its contrast estimator on the GPU, bound for the caller's pipelines. All its
/// buffers belong to it; [`NoiseMaterial::binding`] makes further bind groups that share
/// the table and pattern with their own parameters (e.g. one per view or per tone).
pub struct NoiseMaterial {
    context: GpuContext,
    layout: ReflectedLayout,
    table: wgpu::Buffer,
    pattern: wgpu::Buffer,
    layers: wgpu::Buffer,
    pattern_samples: u32,
    main: MaterialBinding,
    params: GpuParams,
    /// The first layer's mean frequency and the contrast settings (whether the contrast
    /// passes accelerate, `GpuContrastParams::new`).
    frequency: f32,
    contrast: ContrastConfig,
    generation: u64,
}

/// One bind group of a [`NoiseMaterial`] with its own parameters uniform.
pub struct MaterialBinding {
    bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
}

impl MaterialBinding {
    /// The bind group (the `material.wgsl` layout).
    pub fn bind_group(&self) -> &wgpu::BindGroup {
        &self.bind_group
    }

    /// Rewrites the parameters (96 bytes through the queue; takes effect at the next
    /// submission).
    pub fn write(&self, queue: &wgpu::Queue, params: &GpuParams) {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(params));
    }
}

impl NoiseMaterial {
    /// Uploads `noise` with the estimator of `contrast` (its window pattern) and the default
    /// tone (vertex normalization). The bind group is visible to the compute and fragment
    /// stages, and to the vertex stage where the device allows storage buffers there.
    pub fn new(
        context: &GpuContext,
        noise: &GaborNoise,
        contrast: &ContrastConfig,
    ) -> Result<NoiseMaterial> {
        Self::layered(context, noise, 1.0, &[], contrast)
    }

    /// [`NoiseMaterial::new`] for a layered noise ([`crate::layers`]): the first layer
    /// `noise` with `weight`, then up to 3 more (noise, weight); their tables follow the
    /// first's, their parameters are `gabor_layers`.
    pub fn layered(
        context: &GpuContext,
        noise: &GaborNoise,
        weight: f32,
        layers: &[(&GaborNoise, f32)],
        contrast: &ContrastConfig,
    ) -> Result<NoiseMaterial> {
        if layers.len() > crate::layers::MAX_LAYERS - 1 {
            return Err(Error::param(format!(
                "{} layers, more than the {} a noise may have",
                layers.len() + 1,
                crate::layers::MAX_LAYERS
            )));
        }
        contrast.validate()?;
        let device = context.device();
        let scope = ErrorScopes::new(device);
        let mut visibility = wgpu::ShaderStages::COMPUTE | wgpu::ShaderStages::FRAGMENT;
        if context.capabilities().vertex_storage {
            visibility |= wgpu::ShaderStages::VERTEX;
        }
        let MaterialData {
            params,
            layers: layer_params,
            tables,
            pattern,
        } = MaterialData::new(noise, weight, layers, contrast);
        let (layout, table, pattern, layer_buffer) =
            scope.run("uploading the noise", || -> Result<_> {
                let layout = shaders::material_interface()?.layout(
                    device,
                    "gabornorm noise material",
                    0,
                    &[],
                    Visibility::All(visibility),
                );
                let table = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm noise table"),
                    contents: bytemuck::cast_slice(&tables),
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                });
                let layer_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("gabornorm layers"),
                    contents: bytemuck::bytes_of(&layer_params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                Ok((
                    layout,
                    table,
                    pattern_buffer(device, &pattern),
                    layer_buffer,
                ))
            })??;
        let main = make_binding(
            &scope,
            device,
            &layout,
            [&table, &pattern, &layer_buffer],
            &params,
        )?;
        Ok(NoiseMaterial {
            context: context.clone(),
            layout,
            table,
            pattern,
            layers: layer_buffer,
            pattern_samples: contrast.samples,
            main,
            params,
            frequency: noise.table().mean_frequency(),
            contrast: *contrast,
            generation: 0,
        })
    }

    /// The WGSL library a shader using the material starts with: the integer hashes, the
    /// noise (`gabor_2d`, `gabor_solid`, `gabor_surface`), the tangent window's estimator
    /// (`local_contrast`), the fragment logic (`gabornorm_unit_value`, `lut_coordinate`,
    /// `sample_lut`) and the material's bindings at `group`. Append the shader's own code.
    pub fn wgsl(group: u32) -> String {
        shaders::library(group)
    }

    /// The layout of the material's bind groups.
    pub fn layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout.layout
    }

    /// The material's own bind group.
    pub fn bind_group(&self) -> &wgpu::BindGroup {
        &self.main.bind_group
    }

    /// The parameters as last written.
    pub fn params(&self) -> &GpuParams {
        &self.params
    }

    /// Analytic global standard deviation of the surface noise.
    pub fn sigma(&self) -> f32 {
        self.params.tone.sigma
    }

    /// A counter that changes whenever the noise or the estimator changes (not the tone):
    /// a cached contrast computed at another generation is stale.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Sets the tone (target contrast, contrast floor, normalization on or off): 16 bytes
    /// through the queue, cheap enough for every frame; the contrast stays valid.
    pub fn set_tone(&mut self, tone: &ToneParams, normalization: Normalization) {
        self.params.tone = GpuToneParams::new(self.params.tone.sigma, tone, normalization);
        self.main.write(self.context.queue(), &self.params);
    }

    /// Replaces the noise (spectrum, frequency, orientation, seed, impulses): the parameters
    /// and the fixed-size sampling table are rewritten in place, no allocation. Of a layered
    /// material only the first layer is replaced; the others keep their noises.
    pub fn set_noise(&mut self, noise: &GaborNoise) {
        self.params.noise = GpuParams::new(noise).noise;
        self.frequency = noise.table().mean_frequency();
        self.params.contrast = GpuContrastParams::new(&self.contrast, self.frequency);
        self.params.tone.sigma = noise.variance_3d().sqrt();
        let queue = self.context.queue();
        queue.write_buffer(&self.table, 0, bytemuck::cast_slice(&table_data(noise)));
        self.main.write(queue, &self.params);
        self.generation += 1;
    }

    /// Replaces the estimator (squared or envelope, `L`, tangent samples `M`). A new `M`
    /// reallocates the pattern buffer and the bind group (bind groups from
    /// [`NoiseMaterial::binding`] then need making again); other changes are a uniform write.
    pub fn set_contrast(&mut self, contrast: &ContrastConfig) -> Result<()> {
        contrast.validate()?;
        self.params.contrast = GpuContrastParams::new(contrast, self.frequency);
        self.contrast = *contrast;
        if contrast.samples != self.pattern_samples {
            let device = self.context.device();
            let scope = ErrorScopes::new(device);
            self.pattern = scope.run("uploading the window pattern", || {
                pattern_buffer(device, &pattern_data(contrast.samples))
            })?;
            self.pattern_samples = contrast.samples;
            self.main = make_binding(
                &scope,
                device,
                &self.layout,
                [&self.table, &self.pattern, &self.layers],
                &self.params,
            )?;
        } else {
            self.main.write(self.context.queue(), &self.params);
        }
        self.generation += 1;
        Ok(())
    }

    /// A new bind group sharing the table and pattern, with its own uniform holding
    /// `params` (for example the material's parameters with another tone:
    /// `GpuParams { tone, ..*material.params() }`).
    pub fn binding(&self, params: &GpuParams) -> Result<MaterialBinding> {
        if params.contrast.samples != self.pattern_samples {
            return Err(Error::param(format!(
                "a binding for {} window samples, but the material's pattern has {}",
                params.contrast.samples, self.pattern_samples
            )));
        }
        let device = self.context.device();
        make_binding(
            &ErrorScopes::new(device),
            device,
            &self.layout,
            [&self.table, &self.pattern, &self.layers],
            params,
        )
    }
}

/// A window pattern (`contrast::window_pattern`) in a storage buffer.
fn pattern_buffer(device: &wgpu::Device, pattern: &[[f32; 2]]) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("gabornorm window pattern"),
        contents: bytemuck::cast_slice(pattern),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
    })
}

fn make_binding(
    scope: &ErrorScopes,
    device: &wgpu::Device,
    layout: &ReflectedLayout,
    [table, pattern, layers]: [&wgpu::Buffer; 3],
    params: &GpuParams,
) -> Result<MaterialBinding> {
    scope.run("creating the noise bind group", || {
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("gabornorm params"),
            contents: bytemuck::bytes_of(params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bind_group = layout.bind_buffers(
            device,
            &[
                ("gabor", &params),
                ("noise_table", table),
                ("window_pattern", pattern),
                ("gabor_layers", layers),
            ],
        );
        MaterialBinding { bind_group, params }
    })
}
