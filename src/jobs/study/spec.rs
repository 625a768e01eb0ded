//! A study's spec: the scene, the runs a point, the sweeps and the paper's statements; its
//! points, their seeds and labels; the built-in specs; `--shard i/N`.

use std::path::Path;

use serde::Deserialize;

use crate::config::{Config, MAX_DEGREE};
use crate::error::{Error, Result};
use crate::sim::scenario::Scenario;

/// A study as read from its TOML file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    #[serde(default = "one")]
    pub seed: u64,
    pub runs: usize,
    /// A preset name; `[scene]` keys override its fields.
    #[serde(default = "table1")]
    pub preset: String,
    #[serde(default)]
    pub scene: toml::Table,
    pub sweep: Vec<Sweep>,
    /// Values a paper states for these conditions, marked on the figure.
    #[serde(default)]
    pub paper: Vec<PaperMark>,
}

/// A value a paper states: at `x` of the first swept parameter, a score of `y` (a bound).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperMark {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub parameter: String,
    pub values: Vec<toml::Value>,
}

fn one() -> u64 {
    1
}

fn table1() -> String {
    "table1".into()
}

/// The built-in specs: the paper's Fig. 8 (a) accuracy against the vote window T, from 0.02 s
/// to where F1 saturates, beside the adaptive default ("adaptive": the search chooses T);
/// (b) against P_s for each SNR. Each marks what the paper states for its conditions.
pub const BUILTIN: [(&str, &str); 2] = [
    (
        "fig8a",
        r#"seed = 8
runs = 100
preset = "table1"
[scene]
snr_db = -20.0
[[sweep]]
parameter = "window"
values = [0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.12, "adaptive"]
[[paper]]
x = 0.3
y = 0.8
label = "paper: recall > 0.8 for T > 0.3 s"
"#,
    ),
    (
        "fig8b",
        r#"seed = 9
runs = 20
preset = "table1"
[[sweep]]
parameter = "ps"
values = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
[[sweep]]
parameter = "snr_db"
values = [-10.0, -20.0, -30.0]
[[paper]]
x = 0.05
y = 0.99
label = "paper: accuracy > 99 % at P_s 5 %, -20 dB"
"#,
    ),
];

/// More points than this is a mistake in a spec (and would take long just to check).
const MAX_POINTS: usize = 100_000;

/// More runs a point than this is a mistake in a spec: a million runs of even the smallest scene
/// take days on one machine.
const MAX_RUNS: usize = 1_000_000;

impl Spec {
    pub fn parse(path: &Path, text: &str) -> Result<Spec> {
        let spec: Spec = toml::from_str(text)
            .map_err(|e| Error::file(path, format!("not a study spec: {}", e.message().trim())))?;
        if spec.runs == 0 || spec.sweep.is_empty() || spec.sweep.iter().any(|s| s.values.is_empty())
        {
            return Err(Error::file(
                path,
                "a study needs runs >= 1 and at least one [[sweep]], each with values",
            ));
        }
        if spec.runs > MAX_RUNS {
            return Err(Error::file(
                path,
                format!(
                    "runs = {} is more than {MAX_RUNS} a point; split the study",
                    spec.runs
                ),
            ));
        }
        let points = spec.sweep.iter().try_fold(1usize, |n, s| {
            n.checked_mul(s.values.len()).filter(|&n| n <= MAX_POINTS)
        });
        if points.is_none() {
            return Err(Error::file(
                path,
                format!("the sweeps make more than {MAX_POINTS} points; split the study"),
            ));
        }
        // Every point must make a valid scene and config: find out now, not mid-study.
        for p in 0..spec.points() {
            spec.point(p).map_err(|m| Error::file(path, m))?;
        }
        Ok(spec)
    }

    /// The text of a built-in spec, or an error listing them.
    pub fn builtin(name: &str) -> Result<&'static str> {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                Error::new(format!(
                    "no built-in study '{name}'; there are {}",
                    names.join(", ")
                ))
            })
    }

    /// The spec's text with `runs` a point and the first sweep's numbers resampled to `points`
    /// values over the same span (log-spaced where it covers a decade or more; any value that
    /// is not a number, such as `"adaptive"`, kept after them): a study resized from the
    /// command line, written as the folder's own spec.
    pub fn resized(
        text: &str,
        runs: Option<usize>,
        points: Option<usize>,
    ) -> std::result::Result<String, String> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| e.message().trim().to_string())?;
        if let Some(r) = runs {
            table.insert("runs".into(), toml::Value::Integer(r as i64));
        }
        if let Some(k) = points {
            if k < 2 {
                return Err("--points must be at least 2".into());
            }
            let sweep = table
                .get_mut("sweep")
                .and_then(|s| s.as_array_mut())
                .and_then(|a| a.first_mut())
                .and_then(|s| s.get_mut("values"))
                .and_then(|v| v.as_array_mut())
                .ok_or("the spec has no [[sweep]] values to resample")?;
            let numbers: Vec<f64> = sweep
                .iter()
                .filter_map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                .collect();
            let (lo, hi) = numbers
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
            if numbers.len() < 2 || hi <= lo {
                return Err(
                    "--points needs a first sweep of at least two different numbers".into(),
                );
            }
            let log = lo > 0.0 && hi / lo >= 10.0;
            let at = |i: usize| {
                let f = i as f64 / (k - 1) as f64;
                if log {
                    lo * (hi / lo).powf(f)
                } else {
                    lo + (hi - lo) * f
                }
            };
            let others: Vec<toml::Value> = sweep
                .iter()
                .filter(|v| !(v.is_float() || v.is_integer()))
                .cloned()
                .collect();
            // Three significant digits: the values are written into tables and legends.
            let round = |x: f64| format!("{x:.2e}").parse::<f64>().unwrap_or(x);
            *sweep = (0..k)
                .map(|i| toml::Value::Float(round(at(i))))
                .chain(others)
                .collect();
        }
        toml::to_string(&table).map_err(|e| e.to_string())
    }

    pub fn points(&self) -> usize {
        self.sweep.iter().map(|s| s.values.len()).product()
    }

    /// The swept values of point `p` (the last sweep varies fastest).
    pub(super) fn values(&self, mut p: usize) -> Vec<&toml::Value> {
        let mut out = vec![&self.sweep[0].values[0]; self.sweep.len()];
        for (k, s) in self.sweep.iter().enumerate().rev() {
            out[k] = &s.values[p % s.values.len()];
            p /= s.values.len();
        }
        out
    }

    /// The scene and config of point `p`.
    pub fn point(&self, p: usize) -> std::result::Result<(Scenario, Config), String> {
        let base = Scenario::preset(&self.preset).ok_or(format!("no preset '{}'", self.preset))?;
        let mut table = toml::Table::try_from(&base).map_err(|e| e.to_string())?;
        let mut cfg = Config::default();
        for (k, v) in &self.scene {
            table.insert(k.clone(), v.clone());
        }
        for (s, v) in self.sweep.iter().zip(self.values(p)) {
            let number = || v.as_float().or(v.as_integer().map(|i| i as f64));
            match s.parameter.as_str() {
                "window" if v.as_str() == Some("adaptive") => cfg.window = None,
                "window" => {
                    cfg.window = Some(number().ok_or("window must be a number or \"adaptive\"")?)
                }
                "false_alarm" => {
                    cfg.false_alarm = number().ok_or("false_alarm must be a number")?
                }
                "max_degree" => {
                    let d = v.as_integer().ok_or("max_degree must be an integer")?;
                    cfg.max_degree = usize::try_from(d)
                        .map_err(|_| format!("max_degree must be 1 to {MAX_DEGREE}, not {d}"))?
                }
                name => {
                    table.insert(name.to_string(), v.clone());
                }
            }
        }
        let sc: Scenario = table
            .try_into()
            .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
        sc.validate()?;
        cfg.validate().map_err(|e| e.to_string())?;
        Ok((sc, cfg))
    }

    /// The seed of run `r` of point `p`: splitmix64 of the three, so shards agree.
    pub fn run_seed(&self, p: usize, r: usize) -> u64 {
        let mut z = self.seed ^ ((p as u64) << 32) ^ r as u64;
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub(super) fn label(&self, p: usize) -> String {
        self.values(p)
            .iter()
            .map(|v| text_of(v).replace(',', ";"))
            .collect::<Vec<_>>()
            .join(",")
    }

    pub(super) fn header(&self) -> String {
        self.sweep
            .iter()
            .map(|s| s.parameter.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// A swept value as written in tables and legends: strings without their quotes.
pub(super) fn text_of(v: &toml::Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), String::from)
}

/// `--shard i/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn parse(s: &str) -> std::result::Result<Shard, String> {
        let (i, n) = s.split_once('/').ok_or("--shard takes i/N, e.g. 0/4")?;
        let (index, count) = (
            i.trim()
                .parse::<usize>()
                .map_err(|_| "--shard: i is not a number")?,
            n.trim()
                .parse::<usize>()
                .map_err(|_| "--shard: N is not a number")?,
        );
        if count == 0 || index >= count {
            return Err("--shard i/N needs 0 <= i < N".into());
        }
        Ok(Shard { index, count })
    }

    /// Whether run `r` of point `p` is this shard's: runs are dealt out round-robin.
    pub(super) fn owns(&self, spec: &Spec, p: usize, r: usize) -> bool {
        (p * spec.runs + r) % self.count == self.index
    }
}
