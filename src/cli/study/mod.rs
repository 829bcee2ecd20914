//! The design studies: `launcher sweep`, `launcher sensitivity` and
//! `launcher dispersion`, and what they share.
//!
//! Every study is a list of launches that differ in a few parameters. Each
//! launch is the library's launch scenario ([`launcher::core::launch`]: the
//! static equilibrium in the first phase, then a run from rest to
//! `--free-time` after the model enters its last phase) on its own copy of
//! the model, observed by a [`probe::Probe`] that keeps the study's
//! quantities ([`quantity`]) in bounded memory. The launches run in parallel
//! ([`run_jobs`]: rayon, a progress bar on a terminal), each result put in
//! its job's place, and every reduction afterwards runs in job order, so
//! the output is the same, bit for bit, whatever the number of threads.
//!
//! Every model is a [`Model`] (a built-in one or a spec derived
//! in-process), so the studies' code is compiled once; what they know of
//! the launcher is in [`quantity::catalogue`]. Every value a study gives a
//! parameter (a swept value, a stepped one, a draw) is checked against the
//! bounds the spec declares before any launch runs.

pub mod dispersion;
pub mod miss;
mod plot;
pub mod scatter;
pub mod sensitivity;
pub mod shard;
pub mod stats;
pub mod stream;
pub mod sweep;
pub mod values;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use launcher::core::{
    final_phase, launch, End, Envelope, Integrator, Model, ModelInfo, OutputGrid, SimOptions,
};
use launcher::scenario::Starts;
use rayon::prelude::*;

use super::args::StudyArgs;
use super::params::{apply, check_name, check_value, settings, starts};
use super::{open_model, outdir};
pub use launcher::study::{probe, quantity};
use probe::{Plan, Probe};
use quantity::{Catalogue, Quantity};

/// What every launch of a study shares.
pub struct Setup {
    /// The model with the settings of `--params` and `--set` applied: the
    /// template of every launch's working copy.
    pub model: Model,
    /// Its description.
    pub info: Arc<ModelInfo>,
    /// The model's quantities and the studies' defaults.
    pub catalogue: Catalogue,
    /// The integration and end options of each launch.
    pub sim: SimOptions,
    /// Where each launch starts (`--initial`, `--initial-rate`).
    pub starts: Starts,
}

impl Setup {
    /// Checks `args` against the model and applies the parameter settings.
    pub fn new(mut model: Model, args: &StudyArgs) -> Result<Self> {
        let info = model.shared_info().clone();
        apply(
            &mut model,
            &settings(args.params.as_deref(), &args.set, &info)?,
        )?;
        let end = match final_phase(&info) {
            Some(phase) => End::AfterPhase {
                phase,
                after: args.free_time,
                max_wait: args.max_time,
            },
            None if args.free_time > 0.0 => End::At(args.free_time),
            None => bail!(
                "--free-time 0: model `{}` has no phase change to wait for, so --free-time is \
                 the length of the run and must be > 0",
                info.name
            ),
        };
        let sim = SimOptions::new(Integrator::dopri5(args.rtol, args.atol), 0.0)
            .with_end(end)
            .with_output(OutputGrid::Uniform { dt: args.output_dt });
        sim.validate(0.0).map_err(|e| anyhow!("{e}"))?;
        let starts = starts(&args.initial, &args.initial_rate, &info)?;
        Ok(Self {
            catalogue: quantity::catalogue(&info),
            model,
            info,
            sim,
            starts,
        })
    }

    /// The value of parameter `name` in the study's base model.
    pub fn param(&self, name: &str) -> f64 {
        self.model.param(name).unwrap_or(f64::NAN)
    }

    /// Launches a working copy of the model with `overrides` set on top of
    /// its parameters (checked before the study started) and measures
    /// `quantities` with a probe that follows `plan`.
    pub fn measure(
        &self,
        model: &mut Model,
        plan: &Plan,
        quantities: &[Quantity],
        overrides: &[(&str, f64)],
    ) -> Result<Measured> {
        let describe = || {
            overrides
                .iter()
                .map(|(n, v)| format!("{n} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // A group of parameters sets each of its members.
        let info = self.info.clone();
        let expanded = (overrides.iter()).flat_map(|&(n, v)| super::params::expand(n, v, &info));
        model.set_params(expanded).map_err(|e| anyhow!("{e}"))?;
        let mut probe = Probe::new(plan).with_stop(|| outdir::interrupted().is_some());
        let options = self.starts.options(model, self.sim);
        launch(model, &options, &mut probe)
            .map_err(|e| anyhow!("the launch with {} failed: {e}", describe()))?;
        if probe.interrupted {
            outdir::check_interrupt()?;
        }
        let entered = plan.final_phase.is_none() || probe.entry.is_some();
        Ok(Measured {
            values: quantities.iter().map(|q| probe.measure(q)).collect(),
            traces: std::mem::take(&mut probe.traces),
            entered,
            t_entry: probe.entry.as_ref().map(|e| e.t),
        })
    }
}

/// Checks that `name` is a parameter of the model; the error names `option`.
pub fn check_param(name: &str, info: &ModelInfo, option: &str) -> Result<()> {
    check_name(name, info).map_err(|e| anyhow!("{option} {name}: {e}"))
}

/// Checks, before any launch, that every value `option` gives the
/// parameter `name` lies within the bounds its spec declares; the error
/// names the option, the value and the bound with the spec's file and line.
pub fn check_values(name: &str, values: &[f64], info: &ModelInfo, option: &str) -> Result<()> {
    for &v in values {
        check_value(name, v, info).map_err(|e| anyhow!("{option}: {e}"))?;
    }
    Ok(())
}

/// What a study keeps of one launch.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Per quantity, its value and time (NaN where the run does not have
    /// it).
    pub values: Vec<(f64, f64)>,
    /// The traces of the plan's traced series (values from rest).
    pub traces: Vec<Envelope>,
    /// Whether the model entered its last phase (always true for a model
    /// without one).
    pub entered: bool,
    /// Time of the event into the last phase, if it fired.
    pub t_entry: Option<f64>,
}

/// Threads per core a study may ask for: more only waits for the cores
/// (every launch is work for a core, none waits for input).
pub const THREADS_PER_CORE: usize = 8;

/// The threads of a study's pool: `threads` (0 for the default: every
/// core), refused before any is started if more than [`THREADS_PER_CORE`]
/// per core of this machine.
pub fn check_threads(threads: Option<u16>) -> Result<usize> {
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let limit = THREADS_PER_CORE * cores;
    match threads.map(usize::from) {
        Some(n) if n > limit => Err(anyhow!(
            "--threads {n}: at most {limit} threads ({THREADS_PER_CORE} per core of the {cores} \
             this machine has; more only wait for the cores)"
        )),
        n => Ok(n.unwrap_or(0)),
    }
}

/// The model a study names ([`open_model`]), its native code for a launch
/// made before the first launch if it is a spec model
/// ([`launcher::spec_model::Compiled::compile_launch`]: on all cores, the
/// tiered engine's background thread joining in), so that no thread of
/// the study runs its first launches on the interpreter.
pub fn open_study_model(name: &str, spec: Option<&std::path::Path>) -> Result<Model> {
    let model = open_model(name, spec)?;
    if let Some(c) = launcher::spec_model::compiled(&model) {
        c.compile_launch();
    }
    Ok(model)
}

/// Runs `f` on a copy of `model` for every job (one copy per thread, made
/// the template again before each job with `Clone::clone_from`), in parallel on `threads`
/// threads (default: every core), with a progress bar labelled `label` on
/// a terminal. The results are in job order; the first error in job order
/// is returned (the remaining jobs are skipped once one fails). An
/// interrupt (SIGINT, SIGTERM) stops the study.
pub fn run_jobs<J, T, M, F>(
    model: &M,
    jobs: &[J],
    threads: Option<u16>,
    label: &str,
    f: F,
) -> Result<Vec<T>>
where
    J: Sync,
    T: Send,
    M: Clone + Send,
    F: Fn(&mut M, &J) -> Result<T> + Sync + Send,
{
    let threads = check_threads(threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow!("cannot start the threads of the study: {e}"))?;
    let bar = progress_bar(jobs.len(), label);
    let failed = AtomicBool::new(false);
    // One template and one working copy per thread of the pool (so the
    // models made are twice the threads, whatever the number of jobs and
    // however rayon splits them): each job runs on the working copy made
    // the template again in place.
    let slots: Vec<Mutex<(M, Option<M>)>> = (0..pool.current_num_threads())
        .map(|_| Mutex::new((model.clone(), None)))
        .collect();
    let (failed_flag, progress, work, slots) = (&failed, &bar, &f, &slots);
    let results: Vec<Option<Result<T>>> = pool.install(move || {
        jobs.par_iter()
            .map(|job| {
                if failed_flag.load(Ordering::Relaxed) || outdir::interrupted().is_some() {
                    return None;
                }
                let i = rayon::current_thread_index().unwrap_or(0) % slots.len();
                // Only this thread takes its slot: never contended.
                let mut slot = slots[i].lock().unwrap_or_else(|e| e.into_inner());
                let (template, copy) = &mut *slot;
                let m = match copy {
                    Some(m) => {
                        m.clone_from(template);
                        m
                    }
                    None => copy.insert(template.clone()),
                };
                let r = work(m, job);
                if r.is_err() {
                    failed_flag.store(true, Ordering::Relaxed);
                }
                progress.inc(1);
                Some(r)
            })
            .collect()
    });
    bar.finish_and_clear();
    outdir::check_interrupt()?;
    let mut out = Vec::with_capacity(jobs.len());
    let mut skipped = false;
    for r in results {
        match r {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            None => skipped = true,
        }
    }
    if skipped {
        bail!("the study stopped before all launches ran");
    }
    Ok(out)
}

/// The progress bar of `count` launches labelled `label` (drawn on a
/// terminal only).
pub fn progress_bar(count: usize, label: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(count as u64), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} launches, {elapsed} (eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(label.to_string());
    bar
}

/// A number with about five significant digits (as the tables print).
pub fn num(v: f64) -> String {
    if v.is_nan() {
        return "-".into();
    }
    super::modes::num(v)
}

/// The shortest text that reads back as `v`, empty for NaN (CSV cells).
pub fn cell(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        crate::cli::shortest::text(v)
    }
}

/// A display unit for values in `unit` of largest magnitude `peak`:
/// (factor, unit) with millimetres and milliradians for small lengths and
/// angles.
pub fn display_unit(unit: &str, peak: f64) -> (f64, String) {
    let small = peak.is_finite() && peak < 0.1;
    match unit {
        "m" if small => (1e3, "mm".into()),
        "rad" if small => (1e3, "mrad".into()),
        "m/s" if small => (1e3, "mm/s".into()),
        "rad/s" if small => (1e3, "mrad/s".into()),
        "N" if peak.is_finite() && peak >= 1e3 => (1e-3, "kN".into()),
        u => (1.0, u.into()),
    }
}

/// The header of a CSV column for `name` in `unit`.
pub fn column(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// Writes `text` to `path`, naming the file in the error.
pub fn write(path: &std::path::Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| anyhow!("cannot write `{}`: {e}", path.display()))
}

/// Quotes a CSV field if needed.
pub fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
