//! `launcher sensitivity`: the normalised sensitivity `S = (p / y) dy/dp`
//! of each headline number `y` to each parameter `p`, ranked.
//!
//! Central differences: `S = (y(p (1 + h)) - y(p (1 - h))) / (2 h y(p))`,
//! the percentage change of `y` per percent of `p`, with an error of order
//! `h^2` (and a rounding floor of about the integration's tolerance over
//! `h`). Each is computed at the reported step `--step` and at the steps
//! of `--check-steps`; the spread between them is the step study, which
//! shows whether the result depends on the step. A group of parameters
//! (for the launcher `c_jk`, the four supports) is also varied together by
//! a common factor: its sensitivity is that of the common scale, the sum
//! of its members' to first order.
//!
//! Left out: a parameter whose value is 0 (`p / y dy/dp` is 0 whatever
//! `dy/dp`, and a relative step does not move it) and a switch, a
//! parameter without a unit whose description lists its settings
//! (`0: ..., 1: ...`): its intermediate values have no meaning; and the
//! switch of a phase (a model whose phases form groups), which only the
//! phase machine sets.
//!
//! Files: `sensitivity.csv` (every quantity and parameter: the value, `y`,
//! `dy/dp`, `S` at each step, the spread, the rank), `skipped.csv`, and
//! `sensitivity.svg` (the `--top` largest of each quantity as bars), and
//! with `--plot NAME` the series against time of the base launch and of
//! each launch at the reported step (`NAME.svg`).

use std::fmt::Write as _;

use anyhow::{anyhow, bail, Result};
use launcher::core::{final_phase, Model, ModelInfo, ParamInfo};

use super::plot::{self, Bars};
use super::probe::Plan;
use super::quantity::{Quantity, Series};
use super::{cell, check_param, display_unit, field, num, run_jobs, write, Measured, Setup};
use crate::cli::args::{relative_step, SensitivityArgs};
use crate::cli::outdir::{self, Staging};
use crate::cli::params::check_value;

/// Runs `sensitivity`; returns the text to print.
pub fn sensitivity(args: &SensitivityArgs) -> Result<String> {
    super::check_threads(args.study.threads)?;
    let model = super::open_study_model(&args.study.model, args.study.spec.as_deref())?;
    sensitivity_model(model, args)
}

/// Whether a parameter is a switch (see the module docs).
pub fn is_switch(p: &ParamInfo) -> bool {
    p.unit.is_empty() && p.description.contains("0:") && p.description.contains("1:")
}

/// What is varied: one parameter, or a group by a common factor.
#[derive(Debug, Clone)]
struct Target {
    name: String,
    members: Vec<(String, f64)>,
    group: bool,
}

/// One launch: the base (no target) or a target at `1 + sign h`.
#[derive(Debug, Clone, Copy)]
struct Job {
    target: Option<usize>,
    step: usize,
    sign: f64,
}

/// The sensitivities of one quantity to one target.
#[derive(Debug, Clone)]
struct Entry {
    target: usize,
    /// Per step, `S`.
    s: Vec<f64>,
    /// Per step, `dy/dp` (for a group, `dy/d ln(scale)`).
    dydp: Vec<f64>,
}

impl Entry {
    fn reported(&self) -> f64 {
        self.s[0]
    }
    /// Largest difference between the reported `S` and `S` at the other
    /// steps.
    fn spread(&self) -> f64 {
        self.s[1..]
            .iter()
            .map(|v| (v - self.s[0]).abs())
            .fold(0.0, f64::max)
    }
}

fn sensitivity_model(model: Model, args: &SensitivityArgs) -> Result<String> {
    let setup = Setup::new(model, &args.study)?;
    let info = &*setup.info;
    let cat = &setup.catalogue;
    // Every check of the input before anything runs or is written.
    let quantities = cat.select(&args.study.quantity, &cat.sensitivity, info, "--quantity")?;
    for n in &args.param {
        check_param(n, info, "--param")?;
    }
    for n in &args.skip {
        check_param(n, info, "--skip")?;
    }
    let mut steps = vec![args.step];
    for h in args.check_steps.split(',').filter(|s| !s.trim().is_empty()) {
        let h = relative_step(h).map_err(|e| anyhow!("--check-steps: `{}`: {e}", h.trim()))?;
        if !steps.contains(&h) {
            steps.push(h);
        }
    }
    let mut targets = Vec::new();
    let mut skipped: Vec<(String, f64, &str)> = Vec::new();
    for p in &info.params {
        if !args.param.is_empty() && !args.param.contains(&p.name) {
            continue;
        }
        let v = setup.param(&p.name);
        let reason = if args.skip.contains(&p.name) {
            Some("--skip")
        } else if p.switch_of.is_some() {
            Some("the switch of a phase")
        } else if is_switch(p) {
            Some("a switch")
        } else if v == 0.0 {
            Some("its value is 0")
        } else {
            None
        };
        match reason {
            Some(r) => skipped.push((p.name.to_string(), v, r)),
            None => targets.push(Target {
                name: p.name.to_string(),
                members: vec![(p.name.to_string(), v)],
                group: false,
            }),
        }
    }
    let groups: Vec<(String, Vec<String>)> = if !args.group.is_empty() {
        args.group
            .iter()
            .map(|g| parse_group(g, info))
            .collect::<Result<_>>()?
    } else if args.param.is_empty() {
        cat.groups.clone()
    } else {
        // The declared groups that `--param` names.
        args.param
            .iter()
            .filter_map(|n| declared(n, info))
            .collect()
    };
    for (name, members) in groups {
        if targets.iter().any(|t| t.name == name) {
            bail!("--group {name}: `{name}` is already a parameter's name");
        }
        let members: Vec<(String, f64)> = members
            .into_iter()
            .map(|m| {
                let v = setup.param(&m);
                (m, v)
            })
            .collect();
        if members.iter().any(|m| m.1 == 0.0) {
            skipped.push((name, 0.0, "a member's value is 0"));
            continue;
        }
        targets.push(Target {
            name,
            members,
            group: true,
        });
    }
    if targets.is_empty() {
        bail!("no parameter to vary (every one asked for is skipped: see --param and --skip)");
    }
    check_steps(info, &targets, &steps)?;
    outdir::check(&args.out, args.study.force)?;

    let mut jobs = vec![Job {
        target: None,
        step: 0,
        sign: 0.0,
    }];
    for t in 0..targets.len() {
        for s in 0..steps.len() {
            for sign in [1.0, -1.0] {
                jobs.push(Job {
                    target: Some(t),
                    step: s,
                    sign,
                });
            }
        }
    }
    let plan = Plan::new(&quantities, final_phase(info), Vec::new(), 2);
    // `--plot`: the series of the base launch and of the launches at the
    // reported step, traced.
    let traced: Vec<Series> = if args.plot.is_empty() || args.study.no_plots {
        Vec::new()
    } else {
        crate::cli::plot::traced_series(&crate::cli::plot::figures(&args.plot, info)?)
    };
    let drawn = |job: &Job| job.target.is_none() || job.step == 0;
    let capacity = (TRACE_BUDGET / jobs.iter().filter(|j| drawn(j)).count()).clamp(16, 2048) & !1;
    let plan_traced = Plan::new(&quantities, final_phase(info), traced.clone(), capacity);
    outdir::interrupts()?;
    let results = run_jobs(
        &setup.model,
        &jobs,
        args.study.threads,
        "sensitivity",
        |m, job| {
            let over: Vec<(&str, f64)> = match job.target {
                None => Vec::new(),
                Some(t) => targets[t]
                    .members
                    .iter()
                    .map(|(n, v)| (n.as_str(), stepped(*v, job.sign, steps[job.step])))
                    .collect(),
            };
            let p = if drawn(job) && !traced.is_empty() {
                &plan_traced
            } else {
                &plan
            };
            setup.measure(m, p, &quantities, &over)
        },
    )?;
    let base: Vec<f64> = results[0].values.iter().map(|v| v.0).collect();
    // results[1 + 2 (t * steps + s)] is +h, the next one -h.
    let table: Vec<Vec<Entry>> = (0..quantities.len())
        .map(|k| {
            (0..targets.len())
                .map(|t| {
                    let (s, dydp) = (0..steps.len())
                        .map(|si| {
                            let j = 1 + 2 * (t * steps.len() + si);
                            let (yp, ym) = (results[j].values[k].0, results[j + 1].values[k].0);
                            let h = steps[si];
                            let d = (yp - ym) / (2.0 * h);
                            let p = if targets[t].group {
                                1.0
                            } else {
                                targets[t].members[0].1
                            };
                            let s = if base[k] != 0.0 {
                                d / base[k]
                            } else {
                                f64::NAN
                            };
                            (s, d / p)
                        })
                        .unzip();
                    Entry { target: t, s, dydp }
                })
                .collect()
        })
        .collect();

    let mut staging = Staging::new(&args.out, args.study.force)?;
    write(
        &staging.path("sensitivity.csv"),
        &sensitivity_csv(&quantities, &targets, &steps, &base, &table),
    )?;
    let mut sk = String::from("parameter,value,reason\n");
    for (n, v, r) in &skipped {
        let _ = writeln!(sk, "{n},{},{}", cell(*v), field(r));
    }
    write(&staging.path("skipped.csv"), &sk)?;
    let mut files: Vec<String> = vec!["sensitivity.csv".into(), "skipped.csv".into()];
    if !args.study.no_plots {
        outdir::check_interrupt()?;
        let charts: Vec<Bars> = quantities
            .iter()
            .zip(&table)
            .map(|(q, row)| Bars {
                title: q.label.clone(),
                bars: ranked(row)
                    .into_iter()
                    .take(args.top as usize)
                    .map(|e| (targets[e.target].name.clone(), e.reported()))
                    .collect(),
            })
            .collect();
        plot::bars(
            &staging.path("sensitivity.svg"),
            &format!("Normalised sensitivities (p / y) dy/dp of `{}`", info.name),
            &format!(
                "central differences, p (1 ± {}); the {} largest of each quantity; blue: |y| grows \
                 with p, orange: |y| falls\nleft out: {}",
                args.step,
                args.top,
                skipped_text(&skipped)
            ),
            "(p / y) dy/dp",
            &charts,
        )?;
        files.push("sensitivity.svg".into());
        for (k, &series) in traced.iter().enumerate() {
            let file = format!("{}.svg", crate::cli::plot::series_name(series, info));
            // The base last, drawn over the others.
            let mut order: Vec<usize> = (1..jobs.len()).filter(|&i| drawn(&jobs[i])).collect();
            order.push(0);
            let runs: Vec<(String, &Measured)> = (order.iter())
                .map(|&i| (&jobs[i], &results[i]))
                .map(|(j, r)| {
                    let label = match j.target {
                        None => "base".to_string(),
                        Some(t) => format!(
                            "{} × (1 {} {})",
                            targets[t].name,
                            if j.sign > 0.0 { "+" } else { "−" },
                            args.step
                        ),
                    };
                    (label, r)
                })
                .collect();
            draw_traced(&staging.path(&file), info, series, k, &runs, args.step)?;
            files.push(file);
        }
    }
    if args.study.report {
        crate::cli::report::write_study_page(&mut staging, "sensitivity")?;
        files.push(crate::cli::report::FILE.into());
    }
    outdir::check_interrupt()?;
    let dest = staging.dest().display().to_string();
    staging.commit()?;
    if args.study.quiet {
        return Ok(String::new());
    }
    let mut text = report(
        &quantities,
        &targets,
        &steps,
        &base,
        &table,
        args.top as usize,
    );
    let _ = writeln!(text, "left out: {}", skipped_text(&skipped));
    let _ = writeln!(text, "\nwrote {dest}/: {}", files.join(", "));
    Ok(text)
}

/// Buckets of the traces of `--plot` over all the launches drawn (as a
/// sweep's: every row of a few launches, decimated for many).
const TRACE_BUDGET: usize = 16_384;

/// The series `series` (the `k`-th traced) of the base launch and of the
/// launches at the reported step `h`, one curve each, labelled, the
/// event into the last phase marked.
fn draw_traced(
    path: &std::path::Path,
    info: &ModelInfo,
    series: Series,
    k: usize,
    runs: &[(String, &Measured)],
    h: f64,
) -> Result<()> {
    let (name, unit) = series.name_unit(info);
    let peak = (runs.iter())
        .filter_map(|(_, r)| r.traces.get(k).and_then(|t| t.extremes()))
        .map(|(lo, hi)| lo.1.abs().max(hi.1.abs()))
        .fold(0.0, f64::max);
    let (scale, shown_unit) = display_unit(&unit, peak);
    let n = runs.len();
    let curves: Vec<plot::Curve> = (runs.iter().enumerate())
        .map(|(i, (label, r))| {
            let points: Vec<(f64, f64)> = (r.traces.get(k).into_iter())
                .flat_map(|t| t.points())
                .map(|(t, v)| (t, v * scale))
                .collect();
            let mark = r.t_entry.and_then(|te| {
                let j = points.partition_point(|p| p.0 < te);
                points.get(j).map(|p| (te, p.1))
            });
            plot::Curve {
                label: label.clone(),
                points,
                mark,
                shade: if n > 1 {
                    i as f64 / (n - 1) as f64
                } else {
                    0.5
                },
            }
        })
        .collect();
    let mut y_label = match series {
        Series::Rate(_) => format!("{name} [{shown_unit}]"),
        _ => format!("{name} from rest [{shown_unit}]"),
    };
    let sign = crate::cli::plot::sign(info, series);
    if !sign.is_empty() {
        y_label.push_str(&format!(", {sign}"));
    }
    plot::family(
        path,
        &format!("{name} against time: the base launch and each step of the sensitivities"),
        &format!(
            "one curve per launch: the base, and each parameter (or group) at p (1 ± {h}); dots: \
             the event into the last phase"
        ),
        "t [s]",
        &y_label,
        &curves,
    )
}

/// The value `v` stepped to `v (1 + sign h)`.
fn stepped(v: f64, sign: f64, h: f64) -> f64 {
    v * (1.0 + sign * h)
}

/// Checks, before any launch, that every stepped value `p (1 +- h)` of
/// every target at every step lies within the parameter's bounds; the
/// error names the step's option, the parameter, the value and the bound.
fn check_steps(info: &ModelInfo, targets: &[Target], steps: &[f64]) -> Result<()> {
    for (k, &h) in steps.iter().enumerate() {
        let option = if k == 0 { "--step" } else { "--check-steps" };
        for t in targets {
            for (name, v) in &t.members {
                for sign in [1.0, -1.0] {
                    let x = stepped(*v, sign, h);
                    if let Err(e) = check_value(name, x, info) {
                        let of = if t.group {
                            format!("`{name}` (of the group `{}`)", t.name)
                        } else {
                            format!("`{name}`")
                        };
                        bail!(
                            "{option} {h}: the step of {of} from {v} to {v} (1 {} {h}) = {x} \
                             crosses its bound: {e}; choose a smaller step or leave it out \
                             (--skip)",
                            if sign > 0.0 { '+' } else { '-' }
                        );
                    }
                }
            }
        }
    }
    Ok(())
}

fn skipped_text(skipped: &[(String, f64, &str)]) -> String {
    if skipped.is_empty() {
        return "none".into();
    }
    let mut by: Vec<(&str, Vec<&str>)> = Vec::new();
    for (n, _, r) in skipped {
        match by.iter_mut().find(|b| b.0 == *r) {
            Some(b) => b.1.push(n),
            None => by.push((r, vec![n])),
        }
    }
    by.iter()
        .map(|(r, n)| format!("{} ({r})", n.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// `NAME=P1,P2,...` of `--group`, the members checked.
fn parse_group(text: &str, info: &ModelInfo) -> Result<(String, Vec<String>)> {
    let Some((name, list)) = text.split_once('=') else {
        // A group the spec declares, by its name.
        if let Some(g) = declared(text.trim(), info) {
            return Ok(g);
        }
        bail!(
            "--group {text}: expected NAME=P1,P2,... or the name of a group the spec declares{}",
            if info.param_groups.is_empty() {
                " (it declares none)".to_string()
            } else {
                let names: Vec<&str> = info.param_groups.iter().map(|g| g.name.as_str()).collect();
                format!(" ({})", names.join(", "))
            }
        );
    };
    let name = name.trim();
    if name.is_empty() {
        bail!("--group {text}: expected NAME=P1,P2,... (no name)");
    }
    let members: Vec<String> = list
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if members.len() < 2 {
        bail!("--group {text}: a group needs at least two parameters");
    }
    for m in &members {
        check_param(m, info, &format!("--group {name}:"))?;
    }
    Ok((name.to_string(), members))
}

/// The group of parameters `name` that the spec declares: (name, members).
fn declared(name: &str, info: &ModelInfo) -> Option<(String, Vec<String>)> {
    let g = info.param_group(name)?;
    let members = (g.members.iter())
        .filter_map(|&k| info.params.get(k))
        .map(|p| p.name.clone())
        .collect();
    Some((g.name.clone(), members))
}

/// Entries by decreasing magnitude of the reported `S` (NaN last), ties by
/// their order.
fn ranked(row: &[Entry]) -> Vec<&Entry> {
    let mut v: Vec<&Entry> = row.iter().collect();
    v.sort_by(|a, b| {
        let (x, y) = (a.reported().abs(), b.reported().abs());
        match (x.is_nan(), y.is_nan()) {
            (true, true) => std::cmp::Ordering::Equal,
            (true, false) => std::cmp::Ordering::Greater,
            (false, true) => std::cmp::Ordering::Less,
            _ => y.total_cmp(&x),
        }
    });
    v
}

fn sensitivity_csv(
    quantities: &[Quantity],
    targets: &[Target],
    steps: &[f64],
    base: &[f64],
    table: &[Vec<Entry>],
) -> String {
    let mut s = String::from("quantity,unit,y,parameter,kind,value,rank,dy_dp,S");
    for h in steps {
        let _ = write!(s, ",S at h={h}");
    }
    s.push_str(",step spread\n");
    for (k, q) in quantities.iter().enumerate() {
        let ranks = ranked(&table[k]);
        for e in &table[k] {
            let t = &targets[e.target];
            let rank = ranks
                .iter()
                .position(|r| r.target == e.target)
                .map_or(0, |r| r + 1);
            let value = if t.group {
                String::new()
            } else {
                cell(t.members[0].1)
            };
            let _ = write!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                q.key,
                field(&q.unit),
                cell(base[k]),
                field(&t.name),
                if t.group {
                    format!(
                        "group of {}",
                        t.members
                            .iter()
                            .map(|m| m.0.as_str())
                            .collect::<Vec<_>>()
                            .join(" ")
                    )
                } else {
                    "parameter".to_string()
                },
                value,
                rank,
                cell(e.dydp[0]),
                cell(e.reported())
            );
            for v in &e.s {
                let _ = write!(s, ",{}", cell(*v));
            }
            let _ = writeln!(s, ",{}", cell(e.spread()));
        }
    }
    s
}

fn report(
    quantities: &[Quantity],
    targets: &[Target],
    steps: &[f64],
    base: &[f64],
    table: &[Vec<Entry>],
    top: usize,
) -> String {
    let mut s = format!(
        "normalised sensitivities (p / y) dy/dp, central differences at h = {} (step study: \
         h = {})\n",
        steps[0],
        steps[1..]
            .iter()
            .map(|h| h.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (k, q) in quantities.iter().enumerate() {
        let (scale, unit) = display_unit(&q.unit, base[k].abs());
        let _ = writeln!(
            s,
            "\n{} ({}), y = {} {unit}",
            q.label,
            q.key,
            num(base[k] * scale)
        );
        if base[k] == 0.0 || base[k].is_nan() {
            let _ = writeln!(
                s,
                "  y is {} at the base point: no normalised sensitivity",
                num(base[k])
            );
            continue;
        }
        let _ = writeln!(
            s,
            "  {:<5} {:<12} {:>10}  {:>12}",
            "rank", "parameter", "S", "step spread"
        );
        for (r, e) in ranked(&table[k]).into_iter().take(top).enumerate() {
            let _ = writeln!(
                s,
                "  {:<5} {:<12} {:>+10.4}  {:>12.2e}",
                r + 1,
                targets[e.target].name,
                e.reported(),
                e.spread()
            );
        }
    }
    let worst = table
        .iter()
        .flatten()
        .filter(|e| e.reported().abs() >= 0.01)
        .map(|e| e.spread() / e.reported().abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "\nstep study: where |S| >= 0.01, S at the other steps differs from S at h = {} by at \
         most {:.2e} of |S|",
        steps[0], worst
    );
    s
}
