//! The surface window's bind group (`shaders/window.wgsl`; CPU twin `contrast/window.rs`):
//! the window's samples, offsets and neighbour lists uploaded once, bound with the
//! per-sample values a pass wrote. The surface passes gather through it, and so does the
//! real-time render's vertex stage (hence its visibility).

use super::storage_init;
use crate::contrast::surface::SurfaceWindow;
use crate::gpu::reflect::{ReflectedLayout, ShaderInterface, Visibility};
use crate::gpu::shaders::WINDOW_GROUP;

/// The uploaded surface window and its layout (group [`WINDOW_GROUP`]).
pub(crate) struct WindowGroup {
    layout: ReflectedLayout,
    samples: wgpu::Buffer,
    offsets: wgpu::Buffer,
    neighbours: wgpu::Buffer,
}

impl WindowGroup {
    /// Uploads `window`; its layout is read from `interface` (a shader that includes
    /// `window.wgsl`) and visible to `stages`.
    pub(crate) fn new(
        device: &wgpu::Device,
        interface: &ShaderInterface,
        window: &SurfaceWindow,
        stages: wgpu::ShaderStages,
    ) -> WindowGroup {
        let samples: Vec<[f32; 4]> = window.samples.iter().map(|s| (*s).into()).collect();
        WindowGroup {
            layout: interface.layout(
                device,
                "gabornorm surface window",
                WINDOW_GROUP,
                &[],
                Visibility::All(stages),
            ),
            samples: storage_init(
                device,
                "gabornorm window samples",
                bytemuck::cast_slice(&samples),
            ),
            offsets: storage_init(
                device,
                "gabornorm window offsets",
                bytemuck::cast_slice(&window.offsets),
            ),
            neighbours: storage_init(
                device,
                "gabornorm window neighbours",
                bytemuck::cast_slice(&window.neighbours),
            ),
        }
    }

    /// The layout of the window's bind groups.
    pub(crate) fn layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout.layout
    }

    /// The window over `values`, one per sample (energies, or energies / C^2).
    pub(crate) fn over(&self, device: &wgpu::Device, values: &wgpu::Buffer) -> wgpu::BindGroup {
        self.layout.bind_buffers(
            device,
            &[
                ("window_samples", &self.samples),
                ("window_offsets", &self.offsets),
                ("window_neighbours", &self.neighbours),
                ("window_values", values),
            ],
        )
    }
}
