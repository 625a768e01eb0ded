//! vbspc: velocity-based sparse photon clustering (Liu et al.) for single-photon lidar.
//!
//! Data flows one way, a folder a stage: files in ([`io`]) -> [`photons::Photons`] -> the pass
//! in time order, its gate's motion and noise density -> windows and votes ([`vote`], on the CPU
//! or the GPU, [`gpu`]) -> seeds, tracks and the whole-pass search ([`extract`], judged with
//! [`stats`]) -> fits ([`fit`]) -> polished trajectories and labels -> files out ([`io`]) and
//! figures ([`plot`]). Every knob is in [`config`]. The baselines ([`baselines`]: O-C residuals
//! and the parametric Hough transform) share the pass and the back end of [`extract`]. [`jobs`]
//! runs whole files, nights, studies and benchmarks; [`sim`] and [`score`] make and judge
//! synthetic passes; [`backend`] and [`method`] choose what runs.

pub mod backend;
pub mod baselines;
pub mod checksum;
pub mod config;
pub mod error;
pub mod extract;
pub mod fit;
pub mod gpu;
pub mod io;
pub mod jobs;
pub mod method;
pub mod photons;
pub mod plot;
pub mod products;
pub mod score;
pub mod sim;
pub mod stats;
pub mod vote;
