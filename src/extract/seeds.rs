//! Core points linked into seeds (union-find over their voted velocities).

use crate::config::Config;
use crate::extract::pass::Pass;
use crate::extract::window::Votes;

/// Core points (score at or above the null threshold) linked into seeds: two cores within half
/// a window join when the line through the first with their mean voted velocity passes the
/// second within the tolerance. Seeds come back strongest first.
pub(crate) fn seeds(
    pass: &Pass,
    votes: &Votes,
    threshold: u32,
    w: f64,
    cfg: &Config,
) -> Vec<Vec<usize>> {
    let p = &votes.params;
    let cores: Vec<usize> = (0..pass.len())
        .filter(|&i| votes.out.score[i] >= threshold)
        .collect();
    let slope = |i: usize| {
        let (k, _) = p.decode(votes.out.rank[i]);
        let d = ((k as i64 - (p.n_bins / 2) as i64) as f64 + 0.5) * p.bin_width as f64 * votes.q_r;
        d / (0.5 * w)
    };
    let slopes: Vec<f64> = cores.iter().map(|&i| slope(i)).collect();
    let tol = 3.0 * 2.0 * cfg.jitter;
    let mut parent: Vec<usize> = (0..cores.len()).collect();
    fn root(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    for a in 0..cores.len() {
        let (ia, ta) = (cores[a], pass.t[cores[a]]);
        for b in a + 1..cores.len() {
            let ib = cores[b];
            let dt = pass.t[ib] - ta;
            if dt > 0.5 * w {
                break;
            }
            let s = 0.5 * (slopes[a] + slopes[b]);
            if (pass.y[ib] - pass.y[ia] - s * dt).abs() <= tol {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for (a, &core) in cores.iter().enumerate() {
        let r = root(&mut parent, a);
        groups.entry(r).or_default().push(core);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().filter(|g| g.len() >= 3).collect();
    let weight = |g: &Vec<usize>| g.iter().map(|&i| votes.out.score[i] as u64).sum::<u64>();
    out.sort_by(|a, b| weight(b).cmp(&weight(a)).then(a[0].cmp(&b[0])));
    out
}
