//! `launcher merge PART... --out DIR`: the parts of a dispersion run in
//! shards (`launcher dispersion --shard K/N`) made into the files of the
//! study run whole.
//!
//! The parts must be every shard of one study, once each: the same
//! description (options, parameters, the spec's fingerprint), the same
//! `N`, every `K` from 0 to `N - 1`; anything else is refused naming the
//! part. Their samples are put back in sample order (sample `k` is the
//! `k / N`-th of shard `k mod N`) into one stream, and the dispersion's own
//! finishing step ([`crate::cli::study::dispersion::finish`]) makes the
//! files from it, so they are those of the single run, byte for byte.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;

use super::outdir::{self, Staging};
use super::study::dispersion::{self, Finish, Trace, STREAM};
use super::study::shard::{self, Part, Shard, FINGERPRINT, SAMPLES, SPEC};
use super::study::stream::{self, Layout};

/// Options of `merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The parts: the --out folders of `launcher dispersion --shard K/N`,
    /// one for every K from 0 to N - 1, in any order.
    #[arg(value_name = "PART", required = true)]
    pub parts: Vec<PathBuf>,
    /// Output folder (replaced as a whole when the merge succeeds): the
    /// files of the study run whole.
    #[arg(long, value_name = "DIR", default_value = "out-dispersion")]
    pub out: PathBuf,
    /// Replace the output folder even if it holds files of its own.
    #[arg(long)]
    pub force: bool,
    /// Do not print the statistics and what was written.
    #[arg(long)]
    pub quiet: bool,
}

/// The first entry of `a`'s and `b`'s description that differs, with both
/// values (the first differing item of a list).
fn difference(a: &Part, b: &Part) -> Option<(String, String, String)> {
    let keys = a.study.keys().chain(b.study.keys());
    for k in keys {
        let (va, vb) = (a.study.get(k), b.study.get(k));
        if va == vb {
            continue;
        }
        let (va, vb) = (
            va.cloned().unwrap_or_default(),
            vb.cloned().unwrap_or_default(),
        );
        let (ia, ib): (Vec<&str>, Vec<&str>) = (va.split(", ").collect(), vb.split(", ").collect());
        if ia.len() == ib.len() && ia.len() > 1 {
            if let Some((x, y)) = ia.iter().zip(&ib).find(|(x, y)| x != y) {
                return Some((k.clone(), x.to_string(), y.to_string()));
            }
        }
        return Some((k.clone(), va, vb));
    }
    None
}

/// Runs `merge`; returns the text to print.
pub fn merge(args: &MergeArgs) -> Result<String> {
    let parts: Vec<(PathBuf, Part)> = (args.parts.iter())
        .map(|p| Ok((p.clone(), shard::read_part(p)?)))
        .collect::<Result<_>>()?;
    let (first_path, first) = &parts[0];
    let name = |p: &PathBuf| format!("`{}`", p.display());
    let shard_of = |path: &PathBuf, part: &Part| {
        shard::parse(&part.shard)
            .map_err(|e| anyhow!("{}: shard {e}", path.join(shard::PART).display()))
    };
    let count = shard_of(first_path, first)?.count;
    // Every shard once, of one study.
    let mut by_index: Vec<Option<usize>> = vec![None; count as usize];
    for (i, (path, part)) in parts.iter().enumerate() {
        if let Some((key, va, vb)) = difference(first, part) {
            bail!(
                "{} is a part of another study than {}: {key} `{vb}` against `{va}`",
                name(path),
                name(first_path)
            );
        }
        let s = shard_of(path, part)?;
        if s.count != count {
            bail!(
                "{} is shard {s} of another split than {} (shard {}): the parts of one merge \
                 are the N shards of one --shard K/N",
                name(path),
                name(first_path),
                first.shard
            );
        }
        if let Some(j) = by_index[s.index as usize] {
            bail!(
                "{} and {} are both shard {s}: give each shard once",
                name(&parts[j].0),
                name(path)
            );
        }
        by_index[s.index as usize] = Some(i);
    }
    let missing: Vec<String> = (0..count)
        .filter(|&k| by_index[k as usize].is_none())
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard {} of the study is missing (given: {}); a merge needs every shard from 0/{count} \
             to {}/{count}",
            missing.join(", "),
            (parts.iter())
                .map(|(p, part)| format!("{} from {}", part.shard, name(p)))
                .collect::<Vec<_>>()
                .join(", "),
            count - 1
        );
    }
    let order: Vec<&(PathBuf, Part)> = by_index.iter().flatten().map(|&i| &parts[i]).collect();

    // The model: the spec's text the part carries, or the built-in model
    // whose spec has the same fingerprint.
    let f = &first.finish;
    let want = first.study.get(FINGERPRINT).cloned().unwrap_or_default();
    let (model, text) = if f.spec {
        let path = first_path.join(SPEC);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| anyhow!("cannot read `{}`: {e}", path.display()))?;
        let model = launcher::spec_model::from_source(&text, &f.source)
            .map_err(|e| anyhow!("{e}"))
            .with_context(|| format!("the spec of the part {}", name(first_path)))?;
        (model, text)
    } else {
        let (_, _, text) = super::find_spec(&f.model)?;
        (super::open_model(&f.model, None)?, text.to_string())
    };
    let got = format!("fnv1a:{:016x}", shard::fnv1a(&text));
    if got != want {
        bail!(
            "{}: the model `{}` of this program (spec fingerprint {got}) is not the one the part \
             was run with ({want})",
            name(first_path),
            f.model
        );
    }
    let info = model.shared_info().clone();
    let cat = super::study::quantity::catalogue(&info);
    let quantities = cat.select(&f.quantity, &cat.dispersion, &info, "--quantity")?;
    let traced = dispersion::traced_of(&f.plot, f.no_plots, &info)?;
    let scatter = (f.scatter.iter())
        .map(|s| s.scatter())
        .collect::<Result<Vec<_>>>()?;
    let max_time: f64 = f
        .max_time
        .parse()
        .map_err(|_| anyhow!("{}: --max-time `{}`", name(first_path), f.max_time))?;
    let study = Finish {
        info,
        quantities,
        scatter,
        defaults: f.defaults,
        traced,
        n: f.samples as usize,
        seed: f.seed,
        bins: f.bins as usize,
        no_plots: f.no_plots,
        report: f.report,
        max_time,
        miss: None,
    };
    // The miss map the shards ran with, read from its text as they read it.
    let miss = (f.miss.as_ref())
        .map(|m| super::study::miss::parse(&m.text, &m.file, &study.quantities))
        .transpose()
        .with_context(|| format!("the miss map of the part {}", name(first_path)))?;
    let study = Finish { miss, ..study };
    let layout = Layout {
        draws: study.scatter.len(),
        values: study.quantities.len(),
    };
    // Every part holds its shard's samples, whole.
    let mut readers = Vec::new();
    for (path, part) in &order {
        let s = shard_of(path, part)?;
        let want = s.len(study.n) as u64;
        let file = path.join(SAMPLES);
        let held = stream::count(&file, layout)?;
        if held != want || part.held != want {
            bail!(
                "`{}` holds {held} samples; shard {s} of {} has {want}",
                file.display(),
                study.n
            );
        }
        readers.push(stream::Reader::open(&file, layout)?);
    }
    let mut traces: Vec<Trace> = Vec::new();
    for (_, part) in &order {
        for t in &part.traces {
            traces.push(t.trace()?);
        }
    }
    traces.sort_by_key(|t| t.k);

    outdir::check(&args.out, args.force)?;
    outdir::interrupts()?;
    let staging = Staging::new(&args.out, args.force)?;
    let merged = staging.scratch(STREAM);
    let mut writer = stream::Writer::create(&merged, layout)?;
    for k in 0..study.n as u64 {
        let j = (k % count) as usize;
        let r = readers[j].read()?.ok_or_else(|| {
            anyhow!(
                "`{}` ends before sample {k}",
                order[j].0.join(SAMPLES).display()
            )
        })?;
        if r.k != k {
            bail!(
                "`{}`: sample {} where sample {k} of shard {} belongs",
                order[j].0.join(SAMPLES).display(),
                r.k,
                Shard {
                    index: j as u64,
                    count
                }
            );
        }
        writer.push(r.k, r.entered, r.draws, r.values)?;
        if k % 4096 == 0 {
            outdir::check_interrupt()?;
        }
    }
    writer.finish()?;
    dispersion::finish(&study, &merged, &traces, staging, args.quiet)
}
