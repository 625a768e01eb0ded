//! `GpuVote`, the GPU backend of the votes (`shaders/vote.wgsl`), with the same integer
//! semantics as `CpuVote`, so both give bit-identical results.
//!
//! All anchors of a vote go through a few large dispatches, each as large as every binding
//! allows (the adapter's `max_storage_buffer_binding_size`); one readback per dispatch, never
//! per window. Two dispatches are in flight at once, so the next one's upload overlaps this
//! one's compute.

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::vote::chunks::{bands, Chunked, CHUNK};
use crate::vote::spec::{VoteBackend, VoteInput, VoteOutput, VoteParams, MAX_BINS, MAX_CURV};

/// A dispatch's uniform: the parameters and the photons it holds.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Dispatched {
    vote: VoteParams,
    n_photons: u32,
    _pad: [u32; 3],
}

/// The vote shader's source, also validated by naga in a test that needs no GPU.
pub const VOTE_WGSL: &str = include_str!("../../shaders/vote.wgsl");

/// Workgroups per vote dispatch: each loops over anchors (grid stride), so the per-workgroup
/// set-up is paid a few thousand times, not once per anchor.
const WORKGROUPS: u32 = 4096;

/// The velocity bins (per side) each pipeline's workgroup histogram holds: a vote takes the
/// smallest that holds its `n_bins`, so a small histogram claims a fraction of the workgroup
/// memory that a `MAX_BINS` one would (`workgroup_bytes`), and more workgroups fit a compute
/// unit.
const CAPACITIES: [u32; 3] = [256, 1024, MAX_BINS];

/// Bins of a tile of triangle sums (the shader's `tile`): at `MAX_BINS`, four tiles.
const TILE: u32 = 512;

/// An anchor takes the shader's sparse path where `SPARSE` times its partners are fewer than
/// its bins: its scan, three candidates a touched bin at each offset, then visits under 3/8 of
/// the dense scan's candidates (one a bin).
const SPARSE: u32 = 8;

/// The shader's `override` constants for a pipeline of `cap` bins a side: the counts of both
/// sides; the sparse path's touched bins, at most one a partner, so fewer than
/// `cap / SPARSE`; a tile of triangle sums, two rows of up to `TILE` bins and `MAX_CURV` on
/// either side.
fn constants(cap: u32) -> [(&'static str, f64); 4] {
    let tile = cap.min(TILE);
    [
        ("HIST", (2 * cap) as f64),
        ("TOUCHED", (cap / SPARSE) as f64),
        ("TILE", tile as f64),
        ("TILE_ROW", (tile + 2 * MAX_CURV) as f64),
    ]
}

/// The workgroup memory of a pipeline of `cap` bins a side (bytes): its arrays, and five
/// counters (touched, each side's largest sum, the best score and rank).
fn workgroup_bytes(cap: u32) -> u32 {
    let tile = cap.min(TILE);
    4 * (2 * cap + cap / SPARSE + 2 * (tile + 2 * MAX_CURV) + 5)
}

/// The `VoteKernel` on a `Gpu`.
pub struct GpuVote {
    gpu: Gpu,
    /// Per capacity of `CAPACITIES`: the `vote` and `histograms` entry points.
    pipelines: Vec<(wgpu::ComputePipeline, wgpu::ComputePipeline)>,
}

impl GpuVote {
    /// Opens the adapter whose name contains `name` (or WGPU_ADAPTER_NAME), else the default.
    pub fn new(name: Option<&str>) -> Result<GpuVote> {
        GpuVote::on(Gpu::new(name)?)
    }

    pub fn on(gpu: Gpu) -> Result<GpuVote> {
        let need = workgroup_bytes(MAX_BINS);
        if gpu.max_workgroup_memory < need {
            return Err(Error::new(format!(
                "adapter '{}' offers {} bytes of workgroup memory, and the vote kernel needs {need}; use --backend cpu",
                gpu.info.name, gpu.max_workgroup_memory
            )));
        }
        let pipelines = (CAPACITIES.iter())
            .map(|&cap| {
                let constants = constants(cap);
                Ok((
                    gpu.pipeline("vote.wgsl", VOTE_WGSL, "vote", &constants)?,
                    gpu.pipeline("vote.wgsl", VOTE_WGSL, "histograms", &constants)?,
                ))
            })
            .collect::<Result<_>>()?;
        Ok(GpuVote { pipelines, gpu })
    }

    /// The pipelines of the smallest capacity that holds `n_bins`.
    fn sized(&self, n_bins: u32) -> &(wgpu::ComputePipeline, wgpu::ComputePipeline) {
        let k = CAPACITIES.iter().position(|&c| n_bins <= c);
        &self.pipelines[k.unwrap_or(CAPACITIES.len() - 1)]
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Runs `pipeline` over the anchors in dispatches whose photons and results fit one
    /// binding; `per_anchor` is the number of u32 results per anchor.
    fn run(
        &self,
        pipeline: &wgpu::ComputePipeline,
        params: &VoteParams,
        input: &VoteInput,
        per_anchor: usize,
    ) -> Result<Vec<u32>> {
        let n = input.anchor.len();
        let chunked = Chunked::new(input);
        let bands = bands(params);
        let mut out = Vec::with_capacity(n * per_anchor);
        let mut pending = VecDeque::new();
        // A dispatch's photons start and end on whole chunks (`CHUNK`), which may add a chunk
        // at each end to the span its anchors and partners need.
        let max_elems = (self.gpu.max_binding as usize / 16).max(1024 + 2 * CHUNK) - 2 * CHUNK;
        let mut a0 = 0;
        while a0 < n {
            // Grow the dispatch while the photons its anchors and partners span, and its
            // results, still fit one binding.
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
            let (lo, hi) = (
                lo / CHUNK * CHUNK,
                (hi.div_ceil(CHUNK) * CHUNK).min(input.tq.len()),
            );
            let shift = |v: u32| v - lo as u32;
            let anchor: Vec<u32> = input.anchor[a0..a1].iter().map(|&v| shift(v)).collect();
            let part: Vec<[u32; 4]> = input.part[a0..a1].iter().map(|p| p.map(shift)).collect();
            // Empty where no anchor votes by bands (`Chunked`): the shader reads none then.
            let local: Vec<[i32; 4]> = (lo..hi.min(chunked.index.len()))
                .map(|j| {
                    [
                        chunked.y[j],
                        chunked.t[j],
                        shift(chunked.index[j]) as i32,
                        0,
                    ]
                })
                .collect();
            let bounds: Vec<[i32; 2]> = (lo / CHUNK..hi.div_ceil(CHUNK).min(chunked.t_lo.len()))
                .map(|b| [chunked.t_lo[b], chunked.t_hi[b]])
                .collect();
            let mut p = *params;
            p.n_anchors = (a1 - a0) as u32;
            let dispatched = Dispatched {
                vote: p,
                n_photons: (hi - lo) as u32,
                _pad: [0; 3],
            };
            if pending.len() == 2 {
                out.extend(self.gpu.finish(pending.pop_front().expect("two pending"))?);
            }
            pending.push_back(self.gpu.submit(
                pipeline,
                bytemuck::bytes_of(&dispatched),
                &[
                    bytemuck::cast_slice(&input.tq[lo..hi]),
                    bytemuck::cast_slice(&input.yq[lo..hi]),
                    bytemuck::cast_slice(&anchor),
                    bytemuck::cast_slice(&part),
                    bytemuck::cast_slice(&local),
                    bytemuck::cast_slice(&bounds),
                    bytemuck::cast_slice(&bands),
                ],
                (a1 - a0) * per_anchor,
                [WORKGROUPS.min(p.n_anchors).max(1), 1, 1],
            )?);
            a0 = a1;
        }
        while let Some(p) = pending.pop_front() {
            out.extend(self.gpu.finish(p)?);
        }
        Ok(out)
    }

    /// Both histograms of every anchor, `2 * n_bins` counts each: for holding the GPU's
    /// accumulation equal to `vote::anchor_histograms` in tests.
    pub fn histograms(&self, params: &VoteParams, input: &VoteInput) -> Result<Vec<u32>> {
        let pipeline = &self.sized(params.n_bins).1;
        self.run(pipeline, params, input, 2 * params.n_bins as usize)
    }
}

impl VoteBackend for GpuVote {
    fn name(&self) -> String {
        format!("gpu ({})", self.gpu.info.name)
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
        let flat = self.run(&self.sized(params.n_bins).0, params, input, 2)?;
        let (score, rank) = flat.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
        Ok(VoteOutput { score, rank })
    }

    fn device_seconds(&self) -> Option<f64> {
        self.gpu.device_seconds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vote_shader_parses_and_validates() {
        crate::gpu::validate_wgsl(VOTE_WGSL);
    }

    #[test]
    fn the_shader_takes_the_chunks_and_the_sparse_rule_of_the_host() {
        use crate::vote::chunks::LONG;
        // Its constants are the ones the host lays the chunks out by and sizes `touched` by.
        for (name, value) in [
            ("CHUNK", CHUNK),
            ("LONG", LONG),
            ("SPARSE", SPARSE as usize),
        ] {
            let line = format!("const {name}: u32 = {value}u;");
            assert!(VOTE_WGSL.contains(&line), "vote.wgsl lacks `{line}`");
        }
    }

    #[test]
    fn the_largest_pipeline_fits_the_workgroup_memory_of_lavapipe() {
        // 21 652 bytes at MAX_BINS, under lavapipe's 32 KiB (and every desktop GPU's).
        assert_eq!(workgroup_bytes(MAX_BINS), 21_652);
        assert!(CAPACITIES.iter().all(|&c| workgroup_bytes(c) <= 32 * 1024));
    }
}
