//! `vbspc demo`: simulate the paper's Table 1 scene, extract and score it: the built-in example.

use clap::Args;

use vbspc::baselines::oc::Prediction;
use vbspc::error::Result;
use vbspc::io::output::Trajectories;
use vbspc::score::{classify, with_trajectories};
use vbspc::sim::simulate;

use crate::cli::args::{scenario, RunArgs};
use crate::cli::score::print_score;

#[derive(Args)]
pub struct DemoArgs {
    /// The scene to simulate (see `vbspc simulate --list`).
    #[arg(long, default_value = "table1")]
    preset: String,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: DemoArgs) -> Result<()> {
    let DemoArgs { preset, run } = args;
    let cfg = run.config()?;
    let sc = scenario(&preset, None, None, None)?;
    let own = Prediction::sampled(sc.t_start, sc.t_start + sc.duration, |t| {
        sc.prediction(t).unwrap_or(0.0)
    });
    let tools = run.tools(Some(own))?;
    let method = tools.method();
    let sim = simulate(&sc);
    println!(
        "scene '{preset}': {} Hz for {} s, P_s {}, noise {:.2} photons per pulse: {} photons ({} signal)",
        sc.rep_rate,
        sc.duration,
        sc.ps,
        sim.lam,
        sim.photons.len(),
        sim.truth.iter().filter(|&&k| k != 0).count()
    );
    let clock = std::time::Instant::now();
    let ex = method.run(&sim.photons, &cfg)?;
    let ms = clock.elapsed().as_secs_f64() * 1e3;
    println!(
        "{}: {} target(s) in {ms:.1} ms, search window T = {}",
        method.describe(),
        ex.tracks.len(),
        ex.window.map_or("-".into(), |w| format!("{w:.2} s"))
    );
    for note in &ex.notes {
        println!("note: {note}");
    }
    let traj = Trajectories::from_tracks(&ex.tracks, 1);
    let s = with_trajectories(
        classify(&sim.truth, &ex.labels),
        &sim.photons,
        &sim.truth,
        &ex.labels,
        &traj,
        &sc.targets,
        sc.reference_epoch(),
    );
    print_score(&s);
    Ok(())
}
