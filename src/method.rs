//! The methods `extract` can run on a pass: VBSPC, and the two baselines it is compared with.
//! All three share the pass preparation, the growth, the fit and the output formats.

use crate::baselines::hough::extract_hough;
use crate::baselines::hough::spec::HoughBackend;
use crate::baselines::oc::{extract_oc, Prediction};
use crate::checksum::fnv1a;
use crate::config::Config;
use crate::error::Result;
use crate::extract::search::{extract, Finish};
use crate::extract::track::Extraction;
use crate::photons::Photons;
use crate::vote::spec::VoteBackend;

pub enum Method<'a> {
    Vbspc(&'a dyn VoteBackend),
    /// O-C residuals against a prediction.
    Oc {
        prediction: &'a Prediction,
        finish: Finish,
    },
    /// The parametric Hough transform with an accumulator of at most `memory` bytes.
    Hough {
        memory: u64,
        backend: &'a dyn HoughBackend,
        finish: Finish,
    },
}

impl Method<'_> {
    pub fn run(&self, photons: &Photons, cfg: &Config) -> Result<Extraction> {
        match self {
            Method::Vbspc(b) => extract(photons, cfg, *b),
            Method::Oc { prediction, finish } => extract_oc(photons, prediction, cfg, *finish),
            Method::Hough {
                memory,
                backend,
                finish,
            } => extract_hough(photons, cfg, (*memory, *backend), *finish),
        }
    }

    /// What decides the results, whichever backend runs it: the method and its inputs (Hough's
    /// memory budget, O-C's prediction by a checksum of its values). Backends give identical
    /// results, so they are left out.
    pub fn settings(&self) -> String {
        match self {
            Method::Vbspc(_) => "vbspc".into(),
            Method::Oc { prediction, finish } => {
                let sum = fnv1a(format!("{prediction:?}").as_bytes());
                format!("oc, prediction {sum:016x}{}", refined(*finish))
            }
            Method::Hough { memory, finish, .. } => {
                format!("hough, memory {memory} B{}", refined(*finish))
            }
        }
    }

    /// What ran, for the user: the method and where.
    pub fn describe(&self) -> String {
        match self {
            Method::Vbspc(b) => format!("vbspc, backend {}", b.name()),
            Method::Oc { finish, .. } => format!("oc{}, cpu", refined(*finish)),
            Method::Hough {
                backend, finish, ..
            } => format!("hough{}, backend {}", refined(*finish), backend.name()),
        }
    }
}

/// How a baseline's finish reads in its name: nothing as published.
fn refined(finish: Finish) -> &'static str {
    match finish {
        Finish::Published => "",
        Finish::Refined => " + vbspc back end",
    }
}
