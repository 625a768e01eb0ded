//! vbspc: velocity-based sparse photon clustering (Liu et al.) for single-photon lidar.
//!
//! Data flows one way: input ([`table`], [`crd`]) -> [`photons::Photons`] -> windows and votes
//! ([`vote`], on the CPU or the GPU) -> core points, seeds and tracks ([`extract`], [`fit`],
//! [`stats`]; [`track_before_detect`] sums the evidence along whole tracks) -> labels and
//! trajectories ([`output`]) -> figures ([`plot`]). Long tables go through [`blocks`]. [`sim`] and [`score`] make and judge
//! synthetic passes. The baselines [`oc`] (O-C residuals) and [`hough`] (parametric Hough, on
//! the CPU or the GPU) share the pass preparation and the growth and fit of [`extract`].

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
pub mod photons;
pub mod plot;
pub mod score;
pub mod shared;
pub mod sim;
pub mod stats;
pub mod study;
pub mod table;
pub mod track_before_detect;
pub mod vote;
