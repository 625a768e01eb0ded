//! A photon CSV of any length (a file or standard input), extracted in time blocks so that
//! memory does not grow with the input.
//!
//! A block holds `block` to 1.5 `block` new photons (so the last is never a short stub), led by
//! the last quarter block of the one before as context: those rows are labelled already and
//! are not written again, but they anchor the tracks at the block's start, and a track of this
//! block that shares photons with a track of the last one is the same target and keeps its id.
//! An input of up to 1.5 `block` photons is one block: extracted whole, in any row order.
//! With more than one thread, two blocks are extracted at a time (memory holds two blocks).

use std::io::{BufReader, Read};
use std::path::Path;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::extract::track::{Extraction, Track};
use crate::io::output::{is_csv_name, write_output, Target, Trajectories};
use crate::io::table::{Labelled, Rows};
use crate::jobs::report::{Outputs, PassReport, Report};
use crate::method::Method;
use crate::photons::Photons;
use crate::products::normal_points::{form, PassFacts};

/// Default block: 2^20 photons (a block's extraction peaks at about 135 B a photon, its rows
/// as read about 100 B more).
pub const BLOCK: usize = 1 << 20;

/// Tracks of two blocks are one target when they share at least this many context photons.
const SHARED: usize = 3;

/// Extracts the photon table `input` (read from `data`) block by block, writing each block's
/// labelled rows as soon as it is done.
pub fn extract_csv(
    input: &Path,
    data: Box<dyn Read + '_>,
    out: &Outputs,
    cfg: &Config,
    method: &Method,
    block: usize,
) -> Result<Report> {
    if let Some(p) = out.normal_points.as_deref().filter(|p| !is_csv_name(p)) {
        return Err(Error::usage(format!(
            "--np-out {}: a photon table has no CRD headers to give its normal points; name a .csv file",
            p.display()
        )));
    }
    let mut rows = Rows::new(
        input,
        BufReader::with_capacity(1 << 16, data),
        &["t", "range"],
    )?;
    let (labelled, header) = Labelled::new(rows.headers());
    let mut joiner = Joiner::default();
    let mut passes = Vec::new();
    // The labelled photons, kept only for normal points: they take the whole table.
    let mut labelled_photons = (Vec::new(), Vec::new(), Vec::new());
    write_output(&out.labels, |w| {
        let io = |e: csv::Error| Error::io(&out.labels, std::io::Error::other(e));
        let mut wtr = csv::Writer::from_writer(w);
        wtr.write_record(&header).map_err(io)?;
        // Writes a block's new rows from its extraction; the ids of all its rows.
        let mut finish =
            |blk: &Block, ex: Extraction, wtr: &mut csv::Writer<_>| -> Result<Vec<u32>> {
                let ids = joiner.join(&ex, blk);
                let labels: Vec<u32> = ex
                    .labels
                    .iter()
                    .map(|&l| if l == 0 { 0 } else { ids[l as usize - 1] })
                    .collect();
                for (rec, &id) in blk.records.iter().zip(&labels).skip(blk.context) {
                    labelled.write(wtr, rec, id).map_err(io)?;
                }
                if out.normal_points.is_some() {
                    let ctx = blk.context;
                    labelled_photons.0.extend(&blk.photons.t[ctx..]);
                    labelled_photons.1.extend(&blk.photons.range[ctx..]);
                    labelled_photons.2.extend(&labels[ctx..]);
                }
                passes.push(blk.report(input, ex));
                Ok(labels)
            };
        // Where there are threads to share, two blocks are extracted at once: a block's
        // extraction needs only its photons (its context's ids join its tracks after), and
        // its serial stages then overlap the other's, for twice a block's memory. The block
        // read whole and waiting for the next, with the row from which its successor's
        // context starts.
        let pairs = rayon::current_num_threads() > 1;
        // Extracts and writes `blk`, after the block `held` (then both at once); `blk`'s ids.
        let mut done = |held: Option<(Block, usize)>,
                        blk: &mut Block,
                        wtr: &mut csv::Writer<_>|
         -> Result<Vec<u32>> {
            let Some((first, from)) = held else {
                let ex = method.run(&blk.photons, cfg)?;
                return finish(blk, ex, wtr);
            };
            let (a, b) = rayon::join(
                || method.run(&first.photons, cfg),
                || method.run(&blk.photons, cfg),
            );
            blk.written = finish(&first, a?, wtr)?[from..].to_vec();
            finish(blk, b?, wtr)
        };
        let mut held: Option<(Block, usize)> = None;
        let mut buf = Block::default();
        let mut record = csv::StringRecord::new();
        let early = |line: usize| {
            Error::at(
                input,
                line,
                Some("t"),
                format!(
                    "this epoch is earlier than rows of an earlier block of {block} photons: an \
                     input longer than a block must be in time order (sort it by t, or raise \
                     --block-photons)"
                ),
            )
        };
        while let Some(line) = rows.next(&mut record)? {
            let t = rows.number(&record, line, 0, "t")?;
            let range = rows.number(&record, line, 1, "range")?;
            if t < buf.written_until {
                return Err(early(line));
            }
            buf.photons.push(t, range);
            buf.records.push(record.clone());
            let ctx = buf.context;
            if buf.photons.len() < ctx + block + block / 2 {
                continue;
            }
            let Some(cut) = buf.cut(ctx + block) else {
                continue;
            };
            let rest = buf.split_off(cut);
            let until = buf
                .photons
                .t
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            if let Some(k) = rest.photons.t.iter().position(|&t| t < until) {
                return Err(early(rest.line(k)));
            }
            let from = buf.cut(cut - block / 4).unwrap_or(cut);
            let mut next = buf.successor(from, until, rest);
            if pairs && held.is_none() {
                held = Some((buf, from));
            } else {
                next.written = done(held.take(), &mut buf, &mut wtr)?[from..].to_vec();
            }
            buf = next;
        }
        if buf.photons.len() == buf.context {
            return Err(Error::file(
                input,
                "the file has a header but no photon rows",
            ));
        }
        done(held, &mut buf, &mut wtr)?;
        wtr.flush().map_err(|e| Error::io(&out.labels, e))
    })?;
    if let Some(p) = &out.trajectories {
        joiner.trajectories.write(p)?;
    }
    if let Some(p) = &out.normal_points {
        let (t, r, l) = &labelled_photons;
        let products = form((t, r, l), PassFacts::default(), &out.np);
        write_output(p, |w| crate::io::normal_points::write_csv(w, p, &products))?;
        if let Some(last) = passes.last_mut() {
            last.products = products;
        }
    }
    Ok(Report {
        passes,
        warnings: 0,
    })
}

/// The rows of one block as read (for the labelled copy) and its photons; the first `context`
/// rows are context, labelled (with the ids `written`, known once the block before is done)
/// and written by the block before.
struct Block {
    photons: Photons,
    records: Vec<csv::StringRecord>,
    context: usize,
    written: Vec<u32>,
    /// The latest epoch written (-inf for the first block).
    written_until: f64,
}

impl Default for Block {
    fn default() -> Self {
        Block {
            photons: Photons::default(),
            records: Vec::new(),
            context: 0,
            written: Vec::new(),
            written_until: f64::NEG_INFINITY,
        }
    }
}

impl Block {
    /// The first row at or after `at` whose epoch differs from the row before it: a cut
    /// there never splits a pulse.
    fn cut(&self, at: usize) -> Option<usize> {
        let t = &self.photons.t;
        (at.max(1)..t.len()).find(|&i| t[i] != t[i - 1])
    }

    /// Keeps rows before `at`, returns the rest.
    fn split_off(&mut self, at: usize) -> Block {
        Block {
            photons: Photons {
                t: self.photons.t.split_off(at),
                range: self.photons.range.split_off(at),
            },
            records: self.records.split_off(at),
            ..Block::default()
        }
    }

    /// The next block: copies of this one's rows from `from` on (written up to epoch `until`)
    /// as context, then `rest`; the context's ids are this block's, once it is done.
    fn successor(&self, from: usize, until: f64, mut rest: Block) -> Block {
        let mut next = Block {
            photons: Photons {
                t: self.photons.t[from..].to_vec(),
                range: self.photons.range[from..].to_vec(),
            },
            records: self.records[from..].to_vec(),
            context: self.photons.len() - from,
            written_until: until,
            ..Block::default()
        };
        next.photons.t.append(&mut rest.photons.t);
        next.photons.range.append(&mut rest.photons.range);
        next.records.append(&mut rest.records);
        next
    }

    fn line(&self, k: usize) -> usize {
        self.records[k].position().map_or(0, |p| p.line() as usize)
    }

    /// The block's report (its new rows), without its labels (they are written already).
    fn report(&self, input: &Path, mut ex: Extraction) -> PassReport {
        let ctx = self.context;
        let signal = ex.labels[ctx..].iter().filter(|&&l| l != 0).count();
        ex.labels = Vec::new();
        let n = self.photons.len();
        PassReport {
            name: format!(
                "{} lines {}-{}",
                input.display(),
                self.line(ctx),
                self.line(n - 1)
            ),
            photons: n - ctx,
            signal,
            ex,
            products: Vec::new(),
        }
    }
}

/// Gives tracks their ids across blocks, and gathers their trajectories.
#[derive(Default)]
struct Joiner {
    next_id: u32,
    trajectories: Trajectories,
}

impl Joiner {
    /// Ids of the tracks of `ex` (in order), extracted from `blk`: a track that shares at
    /// least SHARED context photons with a target (most shared first, each target once) is
    /// that target; others are new, or 0 (noise) if they lie wholly in the context.
    fn join(&mut self, ex: &Extraction, blk: &Block) -> Vec<u32> {
        let mut shared: Vec<(usize, usize, u32)> = Vec::new();
        for (&new, &old) in ex.labels.iter().zip(&blk.written) {
            if new == 0 || old == 0 {
                continue;
            }
            match shared
                .iter_mut()
                .find(|s| (s.1, s.2) == (new as usize - 1, old))
            {
                Some(s) => s.0 += 1,
                None => shared.push((1, new as usize - 1, old)),
            }
        }
        shared.sort_by(|a, b| b.0.cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        let mut ids = vec![0u32; ex.tracks.len()];
        let mut taken: Vec<u32> = Vec::new();
        for (n, k, old) in shared {
            if n >= SHARED && ids[k] == 0 && !taken.contains(&old) {
                ids[k] = old;
                taken.push(old);
            }
        }
        // A new target needs photons of its own among the new rows.
        let ctx = blk.context;
        for (k, id) in ids.iter_mut().enumerate() {
            if *id == 0 && ex.labels[ctx..].contains(&(k as u32 + 1)) {
                self.next_id += 1;
                *id = self.next_id;
            }
        }
        self.record(&ex.tracks, &ids, blk.written_until);
        ids
    }

    /// Appends the tracks' segments after epoch `from` (before it, the last block's stand).
    fn record(&mut self, tracks: &[Track], ids: &[u32], from: f64) {
        let block = Trajectories::from_tracks(tracks, 1);
        for (target, &id) in block.targets.into_iter().zip(ids) {
            if id == 0 {
                continue;
            }
            let mut segments: Vec<_> = target
                .segments
                .into_iter()
                .filter(|s| s.t_end > from)
                .collect();
            if let Some(first) = segments.first_mut() {
                first.t_start = first.t_start.max(from);
            }
            match self.trajectories.targets.iter_mut().find(|t| t.id == id) {
                Some(t) => t.segments.extend(segments),
                None if !segments.is_empty() => self.trajectories.targets.push(Target {
                    id,
                    pass: None,
                    segments,
                }),
                None => {}
            }
        }
    }
}
