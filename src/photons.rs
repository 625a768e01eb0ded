//! The photon data model: a struct of arrays in input order.
//!
//! 16 bytes per photon (two f64). Everything derived later (time order, pulse index, labels) lives
//! in its own flat array, so a stage reads what it needs and nothing flows backwards.

/// Photon detections, one entry per detection, in input order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Photons {
    /// Pulse emission epoch (s). Photons of one pulse share it.
    pub t: Vec<f64>,
    /// One-way range (m), absolute.
    pub range: Vec<f64>,
}

impl Photons {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    pub fn push(&mut self, t: f64, range: f64) {
        self.t.push(t);
        self.range.push(range);
    }
}
