//! The GPU backend of the `VoteKernel` (wgpu compute, `shaders/vote.wgsl`): the same integer
//! semantics as `CpuVote`, so both give bit-identical results.
//!
//! All anchors of a vote go through a few large dispatches, chunked so that every binding fits
//! the adapter's `max_storage_buffer_binding_size`; one readback per chunk, never per window.

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::vote::{VoteBackend, VoteInput, VoteOutput, VoteParams};

/// The shader source, also validated by naga in a test that needs no GPU.
pub const VOTE_WGSL: &str = include_str!("../shaders/vote.wgsl");

/// Workgroups per dispatch: each loops over anchors (grid stride), so the per-workgroup
/// set-up is paid a few thousand times, not once per anchor.
const WORKGROUPS: u32 = 4096;

pub struct GpuVote {
    device: wgpu::Device,
    queue: wgpu::Queue,
    vote: wgpu::ComputePipeline,
    histograms: wgpu::ComputePipeline,
    info: wgpu::AdapterInfo,
    max_binding: u64,
}

/// Every adapter wgpu can see, for `vbspc devices`.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

impl GpuVote {
    /// Opens the adapter whose name contains `name` (or WGPU_ADAPTER_NAME), else the default.
    pub fn new(name: Option<&str>) -> Result<GpuVote> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let wanted = name
            .map(str::to_string)
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        let adapter = match wanted {
            Some(w) => {
                let all = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
                let names: Vec<String> = all.iter().map(|a| a.get_info().name).collect();
                all.into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&w.to_lowercase()))
                    .ok_or_else(|| {
                        Error::new(format!(
                            "no GPU adapter named like '{w}'; adapters: {}",
                            if names.is_empty() {
                                "none".into()
                            } else {
                                names.join(", ")
                            }
                        ))
                    })?
            }
            None => pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            }))
            .map_err(|e| Error::new(format!("no GPU adapter: {e}")))?,
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        if limits.max_compute_workgroup_storage_size < 16 * 1024 + 512 {
            return Err(Error::new(format!(
                "adapter '{}' offers too little workgroup memory",
                info.name
            )));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("vbspc"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::new(format!("adapter '{}' refused a device: {e}", info.name)))?;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("vote.wgsl"),
            source: wgpu::ShaderSource::Wgsl(VOTE_WGSL.into()),
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let (vote, histograms) = (pipeline("vote"), pipeline("histograms"));
        let max_binding =
            (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        Ok(GpuVote {
            device,
            queue,
            vote,
            histograms,
            info,
            max_binding,
        })
    }

    pub fn adapter(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Runs `pipeline` over the anchors in chunks whose photons and results fit one binding;
    /// `per_anchor` is the number of u32 results per anchor.
    fn run(
        &self,
        pipeline: &wgpu::ComputePipeline,
        params: &VoteParams,
        input: &VoteInput,
        per_anchor: usize,
    ) -> Result<Vec<u32>> {
        let n = input.anchor.len();
        let mut out = Vec::with_capacity(n * per_anchor);
        let max_elems = (self.max_binding / 16).max(1024) as usize;
        let mut a0 = 0;
        while a0 < n {
            // Grow the chunk while the photons its anchors and partners span, and its results,
            // still fit one binding.
            let (mut lo, mut hi, mut a1) = (usize::MAX, 0, a0);
            while a1 < n {
                let (r, i) = (input.part[a1], input.anchor[a1] as usize);
                let (l, h) = (
                    lo.min(r[0] as usize).min(i),
                    hi.max(r[3] as usize).max(i + 1),
                );
                if h - l > max_elems || (a1 - a0 + 1) * per_anchor > max_elems {
                    break;
                }
                (lo, hi, a1) = (l, h, a1 + 1);
            }
            if a1 == a0 {
                return Err(Error::new("one anchor's partners exceed the GPU's largest binding; use --backend cpu or a shorter --window"));
            }
            let shift = |v: u32| v - lo as u32;
            let anchor: Vec<u32> = input.anchor[a0..a1].iter().map(|&v| shift(v)).collect();
            let part: Vec<[u32; 4]> = input.part[a0..a1].iter().map(|p| p.map(shift)).collect();
            let mut p = *params;
            p.n_anchors = (a1 - a0) as u32;
            out.extend(self.dispatch(
                pipeline,
                &p,
                &input.tq[lo..hi],
                &input.yq[lo..hi],
                &anchor,
                &part,
                (a1 - a0) * per_anchor,
            )?);
            a0 = a1;
        }
        Ok(out)
    }

    #[allow(clippy::too_many_arguments)]
    fn dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        params: &VoteParams,
        tq: &[i32],
        yq: &[i32],
        anchor: &[u32],
        part: &[[u32; 4]],
        n_out: usize,
    ) -> Result<Vec<u32>> {
        let storage = |label: &str, bytes: &[u8]| {
            // A binding may not be empty.
            let contents = if bytes.is_empty() {
                &[0u8; 16][..]
            } else {
                bytes
            };
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage: wgpu::BufferUsages::STORAGE,
                })
        };
        let uniform = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(params),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bufs = [
            storage("tq", bytemuck::cast_slice(tq)),
            storage("yq", bytemuck::cast_slice(yq)),
            storage("anchors", bytemuck::cast_slice(anchor)),
            storage("part", bytemuck::cast_slice(part)),
        ];
        let size = (n_out.max(4) * 4) as u64;
        let result = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("result"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: uniform.as_entire_binding(),
        }];
        entries.extend(bufs.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32 + 1,
            resource: b.as_entire_binding(),
        }));
        entries.push(wgpu::BindGroupEntry {
            binding: 5,
            resource: result.as_entire_binding(),
        });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(WORKGROUPS.min(params.n_anchors).max(1), 1, 1);
        }
        enc.copy_buffer_to_buffer(&result, 0, &readback, 0, size);
        let index = self.queue.submit([enc.finish()]);
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: None,
            })
            .map_err(|e| Error::new(format!("the GPU did not finish the votes: {e}")))?;
        rx.recv()
            .map_err(|_| Error::new("the GPU readback was dropped"))?
            .map_err(|e| Error::new(format!("the GPU readback failed: {e}")))?;
        let view = slice
            .get_mapped_range()
            .map_err(|e| Error::new(format!("the GPU readback failed: {e}")))?;
        Ok(bytemuck::cast_slice::<u8, u32>(&view)[..n_out].to_vec())
    }

    /// Both histograms of every anchor, `2 * n_bins` counts each: for holding the GPU's
    /// accumulation equal to `vote::anchor_histograms` in tests.
    pub fn histograms(&self, params: &VoteParams, input: &VoteInput) -> Result<Vec<u32>> {
        self.run(&self.histograms, params, input, 2 * params.n_bins as usize)
    }
}

impl VoteBackend for GpuVote {
    fn name(&self) -> String {
        format!("gpu ({})", self.info.name)
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
        let flat = self.run(&self.vote, params, input, 2)?;
        let (score, rank) = flat.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
        Ok(VoteOutput { score, rank })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_shader_parses_and_validates() {
        let module = naga::front::wgsl::parse_str(super::VOTE_WGSL)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(super::VOTE_WGSL)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(super::VOTE_WGSL)));
    }
}
