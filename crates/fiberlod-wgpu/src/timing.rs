//! Frame timing shared by the renderers: GPU timestamp queries around one
//! pass where the device has them, else the fenced wall-clock time from
//! submit to idle.

use crate::{Gpu, GpuError};

/// How a frame time was measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clock {
    GpuTimestamps,
    FencedWallClock,
}

impl Clock {
    pub fn of(gpu: &Gpu) -> Clock {
        if gpu.device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            Clock::GpuTimestamps
        } else {
            Clock::FencedWallClock
        }
    }
}

impl std::fmt::Display for Clock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Clock::GpuTimestamps => "GPU timestamp queries",
            Clock::FencedWallClock => "fenced wall-clock (submit to idle; the device has no timestamp queries)",
        })
    }
}

#[derive(Clone, Debug)]
pub struct FrameTimes {
    pub clock: Clock,
    pub median_ms: f64,
    pub samples_ms: Vec<f64>,
}

impl FrameTimes {
    pub fn new(clock: Clock, samples_ms: Vec<f64>) -> FrameTimes {
        let mut sorted = samples_ms.clone();
        sorted.sort_by(f64::total_cmp);
        let median_ms = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
        FrameTimes { clock, median_ms, samples_ms }
    }
}

/// `n` passes timed in turn, one frame of each per round, `frames` rounds
/// after one warm-up round, so that a device whose speed drifts (a software
/// one sharing its CPU) slows every pass alike. `encode(i, query_set)`
/// encodes pass `i` as [`time_once`] asks.
pub fn time_interleaved(
    gpu: &Gpu,
    n: usize,
    frames: usize,
    encode: impl Fn(usize, Option<&wgpu::QuerySet>) -> wgpu::CommandEncoder,
) -> Result<Vec<FrameTimes>, GpuError> {
    let clock = Clock::of(gpu);
    let mut ms = vec![Vec::with_capacity(frames); n];
    for round in 0..=frames {
        for (i, out) in ms.iter_mut().enumerate() {
            let t = time_once(gpu, clock, |qs| encode(i, qs))?;
            if round > 0 {
                out.push(t);
            }
        }
    }
    Ok(ms.into_iter().map(|samples| FrameTimes::new(clock, samples)).collect())
}

/// The timestamp writes [`time_once`] expects of a render pass: the
/// beginning at query 0, the end at query 1.
pub fn pass_writes(query_set: Option<&wgpu::QuerySet>) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
    query_set.map(|query_set| wgpu::RenderPassTimestampWrites {
        query_set,
        beginning_of_pass_write_index: Some(0),
        end_of_pass_write_index: Some(1),
    })
}

/// [`pass_writes`] for a frame of two passes, a draw and then a compute
/// pass: the beginning of the one at query 0, the end of the other at 1.
pub fn split_writes(
    query_set: Option<&wgpu::QuerySet>,
) -> (Option<wgpu::RenderPassTimestampWrites<'_>>, Option<wgpu::ComputePassTimestampWrites<'_>>) {
    let Some(query_set) = query_set else { return (None, None) };
    (
        Some(wgpu::RenderPassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: None,
        }),
        Some(wgpu::ComputePassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: None,
            end_of_pass_write_index: Some(1),
        }),
    )
}

/// One frame's time in milliseconds: `encode(query_set)` must write the
/// pass's timestamps at query indices 0 and 1 when given a query set.
pub fn time_once(
    gpu: &Gpu,
    clock: Clock,
    encode: impl Fn(Option<&wgpu::QuerySet>) -> wgpu::CommandEncoder,
) -> Result<f64, GpuError> {
    let fail = |e: &dyn std::fmt::Display| GpuError::Readback(e.to_string());
    if clock == Clock::FencedWallClock {
        let t0 = std::time::Instant::now();
        gpu.queue.submit([encode(None).finish()]);
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| fail(&e))?;
        return Ok(t0.elapsed().as_secs_f64() * 1e3);
    }
    let qs = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
        label: Some("frame"),
        ty: wgpu::QueryType::Timestamp,
        count: 2,
    });
    let buffer = |label, usage| {
        gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 16,
            usage,
            mapped_at_creation: false,
        })
    };
    let resolve = buffer("timestamps", wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC);
    let read = buffer("timestamps readback", wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST);
    let mut enc = encode(Some(&qs));
    enc.resolve_query_set(&qs, 0..2, &resolve, 0);
    enc.copy_buffer_to_buffer(&resolve, 0, &read, 0, 16);
    gpu.queue.submit([enc.finish()]);
    read.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| fail(&e))?;
    let data = read.slice(..).get_mapped_range().map_err(|e| fail(&e))?;
    let t: &[u64] = bytemuck::cast_slice(&data);
    Ok(t[1].saturating_sub(t[0]) as f64 * gpu.queue.get_timestamp_period() as f64 * 1e-6)
}
