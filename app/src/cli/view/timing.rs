//! Frame timing for the viewer's numbers: GPU timestamps around each pass where the
//! adapter has timestamp queries (`TIMESTAMP_QUERY` for the render passes, and
//! `TIMESTAMP_QUERY_INSIDE_ENCODERS` for the contrast work, which the library records into
//! the encoder), read back a frame or two later without waiting; otherwise the CPU-side
//! time from submission to the GPU's completion of the whole frame. And the frame rate:
//! the mean of the last frame intervals ([`FrameTiming`]).

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The timed parts of a frame, in query order.
pub const PARTS: [&str; 3] = ["contrast", "mesh", "UI"];

/// Timestamp queries for the three parts of a frame.
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    period_ns: f32,
    /// The contrast part can be timed (timestamps inside encoders).
    pub inside_encoders: bool,
    /// Whether the readback buffer is mapped or being mapped (no new copy into it then).
    busy: Arc<AtomicBool>,
    ready: Arc<AtomicBool>,
    /// The last measured milliseconds per part (`None`: not measured).
    pub last: [Option<f32>; 3],
}

const QUERIES: u32 = 2 * PARTS.len() as u32;

impl GpuTimer {
    /// A timer where the device has timestamp queries.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Option<GpuTimer> {
        let features = device.features();
        if !features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let queries = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("gabornorm view timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: QUERIES,
        });
        let size = 8 * QUERIES as u64;
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gabornorm timestamps"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gabornorm timestamps readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Some(GpuTimer {
            queries,
            resolve,
            readback,
            period_ns: queue.get_timestamp_period(),
            inside_encoders: features.contains(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS),
            busy: Arc::new(AtomicBool::new(false)),
            ready: Arc::new(AtomicBool::new(false)),
            last: [None; 3],
        })
    }

    /// The timestamp writes of render pass `part` (1: mesh, 2: UI).
    pub fn pass_writes(&self, part: u32) -> wgpu::RenderPassTimestampWrites<'_> {
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * part),
            end_of_pass_write_index: Some(2 * part + 1),
        }
    }

    /// A timestamp inside the encoder (the contrast part: index 0 before, 1 after).
    pub fn write(&self, encoder: &mut wgpu::CommandEncoder, index: u32) {
        if self.inside_encoders {
            encoder.write_timestamp(&self.queries, index);
        }
    }

    /// Resolves this frame's queries into the readback buffer (unless it is still busy).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if self.busy.load(Ordering::Acquire) {
            return;
        }
        encoder.resolve_query_set(&self.queries, 0..QUERIES, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, 8 * QUERIES as u64);
    }

    /// After the submission: maps the readback buffer (once free), and reads a finished
    /// mapping into [`GpuTimer::last`]. `timed[i]`: whether part `i` was recorded.
    pub fn after_submit(&mut self, timed: [bool; 3]) {
        if self.ready.swap(false, Ordering::AcqRel) {
            if let Ok(view) = self.readback.get_mapped_range(..) {
                let stamps: Vec<u64> = bytemuck::pod_collect_to_vec(&view);
                drop(view);
                for (i, part) in self.last.iter_mut().enumerate() {
                    let (a, b) = (stamps[2 * i], stamps[2 * i + 1]);
                    *part = (timed[i] && b > a).then(|| (b - a) as f32 * self.period_ns * 1e-6);
                }
            }
            self.readback.unmap();
            self.busy.store(false, Ordering::Release);
            return;
        }
        if !self.busy.swap(true, Ordering::AcqRel) {
            let ready = self.ready.clone();
            let busy = self.busy.clone();
            self.readback
                .map_async(wgpu::MapMode::Read, .., move |result| match result {
                    Ok(()) => ready.store(true, Ordering::Release),
                    Err(_) => busy.store(false, Ordering::Release),
                });
        }
    }
}

/// The frame rate and the GPU timer, for the controls' numbers.
pub(super) struct FrameTiming {
    pub(super) timer: Option<GpuTimer>,
    last_frame: Instant,
    recent_ms: VecDeque<f32>,
    pub(super) fps: f32,
}

impl FrameTiming {
    /// The timer where the device has timestamp queries; the first interval starts now.
    pub(super) fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> FrameTiming {
        FrameTiming {
            timer: GpuTimer::new(device, queue),
            last_frame: Instant::now(),
            recent_ms: Default::default(),
            fps: 0.0,
        }
    }

    /// A frame ended now.
    pub(super) fn frame_done(&mut self) {
        let now = Instant::now();
        let ms = (now - self.last_frame).as_secs_f32() * 1e3;
        self.last_frame = now;
        // The mean of the last ten frame intervals (forgotten when a new mesh is shown).
        if self.recent_ms.len() == 10 {
            self.recent_ms.pop_front();
        }
        self.recent_ms.push_back(ms);
        self.fps = 1e3 * self.recent_ms.len() as f32 / self.recent_ms.iter().sum::<f32>().max(1e-3);
    }

    /// Forgets the recent frame intervals (a new mesh is shown).
    pub(super) fn forget_recent(&mut self) {
        self.recent_ms.clear();
    }
}
