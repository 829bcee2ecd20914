//! `launcher sweep`: one launch per value of a parameter (or per pair of
//! values of two, a grid), with its headline numbers, its time series and
//! the paper's plots.
//!
//! Files written into `--out`:
//! * `sweep.csv`: a row per launch: the parameter value(s), then each
//!   quantity (and, for a peak, its time);
//! * `series.csv`: the traced series of every launch (for the launcher the
//!   tip deflection from rest and its rate), one row per point: every row
//!   of a run of up to twice the trace capacity, else the first, last,
//!   smallest and largest point of each of that many stretches; the
//!   capacity shrinks as the number of launches grows (2,048 buckets for up
//!   to 8 launches, 16,384 over all launches, at least 16 each), so the file stays bounded;
//! * `fits.csv` with `--fit linear`: each quantity's straight line against
//!   the parameter and its R^2;
//! * one parameter: `<series>.svg` per traced series (one curve per value,
//!   the exit marked) and `headlines.svg` (each quantity against the
//!   parameter, with the fit); a grid: `heat_maps.svg` with the most
//!   favourable point (the smallest magnitude of `--best`) marked.

use std::fmt::Write as _;

use anyhow::{bail, Result};
use launcher::core::{final_phase, Model};

use super::plot::{self, Curve, Heat, Panel};
use super::probe::Plan;
use super::quantity::{Measure, Quantity, Series};
use super::stats::{line_fit, LineFit};
use super::{
    cell, check_param, check_values, column, display_unit, field, num, run_jobs, values, write,
    Measured, Setup,
};
use crate::cli::args::{Fit, SweepArgs};
use crate::cli::outdir::{self, Staging};

/// Total trace buckets per traced series over all launches.
const TRACE_BUDGET: usize = 16_384;

/// Runs `sweep`; returns the text to print.
pub fn sweep(args: &SweepArgs) -> Result<String> {
    super::check_threads(args.study.threads)?;
    let model = super::open_study_model(&args.study.model, args.study.spec.as_deref())?;
    sweep_model(model, args)
}

/// A swept parameter and its values.
struct Axis {
    name: String,
    unit: String,
    values: Vec<f64>,
    log: bool,
}

impl Axis {
    fn new(
        name: &str,
        info: &launcher::core::ModelInfo,
        list: Option<&str>,
        range: Option<&str>,
        log: bool,
        (opt_list, opt_range): (&str, &str),
    ) -> Result<Self> {
        let unit = crate::cli::params::unit_of(name, info).to_string();
        let values = match (list, range) {
            (Some(l), _) => values::list(l, opt_list, &unit)?,
            (None, Some(r)) => values::range(r, opt_range, &unit, log)?,
            (None, None) => bail!("{name}: give its values with {opt_list} or {opt_range}"),
        };
        // Every value within the parameter's bounds, before any launch.
        let option = if list.is_some() { opt_list } else { opt_range };
        check_values(name, &values, info, option)?;
        Ok(Self {
            name: name.to_string(),
            unit,
            values,
            log,
        })
    }

    /// Values for display (degrees for radians) and the axis label.
    fn shown(&self) -> (Vec<f64>, String) {
        if self.unit == "rad" {
            (
                self.values.iter().map(|v| v.to_degrees()).collect(),
                format!("{} [deg]", self.name),
            )
        } else {
            (self.values.clone(), column(&self.name, &self.unit))
        }
    }

    fn label(&self, v: f64) -> String {
        if self.unit == "rad" {
            format!("{} = {}°", self.name, plot::short(v.to_degrees()))
        } else if self.unit.is_empty() {
            format!("{} = {}", self.name, plot::short(v))
        } else {
            format!("{} = {} {}", self.name, plot::short(v), self.unit)
        }
    }
}

fn sweep_model(model: Model, args: &SweepArgs) -> Result<String> {
    let setup = Setup::new(model, &args.study)?;
    let info = &*setup.info;
    // Every check of the input before anything runs or is written.
    check_param(&args.param, info, "sweep")?;
    let x = Axis::new(
        &args.param,
        info,
        args.values.as_deref(),
        args.range.as_deref(),
        args.log,
        ("--values", "--range"),
    )?;
    let y = match &args.grid {
        None => None,
        Some(g) => {
            check_param(g, info, "--grid")?;
            if *g == args.param {
                bail!("--grid {g}: the grid's second parameter must differ from the first");
            }
            if args.grid_values.is_none() && args.grid_range.is_none() {
                bail!("--grid {g}: give its values with --grid-values or --grid-range");
            }
            Some(Axis::new(
                g,
                info,
                args.grid_values.as_deref(),
                args.grid_range.as_deref(),
                args.grid_log,
                ("--grid-values", "--grid-range"),
            )?)
        }
    };
    if args.fit.is_some() && y.is_some() {
        bail!("--fit fits against one parameter; a --grid sweep has two");
    }
    let cat = &setup.catalogue;
    let mut quantities = cat.select(&args.study.quantity, &cat.sweep, info, "--quantity")?;
    let mut heat: Vec<usize> = Vec::new();
    if y.is_some() {
        let best_key = args.best.clone().or_else(|| cat.heat.first().cloned());
        // The measure of the best cell first; then every `--quantity`
        // asked for, or the model's own maps.
        let asked: Vec<String> = quantities.iter().map(|q| q.key.clone()).collect();
        let rest = if args.study.quantity.is_empty() {
            &cat.heat
        } else {
            &asked
        };
        let keys: Vec<String> = best_key
            .iter()
            .cloned()
            .chain(rest.iter().cloned())
            .collect();
        for k in keys {
            let q = cat.resolve(&k, info, "--best")?;
            let i = match quantities.iter().position(|o| o.key == q.key) {
                Some(i) => i,
                None => {
                    quantities.push(q);
                    quantities.len() - 1
                }
            };
            if !heat.contains(&i) {
                heat.push(i);
            }
        }
        if heat.is_empty() {
            heat.push(0);
        }
    }
    let jobs: Vec<(f64, Option<f64>)> = match &y {
        None => x.values.iter().map(|&a| (a, None)).collect(),
        Some(y) => x
            .values
            .iter()
            .flat_map(|&a| y.values.iter().map(move |&b| (a, Some(b))))
            .collect(),
    };
    if jobs.len() > 1_000_000 {
        bail!("the grid has {} points; at most 1,000,000", jobs.len());
    }
    outdir::check(&args.out, args.study.force)?;

    // The series drawn against time: `--plot`, else the model's own.
    let families: Vec<(Series, String, String)> = if args.plot.is_empty() {
        cat.traced.clone()
    } else {
        let figures = crate::cli::plot::figures(&args.plot, info)?;
        (crate::cli::plot::traced_series(&figures).into_iter())
            .map(|s| {
                let name = crate::cli::plot::series_name(s, info);
                (s, name.clone(), name)
            })
            .collect()
    };
    let capacity = (TRACE_BUDGET / jobs.len()).clamp(16, 2048) & !1;
    let traced: Vec<_> = families.iter().map(|t| t.0).collect();
    let plan = Plan::new(&quantities, final_phase(info), traced, capacity);
    outdir::interrupts()?;
    let (xn, yn) = (x.name.as_str(), y.as_ref().map(|a| a.name.as_str()));
    let results = run_jobs(
        &setup.model,
        &jobs,
        args.study.threads,
        "sweep",
        |m, &(a, b)| {
            let mut over = vec![(xn, a)];
            if let (Some(n), Some(b)) = (yn, b) {
                over.push((n, b));
            }
            setup.measure(m, &plan, &quantities, &over)
        },
    )?;

    let mut staging = Staging::new(&args.out, args.study.force)?;
    let mut files = vec!["sweep.csv".to_string(), "series.csv".to_string()];
    write(
        &staging.path("sweep.csv"),
        &sweep_csv(&x, y.as_ref(), &jobs, &quantities, &results),
    )?;
    write(
        &staging.path("series.csv"),
        &series_csv(&x, y.as_ref(), &jobs, &plan, info, &results),
    )?;
    let fits: Vec<Option<LineFit>> = match args.fit {
        Some(Fit::Linear) => quantities
            .iter()
            .enumerate()
            .map(|(k, _)| {
                let v: Vec<f64> = results.iter().map(|r| r.values[k].0).collect();
                line_fit(&x.values, &v)
            })
            .collect(),
        None => Vec::new(),
    };
    if args.fit.is_some() {
        write(&staging.path("fits.csv"), &fits_csv(&x, &quantities, &fits))?;
        files.push("fits.csv".into());
    }
    let best = y.as_ref().map(|_| best_point(&results, heat[0]));
    if !args.study.no_plots {
        outdir::check_interrupt()?;
        match &y {
            None => {
                for (k, (_, title, stem)) in families.iter().enumerate() {
                    let file = format!("{stem}.svg");
                    draw_family(&staging.path(&file), &x, &plan, info, k, title, &results)?;
                    files.push(file);
                }
                draw_headlines(
                    &staging.path("headlines.svg"),
                    &x,
                    &quantities,
                    &results,
                    &fits,
                )?;
                files.push("headlines.svg".into());
            }
            Some(ya) => {
                let b = best.unwrap_or(0);
                draw_heat(
                    &staging.path("heat_maps.svg"),
                    &x,
                    ya,
                    &quantities,
                    &heat,
                    &results,
                    b,
                )?;
                files.push("heat_maps.svg".into());
            }
        }
    }
    if args.study.report {
        crate::cli::report::write_study_page(&mut staging, "sweep")?;
        files.push(crate::cli::report::FILE.into());
    }
    outdir::check_interrupt()?;
    let dest = staging.dest().display().to_string();
    staging.commit()?;
    let missed = results.iter().filter(|r| !r.entered).count();
    if missed > 0 {
        crate::cli::say::warn(&format!(
            "{missed} of {} launches never entered the last phase within --max-time {} \
             s: their quantities at that event are empty in sweep.csv",
            results.len(),
            args.study.max_time
        ));
    }
    if args.study.quiet {
        return Ok(String::new());
    }
    let mut text = report(&x, y.as_ref(), &quantities, &results, &fits, best, &heat);
    let _ = writeln!(text, "\nwrote {dest}/: {}", files.join(", "));
    Ok(text)
}

/// What the most favourable cell `best` of a grid (the smallest magnitude
/// of quantity `k`) is: on the edge of the grid (the optimum may lie
/// beyond it), and a zero crossing where the signed quantity changes sign
/// between the cell and a neighbour (no minimum of a smooth magnitude,
/// but the place where it passes through zero).
fn best_notes(x: &Axis, y: &Axis, results: &[Measured], k: usize, best: usize) -> Vec<String> {
    let (nx, ny) = (x.values.len(), y.values.len());
    let (bi, bj) = (best / ny, best % ny);
    let mut notes = Vec::new();
    let mut edges = Vec::new();
    for (axis, i, n) in [(x, bi, nx), (y, bj, ny)] {
        if n > 1 && (i == 0 || i == n - 1) {
            let end = if i == 0 { "smallest" } else { "largest" };
            edges.push(format!("{} at its {end} value", axis.label(axis.values[i])));
        }
    }
    if !edges.is_empty() {
        notes.push(format!(
            "the most favourable cell lies on the edge of the grid ({}): the optimum may lie \
             beyond it; extend the grid there",
            edges.join(", ")
        ));
    }
    let v = |i: usize, j: usize| results[i * ny + j].values[k].0;
    let here = v(bi, bj);
    let mut neighbours = Vec::new();
    if bi > 0 {
        neighbours.push((bi - 1, bj));
    }
    if bi + 1 < nx {
        neighbours.push((bi + 1, bj));
    }
    if bj > 0 {
        neighbours.push((bi, bj - 1));
    }
    if bj + 1 < ny {
        neighbours.push((bi, bj + 1));
    }
    let across: Vec<String> = neighbours
        .into_iter()
        .filter(|&(i, j)| here != 0.0 && v(i, j).is_finite() && v(i, j).signum() != here.signum())
        .map(|(i, j)| {
            if i != bi {
                x.label(x.values[i])
            } else {
                y.label(y.values[j])
            }
        })
        .collect();
    if !across.is_empty() {
        notes.push(format!(
            "there the signed quantity changes sign (towards {}): its smallest magnitude is a \
             zero crossing, not a minimum",
            across.join(" or ")
        ));
    }
    notes
}

/// The index of the launch with the smallest magnitude of quantity `k`
/// (the first, if tied).
fn best_point(results: &[Measured], k: usize) -> usize {
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in results.iter().enumerate() {
        let v = r.values[k].0.abs();
        if v.is_finite() && best.is_none_or(|b| v < b.1) {
            best = Some((i, v));
        }
    }
    best.map_or(0, |b| b.0)
}

fn sweep_csv(
    x: &Axis,
    y: Option<&Axis>,
    jobs: &[(f64, Option<f64>)],
    quantities: &[Quantity],
    results: &[Measured],
) -> String {
    let mut s = column(&x.name, &x.unit);
    if let Some(y) = y {
        s.push(',');
        s.push_str(&field(&column(&y.name, &y.unit)));
    }
    for q in quantities {
        s.push(',');
        s.push_str(&field(&column(&q.key, &q.unit)));
        if matches!(q.measure, Measure::Peak(_)) {
            s.push(',');
            s.push_str(&column(&format!("{}_t", q.key), "s"));
        }
    }
    s.push('\n');
    for (job, r) in jobs.iter().zip(results) {
        s.push_str(&cell(job.0));
        if let Some(b) = job.1 {
            s.push(',');
            s.push_str(&cell(b));
        }
        for (q, v) in quantities.iter().zip(&r.values) {
            s.push(',');
            s.push_str(&cell(v.0));
            if matches!(q.measure, Measure::Peak(_)) {
                s.push(',');
                s.push_str(&cell(v.1));
            }
        }
        s.push('\n');
    }
    s
}

fn series_csv(
    x: &Axis,
    y: Option<&Axis>,
    jobs: &[(f64, Option<f64>)],
    plan: &Plan,
    info: &launcher::core::ModelInfo,
    results: &[Measured],
) -> String {
    let mut s = format!("run,{}", field(&column(&x.name, &x.unit)));
    if let Some(y) = y {
        s.push(',');
        s.push_str(&field(&column(&y.name, &y.unit)));
    }
    s.push_str(",series,unit,t [s],value from rest\n");
    for (run, (job, r)) in jobs.iter().zip(results).enumerate() {
        let head = match job.1 {
            Some(b) => format!("{run},{},{}", cell(job.0), cell(b)),
            None => format!("{run},{}", cell(job.0)),
        };
        for (k, series) in plan.traced.iter().enumerate() {
            let (name, unit) = series.name_unit(info);
            for (t, v) in r.traces[k].points() {
                let _ = writeln!(s, "{head},{name},{unit},{},{}", cell(t), cell(v));
            }
        }
    }
    s
}

fn fits_csv(x: &Axis, quantities: &[Quantity], fits: &[Option<LineFit>]) -> String {
    let mut s = format!(
        "quantity,unit,against,intercept,slope [unit per {}],r2,points\n",
        if x.unit.is_empty() { "unit" } else { &x.unit }
    );
    for (q, f) in quantities.iter().zip(fits) {
        match f {
            Some(f) => {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{}",
                    q.key,
                    field(&q.unit),
                    x.name,
                    cell(f.intercept),
                    cell(f.slope),
                    cell(f.r2),
                    f.n
                );
            }
            None => {
                let _ = writeln!(s, "{},{},{},,,,0", q.key, field(&q.unit), x.name);
            }
        }
    }
    s
}

/// Largest finite magnitude of quantity `k` over the results.
fn largest(results: &[Measured], k: usize) -> f64 {
    results
        .iter()
        .map(|r| r.values[k].0.abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
}

fn draw_family(
    path: &std::path::Path,
    x: &Axis,
    plan: &Plan,
    info: &launcher::core::ModelInfo,
    k: usize,
    title: &str,
    results: &[Measured],
) -> Result<()> {
    let (name, unit) = plan.traced[k].name_unit(info);
    let peak = results
        .iter()
        .filter_map(|r| r.traces[k].extremes())
        .map(|(lo, hi)| lo.1.abs().max(hi.1.abs()))
        .fold(0.0, f64::max);
    let (scale, shown_unit) = display_unit(&unit, peak);
    let n = results.len();
    let order = sorted_order(&x.values);
    let curves: Vec<Curve> = order
        .iter()
        .enumerate()
        .map(|(rank, &i)| {
            let r = &results[i];
            let points: Vec<(f64, f64)> =
                r.traces[k].points().map(|(t, v)| (t, v * scale)).collect();
            let mark = r
                .t_entry
                .and_then(|te| interpolate(&points, te).map(|v| (te, v)));
            Curve {
                label: x.label(x.values[i]),
                points,
                mark,
                shade: if n > 1 {
                    rank as f64 / (n - 1) as f64
                } else {
                    0.5
                },
            }
        })
        .collect();
    let event = plan
        .final_phase
        .and_then(|p| info.events.iter().find(|e| e.to_phase == Some(p)))
        .map(|e| e.name.as_str());
    let sub = match event {
        Some(e) => format!(
            "one launch per value of {}; dots: the event `{e}` of each launch",
            x.name
        ),
        None => format!("one launch per value of {}", x.name),
    };
    let title = format!("{} against time, for each {}", capitalise(title), x.name);
    plot::family(
        path,
        &title,
        &sub,
        "t [s]",
        &{
            let label = match plan.traced[k] {
                Series::Rate(_) => format!("{name} [{shown_unit}]"),
                _ => format!("{name} from rest [{shown_unit}]"),
            };
            let sign = crate::cli::plot::sign(info, plan.traced[k]);
            if sign.is_empty() {
                label
            } else {
                format!("{label}, {sign}")
            }
        },
        &curves,
    )
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// Indices of `v` in increasing order of value.
fn sorted_order(v: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    idx
}

/// Linear interpolation of `(t, v)` points (time order) at `t`.
fn interpolate(points: &[(f64, f64)], t: f64) -> Option<f64> {
    let k = points.partition_point(|p| p.0 < t);
    match (k.checked_sub(1).and_then(|i| points.get(i)), points.get(k)) {
        (Some(a), Some(b)) if b.0 > a.0 => Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)),
        (_, Some(b)) if b.0 == t => Some(b.1),
        _ => None,
    }
}

fn draw_headlines(
    path: &std::path::Path,
    x: &Axis,
    quantities: &[Quantity],
    results: &[Measured],
    fits: &[Option<LineFit>],
) -> Result<()> {
    let (xs, x_label) = x.shown();
    let panels: Vec<Panel> = quantities
        .iter()
        .enumerate()
        .map(|(k, q)| {
            let (scale, unit) = display_unit(&q.unit, largest(results, k));
            let points = xs
                .iter()
                .zip(results)
                .map(|(&a, r)| (a, r.values[k].0 * scale))
                .collect();
            let fit = fits.get(k).copied().flatten().map(|f| {
                // The line in the plotted units: y = scale (a + b p), p
                // shown in degrees for radians.
                let per = if x.unit == "rad" {
                    1f64.to_radians()
                } else {
                    1.0
                };
                let ab = (f.intercept * scale, f.slope * scale * per);
                (ab, format!("R² = {:.4}", f.r2))
            });
            Panel {
                title: q.label.clone(),
                y_label: if unit.is_empty() {
                    q.key.clone()
                } else {
                    format!("[{unit}]")
                },
                points,
                fit,
            }
        })
        .collect();
    let sub = if fits.is_empty() {
        String::new()
    } else {
        "red: the least-squares straight line and its R²".to_string()
    };
    plot::panels(
        path,
        &format!("Headline numbers against {}", x.name),
        &sub,
        &x_label,
        x.log,
        &panels,
    )
}

fn draw_heat(
    path: &std::path::Path,
    x: &Axis,
    y: &Axis,
    quantities: &[Quantity],
    heat: &[usize],
    results: &[Measured],
    best: usize,
) -> Result<()> {
    let (xs, x_label) = x.shown();
    let (ys, y_label) = y.shown();
    let ny = y.values.len();
    let maps: Vec<Heat> = heat
        .iter()
        .map(|&k| {
            let q = &quantities[k];
            let (scale, unit) = display_unit(&q.unit, largest(results, k));
            let values = (0..x.values.len())
                .map(|i| {
                    (0..ny)
                        .map(|j| results[i * ny + j].values[k].0 * scale)
                        .collect()
                })
                .collect();
            Heat {
                title: if unit.is_empty() {
                    q.key.clone()
                } else {
                    format!("{} [{unit}]", q.key)
                },
                values,
            }
        })
        .collect();
    let (bi, bj) = (best / ny, best % ny);
    let bq = &quantities[heat[0]];
    let (scale, unit) = display_unit(&bq.unit, largest(results, heat[0]));
    let mut sub = format!(
        "one launch per cell; boxed: the smallest |{}| = {} {unit}\nat {}, {}",
        bq.key,
        num(results[best].values[heat[0]].0.abs() * scale),
        x.label(x.values[bi]),
        y.label(y.values[bj])
    );
    for note in best_notes(x, y, results, heat[0], best) {
        sub.push_str(&format!("\n{note}"));
    }
    plot::heat_maps(
        path,
        &format!("{} over {} and {}", capitalise(&bq.label), x.name, y.name),
        &sub,
        (&x_label, &xs),
        (&y_label, &ys),
        &maps,
        (bi, bj),
    )
}

/// The printed report: the quantities per value (one parameter) or the
/// most favourable point and the range of each heat-mapped quantity (a
/// grid).
fn report(
    x: &Axis,
    y: Option<&Axis>,
    quantities: &[Quantity],
    results: &[Measured],
    fits: &[Option<LineFit>],
    best: Option<usize>,
    heat: &[usize],
) -> String {
    let mut s = String::new();
    match (y, best) {
        (None, _) => {
            let shown: Vec<usize> = (0..results.len()).take(12).collect();
            let _ = writeln!(
                s,
                "sweep of {} over {} values{}",
                x.name,
                results.len(),
                if results.len() > shown.len() {
                    " (the first 12 shown; every one in sweep.csv)"
                } else {
                    ""
                }
            );
            let _ = write!(s, "{:<28}", column(&x.name, &x.unit));
            for &i in &shown {
                let _ = write!(s, " {:>11}", plot::short(x.values[i]));
            }
            s.push('\n');
            for (k, q) in quantities.iter().enumerate() {
                let (scale, unit) = display_unit(&q.unit, largest(results, k));
                let _ = write!(s, "{:<28}", column(&q.key, &unit));
                for &i in &shown {
                    let _ = write!(s, " {:>11}", num(results[i].values[k].0 * scale));
                }
                s.push('\n');
            }
            if !fits.is_empty() {
                let _ = writeln!(s, "\nstraight lines against {} (least squares):", x.name);
                for (q, f) in quantities.iter().zip(fits) {
                    if let Some(f) = f {
                        let _ = writeln!(
                            s,
                            "  {:<28} slope {:>12} {}/{}, R^2 = {:.5}",
                            q.key,
                            num(f.slope),
                            if q.unit.is_empty() { "1" } else { &q.unit },
                            if x.unit.is_empty() { "1" } else { &x.unit },
                            f.r2
                        );
                    }
                }
            }
        }
        (Some(y), Some(b)) => {
            let ny = y.values.len();
            let i = b;
            let k = heat[0];
            let q = &quantities[k];
            let _ = writeln!(
                s,
                "grid of {} x {} = {} launches",
                x.name,
                y.name,
                results.len()
            );
            let _ = writeln!(
                s,
                "most favourable point (smallest |{}|): {}, {}",
                q.key,
                x.label(x.values[i / ny]),
                y.label(y.values[i % ny])
            );
            for note in best_notes(x, y, results, k, i) {
                let _ = writeln!(s, "  note: {note}");
            }
            for &k in heat {
                let q = &quantities[k];
                let (scale, unit) = display_unit(&q.unit, largest(results, k));
                let v: Vec<f64> = results.iter().map(|r| r.values[k].0).collect();
                let (lo, hi) = v
                    .iter()
                    .filter(|v| v.is_finite())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                let _ = writeln!(
                    s,
                    "  {:<28} there {:>11} {unit}; over the grid {} .. {} {unit}",
                    q.key,
                    num(v[i] * scale),
                    num(lo * scale),
                    num(hi * scale)
                );
            }
        }
        (Some(_), None) => {}
    }
    s
}
