//! The GPU accumulator (`shaders/hough.wgsl`) and its strongest cell (`shaders/hough_peak.wgsl`),
//! the twin of `cpu`: the photons' chunks accumulate into one buffer that stays on the device,
//! a reduction finds each workgroup's strongest cell, and only those few cells are read back.

use crate::baselines::hough::spec::{strongest, HoughBackend, HoughParams};
use crate::error::{Error, Result};
use crate::gpu::{Dispatch, Gpu, Readback};

/// The accumulator shader's source, also validated by naga in a test that needs no GPU.
pub const HOUGH_WGSL: &str = include_str!("../../../shaders/hough.wgsl");
/// The strongest-cell reduction's source, validated likewise.
pub const HOUGH_PEAK_WGSL: &str = include_str!("../../../shaders/hough_peak.wgsl");

/// Photons a dispatch of the accumulator takes: 65535 workgroups of 64.
const CHUNK: usize = 65535 * 64;
/// The reduction's workgroups (of 256 lanes), at most: their winners are what is read back.
const PEAK_GROUPS: usize = 256;

/// One accumulating dispatch's uniform and photons (`u`, `y` as bytes).
type Chunk<'a> = (HoughParams, [&'a [u8]; 2]);

/// The accumulator on the GPU, with atomics, and its strongest cell found there.
pub struct GpuHough {
    gpu: Gpu,
    accumulate: wgpu::ComputePipeline,
    peak: wgpu::ComputePipeline,
}

impl GpuHough {
    pub fn on(gpu: Gpu) -> Result<GpuHough> {
        Ok(GpuHough {
            accumulate: gpu.pipeline("hough.wgsl", HOUGH_WGSL, "accumulate", &[])?,
            peak: gpu.pipeline("hough_peak.wgsl", HOUGH_PEAK_WGSL, "peak", &[])?,
            gpu,
        })
    }
}

impl HoughBackend for GpuHough {
    fn name(&self) -> String {
        format!("gpu ({})", self.gpu.adapter().name)
    }

    fn peak(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<(usize, u32)> {
        let chunks = self.chunks(p, u, y)?;
        let groups = p.cells().div_ceil(256).clamp(1, PEAK_GROUPS);
        let reduce: [u32; 4] = [p.cells() as u32, 0, 0, 0];
        let mut chain = self.accumulation(p, &chunks);
        chain.push(Dispatch {
            pipeline: &self.peak,
            params: bytemuck::bytes_of(&reduce),
            inputs: &[],
            groups: [groups as u32, 1, 1],
        });
        let back = Readback::Results(2 * groups);
        let best = self
            .gpu
            .finish(self.gpu.submit_chain(&chain, p.cells(), back)?)?;
        // A workgroup that visited no cell wrote u32::MAX as its cell.
        let cells = (best.chunks(2))
            .filter(|w| w[1] != u32::MAX)
            .map(|w| (w[1] as usize, w[0]));
        strongest(cells).ok_or_else(|| Error::new("the GPU's Hough reduction found no cell"))
    }
}

impl GpuHough {
    /// The whole accumulator, read back: for holding it equal to `CpuHough::accumulate` in
    /// tests (a search reads back only the strongest cells, `peak`).
    pub fn accumulator(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<Vec<u32>> {
        let chunks = self.chunks(p, u, y)?;
        let chain = self.accumulation(p, &chunks);
        self.gpu
            .finish(self.gpu.submit_chain(&chain, p.cells(), Readback::Shared)?)
    }

    /// Each dispatch's uniform and photons, the accumulator's size checked against the
    /// adapter's largest binding.
    fn chunks<'a>(&self, p: &HoughParams, u: &'a [i32], y: &'a [i32]) -> Result<Vec<Chunk<'a>>> {
        let bytes = p.cells() as u64 * 4;
        if bytes > self.gpu.max_binding {
            return Err(Error::new(format!(
                "a Hough accumulator of {} MiB exceeds the GPU's largest binding ({} MiB); lower --hough-memory",
                bytes >> 20,
                self.gpu.max_binding >> 20
            )));
        }
        Ok((u.chunks(CHUNK).zip(y.chunks(CHUNK)))
            .map(|(u, y)| {
                let q = HoughParams {
                    n_photons: u.len() as u32,
                    ..*p
                };
                (q, [bytemuck::cast_slice(u), bytemuck::cast_slice(y)])
            })
            .collect())
    }

    /// The accumulating dispatches of `chunks`, into the chain's shared buffer.
    fn accumulation<'a>(&'a self, p: &HoughParams, chunks: &'a [Chunk<'a>]) -> Vec<Dispatch<'a>> {
        (chunks.iter())
            .map(|(q, inputs)| Dispatch {
                pipeline: &self.accumulate,
                params: bytemuck::bytes_of(q),
                inputs,
                groups: [q.n_photons.div_ceil(64), p.n_a, 1],
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hough_shaders_parse_and_validate() {
        crate::gpu::validate_wgsl(HOUGH_WGSL);
        crate::gpu::validate_wgsl(HOUGH_PEAK_WGSL);
    }
}
