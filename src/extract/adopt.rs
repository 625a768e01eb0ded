//! Seeds of any source grown into tracks, judged against chance and taken into the found set.

use crate::config::Config;
use crate::extract::grow::grow;
use crate::extract::judge::{explained, judged, significant};
use crate::extract::merge::merge_fragments;
use crate::extract::pass::Pass;
use crate::extract::track::{claimed, Track};
use crate::extract::track_before_detect::curves::Rigid;
use crate::extract::track_before_detect::nulls::{rigid_seed, Nulls};

/// The tail every method shares: seeds (photon sets, time-order indices) grown into fitted
/// tracks, tested for significance (and, for the chain's seeds, against the rigid search's
/// `nulls`: `Nulls::stands_above`) and merged into `found`. Says whether a track was
/// added.
pub(crate) fn adopt(
    pass: &Pass,
    seeds: Vec<Vec<usize>>,
    w: f64,
    cfg: &Config,
    found: &mut Vec<(Vec<usize>, Track)>,
    mut nulls: Option<&mut Nulls>,
) -> bool {
    let mut claimed = claimed(pass, found);
    let mut added = false;
    for seed in seeds {
        if found.len() >= cfg.max_targets {
            break;
        }
        if seed.iter().filter(|&&i| claimed[i]).count() * 2 >= seed.len() {
            continue;
        }
        let Some((members, track)) = grow(pass, &seed, w, cfg, Some(&claimed)) else {
            continue;
        };
        // Judged without the end segments chance explains and the noise at its ends
        // (`judged`): a piecewise fit that jumped onto noise past the target's end would
        // otherwise count their trials against it. They stay until the pruning, after
        // refinement: a segment that chance explains can still lie near the target and lead
        // its regrowth there.
        let cut = judged(pass, &track.fit, &[], cfg);
        let shared = members.iter().filter(|&&i| claimed[i]).count();
        if shared * 2 >= members.len()
            || !significant(pass, cut.as_ref().unwrap_or(&track.fit), &[], cfg)
        {
            continue;
        }
        if let Some(nulls) = nulls.as_deref_mut() {
            if !nulls.stands_above(&track.fit) {
                continue;
            }
        }
        for &i in &members {
            claimed[i] = true;
        }
        found.push((members, track));
        added = true;
    }
    merge_fragments(pass, found, w, cfg);
    added
}

/// A search's seeds in turn: the chain's, and where the growth refuses it (or there is none),
/// the best refined rigid curve's, judged by the same search on scrambled pulses
/// (`track_before_detect::Nulls`): the chain's find, counted as a rigid curve, and the rigid
/// curve must each beat the nulls at `false_alarm`.
pub(crate) fn adopt_search(
    pass: &Pass,
    seed: Vec<usize>,
    rigid: Option<Rigid>,
    taken: &[bool],
    w: f64,
    cfg: &Config,
    found: &mut Vec<(Vec<usize>, Track)>,
) -> bool {
    let mut nulls = Nulls::new(pass, cfg, taken);
    if !seed.is_empty() && adopt(pass, vec![seed], w, cfg, found, Some(&mut nulls)) {
        return true;
    }
    let Some(rigid) = rigid else {
        return false;
    };
    let seed = rigid_seed(pass, cfg, &rigid, &mut nulls);
    !seed.is_empty() && adopt(pass, vec![seed], w, cfg, found, None)
}

/// A seed of the search (the chain's, or a rigid curve's), grown, against the track that shares
/// the most photons with it: it replaces that track where it explains more photons (a track
/// grown from a local seed can follow the target for part of the pass and bend onto noise past
/// it). A seed that shares no photon with any track is another target's, or noise's: adopted
/// as the chain's seed is, on significance and checked against the `nulls`, where there are
/// any (a rigid curve's seed may only replace). True where it was.
pub(crate) fn contest(
    pass: &Pass,
    found: &mut Vec<(Vec<usize>, Track)>,
    seed: Vec<usize>,
    w: f64,
    cfg: &Config,
    nulls: Option<&mut Nulls>,
) -> bool {
    let shared = |members: &[usize]| {
        seed.iter()
            .filter(|i| members.binary_search(i).is_ok())
            .count()
    };
    let Some((n, k)) = found
        .iter()
        .enumerate()
        .map(|(k, (m, _))| (shared(m), k))
        .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)))
    else {
        return false;
    };
    if n == 0 {
        return nulls.is_some() && adopt(pass, vec![seed], w, cfg, found, nulls);
    }
    if let Some(regrown) = grow(pass, &seed, w, cfg, None) {
        if explained(pass, &regrown.1.fit, cfg) > explained(pass, &found[k].1.fit, cfg) {
            found[k] = regrown;
        }
    }
    false
}
