//! `vbspc extract`: label every photon of a CSV (t, range) or CRD full-rate file as noise or target k.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::{Error, Result};
use vbspc::io::output::is_std;
use vbspc::jobs::job::extract_file;
use vbspc::jobs::report::{Format, Outputs, PassReport, Reading};

use crate::cli::args::{NpArgs, RunArgs};

#[derive(Args)]
pub struct ExtractArgs {
    /// Photon table (CSV) or CRD full-rate file, told by content (a first record `H1` is CRD,
    /// whatever the name); `-` reads standard input.
    input: PathBuf,
    /// Read the input as this format instead of telling it by content.
    #[arg(long, value_enum)]
    format: Option<Format>,
    /// LABELS.csv: every input row and column plus `target` (0 = noise); `-` writes standard output.
    #[arg(long, short, visible_alias = "out")]
    output: PathBuf,
    /// TRAJ.json: the fitted trajectories as polynomial segments; `-` writes standard output.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    /// For CRD input: a copy of the file with filter flags set from the labels (under
    /// --lenient, the malformed records skipped keep their bytes); `-` writes standard output.
    #[arg(long)]
    crd_out: Option<PathBuf>,
    /// For CRD input: set the input file's own filter flags from the labels, keeping the
    /// original beside it as INPUT.bak (which must not exist yet).
    #[arg(long, conflicts_with = "crd_out")]
    in_place: bool,
    /// Normal points: NP.npt, a CRD normal-point file for CRD input (each pass's headers, a
    /// record 11 per bin, a record 50 per target), or NP.csv (the same fields, the range in
    /// metres); `-` writes standard output (CRD).
    #[arg(long)]
    np_out: Option<PathBuf>,
    #[command(flatten)]
    np: NpArgs,
    /// Count malformed CRD records as warnings instead of failing.
    #[arg(long)]
    lenient: bool,
    /// Photons per time block: a table of more than 1.5 blocks is streamed and extracted block
    /// by block (memory stays bounded; it must then be in time order); tracks keep their ids.
    #[arg(long, default_value_t = vbspc::jobs::blocks::BLOCK)]
    block_photons: usize,
    /// Print stage times.
    #[arg(long)]
    timings: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: ExtractArgs) -> Result<()> {
    let ExtractArgs {
        input,
        format,
        output,
        trajectories,
        crd_out,
        in_place,
        np_out,
        np,
        lenient,
        block_photons,
        timings,
        run,
    } = args;
    let cfg = run.config()?;
    let tools = run.tools(None)?;
    let method = tools.method();
    if in_place && (is_std(&input) || format == Some(Format::Csv)) {
        return Err(Error::usage(
            "--in-place rewrites a CRD file's flags; it needs a CRD file as input",
        ));
    }
    let backup = in_place.then(|| {
        let mut name = input.clone().into_os_string();
        name.push(".bak");
        PathBuf::from(name)
    });
    let out = Outputs {
        labels: output,
        trajectories,
        crd_out: if in_place {
            Some(input.clone())
        } else {
            crd_out
        },
        backup,
        normal_points: np_out,
        np: np.settings()?,
    };
    if block_photons == 0 {
        return Err(Error::usage("--block-photons must be at least 1"));
    }
    let reading = Reading {
        format,
        lenient,
        block: block_photons,
    };
    let report = extract_file(&input, &out, &cfg, &method, reading)?;
    if report.warnings > 0 {
        eprintln!(
            "warning: {} malformed record(s) in {} skipped (--lenient)",
            report.warnings,
            input.display()
        );
    }
    for PassReport {
        name,
        photons: n,
        signal: found,
        ex,
        products,
    } in &report.passes
    {
        crate::cli::say!(
            "{name}: {n} photons, {} target(s), {found} signal photons, {}",
            ex.tracks.len(),
            method.describe()
        );
        for p in products {
            let s = &p.stats;
            crate::cli::say!(
                "  target {}: {} normal points of {} s, {} returns kept, pass RMS {:.1} mm",
                p.target,
                s.normal_points,
                p.bin,
                s.kept,
                s.spread.rms * 1e3
            );
        }
        for note in &ex.notes {
            crate::cli::say!("  note: {note}");
        }
        if timings {
            // One line per stage, summed over the windows the search tried.
            let mut stages: Vec<(&str, f64, usize)> = Vec::new();
            for &(stage, s) in &ex.timings {
                match stages.iter_mut().find(|x| x.0 == stage) {
                    Some(x) => (x.1, x.2) = (x.1 + s, x.2 + 1),
                    None => stages.push((stage, s, 1)),
                }
            }
            for (stage, s, n) in &stages {
                eprintln!("  {stage:<20} {:9.2} ms  ({n}x)", s * 1e3);
            }
            let vote_s: f64 = stages.iter().filter(|x| x.0 == "vote").map(|x| x.1).sum();
            eprintln!(
                "  {:<20} {:.3e}  ({:.1} Mpairs/s over the vote stage)",
                "pairs voted",
                ex.pairs as f64,
                ex.pairs as f64 / vote_s.max(1e-9) * 1e-6
            );
        }
    }
    Ok(())
}
