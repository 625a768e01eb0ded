//! The full parametric Hough transform baseline (as in Tong et al. 2016): every photon votes for
//! all parabolas `y = c + b u + a u^2` through it, in a 3-D accumulator over `(a, b, c)`; the
//! strongest cell, if more than chance, gives a trajectory, and the photons in its cell's band
//! are the target's signal, fitted (as published), or seed the same growth and fit as VBSPC
//! (`Finish::Refined`, `extract::extract_seeded`). Its photons are then taken out and the
//! accumulator rebuilt for the next target. `u = (t - t_mid) / t_half` runs over `[-1, 1]` on
//! the pass and `y` is the gate-detrended range of `pass::Pass`.
//!
//! One integer semantics, two backends (`CpuHough`, `GpuHough` on `shaders/hough.wgsl`), so
//! their accumulators are identical: `U = round(1024 u)`, `Y = round((y - y_lo) / q)`; cell
//! `(i, j)` has `A = a0 + i da` and `B = b0 + j db`, and a photon adds one to bin
//! `k = floor((Y - ((A U >> 10) U >> 10) - (B U >> 10) - c0) / cw)` when `0 <= k < n_c`.
//!
//! Grid: `c` over the gate, `a` and `b` over plus and minus the gate (a track that stays in the
//! gate moves less), all three at one resolution: twice the jitter, or coarser until the
//! accumulator fits the memory budget (`--hough-memory`). The cost is `n_a n_b` votes per
//! photon and the memory grows as the cube of the resolution: the reason VBSPC exists.

pub mod cpu;
pub mod gpu;
pub mod spec;

use crate::baselines::hough::spec::{HoughBackend, HoughParams};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::pass::Pass;
use crate::extract::search::{extract_seeded, Finish};
use crate::extract::track::Extraction;
use crate::photons::Photons;
use crate::stats::ln_poisson_tail;

/// The grid for a pass: the parameters, the range quantum (m) and the resolution (m).
fn grid(pass: &Pass, cfg: &Config, memory: u64) -> Result<(HoughParams, f64, f64)> {
    let extent = (pass.y_hi - pass.y_lo).max(2.0 * cfg.jitter);
    let q = (cfg.jitter / 4.0).max(extent / (1u32 << 18) as f64);
    let y_max = (extent / q).ceil() as i64;
    let cells_max = (memory / 4) as i64;
    if cells_max < 8 {
        return Err(Error::new(
            "--hough-memory is too small for any accumulator",
        ));
    }
    let cells = |res: i64| (2 * y_max / res + 1).pow(2) * (y_max / res + 1);
    let mut res = ((2.0 * cfg.jitter / q).ceil() as i64)
        .max((y_max as f64 * (4.0 / cells_max as f64).cbrt()) as i64)
        .max(1);
    while cells(res) > cells_max {
        res += 1 + res / 64;
    }
    let n_ab = (2 * y_max / res + 1) as u32;
    let p = HoughParams {
        n_a: n_ab,
        n_b: n_ab,
        n_c: (y_max / res + 1) as u32,
        n_photons: 0,
        a0: -(y_max as i32),
        da: res as i32,
        b0: -(y_max as i32),
        db: res as i32,
        c0: 0,
        cw: res as i32,
        _pad: [0; 2],
    };
    Ok((p, q, res as f64 * q))
}

/// Hough over one pass; the grid used goes into the notes.
pub fn extract_hough(
    photons: &Photons,
    cfg: &Config,
    (memory, backend): (u64, &dyn HoughBackend),
    finish: Finish,
) -> Result<Extraction> {
    let mut note = String::new();
    let mut ex = extract_seeded(photons, cfg, finish, |pass, _| {
        let (p, q, res) = grid(pass, cfg, memory)?;
        note = format!(
            "Hough grid {} x {} x {} cells (a, b, c) at {:.3} m, {:.1} MiB, on {}",
            p.n_a,
            p.n_b,
            p.n_c,
            res,
            p.cells() as f64 * 4.0 / (1u64 << 20) as f64,
            backend.name()
        );
        seeds(pass, cfg, p, q, backend)
    })?;
    if !note.is_empty() {
        ex.notes.push(note);
    }
    Ok(ex)
}

/// One seed per significant peak, strongest first; each peak's photons leave the next round.
fn seeds(
    pass: &Pass,
    cfg: &Config,
    p: HoughParams,
    q: f64,
    backend: &dyn HoughBackend,
) -> Result<Vec<Vec<usize>>> {
    let n = pass.len();
    let (t_mid, t_half) = (
        0.5 * (pass.t[0] + pass.t[n - 1]),
        (0.5 * (pass.t[n - 1] - pass.t[0])).max(1e-9),
    );
    let u: Vec<i32> = pass
        .t
        .iter()
        .map(|&t| ((t - t_mid) / t_half * 1024.0).round() as i32)
        .collect();
    let y: Vec<i32> = pass
        .y
        .iter()
        .map(|&v| ((v - pass.y_lo) / q).round() as i32)
        .collect();
    let mut left: Vec<usize> = (0..n).collect();
    let mut out = Vec::new();
    let ln_cells = (p.cells() as f64).ln();
    while out.len() < cfg.max_targets && left.len() >= 2 * (cfg.max_degree + 2) {
        let us: Vec<i32> = left.iter().map(|&i| u[i]).collect();
        let ys: Vec<i32> = left.iter().map(|&i| y[i]).collect();
        let (cell, peak) = backend.peak(&p, &us, &ys)?;
        let mu = left.len() as f64 / p.n_c as f64;
        if ln_poisson_tail(peak as u64, mu) >= cfg.false_alarm.ln() - ln_cells {
            break;
        }
        let (k, ij) = (cell % p.n_c as usize, cell / p.n_c as usize);
        let (i, j) = (ij / p.n_b as usize, ij % p.n_b as usize);
        let a = (p.a0 + i as i32 * p.da) as f64;
        let b = (p.b0 + j as i32 * p.db) as f64;
        let c = p.c0 as f64 + (k as f64 + 0.5) * p.cw as f64;
        let near = |m: usize| {
            let v = u[m] as f64 / 1024.0;
            (y[m] as f64 - (c + b * v + a * v * v)).abs() <= p.cw as f64
        };
        let (seed, rest): (Vec<usize>, Vec<usize>) = left.iter().partition(|&&m| near(m));
        if seed.len() < cfg.max_degree + 2 {
            break;
        }
        out.push(seed);
        left = rest;
    }
    Ok(out)
}
