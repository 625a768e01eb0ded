use rand::{Rng, SeedableRng};

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::track_before_detect::curves::*;
use crate::extract::track_before_detect::grid::*;
use crate::extract::track_before_detect::nulls::*;
use crate::extract::track_before_detect::search::*;
use crate::fit::{fit_poly, Piecewise};
use crate::sim::scenario::Scenario;
use crate::sim::{simulate, Simulation};
use crate::vote::cpu::avx2;

/// The crate's -30 dB preset (100 noise photons a pulse, 5 mm jitter) at `seed`.
fn faint(seed: u64) -> Simulation {
    simulate(&Scenario {
        seed,
        ..Scenario::preset("m30db").unwrap()
    })
}

fn seed(sim: &Simulation) -> Vec<usize> {
    seed_of(&sim.photons, &Config::default()).unwrap().unwrap()
}

#[test]
fn the_chain_follows_a_30_db_target() {
    // Seed 3's best-scoring chain leaves the target over the pass's last 3 s; the second
    // turn's follows it to the end.
    for sim_seed in [3, 4] {
        let sim = faint(sim_seed);
        let seed = seed(&sim);
        let total = sim.truth.iter().filter(|&&s| s != 0).count();
        let held = seed.iter().filter(|&&i| sim.truth[i] != 0).count();
        // At least 85 % of the signal photons, the seed at least a third signal (the band of
        // 2 J holds 0.13 noise photons a pulse).
        assert!(
            held * 20 >= total * 17,
            "seed {sim_seed}: {held} of {total} signal photons"
        );
        assert!(
            held * 3 >= seed.len(),
            "seed {sim_seed}: {held} signal in a seed of {}",
            seed.len()
        );
    }
}

#[test]
fn photons_taken_neither_vote_nor_join_the_seed() {
    // With the target's photons taken out the chain has only noise to follow: had they
    // still voted, its curve would lie on the target's again, with the same noise photons
    // beside it.
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let seed = |taken: &[bool]| match search(&pass, &cfg, taken) {
        Search::Seed(seed, _) => seed,
        Search::TooLarge { .. } => panic!("grid too large"),
    };
    let signal: Vec<bool> = pass
        .idx
        .iter()
        .map(|&i| sim.truth[i as usize] != 0)
        .collect();
    let first = seed(&vec![false; pass.len()]);
    let next = seed(&signal);
    let again = next.iter().filter(|i| first.contains(i)).count();
    assert!(!next.is_empty() && next.iter().all(|&i| !signal[i]));
    assert!(
        again * 10 < next.len(),
        "{again} of {} seen before",
        next.len()
    );
}

/// The search's rigid curve and the seed `rigid_seed` makes of it, as input indices.
fn rigid(sim: &Simulation) -> Vec<usize> {
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let none = vec![false; pass.len()];
    let Search::Seed(_, Some(curve)) = search(&pass, &cfg, &none) else {
        panic!("no rigid curve");
    };
    rigid_seed(&pass, &cfg, &curve, &mut Nulls::new(&pass, &cfg, &none))
        .iter()
        .map(|&i| pass.idx[i] as usize)
        .collect()
}

/// The seed (input indices) holds at least `share` of the signal photons, and is at least
/// a third signal.
fn assert_follows(sim: &Simulation, seed: &[usize], share: f64) {
    let held = seed.iter().filter(|&&i| sim.truth[i] != 0).count();
    let total = sim.truth.iter().filter(|&&s| s != 0).count();
    assert!(
        held as f64 >= share * total as f64 && held * 3 >= seed.len(),
        "{held} of {total} signal photons in a seed of {}",
        seed.len()
    );
}

#[test]
fn the_rigid_curve_beats_the_null_on_a_target_and_not_on_noise() {
    // Seed 4 of the -30 dB preset: 160 signal photons, all in the chain's seed too.
    let sim = faint(4);
    assert_follows(&sim, &rigid(&sim), 0.85);
    // The best of all parabolas through noise alone scores as the null's do.
    let noise = simulate(&Scenario::preset("noise").unwrap());
    assert_eq!(rigid(&noise), Vec::<usize>::new());
}

#[test]
fn a_curve_the_first_null_cannot_judge_is_judged_by_more() {
    // Seed 10 of the -30 dB preset: its refined rigid curve beats the first null's best
    // but not that null's exponential tail, and beats the Gumbel quantile of 16 nulls' bests.
    let sim = faint(10);
    assert_follows(&sim, &rigid(&sim), 0.8);
}

/// The least-squares parabola through `(t, r)`, one segment over `span`.
fn parabola_over((a, b): (f64, f64), t: &[f64], r: &[f64]) -> Piecewise {
    Piecewise::single(a, b, fit_poly(t, r, None, 2, false).unwrap())
}

#[test]
fn a_track_must_beat_the_nulls() {
    // The -30 dB preset's target (seed 4) as the fit through its signal photons beats what
    // the rigid search reaches on scrambled pulses; the same fit a metre aside, over noise
    // alone, does not.
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let none = vec![false; pass.len()];
    let (a, b) = (pass.t[0], pass.t[pass.len() - 1]);
    let fit_of = |off: f64| {
        let (t, r): (Vec<f64>, Vec<f64>) = (0..pass.len())
            .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
            .map(|i| (pass.t[i], pass.r[i] + off))
            .unzip();
        parabola_over((a, b), &t, &r)
    };
    let mut nulls = Nulls::new(&pass, &cfg, &none);
    assert!(nulls.stands_above(&fit_of(0.0)));
    assert!(!nulls.stands_above(&fit_of(1.0)));
}

#[test]
fn a_track_that_beats_the_first_null_alone_is_refused() {
    // Photons put on a parabola over a noise-only pass, one more each time, until it
    // counts more within J than the first null's best: as a chance alignment does on one
    // noise pass in two, even one that passes the significance test, so the nulls after the
    // first must judge it.
    let sim = simulate(&Scenario::preset("noise").unwrap());
    let mut epochs = sim.photons.t.clone();
    epochs.sort_by(f64::total_cmp);
    epochs.dedup();
    let curve = |t: f64| 15.0 + 0.2 * (t - 10.0) - 0.01 * (t - 10.0).powi(2);
    let cfg = Config::default();
    for k in 4..epochs.len() {
        let mut photons = sim.photons.clone();
        let on: Vec<f64> = (0..k).map(|j| epochs[j * epochs.len() / k]).collect();
        for &t in &on {
            photons.push(t, curve(t));
        }
        let r: Vec<f64> = on.iter().map(|&t| curve(t)).collect();
        let fit = parabola_over((on[0], on[k - 1]), &on, &r);
        let pass = Pass::new(&photons).unwrap();
        let none = vec![false; pass.len()];
        let mut nulls = Nulls::new(&pass, &cfg, &none);
        let n = nulls.count(&fit);
        if n as f64 > f64::from(nulls.first().0[0]) {
            assert!(
                !nulls.stands_above(&fit),
                "{k} photons put on it, {n} within J"
            );
            return;
        }
    }
    panic!("no count beat the first null's best");
}

#[test]
fn the_gumbel_quantile_is_that_of_the_distribution_fitted() {
    // Quantiles of a Gumbel (mode 90, scale 2) at evenly spaced probabilities: their
    // moments are the distribution's, and so is the fitted tail.
    let (mode, beta) = (90.0, 2.0);
    let x: Vec<f64> = (0..4000)
        .map(|i| mode - beta * (-((i as f64 + 0.5) / 4000.0).ln()).ln())
        .collect();
    let exact = mode - beta * (-(-1e-3f64).ln_1p()).ln();
    assert!((exact - 103.8).abs() < 0.1, "{exact}");
    let fitted = gumbel_quantile(&x, 1e-3);
    assert!(
        (fitted - exact).abs() < 0.05 * beta,
        "{fitted} against {exact}"
    );
}

#[test]
fn a_rigid_curve_is_carried_onto_its_photons() {
    // The parabola through the -30 dB target's signal photons in grid coordinates, put one
    // jitter (half an offset bin) aside, or bent five jitters off at the pass's ends with
    // its middle on the track: its band of one jitter then holds about half the signal,
    // and the refined curve lies on the target again.
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let g = Grid::new(&pass, &cfg);
    let signal: Vec<usize> = (0..pass.len())
        .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
        .collect();
    let points: Vec<(f64, f64)> = signal
        .iter()
        .map(|&i| ((pass.t[i] - g.t0) / g.block, (pass.y[i] - g.y_lo) / g.dy))
        .collect();
    let truth = Parabola::through(&points).unwrap();
    let none = vec![false; pass.len()];
    let in_band = |f: &dyn Fn(f64) -> f64| {
        (0..pass.len())
            .filter(|&i| (pass.y[i] - f(pass.t[i])).abs() <= cfg.jitter)
            .count() as u32
    };
    let half = (BLOCKS / 2) as f64;
    let shifted = Parabola {
        a: truth.a + 0.5,
        ..truth
    };
    let bent = Parabola {
        c: truth.c + 2.5 / (half * half),
        ..truth
    };
    // Offsets in `cfg.jitter` (1 cm; the scene's is 5 mm, 160 signal photons): at every
    // block's centre the refined curve lies within 0.2 of the signal's least-squares curve
    // when shifted, 0.5 when bent (that curve is not the kernel's best), and its band gains
    // at least half the signal photons.
    for (what, aside, near) in [("shifted", shifted, 0.2), ("bent", bent, 0.5)] {
        let [(count, fit)] = &refined(&g, &pass, (&pass.y, &none), cfg.jitter, &[aside])[..] else {
            panic!("{what}: no refined curve");
        };
        for k in 0..BLOCKS {
            let t = g.centre(k);
            let off = fit.poly.eval(t) - truth.range(&g, t);
            assert!(
                off.abs() < near * cfg.jitter,
                "{what}, block {k}: {off} m off"
            );
        }
        assert_eq!(*count, in_band(&|t| fit.poly.eval(t)));
        let before = in_band(&|t| aside.range(&g, t));
        assert!(
            *count >= before + signal.len() as u32 / 2,
            "{what}: {count} against {before}"
        );
    }
}

#[test]
fn the_best_rigid_curves_follow_each_of_two_targets() {
    // Two targets at -20 dB (the `two` preset's, 20 noise photons a pulse): the two best
    // contenders' seeds each hold most of one target's signal photons, and little else.
    let sim = simulate(&Scenario {
        snr_db: Some(-20.0),
        ..Scenario::preset("two").unwrap()
    });
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let none = vec![false; pass.len()];
    let Search::Seed(_, Some(rigid)) = search(&pass, &cfg, &none) else {
        panic!("no rigid curve");
    };
    let seeds = contenders(&pass, &cfg, &rigid, 2);
    let mut followed: Vec<u32> = seeds
        .iter()
        .map(|seed| {
            let of = |k: u32| {
                seed.iter()
                    .filter(|&&i| sim.truth[pass.idx[i] as usize] == k)
                    .count()
            };
            let (k, held) = (1..=2).map(|k| (k, of(k))).max_by_key(|x| x.1).unwrap();
            let total = sim.truth.iter().filter(|&&s| s == k).count();
            assert!(
                held * 10 >= total * 8 && held * 2 >= seed.len(),
                "target {k}: {held} of {total} in a seed of {}",
                seed.len()
            );
            k
        })
        .collect();
    followed.sort_unstable();
    assert_eq!(followed, [1, 2]);
}

#[test]
fn the_seed_does_not_depend_on_the_thread_count() {
    // Seed 10's rigid curve is judged by the nulls' Gumbel, seed 4's by the first tail.
    let (sim, gray) = (faint(4), faint(10));
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| (seed(&sim), rigid(&sim), rigid(&gray)))
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_photons_bin_is_the_floor_of_its_offset() {
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let g = Grid::new(&pass, &Config::default());
    let n_m = g.n_m as f64;
    // Integers, halves and their neighbours, the grid's edges, and the photons' own lines.
    let near = |x: f64| [x.next_down(), x, x.next_up()];
    let edges = [
        -1.0,
        -0.5,
        -0.0,
        0.0,
        0.5,
        1.0,
        2.5,
        3.5,
        n_m - 0.5,
        n_m,
        n_m + 0.5,
    ];
    let lines = edges.into_iter().flat_map(near).map(|a| (a, 0.0)).chain(
        (0..pass.len())
            .step_by(97)
            .map(|i| g.line(pass.t[i], pass.y[i])),
    );
    for l in lines {
        for s in [0, 1, g.half_s as usize, g.n_s - 1] {
            let m = (l.0 - s as f64 * l.1).floor();
            let want = (m >= 0.0 && m < n_m).then_some(m as usize);
            assert_eq!(g.bin(l, s), want, "line {l:?}, slope {s}");
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn the_avx2_totals_equal_the_baseline_ones() {
    if !avx2() {
        return;
    }
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let g = Grid::new(&pass, &Config::default());
    let score = block_scores(&g, &pass, &pass.y, &vec![false; pass.len()]);
    let own = &score[1][..g.n_m];
    for turn in -MAX_TURN..=MAX_TURN {
        for s in [0, 1, g.half_s as usize, g.n_s - 2, g.n_s - 1] {
            let (mut want, mut got) = (vec![7; g.n_m], vec![9; g.n_m]);
            row_totals(&g, turn, s, &score[0], own, &mut want);
            // SAFETY: the processor reports AVX2 (checked above).
            unsafe { row_totals_avx2(&g, turn, s, &score[0], own, &mut got) };
            assert_eq!(want, got, "turn {turn}, slope {s}");
        }
    }
}

/// Rows of few distinct values, so that ties decide which cells are taken.
fn tied_row(len: usize, seed: u64) -> Vec<u32> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    (0..len).map(|_| rng.gen_range(0..6u32).pow(2)).collect()
}

/// Every cell in order of its value, best first, ties to the lower cell.
fn ranked(row: &[u32]) -> Vec<usize> {
    let mut cells: Vec<usize> = (0..row.len()).collect();
    cells.sort_by(|&a, &b| row[b].cmp(&row[a]).then(a.cmp(&b)));
    cells
}

#[test]
fn the_best_cells_are_the_first_of_every_cell_ranked() {
    for (len, seed) in [(1, 1), (7, 2), (1000, 3), (40_000, 4)] {
        let row = tied_row(len, seed);
        let all = ranked(&row);
        for k in [0, 1, 2, len / 3, len - 1, len, len + 5] {
            assert_eq!(
                best_cells(&row, k),
                all[..k.min(len)],
                "{len} cells, k = {k}"
            );
        }
    }
}

#[test]
fn the_chain_ends_are_those_of_the_pairwise_rule() {
    let sim = faint(4);
    let pass = Pass::new(&sim.photons).unwrap();
    let g = Grid::new(&pass, &Config::default());
    // Values below 10: ties and crowded ends, so that the rule blocks many cells.
    let row: Vec<u32> = tied_row(g.n_s * g.n_m, 5).iter().map(|x| x % 10).collect();
    let mut want: Vec<usize> = Vec::new();
    for &c in ranked(&row).iter().take(ENDS * 16) {
        let (s, m) = ((c / g.n_m) as i64, (c % g.n_m) as i64);
        let apart = |&e: &usize| {
            let (es, em) = ((e / g.n_m) as i64, (e % g.n_m) as i64);
            (es - s).abs() > SPREAD || (em - m).abs() > SPREAD
        };
        if want.len() < ENDS && want.iter().all(apart) {
            want.push(c);
        }
    }
    assert!(want.len() > 100);
    assert_eq!(chain_ends(&g, &row), want);
}

#[test]
fn a_grid_too_large_is_refused() {
    let cfg = Config {
        jitter: 1e-4,
        ..Config::default()
    };
    assert_eq!(seed_of(&faint(4).photons, &cfg).unwrap(), None);
}

#[test]
fn a_track_with_photons_in_every_block_or_many_photons_is_dense() {
    // The Table 1 preset's pass (20 s, 32 blocks of 0.625 s): its signal photons, 107, lie in
    // every block; without those of one block they do not, and fewer than `32 ln 3200` (258.3)
    // do not make the rest sure to; 259 photons of half the pass do.
    let sim = simulate(&Scenario::preset("table1").unwrap());
    let pass = Pass::new(&sim.photons).unwrap();
    let cfg = Config::default();
    let signal: Vec<usize> = (0..pass.len())
        .filter(|&i| sim.truth[pass.idx[i] as usize] != 0)
        .collect();
    assert!(signal.len() < 259);
    assert!(dense(&pass, &cfg, &signal));
    let g = Grid::new(&pass, &cfg);
    let block = g.block_of(pass.t[signal[signal.len() / 2]]);
    let gapped: Vec<usize> = (signal.iter().copied())
        .filter(|&i| g.block_of(pass.t[i]) != block)
        .collect();
    assert!(!dense(&pass, &cfg, &gapped));
    let first_half: Vec<usize> = (0..pass.len())
        .filter(|&i| g.block_of(pass.t[i]) < BLOCKS / 2)
        .take(259)
        .collect();
    assert_eq!(first_half.len(), 259);
    assert!(dense(&pass, &cfg, &first_half));
}
