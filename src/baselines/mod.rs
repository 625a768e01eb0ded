//! The baselines VBSPC is compared with, as the paper compares them: O-C residuals against a
//! prediction (`oc`) and the full parametric Hough transform (`hough`).

pub mod hough;
pub mod oc;
