//! The GPU accumulator (`shaders/hough.wgsl`), the twin of `cpu`.

use crate::baselines::hough::spec::{zeroed, HoughBackend, HoughParams};
use crate::error::{Error, Result};
use crate::gpu::Gpu;

/// The accumulator shader's source, also validated by naga in a test that needs no GPU.
pub const HOUGH_WGSL: &str = include_str!("../../../shaders/hough.wgsl");

/// The accumulator on the GPU, with atomics; photons in chunks of at most 65535 workgroups.
pub struct GpuHough {
    gpu: Gpu,
    pipeline: wgpu::ComputePipeline,
}

impl GpuHough {
    pub fn on(gpu: Gpu) -> Result<GpuHough> {
        Ok(GpuHough {
            pipeline: gpu.pipeline("hough.wgsl", HOUGH_WGSL, "accumulate")?,
            gpu,
        })
    }
}

impl HoughBackend for GpuHough {
    fn name(&self) -> String {
        format!("gpu ({})", self.gpu.adapter().name)
    }

    fn accumulate(&self, p: &HoughParams, u: &[i32], y: &[i32]) -> Result<Vec<u32>> {
        let bytes = p.cells() as u64 * 4;
        if bytes > self.gpu.max_binding {
            return Err(Error::new(format!(
                "a Hough accumulator of {} MiB exceeds the GPU's largest binding ({} MiB); lower --hough-memory",
                bytes >> 20,
                self.gpu.max_binding >> 20
            )));
        }
        const CHUNK: usize = 65535 * 64;
        let mut acc = zeroed(p)?;
        for (u, y) in u.chunks(CHUNK).zip(y.chunks(CHUNK)) {
            let mut q = *p;
            q.n_photons = u.len() as u32;
            let pending = self.gpu.submit(
                &self.pipeline,
                bytemuck::bytes_of(&q),
                &[bytemuck::cast_slice(u), bytemuck::cast_slice(y)],
                p.cells(),
                [(u.len() as u32).div_ceil(64), p.n_a, 1],
            )?;
            for (a, v) in acc.iter_mut().zip(self.gpu.finish(pending)?) {
                *a += v;
            }
        }
        Ok(acc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hough_shader_parses_and_validates() {
        crate::gpu::validate_wgsl(HOUGH_WGSL);
    }
}
