//! The search over one pass: windows doubling from the first, the track-before-detect search
//! after them, then settling, polish and labels.

use std::time::Instant;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::adopt::{adopt, adopt_search, contest};
use crate::extract::bridge::bridge;
use crate::extract::cut;
use crate::extract::jitters::{likelihood, WIDER};
use crate::extract::pass::Pass;
use crate::extract::polish::{labels, polish};
use crate::extract::seeds::seeds;
use crate::extract::settle::settle;
use crate::extract::track::{claimed, Extraction, Track};
use crate::extract::track_before_detect::curves::contenders;
use crate::extract::track_before_detect::grid::MAX_CELLS;
use crate::extract::track_before_detect::nulls::Nulls;
use crate::extract::track_before_detect::search::{dense, search, too_large, Search};
use crate::extract::track_before_detect::triples::triple_seeds;
use crate::extract::window::{vote, Window};
use crate::fit::{fit_bic, Model, Piecewise};
use crate::photons::Photons;
use crate::vote::spec::VoteBackend;

/// Every method's last step: the polished trajectories, then the labels from their photons
/// (timed as `polish+labels`).
fn conclude(
    pass: &Pass,
    mut found: Vec<(Vec<usize>, Track)>,
    n: usize,
    cfg: &Config,
    timings: &mut Vec<(&'static str, f64)>,
) -> (Vec<u32>, Vec<Track>) {
    if pass.orbital {
        let clock = Instant::now();
        bridge(pass, &mut found, cfg);
        timings.push(("bridge", clock.elapsed().as_secs_f64()));
    }
    let clock = Instant::now();
    polish(pass, &mut found, cfg);
    let labels = labels(pass, &found, n);
    timings.push(("polish+labels", clock.elapsed().as_secs_f64()));
    (labels, found.into_iter().map(|(_, t)| t).collect())
}

/// The pass, or `None` when it has too few photons for any track (everything is noise). A
/// non-finite value is an error whatever the size.
fn prepare(photons: &Photons, cfg: &Config) -> Result<Option<Pass>> {
    // Every method's entry: a configuration from any path is checked before any work.
    cfg.validate()?;
    for i in 0..photons.len() {
        if !photons.t[i].is_finite() || !photons.range[i].is_finite() {
            return Err(Error::new(format!(
                "photon {} has a non-finite epoch or range",
                i + 1
            )));
        }
    }
    if photons.len() < 2 * (cfg.max_degree + 2) {
        return Ok(None);
    }
    Pass::new(photons).map(Some)
}

/// How a baseline's candidates become targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Finish {
    /// As the paper describes the baseline: a candidate's photons are the target's signal,
    /// fitted by least squares (one range polynomial, degree by BIC up to `max_degree`).
    Published,
    /// Through VBSPC's own growth, significance test, polish and labels, so that the methods
    /// differ only in how they find their candidates.
    Refined,
}

/// Another method's seeds (`oc`, `hough`), finished as `finish` says. `seeder` gets the pass
/// and the growth window (the first VBSPC window) and returns seeds strongest first.
pub(crate) fn extract_seeded(
    photons: &Photons,
    cfg: &Config,
    finish: Finish,
    seeder: impl FnOnce(&Pass, f64) -> Result<Vec<Vec<usize>>>,
) -> Result<Extraction> {
    let clock = Instant::now();
    let Some(pass) = prepare(photons, cfg)? else {
        return Ok(Extraction {
            labels: vec![0; photons.len()],
            ..Default::default()
        });
    };
    let w = pass.first_window(cfg);
    let mut timings = vec![("prepare", clock.elapsed().as_secs_f64())];
    let clock = Instant::now();
    let seeds = seeder(&pass, w)?;
    timings.push(("seeds", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    if finish == Finish::Published {
        let (labels, tracks) = as_published(&pass, seeds, photons.len(), cfg);
        timings.push(("fit", clock.elapsed().as_secs_f64()));
        return Ok(Extraction {
            labels,
            tracks,
            timings,
            ..Default::default()
        });
    }
    let mut found = Vec::new();
    adopt(&pass, seeds, w, cfg, &mut found, None);
    timings.push(("cluster+fit", clock.elapsed().as_secs_f64()));
    let (labels, tracks) = conclude(&pass, found, photons.len(), cfg, &mut timings);
    Ok(Extraction {
        labels,
        tracks,
        timings,
        ..Default::default()
    })
}

/// Each seed's photons (those no earlier seed took) as a target, fitted by least squares: a
/// baseline as published, with no test of its own beyond the one that made the seed.
fn as_published(
    pass: &Pass,
    seeds: Vec<Vec<usize>>,
    n: usize,
    cfg: &Config,
) -> (Vec<u32>, Vec<Track>) {
    let mut labels = vec![0u32; n];
    let mut tracks = Vec::new();
    for mut seed in seeds {
        if tracks.len() == cfg.max_targets {
            break;
        }
        seed.retain(|&i| labels[pass.idx[i] as usize] == 0);
        seed.sort_unstable();
        let t: Vec<f64> = seed.iter().map(|&i| pass.t[i]).collect();
        let r: Vec<f64> = seed.iter().map(|&i| pass.r[i]).collect();
        let Some(fit) = fit_bic(&t, &r, None, Model::upto(cfg.max_degree)) else {
            continue;
        };
        let k = tracks.len() as u32 + 1;
        for &i in &seed {
            labels[pass.idx[i] as usize] = k;
        }
        let (a, b) = (t[0], t[t.len() - 1]);
        let sigma = (fit.rss / fit.n as f64).sqrt();
        // The band its photons span about the fit.
        let band = (t.iter().zip(&r))
            .map(|(&ti, &x)| (x - fit.poly.eval(ti)).abs())
            .fold(0.0, f64::max);
        tracks.push(Track {
            fit: Piecewise::single(a, b, fit),
            photons: seed.len(),
            sigma,
            rate: seed.len() as f64 / pass.pulses_in(a, b),
            band,
        });
    }
    (labels, tracks)
}

/// VBSPC over all photons of one pass. Where the photon triples search it (a wide gate over
/// minutes) and the configured jitter finds no track in every block, at two jitters
/// (`jitters`), the more likely result kept.
pub fn extract(photons: &Photons, cfg: &Config, backend: &dyn VoteBackend) -> Result<Extraction> {
    let clock = Instant::now();
    let Some(pass) = prepare(photons, cfg)? else {
        return Ok(Extraction {
            labels: vec![0; photons.len()],
            ..Default::default()
        });
    };
    let longest = pass.first_window(cfg) * cut::MAX_WINDOWS;
    if pass.duration() > longest {
        return by_parts(photons, &pass, longest, cfg, backend);
    }
    let timings = vec![("prepare", clock.elapsed().as_secs_f64())];
    // A fixed window (a study of accuracy against T) asks for that window's search alone.
    if cfg.window.is_some() || !too_large(&pass, cfg) {
        return searched(pass, photons.len(), cfg, backend, timings);
    }
    let half = Config {
        false_alarm: cfg.false_alarm / 2.0,
        ..cfg.clone()
    };
    let wide = Config {
        jitter: WIDER * cfg.jitter,
        ..half.clone()
    };
    let at = searched(pass.clone(), photons.len(), &half, backend, timings)?;
    // A track with evidence in every block (a dense pass's) is the pass's whole story at the
    // station's jitter, as it is for the track-before-detect search.
    let members = |k: usize| -> Vec<usize> {
        (0..pass.len())
            .filter(|&i| at.labels[pass.idx[i] as usize] == k as u32 + 1)
            .collect()
    };
    if (0..at.tracks.len()).any(|k| dense(&pass, cfg, &members(k))) {
        return Ok(at);
    }
    let wider = searched(pass.clone(), photons.len(), &wide, backend, Vec::new())?;
    // The configured jitter is the station's word: the wider one must be as much more likely
    // as a detection must be than chance.
    let evidence = likelihood(&pass, &wider) - likelihood(&pass, &at);
    let note = || {
        format!(
            "the tracks are a search's at {WIDER} times the jitter ({:.4} m), which the photons make more likely than the configured jitter's",
            wide.jitter
        )
    };
    Ok(either(
        at,
        wider,
        (evidence > -cfg.false_alarm.ln()).then(note),
    ))
}

/// One of two searches of a pass, with both searches' work: the second where `note` says why.
fn either(first: Extraction, second: Extraction, note: Option<String>) -> Extraction {
    let pairs = first.pairs + second.pairs;
    let timings = (first.timings.iter())
        .chain(&second.timings)
        .copied()
        .collect();
    let mut out = match note {
        Some(note) => {
            let mut out = second;
            out.notes.insert(0, note);
            out
        }
        None => first,
    };
    (out.pairs, out.timings) = (pairs, timings);
    out
}

/// The search of one pass. Where it finds nothing and the pass is mostly one track's photons,
/// it searches again along that track (`Pass::along_track`): a sparse track can curve faster
/// than a window's votes follow in the gate track's residual (about closest approach that
/// residual can curve by hundreds of metres).
fn searched(
    mut pass: Pass,
    n: usize,
    cfg: &Config,
    backend: &dyn VoteBackend,
    timings: Vec<(&'static str, f64)>,
) -> Result<Extraction> {
    let first = search_pass(&mut pass, n, cfg, backend, timings)?;
    if !first.tracks.is_empty() {
        return Ok(first);
    }
    let clock = Instant::now();
    let Some(mut along) = pass.along_track() else {
        return Ok(first);
    };
    let timings = vec![("along the track", clock.elapsed().as_secs_f64())];
    let again = search_pass(&mut along, n, cfg, backend, timings)?;
    let note =
        "nothing was found on the gate track's residual; searched again along the pass's own track";
    let found = !again.tracks.is_empty();
    Ok(either(first, again, found.then(|| note.into())))
}

/// An input longer than a pass can be, searched part by part (`cut`): each part's
/// targets numbered on from the last part's.
fn by_parts(
    photons: &Photons,
    pass: &Pass,
    longest: f64,
    cfg: &Config,
    backend: &dyn VoteBackend,
) -> Result<Extraction> {
    let parts = cut::parts(&pass.t, longest);
    let mut out = Extraction {
        labels: vec![0; photons.len()],
        ..Default::default()
    };
    out.notes.push(format!(
        "an input of {:.0} s is longer than one pass can be at a {:.3} s first window ({longest:.0} s); searched as {} passes cut at its longest gaps",
        pass.duration(),
        pass.first_window(cfg),
        parts.len()
    ));
    for part in parts {
        let idx: Vec<usize> = pass.idx[part].iter().map(|&i| i as usize).collect();
        let sub = Photons {
            t: idx.iter().map(|&i| photons.t[i]).collect(),
            range: idx.iter().map(|&i| photons.range[i]).collect(),
        };
        let ex = extract(&sub, cfg, backend)?;
        let first = out.tracks.len() as u32;
        for (k, &l) in ex.labels.iter().enumerate() {
            if l != 0 {
                out.labels[idx[k]] = l + first;
            }
        }
        out.tracks.extend(ex.tracks);
        out.window = out.window.or(ex.window);
        out.timings.extend(ex.timings);
        out.notes.extend(ex.notes);
        out.pairs += ex.pairs;
    }
    Ok(out)
}

/// One VBSPC search of a prepared pass of `n` input photons.
fn search_pass(
    pass: &mut Pass,
    n: usize,
    cfg: &Config,
    backend: &dyn VoteBackend,
    mut timings: Vec<(&'static str, f64)>,
) -> Result<Extraction> {
    let duration = pass.duration();
    let mut w = pass.first_window(cfg);
    let mut found: Vec<(Vec<usize>, Track)> = Vec::new();
    let mut window = None;
    let mut notes = Vec::new();
    let mut pairs = 0;
    let mut idle = 0;
    let mut win = Window::new(pass, w, cfg)?;
    loop {
        let clock = Instant::now();
        let on_device = backend.device_seconds();
        let (votes, threshold) = vote(pass, win, cfg, backend)?;
        timings.push(("vote", clock.elapsed().as_secs_f64()));
        // The range quantum is half the jitter unless the pass's detrended range spans more
        // than 2^20 of those: then the votes lose resolution, and the user should know.
        if votes.q_r > 0.51 * cfg.jitter
            && !notes
                .iter()
                .any(|n: &String| n.starts_with("the votes' range quantum"))
        {
            notes.push(format!(
                "the votes' range quantum is {:.4} m, coarser than half the jitter ({:.4} m): the pass's detrended range spans {:.0} m; split the pass or narrow the gate for full resolution",
                votes.q_r,
                0.5 * cfg.jitter,
                pass.y_hi - pass.y_lo
            ));
        }
        pairs += votes.pairs;
        if let (Some(a), Some(b)) = (on_device, backend.device_seconds()) {
            timings.push(("vote on the GPU", b - a));
        }
        let clock = Instant::now();
        let before: usize = found.iter().map(|(m, _)| m.len()).sum();
        let added = adopt(
            pass,
            seeds(pass, &votes, threshold, w, cfg),
            w,
            cfg,
            &mut found,
            None,
        );
        timings.push(("cluster+fit", clock.elapsed().as_secs_f64()));
        if added {
            window = Some(w);
        }
        // Algorithm 1, step 3: double T while nothing (new) is found, up to the whole pass.
        // Once a target is found, two doublings in a row that neither add a track nor grow
        // one end the search: a track found in part at one T often needs a longer T for the
        // seeds of its other parts, which then merge with it.
        // Only a track that grew beyond its windows (spans 2 T) counts as found here: a chance
        // alignment inside one window must not end the search for a sparse target.
        let after: usize = found.iter().map(|(m, _)| m.len()).sum();
        idle = if added || after > before { 0 } else { idle + 1 };
        let grown = found.iter().any(|(_, tr)| {
            let (a, b) = tr.fit.span();
            b - a >= 2.0 * w
        });
        let stalled = grown && idle >= 2;
        if stalled || found.len() >= cfg.max_targets || cfg.window.is_some() || w >= duration {
            break;
        }
        let next = (2.0 * w).min(duration);
        win = Window::new(pass, next, cfg)?;
        let pairs = win.pairs() as f64;
        if pairs > cfg.max_pairs {
            notes.push(format!(
                "stopped doubling the search window at T = {w:.3} s: T = {next:.3} s would vote {pairs:.1e} photon pairs (budget {:.1e}, --max-pairs)",
                cfg.max_pairs
            ));
            break;
        }
        w = next;
    }
    // A target too faint for any window's votes can still stand out summed along its track,
    // and a track the windows found can have bent onto noise past part of it: the chain's seed
    // is adopted where nothing was found, and contests the track it overlaps where something
    // was (or is adopted beside them where it overlaps none). The chain follows the strongest
    // target, so after one that brought a target of its own the search runs again without
    // the found targets' photons, for the next. A found track whose photons lie in every
    // block (or surely would) had evidence everywhere, and the chain would only follow it.
    // A fixed window (`--window`, a study of accuracy against T) asks for that window's
    // votes alone.
    let dense = found.iter().any(|(m, _)| dense(pass, cfg, m));
    // The search's rigid curves, where the windows found tracks for them to contest.
    let mut rigid = None;
    let mut chain = Vec::new();
    // Whether the last chain brought a target of its own: then the next strongest may be
    // another's, and the search goes on without the found targets' photons.
    let mut more = false;
    if cfg.window.is_none() && !dense {
        let clock = Instant::now();
        let none = vec![false; pass.len()];
        match search(pass, cfg, &none) {
            Search::Seed(seed, curve) => (chain, rigid) = (seed, curve),
            // The photons' own triples search in the grid's place, for a first target or the
            // rest of one the windows found in part; where nothing was found the user should
            // know which search ran.
            Search::TooLarge { cells, votes } => {
                let nothing = found.is_empty();
                let taken = claimed(pass, &found);
                // A triple's seed is as local as a first window's, whatever window the
                // doubling reached: its growth starts from what the seed itself shows.
                let first = pass.first_window(cfg);
                if adopt(
                    pass,
                    triple_seeds(pass, cfg, &taken),
                    first,
                    cfg,
                    &mut found,
                    None,
                ) {
                    window = Some(w);
                }
                if nothing {
                    notes.push(format!(
                        "searched photon triples in place of the track-before-detect grid, which would hold {cells:.1e} cells (at most {:.1e}) and cost {votes:.1e} votes (budget {:.1e}, --max-pairs)",
                        MAX_CELLS as f64,
                        cfg.max_pairs
                    ));
                }
            }
        }
        if found.is_empty() {
            // Adopted or refused, it has nothing left to contest.
            let seed = std::mem::take(&mut chain);
            if adopt_search(pass, seed, rigid.take(), &none, w, cfg, &mut found) {
                window = Some(w);
                more = true;
            }
        }
        timings.push(("track-before-detect", clock.elapsed().as_secs_f64()));
    }
    if let Some(w) = window {
        let clock = Instant::now();
        let free = claimed(pass, &found).iter().filter(|&&c| !c).count();
        pass.rho = pass.noise_density(free);
        if !chain.is_empty() {
            let none = vec![false; pass.len()];
            let mut nulls = Nulls::new(pass, cfg, &none);
            let seed = std::mem::take(&mut chain);
            more = contest(pass, &mut found, seed, w, cfg, Some(&mut nulls));
        }
        if let Some(rigid) = &rigid {
            for seed in contenders(pass, cfg, rigid, cfg.max_targets) {
                contest(pass, &mut found, seed, w, cfg, None);
            }
        }
        settle(pass, &mut found, w, cfg);
        timings.push(("contest+settle", clock.elapsed().as_secs_f64()));
        // A round goes on only where it changed what the next search sees (the photons the
        // tracks claim): a track that the settling drops again would otherwise be found
        // again, round after round, each round a whole search for nothing new. At most
        // `max_targets`.
        for _ in 0..cfg.max_targets {
            if !more || found.len() >= cfg.max_targets {
                break;
            }
            let clock = Instant::now();
            let taken = claimed(pass, &found);
            more = match search(pass, cfg, &taken) {
                Search::Seed(seed, rigid) => {
                    adopt_search(pass, seed, rigid, &taken, w, cfg, &mut found)
                }
                Search::TooLarge { .. } => false,
            };
            if more {
                settle(pass, &mut found, w, cfg);
                more = claimed(pass, &found) != taken;
            }
            timings.push(("track-before-detect", clock.elapsed().as_secs_f64()));
        }
    }
    let (labels, tracks) = conclude(pass, found, n, cfg, &mut timings);
    Ok(Extraction {
        labels,
        tracks,
        window,
        timings,
        notes,
        pairs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::Scenario;
    use crate::sim::simulate;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_window_stops_doubling_where_its_exact_pair_count_passes_the_budget() {
        // Noise alone doubles the window until the budget stops it: a budget of exactly the
        // second window's pairs lets that window vote, one pair less stops before it.
        let sim = simulate(&Scenario::preset("noise").unwrap());
        let cfg = Config::default();
        let pass = prepare(&sim.photons, &cfg).unwrap().unwrap();
        let first = pass.first_window(&cfg);
        let second = Window::new(&pass, 2.0 * first, &cfg).unwrap().pairs() as f64;
        let stop = |max_pairs: f64| {
            let cfg = Config {
                max_pairs,
                ..cfg.clone()
            };
            let out = extract(&sim.photons, &cfg, &crate::vote::cpu::CpuVote).unwrap();
            out.notes
                .into_iter()
                .find(|n| n.starts_with("stopped doubling"))
        };
        let at = |w: f64| format!("stopped doubling the search window at T = {w:.3} s:");
        assert!(stop(second - 1.0).unwrap().starts_with(&at(first)));
        assert!(stop(second).unwrap().starts_with(&at(2.0 * first)));
    }

    #[test]
    fn a_sparse_pass_about_closest_approach_is_found_along_its_track() {
        // MLRS Beacon-C's first 36 s of a 2007 pass (a record file in data/), as a pass of its
        // own: 37 records about closest approach (1 600 km, 30 m/s^2 of curvature) on a tenth of
        // the 10 Hz pulses, one the station flagged as noise. The gate track's residual still
        // curves by 300 m and no window's votes follow it.
        let csv = include_str!("../../data/beaconc_20070511_pass2_first_36s.csv");
        let mut photons = Photons::default();
        let mut flags = Vec::new();
        for line in csv.lines().skip(1) {
            let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            photons.push(f[0], f[1]);
            flags.push(f[2] as u32);
        }
        let found = extract(&photons, &Config::default(), &crate::vote::cpu::CpuVote).unwrap();
        assert_eq!(found.tracks.len(), 1, "{:?}", found.notes);
        let signal = |&f: &u32| if f == 2 { 1 } else { 0 };
        assert_eq!(found.labels, flags.iter().map(signal).collect::<Vec<u32>>());
    }

    #[test]
    fn a_sparse_pass_of_signal_alone_is_found_whole() {
        // Forty records of a LEO pass over two minutes at 10 Hz, all signal (a station that
        // kept only its returns), as in a YARL Jason-2 pass: a block of 1/32 of the pass holds
        // one or two, so fewer than 8 blocks are kept and the gate would be the range itself,
        // 600 km of it. Each record on one of the pulses, picked by a fixed-seed draw.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(40);
        let mut pulses: Vec<u32> = (0..40).map(|_| rng.gen_range(0..1200)).collect();
        pulses.sort_unstable();
        pulses.dedup();
        let mut photons = Photons::default();
        for &k in &pulses {
            let t = 5250.0 + 0.1 * f64::from(k);
            let x = 7000.0 * (t - 5200.0);
            photons.push(
                t,
                (2.5e6f64.powi(2) + x * x).sqrt() + rng.gen_range(-0.01..0.01),
            );
        }
        let cfg = Config::default();
        let found = extract(&photons, &cfg, &crate::vote::cpu::CpuVote).unwrap();
        assert_eq!(found.tracks.len(), 1);
        assert!(found.labels.iter().all(|&l| l == 1), "{:?}", found.labels);
    }
}
