//! vbspc: velocity-based sparse photon clustering (Liu et al.) for single-photon lidar.
//!
//! Data flows one way: input ([`table`], [`crd`]) -> [`photons::Photons`] -> the pass in time
//! order, its gate's motion and noise density (`pass`) -> windows and votes ([`vote`], on the
//! CPU or the GPU) -> core points, seeds and tracks ([`extract`], [`fit`], [`stats`];
//! [`track_before_detect`] sums the evidence along whole tracks) -> polished trajectories and
//! labels (`polish`) -> output files ([`output`]) -> figures ([`plot`]). Long tables go through
//! [`blocks`]. [`sim`] and [`score`] make and judge synthetic passes. The baselines [`oc`] (O-C
//! residuals) and [`hough`] (parametric Hough, on the CPU or the GPU) share the pass, the growth
//! and fit of [`extract`] and the polish.

pub mod backend;
pub mod batch;
pub mod bench;
pub mod blocks;
pub mod compare;
pub mod crd;
pub mod error;
pub mod extract;
pub mod fit;
pub mod gpu;
pub mod hough;
pub mod job;
pub mod method;
pub mod oc;
pub mod output;
mod pass;
pub mod photons;
pub mod plot;
mod polish;
pub mod score;
pub mod shared;
pub mod sim;
pub mod stats;
pub mod study;
pub mod table;
pub mod track_before_detect;
pub mod vote;
