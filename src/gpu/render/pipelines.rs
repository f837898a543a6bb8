//! The offline renderer's shader modules and render pipelines (`render.wgsl` with the
//! varyings' interpolation of the target), built on first use and cached per key.

use super::*;

impl GpuRenderer {
    pub(super) fn module(&self, interpolation: Interpolation) -> Result<wgpu::ShaderModule> {
        let mut modules = self.modules.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(m) = modules.get(&interpolation) {
            return Ok(m.clone());
        }
        let source = shaders::render_shader(interpolation.attribute());
        let module = self.scope.run("compiling shaders/render.wgsl", || {
            self.context
                .device()
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("gabornorm render.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(source.into()),
                })
        })?;
        modules.insert(interpolation, module.clone());
        Ok(module)
    }

    /// The vertex entry point of `mode` and, for the vertex-stage surface window, the layout
    /// of its window group.
    pub(super) fn vertex_stage(
        &self,
        mode: GpuMode,
    ) -> Result<(
        &'static str,
        Option<(wgpu::BindGroupLayout, wgpu::BindGroup)>,
    )> {
        Ok(match mode {
            GpuMode::Raw => ("vs_raw", None),
            GpuMode::RealTimeCompute | GpuMode::Cached | GpuMode::Progressive => {
                ("vs_cached", None)
            }
            GpuMode::RealTime => match &self.window {
                None => ("vs_realtime", None),
                Some(_) => {
                    let pass = self.contrast_pass(ContrastSchedule::VertexStage)?;
                    let (layout, group) = pass
                        .vertex_stage_window()
                        .ok_or_else(|| Error::Gpu("no vertex-stage window".into()))?;
                    ("vs_realtime_surface", Some((layout.clone(), group.clone())))
                }
            },
        })
    }

    pub(super) fn pipeline(&self, key: PipelineKey) -> Result<wgpu::RenderPipeline> {
        if let Some(p) = self
            .pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return Ok(p.clone());
        }
        let module = self.module(key.interpolation)?;
        let (entry, window) = self.vertex_stage(key.mode)?;
        let contrast_attribute = [ContrastPass::vertex_attribute(3)];
        let mut buffers = vec![Some(GpuMesh::vertex_layout())];
        if key.mode.reads_contrast_buffer() {
            buffers.push(Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &contrast_attribute,
            }));
        }
        let label = format!("gabornorm {entry} {:?} x{}", key.target, key.samples);
        let device = self.context.device();
        let pipeline = self
            .scope
            .run(&format!("building the {label} pipeline"), || {
                let mut groups = vec![
                    Some(self.material.layout()),
                    Some(&self.frame_layout.layout),
                ];
                if let Some((layout, _)) = &window {
                    groups.push(Some(layout));
                }
                let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(&label),
                    bind_group_layouts: &groups,
                    immediate_size: 0,
                });
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some(entry),
                        compilation_options: Default::default(),
                        buffers: &buffers,
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        // The CPU ray caster sees both sides of every triangle.
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: wgpu::MultisampleState {
                        count: key.samples,
                        mask: !0,
                        alpha_to_coverage_enabled: false,
                    },
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some(key.target.entry()),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: key.format,
                            blend: None,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })?;
        self.pipelines
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(key, pipeline.clone());
        Ok(pipeline)
    }
}
