//! The pair votes, one stage in four files side by side: `spec` (the parameters, the input and
//! the semantics every backend must give), `reference` (the semantics as a plain loop), `cpu`
//! (the fast CPU path) and `gpu` (its wgpu twin, `shaders/vote.wgsl`). Tests hold the three
//! equal bit for bit. `tail` keeps the largest scores alone under a rising floor, which the null
//! model needs (`VoteBackend::largest`).

pub mod chunks;
pub mod cpu;
pub mod gpu;
pub mod reference;
pub mod spec;
mod tail;
