//! A dispersion spread over processes or machines: `--shard K/N` runs the
//! samples `K, K + N, K + 2N, ...` of the study (each sample's draws depend
//! on the seed, its number and the parameter's name alone, so a sample is
//! the same in every shard and in a run of the whole study) and writes a
//! part: a folder with
//!
//! - `part.json`: the shard, the study's description (every option that
//!   shapes its results, the parameters' values, the spec's fingerprint:
//!   a merge refuses parts that differ in any of them, naming it), what
//!   the finishing step needs, and the traced series of the first
//!   launches it ran (for `--plot`);
//! - `samples.bin`: its samples in sample order ([`super::stream`]'s
//!   records: the sample's number, its draws and its quantities, exact);
//! - `spec.toml`: the spec's text, for a study of a spec file (`--spec`),
//!   so that the merge needs no file but the parts.
//!
//! `launcher merge` ([`crate::cli::merge`]) reads the parts back.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Result};
use serde::{Deserialize, Serialize};

use super::dispersion::{Finish, Trace};
use super::scatter::{Dist, Scatter};
use super::Setup;
use crate::cli::args::DispersionArgs;
use crate::cli::outdir::Staging;

/// The part's description.
pub const PART: &str = "part.json";
/// The part's samples.
pub const SAMPLES: &str = "samples.bin";
/// The spec's text, for a study of a spec file.
pub const SPEC: &str = "spec.toml";
/// What `part.json` says it is.
pub const FORMAT: &str = "launcher dispersion part";
/// The version of the part's format.
pub const VERSION: u32 = 1;

/// Shard `index` of `count`: the samples `index, index + count, ...`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `K`, from 0.
    pub index: u64,
    /// `N`.
    pub count: u64,
}

impl Shard {
    /// The whole study.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether this is the whole study.
    pub fn whole(&self) -> bool {
        self.count == 1
    }

    /// The samples of this shard among `n`.
    pub fn len(&self, n: usize) -> usize {
        let (k, c) = (self.index as usize, self.count as usize);
        if k >= n {
            0
        } else {
            (n - k).div_ceil(c)
        }
    }

    /// The study's number of the shard's `i`-th sample.
    pub fn sample(&self, i: usize) -> usize {
        self.index as usize + i * self.count as usize
    }

    /// Refuses a shard without samples among `n`.
    pub fn check(&self, n: usize) -> Result<()> {
        if self.len(n) == 0 {
            bail!(
                "--shard {self}: a study of {n} samples has no sample {}; use at most {n} shards",
                self.index
            );
        }
        Ok(())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Reads `K/N` (`--shard`): `0 <= K < N`.
pub fn parse(s: &str) -> Result<Shard, String> {
    let bad = || format!("`{s}`: expected K/N, shard K (from 0) of N, such as 0/4");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let index: u64 = k.trim().parse().map_err(|_| bad())?;
    let count: u64 = n.trim().parse().map_err(|_| bad())?;
    if count == 0 || index >= count {
        return Err(format!(
            "`{s}`: K must be below N (the shards of N are 0/N to {}/N)",
            count.max(1) - 1
        ));
    }
    Ok(Shard { index, count })
}

/// A number as the text that reads back as it, bit for bit.
fn exact(v: f64) -> String {
    crate::cli::shortest::text(v)
}

/// The number [`exact`] wrote; `what` names it in the error.
fn read_exact(s: &str, what: &str) -> Result<f64> {
    s.parse()
        .map_err(|_| anyhow!("{what}: `{s}` is not a number"))
}

/// A scattered parameter as a part stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartScatter {
    /// The parameter (or group).
    pub name: String,
    /// `normal`, `truncnormal`, `lognormal` or `uniform`.
    pub dist: String,
    /// Its numbers, exact.
    pub values: Vec<String>,
}

impl PartScatter {
    fn of(s: &Scatter) -> Self {
        let (dist, values) = match s.dist {
            Dist::Normal { mean, sigma } => ("normal", vec![mean, sigma]),
            Dist::TruncNormal {
                mean,
                sigma,
                low,
                high,
            } => ("truncnormal", vec![mean, sigma, low, high]),
            Dist::LogNormal { mean, sigma } => ("lognormal", vec![mean, sigma]),
            Dist::Uniform { low, high } => ("uniform", vec![low, high]),
        };
        Self {
            name: s.name.clone(),
            dist: dist.into(),
            values: values.into_iter().map(exact).collect(),
        }
    }

    /// The scatter again.
    pub fn scatter(&self) -> Result<Scatter> {
        let what = format!("the scatter of `{}`", self.name);
        let v: Vec<f64> = (self.values.iter())
            .map(|x| read_exact(x, &what))
            .collect::<Result<_>>()?;
        let dist = match (self.dist.as_str(), v.as_slice()) {
            ("normal", &[mean, sigma]) => Dist::Normal { mean, sigma },
            ("truncnormal", &[mean, sigma, low, high]) => Dist::TruncNormal {
                mean,
                sigma,
                low,
                high,
            },
            ("lognormal", &[mean, sigma]) => Dist::LogNormal { mean, sigma },
            ("uniform", &[low, high]) => Dist::Uniform { low, high },
            _ => bail!("{what}: `{}` with {} numbers", self.dist, v.len()),
        };
        Ok(Scatter {
            name: self.name.clone(),
            dist,
        })
    }
}

/// The traced series of one launch, as a part stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartTrace {
    /// The sample.
    pub k: u64,
    /// Time of the event into the last phase, exact (none if it did not
    /// fire).
    pub t_entry: Option<String>,
    /// The points `[t, value]` of each traced series, exact.
    pub series: Vec<Vec<[String; 2]>>,
}

impl PartTrace {
    fn of(t: &Trace) -> Self {
        Self {
            k: t.k,
            t_entry: t.t_entry.map(exact),
            series: (t.series.iter())
                .map(|s| s.iter().map(|&(a, b)| [exact(a), exact(b)]).collect())
                .collect(),
        }
    }

    /// The trace again.
    pub fn trace(&self) -> Result<Trace> {
        let what = format!("the traced series of sample {}", self.k);
        Ok(Trace {
            k: self.k,
            t_entry: self
                .t_entry
                .as_deref()
                .map(|t| read_exact(t, &what))
                .transpose()?,
            series: (self.series.iter())
                .map(|s| {
                    s.iter()
                        .map(|[a, b]| Ok((read_exact(a, &what)?, read_exact(b, &what)?)))
                        .collect::<Result<Vec<_>>>()
                })
                .collect::<Result<_>>()?,
        })
    }
}

/// What the finishing step of the merge needs, beside the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartFinish {
    /// The model's name.
    pub model: String,
    /// Whether the model is a spec file's (its text in [`SPEC`]); else a
    /// built-in model.
    pub spec: bool,
    /// The spec's label in messages (its path when it was run).
    pub source: String,
    /// `--quantity` as given.
    pub quantity: Vec<String>,
    /// `--plot` as given.
    pub plot: Vec<String>,
    /// The scatter, every distribution resolved.
    pub scatter: Vec<PartScatter>,
    /// Whether it is the model's default scatter.
    pub defaults: bool,
    /// `--samples`.
    pub samples: u64,
    /// `--seed`.
    pub seed: u64,
    /// `--bins`.
    pub bins: u16,
    /// `--no-plots`.
    pub no_plots: bool,
    /// `--report`.
    pub report: bool,
    /// `--max-time`, exact.
    pub max_time: String,
    /// `--miss`: the map's file as given and its text, read again by the
    /// merge (absent without `--miss`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub miss: Option<PartMiss>,
}

/// The miss map of a sharded study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartMiss {
    /// The file as `--miss` named it (as the outputs of a whole run name it).
    pub file: String,
    /// Its text.
    pub text: String,
}

/// `part.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// The shard, `K/N`.
    pub shard: String,
    /// Samples in `samples.bin`.
    pub held: u64,
    /// The study's description: a merge refuses parts where any entry
    /// differs.
    pub study: BTreeMap<String, String>,
    /// What the merge's finishing step needs.
    pub finish: PartFinish,
    /// The traced series of the first launches of this shard.
    pub traces: Vec<PartTrace>,
}

/// FNV-1a, 64 bits: the fingerprint of a spec's text.
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The spec's text of the study's model: the spec file's, or the one the
/// built-in model was generated from.
fn spec_text(args: &DispersionArgs) -> Result<String> {
    match &args.study.spec {
        Some(path) => std::fs::read_to_string(path)
            .map_err(|e| anyhow!("cannot read `{}`: {e}", path.display())),
        None => Ok(crate::cli::find_spec(&args.study.model)?.2.to_string()),
    }
}

/// The entry of a study's description that holds its spec's fingerprint.
pub const FINGERPRINT: &str = "spec fingerprint";

/// Writes the part of shard `shard` into `staging` (whose [`SAMPLES`]
/// holds its samples) and commits it; the text to print.
pub fn write_part(
    mut staging: Staging,
    study: &Finish,
    setup: &Setup,
    args: &DispersionArgs,
    shard: Shard,
    traces: &[Trace],
) -> Result<String> {
    let info = &*study.info;
    let text = spec_text(args)?;
    let held = shard.len(study.n) as u64;
    let mut d = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        d.insert(k.to_string(), v);
    };
    put("program", env!("CARGO_PKG_VERSION").to_string());
    put("model", info.name.clone());
    put(FINGERPRINT, format!("fnv1a:{:016x}", fnv1a(&text)));
    put(
        "parameters",
        (info.params.iter())
            .map(|p| format!("{}={}", p.name, exact(setup.param(&p.name))))
            .collect::<Vec<_>>()
            .join(", "),
    );
    put("launch", format!("{:?}", setup.sim));
    put("starts", format!("{:?}", setup.starts));
    put(
        "--quantity",
        (study.quantities.iter())
            .map(|q| q.key.clone())
            .collect::<Vec<_>>()
            .join(", "),
    );
    put(
        "--scatter",
        (study.scatter.iter())
            .map(|s| format!("{}={:?}", s.name, s.dist))
            .collect::<Vec<_>>()
            .join(", "),
    );
    put("--samples", study.n.to_string());
    put("--seed", study.seed.to_string());
    put("--bins", study.bins.to_string());
    put("--plot", args.plot.join(", "));
    put("--no-plots", study.no_plots.to_string());
    put("--report", study.report.to_string());
    let miss = match (&study.miss, &args.miss) {
        (Some(map), Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow!("--miss: cannot read `{}`: {e}", path.display()))?;
            put(
                "--miss",
                format!("{} (fnv1a:{:016x})", map.file, fnv1a(&text)),
            );
            Some(PartMiss {
                file: map.file.clone(),
                text,
            })
        }
        _ => None,
    };
    let part = Part {
        format: FORMAT.into(),
        version: VERSION,
        shard: shard.to_string(),
        held,
        study: d,
        finish: PartFinish {
            model: info.name.clone(),
            spec: args.study.spec.is_some(),
            source: info.source.to_string(),
            quantity: args.study.quantity.clone(),
            plot: args.plot.clone(),
            scatter: study.scatter.iter().map(PartScatter::of).collect(),
            defaults: study.defaults,
            samples: study.n as u64,
            seed: study.seed,
            bins: args.bins,
            no_plots: study.no_plots,
            report: study.report,
            max_time: exact(study.max_time),
            miss,
        },
        traces: traces.iter().map(PartTrace::of).collect(),
    };
    let json = serde_json::to_string_pretty(&part)
        .map_err(|e| anyhow!("cannot write the part's description: {e}"))?;
    super::write(&staging.path(PART), &(json + "\n"))?;
    let mut files = vec![PART, SAMPLES];
    if args.study.spec.is_some() {
        super::write(&staging.path(SPEC), &text)?;
        files.push(SPEC);
    }
    crate::cli::outdir::check_interrupt()?;
    let dest = staging.dest().display().to_string();
    staging.commit()?;
    if args.study.quiet {
        return Ok(String::new());
    }
    Ok(format!(
        "dispersion of `{}`, shard {shard}: {held} of {} launches (samples {}, {}, ...), seed \
         {}\nwrote {dest}/: {}\nmerge the parts of every shard with `launcher merge PART... \
         --out DIR`\n",
        info.name,
        study.n,
        shard.sample(0),
        shard.sample(1),
        study.seed,
        files.join(", ")
    ))
}

/// Reads the part in the folder `dir`.
pub fn read_part(dir: &Path) -> Result<Part> {
    let path = dir.join(PART);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        anyhow!(
            "`{}` is not a part of a dispersion (cannot read `{}`: {e}); a part is the --out \
             folder of `launcher dispersion --shard K/N`",
            dir.display(),
            path.display()
        )
    })?;
    let part: Part = serde_json::from_str(&text)
        .map_err(|e| anyhow!("`{}`: not the description of a part: {e}", path.display()))?;
    if part.format != FORMAT || part.version != VERSION {
        bail!(
            "`{}`: a part of format `{}` version {}, this program reads `{FORMAT}` version \
             {VERSION}",
            path.display(),
            part.format,
            part.version
        );
    }
    Ok(part)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_samples_without_overlap() {
        for n in [2usize, 7, 12, 13] {
            for count in 1..=5u64 {
                let mut seen = vec![0; n];
                for index in 0..count {
                    let s = Shard { index, count };
                    for i in 0..s.len(n) {
                        seen[s.sample(i)] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "n {n}, {count} shards");
            }
        }
        assert_eq!(parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        assert!(parse("4/4").unwrap_err().contains("below N"));
        assert!(parse("1").unwrap_err().contains("K/N"));
        assert!(parse("0/0").is_err());
        assert!(Shard { index: 5, count: 8 }.check(5).is_err());
    }

    #[test]
    fn a_stored_scatter_and_trace_read_back_exactly() {
        let s = Scatter {
            name: "c_11".into(),
            dist: Dist::TruncNormal {
                mean: 4e5,
                sigma: 0.1 + 0.2,
                low: 0.0,
                high: f64::INFINITY,
            },
        };
        let back = PartScatter::of(&s).scatter().unwrap();
        assert_eq!(format!("{:?}", back.dist), format!("{:?}", s.dist));
        let t = Trace {
            k: 3,
            t_entry: Some(1.0 / 3.0),
            series: vec![vec![(0.1, -0.0), (f64::MIN_POSITIVE, 1e300)]],
        };
        let back = PartTrace::of(&t).trace().unwrap();
        assert_eq!(back.t_entry.unwrap().to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(back.series[0][0].1.to_bits(), (-0.0f64).to_bits());
        assert_eq!(back, t);
    }
}
