//! The methods `extract` can run on a pass: VBSPC, and the two baselines it is compared with.
//! All three share the pass preparation, the growth, the fit and the output formats.

use crate::baselines::hough::extract_hough;
use crate::baselines::hough::spec::HoughBackend;
use crate::baselines::oc::{extract_oc, Prediction};
use crate::checksum::fnv1a;
use crate::config::Config;
use crate::error::Result;
use crate::extract::search::extract;
use crate::extract::track::Extraction;
use crate::photons::Photons;
use crate::vote::spec::VoteBackend;

pub enum Method<'a> {
    Vbspc(&'a dyn VoteBackend),
    /// O-C residuals against a prediction.
    Oc(&'a Prediction),
    /// The parametric Hough transform with an accumulator of at most `memory` bytes.
    Hough {
        memory: u64,
        backend: &'a dyn HoughBackend,
    },
}

impl Method<'_> {
    pub fn run(&self, photons: &Photons, cfg: &Config) -> Result<Extraction> {
        match self {
            Method::Vbspc(b) => extract(photons, cfg, *b),
            Method::Oc(p) => extract_oc(photons, p, cfg),
            Method::Hough { memory, backend } => extract_hough(photons, cfg, *memory, *backend),
        }
    }

    /// What decides the results, whichever backend runs it: the method and its inputs (Hough's
    /// memory budget, O-C's prediction by a checksum of its values). Backends give identical
    /// results, so they are left out.
    pub fn settings(&self) -> String {
        match self {
            Method::Vbspc(_) => "vbspc".into(),
            Method::Oc(p) => {
                let sum = fnv1a(format!("{p:?}").as_bytes());
                format!("oc, prediction {sum:016x}")
            }
            Method::Hough { memory, .. } => format!("hough, memory {memory} B"),
        }
    }

    /// What ran, for the user: the method and where.
    pub fn describe(&self) -> String {
        match self {
            Method::Vbspc(b) => format!("vbspc, backend {}", b.name()),
            Method::Oc(_) => "oc, cpu".into(),
            Method::Hough { backend, .. } => format!("hough, backend {}", backend.name()),
        }
    }
}
