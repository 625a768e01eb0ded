//! The GPU device (wgpu compute): `Gpu`, the adapter and device with the plumbing every kernel
//! shares (pipelines, chunked submissions, readback, timestamps). The vote kernel's host side is
//! `vote::gpu`, Hough's `baselines::hough::gpu`.
//!
//! Every GPU error (validation, out of memory, device loss, a dispatch that never finishes) comes
//! back as an `Err`, never a panic or a hang; `backend::select` turns it into a CPU fallback.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};

/// Mesa's software Vulkan (lavapipe) asks Wayland for a display, and without `XDG_RUNTIME_DIR`
/// (a headless machine) Wayland prints "error: XDG_RUNTIME_DIR is invalid or not set" twice,
/// though nothing is wrong. Any absolute directory quiets it: where none is set, the temporary
/// one (no Wayland socket lies there). Called first in a `main` (the CLI's, the benches'), before
/// any thread exists to read the environment.
pub fn quiet_headless_vulkan() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
}

/// A dispatch still running after this is taken as a hung device.
const DISPATCH_TIMEOUT: Duration = Duration::from_secs(600);

/// An opened adapter and device; cheap to clone (the kernels of one run share it).
#[derive(Clone)]
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub(crate) info: wgpu::AdapterInfo,
    /// Whether the adapter was asked for by name (`--adapter`, `WGPU_ADAPTER_NAME`).
    named: bool,
    /// The largest buffer one binding may hold (bytes).
    pub max_binding: u64,
    /// The workgroup memory one workgroup may hold (bytes).
    pub max_workgroup_memory: u32,
    /// Nanoseconds per timestamp tick, where the adapter has timestamp queries.
    tick_ns: Option<f64>,
    /// GPU-side time of all dispatches so far (ns), from the timestamps.
    device_ns: Arc<AtomicU64>,
    /// Why the device was lost, once it was.
    lost: Arc<Mutex<Option<String>>>,
}

/// One dispatch of a chain (`Gpu::submit_chain`): its pipeline, uniform, read-only inputs and
/// workgroups.
pub struct Dispatch<'a> {
    pub pipeline: &'a wgpu::ComputePipeline,
    pub params: &'a [u8],
    pub inputs: &'a [&'a [u8]],
    pub groups: [u32; 3],
}

/// What a chain of dispatches reads back (`Gpu::submit_chain`): the last one's results, this
/// many u32s, or the chain's shared buffer itself.
pub enum Readback {
    Results(usize),
    Shared,
}

/// One submitted dispatch, waiting to be read back.
pub struct Pending {
    readback: wgpu::Buffer,
    stamps: Option<wgpu::Buffer>,
    n_out: usize,
    index: wgpu::SubmissionIndex,
}

/// The backends wgpu may open: its first tier (Vulkan, Metal, DX12), or those `WGPU_BACKEND`
/// names. Its GL backend is left out unless named: on Mesa's software GL (llvmpipe, present
/// wherever Mesa's GL is and no Vulkan driver), a pass extracts over a hundred times slower
/// than on the CPU backend (with the same labels), so `--backend auto` takes the CPU there.
fn backends() -> wgpu::Backends {
    wgpu::Backends::PRIMARY.with_env()
}

/// The wgpu instance over `backends()`.
fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends();
    wgpu::Instance::new(desc)
}

/// Every adapter wgpu may open, for `vbspc devices`.
pub fn adapters() -> Vec<wgpu::AdapterInfo> {
    pollster::block_on(instance().enumerate_adapters(backends()))
        .iter()
        .map(|a| a.get_info())
        .collect()
}

impl Gpu {
    /// Opens the adapter whose name contains `name` (or WGPU_ADAPTER_NAME), else the default.
    pub fn new(name: Option<&str>) -> Result<Gpu> {
        let instance = instance();
        let wanted = name
            .map(str::to_string)
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        let named = wanted.is_some();
        let adapter = match wanted {
            Some(w) => {
                let all = pollster::block_on(instance.enumerate_adapters(backends()));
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
            .map_err(|e| {
                Error::new(format!(
                    "no GPU adapter ({e}): install a Vulkan driver (Debian: mesa-vulkan-drivers) or name a wgpu backend in WGPU_BACKEND"
                ))
            })?,
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("vbspc"),
            required_features: if timestamps {
                wgpu::Features::TIMESTAMP_QUERY
            } else {
                wgpu::Features::empty()
            },
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::new(format!("adapter '{}' refused a device: {e}", info.name)))?;
        let lost = Arc::new(Mutex::new(None));
        let sink = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            *sink.lock().unwrap_or_else(|e| e.into_inner()) =
                Some(format!("{reason:?}: {message}"));
        });
        // Errors outside a scope would otherwise panic; every call below runs inside one, so this
        // only keeps a stray one from taking the process down.
        device.on_uncaptured_error(Arc::new(|e| eprintln!("warning: GPU error: {e}")));
        let max_binding =
            (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        let tick_ns = timestamps.then(|| queue.get_timestamp_period() as f64);
        Ok(Gpu {
            device,
            queue,
            info,
            named,
            max_binding,
            max_workgroup_memory: limits.max_compute_workgroup_storage_size,
            tick_ns,
            device_ns: Arc::new(AtomicU64::new(0)),
            lost,
        })
    }

    pub fn adapter(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Whether wgpu took this adapter by default and it renders in software (Mesa's lavapipe,
    /// SwiftShader, WARP: wgpu's `DeviceType::Cpu`). It runs the votes on the CPU's own cores,
    /// slower than the CPU backend does.
    pub fn software_by_default(&self) -> bool {
        !self.named && self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Device-side time of every dispatch so far (s), where the adapter has timestamps.
    pub fn device_seconds(&self) -> Option<f64> {
        self.tick_ns
            .map(|_| self.device_ns.load(Ordering::Relaxed) as f64 * 1e-9)
    }

    /// The compute pipeline of `entry` in the WGSL `source`, its `override` constants set to
    /// `constants` (name, value).
    pub fn pipeline(
        &self,
        label: &str,
        source: &str,
        entry: &str,
        constants: &[(&str, f64)],
    ) -> Result<wgpu::ComputePipeline> {
        let scope = Scope::push(&self.device);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    ..Default::default()
                },
                cache: None,
            });
        scope.pop().map_err(|e| {
            Error::new(format!(
                "adapter '{}' rejected {label} ({entry}): {e}",
                self.info.name
            ))
        })?;
        Ok(pipeline)
    }

    /// Uploads the inputs and submits one dispatch of `groups` workgroups and its readback,
    /// without waiting. Bindings: 0 = `params` (uniform), 1.. = `inputs` (read-only storage),
    /// then the `n_out` u32 results (read-write storage, zeroed).
    pub fn submit(
        &self,
        pipeline: &wgpu::ComputePipeline,
        params: &[u8],
        inputs: &[&[u8]],
        n_out: usize,
        groups: [u32; 3],
    ) -> Result<Pending> {
        let one = Dispatch {
            pipeline,
            params,
            inputs,
            groups,
        };
        self.submit_chain(&[one], 0, Readback::Results(n_out))
    }

    /// Dispatches in order, in one submission and one round trip, without waiting. Each binds
    /// 0 = its `params` (uniform), 1.. = its `inputs` (read-only storage), then, where `shared`
    /// is not 0, the chain's buffer of `shared` u32s (read-write storage, zeroed), which stays
    /// on the device: one dispatch's results are the next one's input. For
    /// `Readback::Results(n)` the last also binds, after those, its `n` u32 results (read-write
    /// storage, zeroed), which alone are read back; `Readback::Shared` reads the shared buffer.
    pub fn submit_chain(
        &self,
        chain: &[Dispatch],
        shared: usize,
        back: Readback,
    ) -> Result<Pending> {
        let scope = Scope::push(&self.device);
        let init = |label: &str, bytes: &[u8], usage| {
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
                    usage,
                })
        };
        let buffer = |label: &str, size: u64, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let n_out = match back {
            Readback::Results(n) => n,
            Readback::Shared => shared,
        };
        let size = (n_out.max(4) * 4) as u64;
        let resident = (shared > 0).then(|| {
            buffer(
                "shared",
                (shared.max(4) * 4) as u64,
                U::STORAGE | U::COPY_SRC,
            )
        });
        let result = match back {
            Readback::Results(_) => Some(buffer("result", size, U::STORAGE | U::COPY_SRC)),
            Readback::Shared => None,
        };
        let readback = buffer("readback", size, U::MAP_READ | U::COPY_DST);
        let binds: Vec<wgpu::BindGroup> = (chain.iter().enumerate())
            .map(|(k, d)| {
                let mut bufs = vec![init("params", d.params, U::UNIFORM)];
                bufs.extend(d.inputs.iter().map(|b| init("input", b, U::STORAGE)));
                let own: Vec<&wgpu::Buffer> = (bufs.iter())
                    .chain(&resident)
                    .chain(result.iter().filter(|_| k + 1 == chain.len()))
                    .collect();
                let entries: Vec<wgpu::BindGroupEntry> = (own.iter().enumerate())
                    .map(|(i, b)| wgpu::BindGroupEntry {
                        binding: i as u32,
                        resource: b.as_entire_binding(),
                    })
                    .collect();
                self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: None,
                    layout: &d.pipeline.get_bind_group_layout(0),
                    entries: &entries,
                })
            })
            .collect();
        let stamps = self.tick_ns.map(|_| {
            let set = self.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("dispatch time"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            });
            let resolve = buffer("stamps", 16, U::QUERY_RESOLVE | U::COPY_SRC);
            let read = buffer("stamps readback", 16, U::MAP_READ | U::COPY_DST);
            (set, resolve, read)
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: stamps.as_ref().map(|(set, _, _)| {
                    wgpu::ComputePassTimestampWrites {
                        query_set: set,
                        beginning_of_pass_write_index: Some(0),
                        end_of_pass_write_index: Some(1),
                    }
                }),
            });
            for (d, bind) in chain.iter().zip(&binds) {
                pass.set_pipeline(d.pipeline);
                pass.set_bind_group(0, bind, &[]);
                pass.dispatch_workgroups(d.groups[0], d.groups[1], d.groups[2]);
            }
        }
        let source = result.as_ref().or(resident.as_ref());
        if let Some(source) = source {
            enc.copy_buffer_to_buffer(source, 0, &readback, 0, size);
        }
        if let Some((set, resolve, read)) = &stamps {
            enc.resolve_query_set(set, 0..2, resolve, 0);
            enc.copy_buffer_to_buffer(resolve, 0, read, 0, 16);
        }
        let index = self.queue.submit([enc.finish()]);
        scope
            .pop()
            .map_err(|e| Error::new(format!("the GPU rejected the dispatch: {e}")))?;
        Ok(Pending {
            readback,
            stamps: stamps.map(|(_, _, read)| read),
            n_out,
            index,
        })
    }

    /// Waits for a submitted dispatch and reads its results (and its GPU time) back.
    pub fn finish(&self, p: Pending) -> Result<Vec<u32>> {
        let (tx, rx) = std::sync::mpsc::channel();
        let bufs: Vec<&wgpu::Buffer> = std::iter::once(&p.readback).chain(&p.stamps).collect();
        for b in &bufs {
            let tx = tx.clone();
            b.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
        }
        drop(tx);
        let waited = self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(p.index),
            timeout: Some(DISPATCH_TIMEOUT),
        });
        if let Some(why) = self.lost.lock().unwrap_or_else(|e| e.into_inner()).clone() {
            return Err(Error::new(format!("the GPU device was lost ({why})")));
        }
        waited.map_err(|e| Error::new(format!("the GPU did not finish: {e}")))?;
        for r in rx.iter() {
            r.map_err(|e| Error::new(format!("the GPU readback failed: {e}")))?;
        }
        let read = |b: &wgpu::Buffer| -> Result<Vec<u32>> {
            let view = b
                .slice(..)
                .get_mapped_range()
                .map_err(|e| Error::new(format!("the GPU readback failed: {e}")))?;
            Ok(bytemuck::cast_slice::<u8, u32>(&view).to_vec())
        };
        let mut out = read(&p.readback)?;
        out.truncate(p.n_out);
        if let (Some(b), Some(tick)) = (&p.stamps, self.tick_ns) {
            let v = read(b)?;
            let (t0, t1) = (
                v[0] as u64 | (v[1] as u64) << 32,
                v[2] as u64 | (v[3] as u64) << 32,
            );
            let ns = (t1.saturating_sub(t0) as f64 * tick) as u64;
            self.device_ns.fetch_add(ns, Ordering::Relaxed);
        }
        Ok(out)
    }
}

/// Validation, out-of-memory and internal errors of the calls made while it is held.
struct Scope(Vec<wgpu::ErrorScopeGuard>);

impl Scope {
    fn push(device: &wgpu::Device) -> Scope {
        Scope(
            [
                wgpu::ErrorFilter::Validation,
                wgpu::ErrorFilter::OutOfMemory,
                wgpu::ErrorFilter::Internal,
            ]
            .map(|f| device.push_error_scope(f))
            .into(),
        )
    }

    /// The first error caught, innermost scope first (scopes pop in reverse order).
    fn pop(mut self) -> std::result::Result<(), wgpu::Error> {
        let mut first = None;
        while let Some(g) = self.0.pop() {
            if let Some(e) = pollster::block_on(g.pop()) {
                first.get_or_insert(e);
            }
        }
        first.map_or(Ok(()), Err)
    }
}

/// naga parses and validates a shader, with no GPU: every shader has a test calling this.
#[cfg(test)]
pub(crate) fn validate_wgsl(source: &str) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}", e.emit_to_string(source)));
}

#[cfg(test)]
mod tests {

    #[test]
    fn gl_adapters_are_opened_only_where_wgpu_backend_names_them() {
        let named = std::env::var("WGPU_BACKEND").is_ok_and(|b| b.contains("gl"));
        assert_eq!(super::backends().contains(wgpu::Backends::GL), named);
        assert!(named || super::backends().contains(wgpu::Backends::VULKAN));
    }
}
