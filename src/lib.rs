//! vbspc: velocity-based sparse photon clustering (Liu et al.) for single-photon lidar.
//!
//! Data flows one way: input ([`table`], [`crd`]) -> [`photons::Photons`] -> windows and votes
//! ([`vote`], on the CPU or the GPU) -> core points, seeds and tracks ([`extract`], [`fit`],
//! [`stats`]) -> labels and trajectories ([`output`]). [`sim`] and [`score`] make and judge
//! synthetic passes.

pub mod backend;
pub mod crd;
pub mod error;
pub mod extract;
pub mod fit;
pub mod gpu;
pub mod job;
pub mod output;
pub mod photons;
pub mod score;
pub mod sim;
pub mod stats;
pub mod table;
pub mod vote;
