//! What extraction produces: a found track and the whole pass's result.

use crate::extract::pass::Pass;
use crate::fit::Piecewise;

/// A found target: its trajectory and what the mixture fit says of it.
#[derive(Clone, Debug)]
pub struct Track {
    pub fit: Piecewise,
    pub photons: usize,
    /// Fitted spread of the signal about the trajectory (m).
    pub sigma: f64,
    /// Signal photons per pulse.
    pub rate: f64,
    /// Half-width of the band labelled signal (m).
    pub band: f64,
}

/// What `extract` found in one pass.
#[derive(Clone, Debug, Default)]
pub struct Extraction {
    /// Per input photon, in input order: 0 = noise, k = the k-th track.
    pub labels: Vec<u32>,
    pub tracks: Vec<Track>,
    /// The search window T that found the tracks (s), if any did.
    pub window: Option<f64>,
    /// Stage name and seconds.
    pub timings: Vec<(&'static str, f64)>,
    /// What the user should know about how the search ended.
    pub notes: Vec<String>,
    /// Photon pairs voted over all windows tried (null copies included): the work done.
    pub pairs: u64,
}

/// Which photons (time order) the found tracks hold.
pub(crate) fn claimed(pass: &Pass, found: &[(Vec<usize>, Track)]) -> Vec<bool> {
    let mut claimed = vec![false; pass.len()];
    for &i in found.iter().flat_map(|(m, _)| m) {
        claimed[i] = true;
    }
    claimed
}
