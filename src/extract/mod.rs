//! VBSPC for one pass, end to end, one file a stage: an input cut into passes where it is
//! longer than one can be (`cut`) -> the time-ordered pass (`pass`) -> one
//! window's quantised photons and votes (`window`) -> seeds (`seeds`) -> grown and fitted
//! tracks (`grow`), judged against chance (`judge`), adopted (`adopt`), merged (`merge`),
//! settled (`settle`) -> the whole-pass search for faint tracks (`track_before_detect`) ->
//! tracks carried across gaps by their orbit (`bridge`) -> polished fits and labels (`polish`);
//! `search` drives them, and where a sparse pass is searched at two jitters `jitters` weighs
//! the results. `docs/algorithm.md` states every step and default.

mod adopt;
mod bridge;
mod cut;
mod grow;
mod jitters;
mod judge;
mod merge;
pub(crate) mod pass;
mod polish;
pub mod search;
mod seeds;
mod settle;
#[cfg(test)]
mod testing;
pub mod track;
pub mod track_before_detect;
mod window;
