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
use crate::vote::tail::sampled;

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
/// its bins. A sparse anchor costs its touched bins (each adds its votes into the tile's sums,
/// takes them out after and has its three neighbours scored at every offset, several loads a
/// bin), a dense one its bins (each built from the histogram, scored and zeroed); on lavapipe
/// the two cost the same near half as many partners as bins (the Table 1 scene's vote stage at
/// 1, 2, 4 and 8: 2 and 1 the fastest and alike, `docs/performance.md`).
const SPARSE: u32 = 2;

/// Invocations a workgroup on a GPU: two NVIDIA warps, one AMD wavefront.
pub const GPU_LANES: u32 = 64;

/// Invocations a workgroup on an adapter that renders in software (lavapipe): one vector of the
/// processor's widest (AVX2's eight 32-bit lanes). Such an adapter runs a workgroup's vectors
/// one after another on one thread, switching between them at every barrier, and an anchor
/// passes several barriers: more vectors a workgroup only adds switches.
pub const SOFTWARE_LANES: u32 = 8;

/// The shader's `override` constants for a pipeline of `cap` bins a side and `lanes`
/// invocations a workgroup: the counts of both sides; the sparse path's touched bins, at most
/// one a partner, so fewer than `cap / SPARSE`; a tile of triangle sums, two rows of up to
/// `TILE` bins and `MAX_CURV` on either side.
fn constants(cap: u32, lanes: u32) -> [(&'static str, f64); 5] {
    let tile = cap.min(TILE);
    [
        ("HIST", (2 * cap) as f64),
        ("TOUCHED", (cap / SPARSE) as f64),
        ("TILE", tile as f64),
        ("TILE_ROW", (tile + 2 * MAX_CURV) as f64),
        ("WG", lanes as f64),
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

    /// The kernel on `gpu`, as wide a workgroup as suits the adapter.
    pub fn on(gpu: Gpu) -> Result<GpuVote> {
        let lanes = if gpu.info.device_type == wgpu::DeviceType::Cpu {
            SOFTWARE_LANES
        } else {
            GPU_LANES
        };
        GpuVote::with_lanes(gpu, lanes)
    }

    /// The kernel on `gpu` with `lanes` invocations a workgroup (any width gives the same
    /// votes, which the tests hold on both).
    pub fn with_lanes(gpu: Gpu, lanes: u32) -> Result<GpuVote> {
        let need = workgroup_bytes(MAX_BINS);
        if gpu.max_workgroup_memory < need {
            return Err(Error::new(format!(
                "adapter '{}' offers {} bytes of workgroup memory, and the vote kernel needs {need}; use --backend cpu",
                gpu.info.name, gpu.max_workgroup_memory
            )));
        }
        let pipelines = (CAPACITIES.iter())
            .map(|&cap| {
                let constants = constants(cap, lanes);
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

    /// Runs `pipeline` over the anchors `which` (positions in `chunked.input.anchor`, in
    /// ascending order) in dispatches whose photons and results fit one binding; `per_anchor`
    /// is the number of u32 results per anchor.
    fn run(
        &self,
        pipeline: &wgpu::ComputePipeline,
        params: &VoteParams,
        chunked: &Chunked,
        which: &[u32],
        per_anchor: usize,
    ) -> Result<Vec<u32>> {
        let input = chunked.input;
        let n = which.len();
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
                let w = which[a1] as usize;
                let (r, i) = (input.part[w], input.anchor[w] as usize);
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
            let chosen = which[a0..a1].iter().map(|&w| w as usize);
            let anchor: Vec<u32> = chosen.clone().map(|w| shift(input.anchor[w])).collect();
            let part: Vec<[u32; 4]> = chosen.map(|w| input.part[w].map(shift)).collect();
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
        let all: Vec<u32> = (0..input.anchor.len() as u32).collect();
        self.run(
            pipeline,
            params,
            &Chunked::new(input),
            &all,
            2 * params.n_bins as usize,
        )
    }

    /// The (score, rank) pairs of the anchors `which`, flat.
    fn scores(&self, params: &VoteParams, chunked: &Chunked, which: &[u32]) -> Result<Vec<u32>> {
        self.run(&self.sized(params.n_bins).0, params, chunked, which, 2)
    }
}

impl VoteBackend for GpuVote {
    fn name(&self) -> String {
        format!("gpu ({})", self.gpu.info.name)
    }

    fn vote(&self, params: &VoteParams, input: &VoteInput) -> Result<VoteOutput> {
        let all: Vec<u32> = (0..input.anchor.len() as u32).collect();
        let flat = self.scores(params, &Chunked::new(input), &all)?;
        let (score, rank) = flat.chunks_exact(2).map(|c| (c[0], c[1])).unzip();
        Ok(VoteOutput { score, rank })
    }

    /// The CPU's tail, from a sample's floor (`tail::sampled`): a dispatch cannot raise its
    /// floor as it goes, as the CPU's threads do.
    fn largest(&self, params: &VoteParams, input: &VoteInput, k: usize) -> Result<Vec<u32>> {
        let chunked = Chunked::new(input);
        sampled(input.anchor.len(), params.floor, k, |which, floor| {
            let p = VoteParams { floor, ..*params };
            let flat = self.scores(&p, &chunked, which)?;
            Ok(flat.chunks_exact(2).map(|c| c[0]).collect())
        })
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
        // 24 724 bytes at MAX_BINS, under lavapipe's 32 KiB (and every desktop GPU's).
        assert_eq!(workgroup_bytes(MAX_BINS), 24_724);
        assert!(CAPACITIES.iter().all(|&c| workgroup_bytes(c) <= 32 * 1024));
    }
}
