//! Files in and out: photon tables (`table`), ILRS CRD full-rate files (`crd`), and the labels
//! and trajectories written (`output`).

pub mod crd;
pub mod normal_points;
pub mod output;
pub mod table;
