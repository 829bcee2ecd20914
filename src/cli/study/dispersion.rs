//! `launcher dispersion`: a Monte Carlo study of the rocket's disturbances
//! at the exit (for the launcher: its pitch, yaw and their rates from rest,
//! and its speed) under parameters that scatter in service.
//!
//! Each sample draws every scattered parameter from its distribution
//! ([`super::scatter`]: its own stream per sample and parameter), launches,
//! and keeps the quantities. Then, in sample order: the mean, the sample
//! standard deviation, the smallest and largest value and the percentiles
//! 1, 5, 25, 50, 75, 95 and 99 (linear interpolation between order
//! statistics) of each quantity, its histogram, and Pearson's correlation
//! of each quantity with each scattered parameter.
//!
//! Files: `samples.csv` (every sample: its draws and its quantities),
//! `statistics.csv`, `histograms.csv`, `correlation.csv`, and the plots
//! `histograms.svg` and `correlation.svg`.
//!
//! The samples go to disk as they finish ([`super::stream`]), and
//! [`finish`] makes every file from passes over them, so a study's memory
//! does not grow with `--samples`. With `--shard K/N` the study runs the
//! samples `K, K + N, ...` and writes them as a part ([`super::shard`]);
//! `launcher merge` puts the parts back in sample order and calls the same
//! [`finish`].

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use launcher::core::{final_phase, Envelope, Model, ModelInfo};

use super::plot::{self, Hist};
use super::probe::Plan;
use super::quantity::{Quantity, Series};
use super::scatter::{read_scatter_file, sample, Dist, Scatter};
use super::shard::Shard;
use super::stats::{percentile_by, Histogram};
use super::stream::{self, Layout, Moments, PairSums, Select};
use super::{cell, check_param, column, display_unit, field, num, write, Setup};
use crate::cli::args::DispersionArgs;
use crate::cli::outdir::{self, Staging};
use crate::cli::params::check_value;

/// The percentiles reported.
const PERCENTILES: [f64; 7] = [1.0, 5.0, 25.0, 50.0, 75.0, 95.0, 99.0];

/// Runs `dispersion`; returns the text to print.
pub fn dispersion(args: &DispersionArgs) -> Result<String> {
    super::check_threads(args.study.threads)?;
    let model = super::open_study_model(&args.study.model, args.study.spec.as_deref())?;
    dispersion_model(model, args)
}

/// Statistics of one series of values.
#[derive(Debug, Clone)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// The values at [`PERCENTILES`].
    pub percentiles: Vec<f64>,
    /// Finite values.
    pub n: usize,
}

impl Stat {
    /// The ranks (from 0, in the sorted finite values) that the
    /// percentiles of `n` values read.
    fn ranks(n: u64) -> Vec<u64> {
        let mut ranks = Vec::new();
        for p in PERCENTILES {
            percentile_by(n as usize, p, |i| {
                ranks.push(i as u64);
                0.0
            });
        }
        ranks
    }

    /// The statistics of a series from its moments and order statistics.
    fn of(m: &Moments, order: &Select) -> Self {
        let (min, max) = m.extremes();
        Self {
            mean: m.mean(),
            sd: m.sd(),
            min,
            max,
            percentiles: PERCENTILES
                .iter()
                .map(|&p| percentile_by(m.n as usize, p, |i| order.get(i as u64)))
                .collect(),
            n: m.n as usize,
        }
    }
}

/// What a dispersion's finishing step reads besides its samples: the same
/// for a study run whole and for the merge of its shards.
pub struct Finish {
    /// The model's description.
    pub info: Arc<ModelInfo>,
    /// The quantities measured, in the order of the samples' values.
    pub quantities: Vec<Quantity>,
    /// The scattered parameters, in the order of the samples' draws.
    pub scatter: Vec<Scatter>,
    /// Whether the scatter is the model's default one.
    pub defaults: bool,
    /// The series traced for `--plot`.
    pub traced: Vec<Series>,
    /// Samples of the study (all shards).
    pub n: usize,
    /// `--seed`.
    pub seed: u64,
    /// `--bins`.
    pub bins: usize,
    /// `--no-plots`.
    pub no_plots: bool,
    /// `--report`.
    pub report: bool,
    /// `--max-time` (for the warning about launches that never ended).
    pub max_time: f64,
    /// `--miss`: the map to the points of impact (a sharded study carries
    /// its text in each part, for the merge;
    /// it holds every sample's quantities in memory).
    pub miss: Option<super::miss::Map>,
}

/// The series of one of the first launches, traced for `--plot`.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The sample's number.
    pub k: u64,
    /// Time of the event into the last phase, if it fired.
    pub t_entry: Option<f64>,
    /// The points of each traced series.
    pub series: Vec<Vec<(f64, f64)>>,
}

impl Trace {
    fn of(k: usize, r: &super::Measured) -> Self {
        Self {
            k: k as u64,
            t_entry: r.t_entry,
            series: r.traces.iter().map(|t| t.points().collect()).collect(),
        }
    }
}

/// The scratch file of a run's samples, removed before the commit.
pub const STREAM: &str = "samples.stream";

/// The series `--plot` traces (none without it or with `--no-plots`).
pub fn traced_of(plot: &[String], no_plots: bool, info: &ModelInfo) -> Result<Vec<Series>> {
    Ok(if plot.is_empty() || no_plots {
        Vec::new()
    } else {
        crate::cli::plot::traced_series(&crate::cli::plot::figures(plot, info)?)
    })
}

fn dispersion_model(model: Model, args: &DispersionArgs) -> Result<String> {
    let setup = Setup::new(model, &args.study)?;
    let info = &*setup.info;
    let cat = &setup.catalogue;
    // Every check of the input before anything runs or is written.
    let quantities = cat.select(&args.study.quantity, &cat.dispersion, info, "--quantity")?;
    let mut scatter: Vec<Scatter> = Vec::new();
    if let Some(path) = &args.scatter_file {
        let units = |name: &str| crate::cli::params::unit_of(name, info).to_string();
        for s in read_scatter_file(path, &units)? {
            check_param(&s.name, info, &format!("{}:", path.display()))?;
            scatter.push(s);
        }
    }
    for s in &args.scatter {
        check_param(&s.name, info, "--scatter")?;
        let s = s.resolve(crate::cli::params::unit_of(&s.name, info))?;
        scatter.retain(|o| o.name != s.name);
        scatter.push(s);
    }
    let defaults = scatter.is_empty();
    if defaults {
        for (n, d) in &cat.scatter {
            let dist = Dist::parse(d).map_err(anyhow::Error::msg)?;
            scatter.push(Scatter {
                name: n.clone(),
                dist,
            });
        }
    }
    if scatter.is_empty() {
        bail!(
            "model `{}` has no default scatter: give the parameters that scatter with --scatter \
             NAME=normal:MEAN:SIGMA or NAME=uniform:LOW:HIGH, or --scatter-file",
            info.name
        );
    }
    for (k, s) in scatter.iter().enumerate() {
        if scatter[..k].iter().any(|o| o.name == s.name) {
            bail!("{}: given twice in the scatter file", s.name);
        }
    }
    // A distribution that can cross a declared bound is refused before any
    // launch (a truncated one is truncated at the bounds it was written
    // without).
    for s in &mut scatter {
        s.dist = within_bounds(s, info)?;
    }
    let n = args.samples as usize;
    let seed = args.seed;
    // Every draw (each a function of the seed, the sample's number and the
    // parameter's name alone, made again for its launch) checked against
    // the parameter's bounds before any launch.
    check_draws(&scatter, seed, n, info)?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    shard.check(n)?;
    let miss = (args.miss.as_deref())
        .map(|p| super::miss::read(p, &quantities))
        .transpose()?;
    outdir::check(&args.out, args.study.force)?;

    let plan = Plan::new(&quantities, final_phase(info), Vec::new(), 2);
    // `--plot`: the series of the first launches, traced.
    let traced = traced_of(&args.plot, args.study.no_plots, info)?;
    let plan_traced = Plan::new(
        &quantities,
        final_phase(info),
        traced.clone(),
        Envelope::DEFAULT_CAPACITY,
    );
    outdir::interrupts()?;
    let mut staging = Staging::new(&args.out, args.study.force)?;
    let layout = Layout {
        draws: scatter.len(),
        values: quantities.len(),
    };
    let stream_path = if shard.whole() {
        staging.scratch(STREAM)
    } else {
        staging.path(super::shard::SAMPLES)
    };
    let mut writer = stream::Writer::create(&stream_path, layout)?;
    let mut traces: Vec<Trace> = Vec::new();
    stream::run_stream(
        &setup.model,
        shard.len(n),
        args.study.threads,
        "dispersion",
        |m, i| {
            let k = shard.sample(i);
            let draw: Vec<f64> = scatter.iter().map(|s| sample(s, seed, k as u64)).collect();
            let over: Vec<(&str, f64)> = scatter
                .iter()
                .zip(&draw)
                .map(|(s, &v)| (s.name.as_str(), v))
                .collect();
            let p = if k < TRACED_LAUNCHES && !traced.is_empty() {
                &plan_traced
            } else {
                &plan
            };
            let r = setup
                .measure(m, p, &quantities, &over)
                .with_context(|| format!("sample {k} (seed {seed})"))?;
            Ok((k, draw, r))
        },
        |_, (k, draw, r)| {
            let values: Vec<f64> = r.values.iter().map(|v| v.0).collect();
            writer.push(k as u64, r.entered, &draw, &values)?;
            if k < TRACED_LAUNCHES && !traced.is_empty() {
                traces.push(Trace::of(k, &r));
            }
            Ok(())
        },
    )?;
    writer.finish()?;
    let study = Finish {
        info: setup.info.clone(),
        quantities,
        scatter,
        defaults,
        traced,
        n,
        seed,
        bins: args.bins as usize,
        no_plots: args.study.no_plots,
        report: args.study.report,
        max_time: args.study.max_time,
        miss,
    };
    if !shard.whole() {
        return super::shard::write_part(staging, &study, &setup, args, shard, &traces);
    }
    finish(&study, &stream_path, &traces, staging, args.study.quiet)
}

/// The finishing step of a dispersion: every file and the printed text
/// from the samples in the file `samples` (in sample order, every sample
/// of the study; removed before the commit), `traces` (the first
/// launches' traced series) and the study's description, staged in
/// `staging` and committed. A study run whole and the merge of its shards
/// both end here, so they write the same files.
pub fn finish(
    study: &Finish,
    samples: &Path,
    traces: &[Trace],
    mut staging: Staging,
    quiet: bool,
) -> Result<String> {
    let info = &*study.info;
    let cat = super::quantity::catalogue(info);
    let (quantities, scatter) = (&study.quantities, &study.scatter);
    let (n, seed, defaults, traced) = (study.n, study.seed, study.defaults, &study.traced);
    let (np, nq) = (scatter.len(), quantities.len());
    let layout = Layout {
        draws: np,
        values: nq,
    };
    // The pairs of quantities drawn against each other: the hits.
    let pairs: Vec<(usize, usize)> = (cat.joint.iter())
        .filter_map(|(a, b)| {
            let ka = quantities.iter().position(|q| q.key == *a)?;
            let kb = quantities.iter().position(|q| q.key == *b)?;
            Some((ka, kb))
        })
        .collect();
    // Series `s`: the draws of parameter `s`, then the quantity `s - np`.
    let at = |r: &stream::Record, s: usize| {
        if s < np {
            r.draws[s]
        } else {
            r.values[s - np]
        }
    };
    // Pass 1: samples.csv, the sums, the extremes, the first points of
    // the hits.
    let mut moments = vec![Moments::default(); np + nq];
    let mut sums = vec![PairSums::default(); nq * np];
    let mut joint = vec![PairSums::default(); pairs.len()];
    let mut hit_points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); pairs.len()];
    let mut missed = 0usize;
    let mut miss =
        (study.miss.as_ref()).map(|map| super::miss::Streamed::new(map, staging.path("miss.csv")));
    if let Some(m) = &mut miss {
        m.begin(1)?;
    }
    let csv_path = staging.path("samples.csv");
    let cannot = |e: std::io::Error| anyhow!("cannot write `{}`: {e}", csv_path.display());
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&csv_path).map_err(cannot)?);
    csv.write_all(samples_header(scatter, quantities).as_bytes())
        .map_err(cannot)?;
    let mut line = String::new();
    let mut next = 0u64;
    let count = stream::scan(samples, layout, |r| {
        if r.k != next {
            bail!(
                "`{}`: sample {} where sample {next} belongs",
                samples.display(),
                r.k
            );
        }
        next += 1;
        line.clear();
        sample_row(&mut line, r.k, r.draws, r.values);
        csv.write_all(line.as_bytes()).map_err(cannot)?;
        missed += usize::from(!r.entered);
        if let Some(m) = &mut miss {
            m.add(1, r.values)?;
        }
        for (s, m) in moments.iter_mut().enumerate() {
            m.add(at(&r, s));
        }
        for q in 0..nq {
            for p in 0..np {
                sums[q * np + p].add(r.draws[p], r.values[q]);
            }
        }
        for (j, &(a, b)) in pairs.iter().enumerate() {
            let (x, y) = (r.values[a], r.values[b]);
            joint[j].add(x, y);
            if x.is_finite() && y.is_finite() && hit_points[j].len() < HIT_POINTS {
                hit_points[j].push((x, y));
            }
        }
        Ok(())
    })?;
    csv.flush().map_err(cannot)?;
    drop(csv);
    if let Some(m) = &mut miss {
        m.end(1)?;
    }
    if count != n as u64 {
        bail!(
            "`{}` holds {count} samples of the study's {n}",
            samples.display()
        );
    }
    // Pass 2 on: the squares about the means, the histograms, the shares
    // inside the ellipses (pass 3, once the covariances are known) and
    // the order statistics until every one is found.
    let mut order: Vec<Select> = moments
        .iter()
        .map(|m| Select::new(m.n, &Stat::ranks(m.n)))
        .collect();
    let mut hists: Vec<Histogram> = moments[np..]
        .iter()
        .map(|m| {
            let (lo, hi) = m.extremes();
            Histogram::over((m.n > 0).then_some((lo, hi)), study.bins)
        })
        .collect();
    let mut ellipses: Vec<(usize, usize, Option<Ellipse>)> = Vec::new();
    let mut pass = 2;
    while pass <= 3
        || order.iter().any(Select::pending)
        || miss.as_ref().is_some_and(|m| m.needs(pass))
    {
        if pass == 3 {
            ellipses = (pairs.iter().zip(&joint))
                .map(|(&(a, b), sums)| (a, b, Ellipse::of_sums(sums)))
                .collect();
        }
        order.iter_mut().for_each(Select::begin);
        if let Some(m) = &mut miss {
            m.begin(pass)?;
        }
        outdir::check_interrupt()?;
        stream::scan(samples, layout, |r| {
            if let Some(m) = &mut miss {
                m.add(pass, r.values)?;
            }
            for (s, o) in order.iter_mut().enumerate() {
                o.add(at(&r, s));
            }
            if pass == 2 {
                for (s, m) in moments.iter_mut().enumerate() {
                    m.add_square(at(&r, s));
                }
                for q in 0..nq {
                    for p in 0..np {
                        sums[q * np + p].add_products(r.draws[p], r.values[q]);
                    }
                }
                for (j, &(a, b)) in pairs.iter().enumerate() {
                    joint[j].add_products(r.values[a], r.values[b]);
                }
                for (h, &x) in hists.iter_mut().zip(r.values) {
                    if x.is_finite() {
                        h.add(x);
                    }
                }
            }
            if pass == 3 {
                for (a, b, e) in ellipses.iter_mut() {
                    if let Some(e) = e {
                        e.count_pair(r.values[*a], r.values[*b]);
                    }
                }
            }
            Ok(())
        })?;
        order.iter_mut().for_each(Select::end);
        if let Some(m) = &mut miss {
            m.end(pass)?;
        }
        pass += 1;
    }
    std::fs::remove_file(samples)
        .map_err(|e| anyhow!("cannot remove `{}`: {e}", samples.display()))?;
    for e in ellipses.iter_mut().filter_map(|(_, _, e)| e.as_mut()) {
        e.shares();
    }
    let all: Vec<Stat> = moments
        .iter()
        .zip(&order)
        .map(|(m, o)| Stat::of(m, o))
        .collect();
    let (drawn, stats) = (&all[..np], &all[np..]);
    let corr: Vec<Vec<f64>> = (0..nq)
        .map(|q| (0..np).map(|p| sums[q * np + p].correlation()).collect())
        .collect();
    let fits: Vec<Option<Fit>> = (0..nq)
        .map(|q| {
            let lines: Vec<Option<(f64, f64)>> = (0..np).map(|p| sums[q * np + p].line()).collect();
            fit(scatter, &stats[q], &corr[q], &lines)
        })
        .collect();
    let peaks: Vec<f64> = moments[np..].iter().map(|m| m.peak).collect();

    write(
        &staging.path("statistics.csv"),
        &statistics_csv(scatter, drawn, quantities, stats),
    )?;
    write(
        &staging.path("histograms.csv"),
        &histograms_csv(quantities, &hists),
    )?;
    write(
        &staging.path("correlation.csv"),
        &correlation_csv(scatter, quantities, &corr),
    )?;
    let mut files: Vec<String> = [
        "samples.csv",
        "statistics.csv",
        "histograms.csv",
        "correlation.csv",
    ]
    .map(String::from)
    .to_vec();
    if !ellipses.is_empty() {
        write(
            &staging.path("ellipses.csv"),
            &ellipses_csv(quantities, &ellipses),
        )?;
        files.push("ellipses.csv".into());
    }
    let scatter_text = scatter
        .iter()
        .map(|s| format!("{} {}", s.name, s.dist.text()))
        .collect::<Vec<_>>()
        .join(", ");
    if !study.no_plots {
        outdir::check_interrupt()?;
        let panels: Vec<Hist> = quantities
            .iter()
            .zip(&hists)
            .zip(stats)
            .enumerate()
            .map(|(k, ((q, h), st))| {
                let (scale, unit) = display_unit(&q.unit, st.min.abs().max(st.max.abs()));
                let (x0, x1) = (
                    h.lo * scale,
                    (h.lo + h.width * h.counts.len() as f64) * scale,
                );
                let fit = fits[k].as_ref();
                let overlay = fit.map(|f| {
                    (0..=400)
                        .map(|i| {
                            let x = x0 + (x1 - x0) * i as f64 / 400.0;
                            (x, f.density(x / scale) / scale)
                        })
                        .collect()
                });
                let why = fit.map_or("no density drawn: none fits".to_string(), |f| {
                    f.what.clone()
                });
                Hist {
                    title: q.label.clone(),
                    x_label: column(&q.key, &unit),
                    lo: h.lo * scale,
                    width: h.width * scale,
                    counts: h.counts.clone(),
                    overlay,
                    note: format!(
                        "mean {}, σ {}\nred: {why}",
                        num(st.mean * scale),
                        num(st.sd * scale)
                    ),
                }
            })
            .collect();
        plot::histograms(
            &staging.path("histograms.svg"),
            &format!("Dispersion of `{}`: {n} launches, seed {seed}", info.name),
            &format!(
                "scattered: {scatter_text}; red: the density of the drawn distributions' effect, \
                 where one fits"
            ),
            &panels,
        )?;
        plot::matrix(
            &staging.path("correlation.svg"),
            "Correlation of each quantity with each scattered parameter",
            &format!("Pearson's r over {n} launches (seed {seed})"),
            &quantities.iter().map(|q| q.key.clone()).collect::<Vec<_>>(),
            &scatter.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
            &corr,
        )?;
        files.push("histograms.svg".into());
        files.push("correlation.svg".into());
        for (j, &series) in traced.iter().enumerate() {
            let name = crate::cli::plot::series_name(series, info);
            let file = format!("{name}.svg");
            draw_traced(&staging.path(&file), info, series, j, traces)?;
            files.push(file);
        }
        if !ellipses.is_empty() {
            draw_hits(
                &staging.path("hits.svg"),
                &format!("The hits' disturbances at the exit: {n} launches, seed {seed}"),
                quantities,
                &hit_points,
                &peaks,
                &ellipses,
            )?;
            files.push("hits.svg".into());
        }
    }
    let miss_text = match (&study.miss, miss.map(super::miss::Streamed::finish)) {
        (Some(map), Some(values)) => {
            let title = format!("The points of impact: {n} launches, seed {seed}");
            let (written, text) = super::miss::stage(
                &mut staging,
                map,
                quantities,
                &values,
                !study.no_plots,
                &title,
            )?;
            files.extend(written);
            text
        }
        _ => String::new(),
    };
    if study.report {
        crate::cli::report::write_study_page(&mut staging, "dispersion")?;
        files.push(crate::cli::report::FILE.into());
    }
    outdir::check_interrupt()?;
    let dest = staging.dest().display().to_string();
    staging.commit()?;
    if missed > 0 {
        crate::cli::say::warn(&format!(
            "{missed} of {n} launches never entered the last phase within --max-time {} \
             s: their quantities at that event are left out of the statistics",
            study.max_time
        ));
    }
    if quiet {
        return Ok(String::new());
    }
    let mut text = format!(
        "dispersion of `{}`: {n} launches, seed {seed}{}\nscattered: {scatter_text}\n\n",
        info.name,
        if defaults {
            " (the model's default scatter)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        text,
        "{:<26} {:>11} {:>11} {:>11} {:>11} {:>11}  unit",
        "quantity", "mean", "sigma", "p5", "p50", "p95"
    );
    for (q, st) in quantities.iter().zip(stats) {
        let (scale, unit) = display_unit(&q.unit, st.min.abs().max(st.max.abs()));
        let _ = writeln!(
            text,
            "{:<26} {:>11} {:>11} {:>11} {:>11} {:>11}  {unit}",
            q.key,
            num(st.mean * scale),
            num(st.sd * scale),
            num(st.percentiles[1] * scale),
            num(st.percentiles[3] * scale),
            num(st.percentiles[5] * scale)
        );
    }
    let _ = writeln!(
        text,
        "\ncorrelation (Pearson's r) with each scattered parameter:"
    );
    let _ = write!(text, "{:<26}", "");
    for s in scatter {
        let _ = write!(text, " {:>9}", s.name);
    }
    text.push('\n');
    for (q, row) in quantities.iter().zip(&corr) {
        let _ = write!(text, "{:<26}", q.key);
        for r in row {
            let _ = write!(
                text,
                " {:>9}",
                if r.is_finite() {
                    format!("{r:+.3}")
                } else {
                    "-".into()
                }
            );
        }
        text.push('\n');
    }
    text.push_str(&miss_text);
    let _ = writeln!(text, "\nwrote {dest}/: {}", files.join(", "));
    Ok(text)
}

/// Launches whose series `--plot` draws.
const TRACED_LAUNCHES: usize = 12;

/// The series `series` (the `j`-th traced) of the first launches against
/// time, one curve each, the event into the last phase marked.
fn draw_traced(
    path: &std::path::Path,
    info: &ModelInfo,
    series: Series,
    j: usize,
    traces: &[Trace],
) -> Result<()> {
    let (name, unit) = series.name_unit(info);
    let shown: Vec<&Trace> = traces.iter().take(TRACED_LAUNCHES).collect();
    // The largest magnitude of each curve's points (which hold its
    // extremes), the largest of the curves.
    let peak = (shown.iter())
        .filter_map(|r| {
            let points = r.series.get(j)?;
            (!points.is_empty()).then(|| points.iter().fold(0.0, |m: f64, p| m.max(p.1.abs())))
        })
        .fold(0.0, f64::max);
    let (scale, shown_unit) = display_unit(&unit, peak);
    let n = shown.len();
    let curves: Vec<plot::Curve> = (shown.iter().enumerate())
        .map(|(k, r)| {
            let points: Vec<(f64, f64)> = (r.series.get(j).into_iter())
                .flat_map(|t| t.iter().copied())
                .map(|(t, v)| (t, v * scale))
                .collect();
            let mark = r.t_entry.and_then(|te| {
                let i = points.partition_point(|p| p.0 < te);
                points.get(i).map(|p| (te, p.1))
            });
            plot::Curve {
                label: format!("sample {k}"),
                points,
                mark,
                shade: if n > 1 {
                    k as f64 / (n - 1) as f64
                } else {
                    0.5
                },
            }
        })
        .collect();
    let sign = crate::cli::plot::sign(info, series);
    let mut y_label = match series {
        Series::Rate(_) => format!("{name} [{shown_unit}]"),
        _ => format!("{name} from rest [{shown_unit}]"),
    };
    if !sign.is_empty() {
        y_label.push_str(&format!(", {sign}"));
    }
    plot::family(
        path,
        &format!("{name} against time: the first {n} launches of the dispersion"),
        "one curve per launch; dots: the event into the last phase",
        "t [s]",
        &y_label,
        &curves,
    )
}

/// Share of a bivariate normal inside its `k` sigma ellipse: `1 - exp(-k^2/2)`.
fn normal_inside(k: f64) -> f64 {
    1.0 - (-0.5 * k * k).exp()
}

/// The sample mean and covariance of two quantities (pairs where both are
/// finite), their sigma ellipses (the points at Mahalanobis distance `k`)
/// and the share of the launches inside each.
#[derive(Debug, Clone, PartialEq)]
struct Ellipse {
    n: usize,
    mean: (f64, f64),
    /// `s_xx`, `s_yy`, `s_xy` (`n - 1`).
    cov: (f64, f64, f64),
    /// Half-axes (square roots of the covariance's eigenvalues), larger
    /// first, and the angle of the larger from the x axis.
    axes: (f64, f64),
    angle: f64,
    /// Share of the launches inside the 1 and the 2 sigma ellipse.
    inside: [f64; 2],
}

impl Ellipse {
    /// The ellipses of the pairs whose sums these are (both passes), the
    /// shares inside still to count ([`Ellipse::count`] on every sample,
    /// then [`Ellipse::shares`]).
    fn of_sums(p: &PairSums) -> Option<Self> {
        let n = p.n as usize;
        if n < 3 {
            return None;
        }
        let nf = n as f64;
        let (mx, my) = p.means();
        let (sxx, syy, sxy) = (p.sxx / (nf - 1.0), p.syy / (nf - 1.0), p.sxy / (nf - 1.0));
        let det = sxx * syy - sxy * sxy;
        // A degenerate pair (one constant, or one a multiple of the other)
        // has no ellipse.
        if det <= 1e-12 * sxx * syy || det <= 0.0 {
            return None;
        }
        let half = 0.5 * (sxx + syy);
        let root = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
        let (l1, l2) = (half + root, (half - root).max(0.0));
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        Some(Self {
            n,
            mean: (mx, my),
            cov: (sxx, syy, sxy),
            axes: (l1.sqrt(), l2.sqrt()),
            angle,
            inside: [0.0; 2],
        })
    }

    /// The squared Mahalanobis distance of `(a, b)`.
    fn d2(&self, (a, b): (f64, f64)) -> f64 {
        let (sxx, syy, sxy) = self.cov;
        let det = sxx * syy - sxy * sxy;
        let (dx, dy) = (a - self.mean.0, b - self.mean.1);
        (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det
    }

    /// Counts the sample of quantities `values` inside the 1 and 2 sigma
    /// ellipses of the pair `(a, b)` (in `inside` until [`Ellipse::shares`]).
    fn count_pair(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            let d2 = self.d2((x, y));
            for (i, k) in [1.0f64, 2.0].iter().enumerate() {
                if d2 <= k * k {
                    self.inside[i] += 1.0;
                }
            }
        }
    }

    /// The counts of [`Ellipse::count_pair`] as shares of the pairs.
    fn shares(&mut self) {
        let nf = self.n as f64;
        self.inside = self.inside.map(|c| c / nf);
    }

    /// The `k` sigma ellipse as a closed curve of `m` points.
    fn curve(&self, k: f64, m: usize) -> Vec<(f64, f64)> {
        let (c, s) = (self.angle.cos(), self.angle.sin());
        (0..=m)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / m as f64;
                let (u, v) = (k * self.axes.0 * t.cos(), k * self.axes.1 * t.sin());
                (self.mean.0 + c * u - s * v, self.mean.1 + s * u + c * v)
            })
            .collect()
    }
}

fn ellipses_csv(quantities: &[Quantity], ellipses: &[(usize, usize, Option<Ellipse>)]) -> String {
    let mut s = String::from(
        "x,y,x unit,y unit,n,mean x,mean y,sigma x,sigma y,correlation,half-axis 1,half-axis 2,\
         angle of axis 1 [rad],inside 1 sigma,inside 2 sigma,normal inside 1 sigma,normal inside \
         2 sigma\n",
    );
    for (a, b, e) in ellipses {
        let (qa, qb) = (&quantities[*a], &quantities[*b]);
        let _ = write!(
            s,
            "{},{},{},{}",
            qa.key,
            qb.key,
            field(&qa.unit),
            field(&qb.unit)
        );
        match e {
            Some(e) => {
                let (sx, sy) = (e.cov.0.sqrt(), e.cov.1.sqrt());
                let _ = writeln!(
                    s,
                    ",{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    e.n,
                    cell(e.mean.0),
                    cell(e.mean.1),
                    cell(sx),
                    cell(sy),
                    cell(e.cov.2 / (sx * sy)),
                    cell(e.axes.0),
                    cell(e.axes.1),
                    cell(e.angle),
                    cell(e.inside[0]),
                    cell(e.inside[1]),
                    cell(normal_inside(1.0)),
                    cell(normal_inside(2.0))
                );
            }
            None => s.push_str(",0,,,,,,,,,,,,\n"),
        }
    }
    s
}

/// Launches drawn as points of the hits.
const HIT_POINTS: usize = 5000;

/// The joint scatter of each pair with its 1 and 2 sigma ellipses (the
/// first [`HIT_POINTS`] launches where both are finite drawn, `points`;
/// the ellipses and shares from all). `peaks`: the largest magnitude of
/// each quantity.
fn draw_hits(
    path: &std::path::Path,
    title: &str,
    quantities: &[Quantity],
    points: &[Vec<(f64, f64)>],
    peaks: &[f64],
    ellipses: &[(usize, usize, Option<Ellipse>)],
) -> Result<()> {
    let panels: Vec<plot::Joint> = (ellipses.iter().zip(points))
        .map(|((a, b, e), points)| {
            let (qa, qb) = (&quantities[*a], &quantities[*b]);
            let (sa, ua) = display_unit(&qa.unit, peaks[*a]);
            let (sb, ub) = display_unit(&qb.unit, peaks[*b]);
            let points = (points.iter()).map(|(x, y)| (x * sa, y * sb)).collect();
            let scaled =
                |c: Vec<(f64, f64)>| c.into_iter().map(|(x, y)| (x * sa, y * sb)).collect();
            let (ellipses, note) = match e {
                Some(e) => (
                    vec![
                        ("1 σ".to_string(), scaled(e.curve(1.0, 200))),
                        ("2 σ".to_string(), scaled(e.curve(2.0, 200))),
                    ],
                    format!(
                        "red: 1 σ ellipse, {:.1} % of the launches inside (a normal: {:.1} %)\n\
                         orange: 2 σ, {:.1} % inside (a normal: {:.1} %)\n\
                         mean {} {ua}, {} {ub}; r = {:.3}",
                        100.0 * e.inside[0],
                        100.0 * normal_inside(1.0),
                        100.0 * e.inside[1],
                        100.0 * normal_inside(2.0),
                        num(e.mean.0 * sa),
                        num(e.mean.1 * sb),
                        e.cov.2 / (e.cov.0 * e.cov.1).sqrt()
                    ),
                ),
                None => (
                    Vec::new(),
                    "no ellipse: one of the two does not vary, or they vary as one".to_string(),
                ),
            };
            plot::Joint {
                title: format!("{} against {}", qb.label, qa.label),
                x_label: column(&qa.key, &ua),
                y_label: column(&qb.key, &ub),
                points,
                ellipses,
                note,
            }
        })
        .collect();
    plot::joint(
        path,
        title,
        "each dot one launch; the ellipses hold the points at 1 and 2 standard deviations in the \
         Mahalanobis sense of the sample covariance",
        &panels,
    )
}

/// Share of a quantity's variance one parameter must explain (`r^2`) for
/// the quantity to be that parameter's distribution seen through a
/// straight line.
const DOMINANT_R2: f64 = 0.9;
/// At most this share of a quantity's variance may go with parameters
/// that are not normal for the quantity to count as normal.
const NOT_NORMAL_R2: f64 = 0.02;
/// A truncated normal that keeps at least this share of its normal is a
/// normal for the overlay.
const NEARLY_WHOLE: f64 = 0.999;

/// The density that fits a quantity's draws: a normal where every scattered
/// parameter is normal (a smooth function of normals, near its mean a
/// straight line, is normal), else the distribution of the one parameter
/// that explains at least [`DOMINANT_R2`] of its variance seen through
/// the least-squares line `y = a + b p`; none otherwise.
struct Fit {
    /// The density of the quantity at `y`.
    density: Box<dyn Fn(f64) -> f64>,
    /// In words.
    what: String,
}

impl Fit {
    fn density(&self, y: f64) -> f64 {
        (self.density)(y)
    }
}

fn fit(scatter: &[Scatter], st: &Stat, r: &[f64], lines: &[Option<(f64, f64)>]) -> Option<Fit> {
    if st.n == 0 {
        return None;
    }
    let (m, sd) = (st.mean, st.sd);
    if !(sd > 0.0 && sd.is_finite()) {
        return None;
    }
    let normal = |d: &Dist| match *d {
        Dist::Normal { .. } => true,
        Dist::TruncNormal {
            mean,
            sigma,
            low,
            high,
        } => super::scatter::kept_share(mean, sigma, low, high) >= NEARLY_WHOLE,
        _ => false,
    };
    // The share of the variance that goes with the parameters that are not
    // normal (r^2 of each, uncorrelated draws).
    let other: f64 = (scatter.iter().zip(r))
        .filter(|(s, _)| !normal(&s.dist))
        .map(|(_, r)| r * r)
        .sum();
    if other <= NOT_NORMAL_R2 {
        let d = Dist::Normal { mean: m, sigma: sd };
        let what = if other == 0.0 {
            "normal of the same mean and σ (every parameter normal)".to_string()
        } else {
            format!(
                "normal of the same mean and σ (the parameters that are not normal: r² = {other:.3})"
            )
        };
        return Some(Fit {
            density: Box::new(move |y| d.density(y)),
            what,
        });
    }
    let (p, r2) = (r.iter().map(|r| r * r).enumerate())
        .filter(|(_, r2)| r2.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if r2 < DOMINANT_R2 {
        return None;
    }
    let (a, b) = lines[p]?;
    if b == 0.0 || !b.is_finite() {
        return None;
    }
    let d = scatter[p].dist;
    Some(Fit {
        density: Box::new(move |y| d.density((y - a) / b) / b.abs()),
        what: format!(
            "{} {} through its line (r² = {:.3})",
            scatter[p].name,
            d.text().split(':').next().unwrap_or(""),
            r2
        ),
    })
}

/// The distribution of `s` for the bounds its parameter (or every member
/// of its group) declares: truncated at them if written `truncnormal`
/// without ends, refused if its draws can break them.
fn within_bounds(s: &Scatter, info: &ModelInfo) -> Result<Dist> {
    let mut dist = s.dist;
    for (member, _) in crate::cli::params::expand(&s.name, 0.0, info) {
        let Some(p) = info.params.iter().find(|p| p.name == member) else {
            continue;
        };
        let of = if member == s.name {
            format!("`{member}`")
        } else {
            format!("`{member}` (of the group `{}`)", s.name)
        };
        let at = format!("{}:{}", info.source, p.line);
        dist = dist.within(&p.bounds).map_err(|e| {
            anyhow!(
                "scatter {}={}: {e} (the bounds of {of}, declared at {at})",
                s.name,
                s.dist.text()
            )
        })?;
        if let Some(why) = dist.crosses(&p.bounds) {
            let (m, sd) = (s.dist.mean(), s.dist.sigma());
            let instead = match s.dist {
                Dist::Normal { .. } | Dist::LogNormal { .. } => format!(
                    "; write `truncnormal:{m}:{sd}` for the normal truncated at the bounds{}",
                    if p.bounds.max.is_none() && m > 0.0 {
                        format!(", or `lognormal:{m}:{sd}` for a spread that stays positive")
                    } else {
                        String::new()
                    }
                ),
                _ => "; choose a range within the bounds".to_string(),
            };
            bail!(
                "scatter {}={}: refused before any launch: {why}, declared for {of} at \
                 {at}{instead}",
                s.name,
                s.dist.text()
            );
        }
    }
    Ok(dist)
}

/// Checks the draws of every sample (`n` of them) against the bounds of
/// its parameter: the first draw out of bounds is refused, with the
/// sample, the distribution, the bound and how many of the parameter's
/// draws cross it.
fn check_draws(scatter: &[Scatter], seed: u64, n: usize, info: &ModelInfo) -> Result<()> {
    for s in scatter {
        let mut refused = (0..n).filter_map(|k| {
            check_value(&s.name, sample(s, seed, k as u64), info)
                .err()
                .map(|e| (k, e))
        });
        if let Some((k, e)) = refused.next() {
            let more = refused.count();
            bail!(
                "{} {}: the draw of sample {k} (seed {seed}) is refused before any launch: \
                 {e}{}; choose a distribution within the bounds",
                s.name,
                s.dist.text(),
                if more > 0 {
                    format!(" (and {more} more of the {n} draws)")
                } else {
                    String::new()
                }
            );
        }
    }
    Ok(())
}

/// The header of `samples.csv`.
fn samples_header(scatter: &[Scatter], quantities: &[Quantity]) -> String {
    let mut s = String::from("sample");
    for p in scatter {
        let _ = write!(s, ",{}", field(&p.name));
    }
    for q in quantities {
        let _ = write!(s, ",{}", field(&column(&q.key, &q.unit)));
    }
    s.push('\n');
    s
}

/// One line of `samples.csv`.
fn sample_row(s: &mut String, k: u64, draws: &[f64], values: &[f64]) {
    let _ = write!(s, "{k}");
    for v in draws.iter().chain(values) {
        let _ = write!(s, ",{}", cell(*v));
    }
    s.push('\n');
}

fn statistics_csv(
    scatter: &[Scatter],
    drawn: &[Stat],
    quantities: &[Quantity],
    stats: &[Stat],
) -> String {
    let mut s = String::from("kind,name,unit,distribution,n,mean,sigma,min,max");
    for p in PERCENTILES {
        let _ = write!(s, ",p{p}");
    }
    s.push('\n');
    let mut row = |kind: &str, name: &str, unit: &str, dist: &str, st: &Stat| {
        let _ = write!(
            s,
            "{kind},{},{},{},{},{},{},{},{}",
            field(name),
            field(unit),
            field(dist),
            st.n,
            cell(st.mean),
            cell(st.sd),
            cell(st.min),
            cell(st.max)
        );
        for p in &st.percentiles {
            let _ = write!(s, ",{}", cell(*p));
        }
        s.push('\n');
    };
    for (p, st) in scatter.iter().zip(drawn) {
        row("parameter", &p.name, "", &p.dist.text(), st);
    }
    for (q, st) in quantities.iter().zip(stats) {
        row("quantity", &q.key, &q.unit, "", st);
    }
    s
}

fn histograms_csv(quantities: &[Quantity], hists: &[Histogram]) -> String {
    let mut s = String::from("quantity,unit,bin,from,to,count\n");
    for (q, h) in quantities.iter().zip(hists) {
        for (b, c) in h.counts.iter().enumerate() {
            let _ = writeln!(
                s,
                "{},{},{b},{},{},{c}",
                q.key,
                field(&q.unit),
                cell(h.edge(b)),
                cell(h.edge(b + 1))
            );
        }
    }
    s
}

fn correlation_csv(scatter: &[Scatter], quantities: &[Quantity], corr: &[Vec<f64>]) -> String {
    let mut s = String::from("quantity");
    for p in scatter {
        let _ = write!(s, ",{}", field(&p.name));
    }
    s.push('\n');
    for (q, row) in quantities.iter().zip(corr) {
        s.push_str(&q.key);
        for r in row {
            let _ = write!(s, ",{}", cell(*r));
        }
        s.push('\n');
    }
    s
}
