//! `launcher modes`: the model linearized about its static equilibrium in
//! one phase, its damped modes (natural frequencies, damping ratios, shapes,
//! the coordinate that dominates each), written as CSV and SVG.
//!
//! The rest state is the static equilibrium of the chosen phase (the first
//! one by default: for the launcher, the rocket loaded and held). The
//! coordinates frozen in that phase stay where the spec's starting guess or
//! `--at NAME=VALUE` puts them (for the launcher, `--at xi=0.8` holds the
//! rocket 0.8 m along the ramp); the others are found by Newton's method.
//! The analysis itself is [`launcher::core::modes`].

mod plot;

use std::fmt::Write as _;
use std::path::Path;

use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use launcher::core::{
    linearize, rest_state, DampedMode, EquilibriumOptions, ModeKind, Model, ModelInfo,
};

use super::args::ModesArgs;
use super::open_model;
use super::outdir::{self, Staging};
use super::params::{apply, did_you_mean, settings, Setting};

pub use launcher::scenario::num;

/// `v` with `prec` decimals, without the sign of a value that rounds to
/// zero (no `-0.0`).
pub fn fixed(v: f64, prec: usize) -> String {
    let s = format!("{v:.prec$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The shortest text that reads back as `v` (for CSV files).
pub fn exact(v: f64) -> String {
    crate::cli::shortest::text(v)
}

/// The linearization and its modes at the rest state of one phase.
pub struct Analysis {
    /// The model's description.
    pub info: Arc<ModelInfo>,
    /// Index of the phase.
    pub phase: usize,
    /// The rest state: the coordinates.
    pub rest_q: Vec<f64>,
    /// The rest state's residual (max-norm of the potential gradient).
    pub rest_residual: f64,
    /// Outputs at rest (rates zero, t = 0).
    pub rest_outputs: Vec<f64>,
    /// The modes, rigid-body modes first.
    pub modes: Vec<DampedMode>,
    /// The undamped problem's eigenvalues `w^2`.
    pub undamped_eigenvalues: Vec<f64>,
    /// Indices of the free coordinates.
    pub free: Vec<usize>,
}

/// Runs `modes`; returns the text to print.
pub fn modes(args: &ModesArgs) -> Result<String> {
    let model = open_model(&args.model, args.spec.as_deref())?;
    modes_model(model, args)
}

fn modes_model(mut model: Model, args: &ModesArgs) -> Result<String> {
    let info = model.shared_info().clone();
    // Every check of the input before anything runs or is written.
    let settings = settings(args.params.as_deref(), &args.set, &info)?;
    let phase = match &args.phase {
        None => 0,
        Some(name) => info.phase_index(name).ok_or_else(|| {
            let names: Vec<&str> = info.phases.iter().map(|p| p.name.as_str()).collect();
            anyhow!(
                "--phase {name}: model `{}` has no phase `{name}`{}; its phases: {}",
                info.name,
                did_you_mean(name, &names),
                names.join(", ")
            )
        })?,
    };
    let frozen = info.phases.get(phase).map_or(&[][..], |p| &p.frozen[..]);
    let (mut guess, _) = model.initial_state();
    for a in &args.at {
        let names: Vec<&str> = info.coordinates.iter().map(|c| c.name.as_str()).collect();
        let i = info.coordinate_index(&a.name).ok_or_else(|| {
            anyhow!(
                "--at {}={}: model `{}` has no coordinate `{}`{}; its coordinates: {}",
                a.name,
                a.text,
                info.name,
                a.name,
                did_you_mean(&a.name, &names),
                names.join(", ")
            )
        })?;
        if !frozen.contains(&i) {
            let held: Vec<&str> = info
                .phases
                .iter()
                .filter(|p| p.frozen.contains(&i))
                .map(|p| p.name.as_str())
                .collect();
            bail!(
                "--at {}={}: `{}` is free in phase `{}`, so its value at rest comes from the \
                 equilibrium; --at places coordinates that the phase holds{}",
                a.name,
                a.text,
                a.name,
                info.phases[phase].name,
                if held.is_empty() {
                    String::new()
                } else {
                    format!(
                        " (phases that hold `{}`: {})",
                        a.name,
                        held.iter()
                            .map(|p| format!("`{p}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            );
        }
        guess[i] = a
            .value_in(&info.coordinates[i].unit, "--at", "coordinate")
            .map_err(anyhow::Error::msg)?;
    }
    outdir::check(&args.out, args.force)?;

    let analysis = analyse(&mut model, &settings, phase, &guess)?;

    let mut staging = Staging::new(&args.out, args.force)?;
    write_modes_csv(&analysis, &staging.path("modes.csv"))?;
    write_shapes_csv(&analysis, &staging.path("mode_shapes.csv"))?;
    write_rest_csv(&analysis, &staging.path("rest.csv"))?;
    let mut files = vec!["modes.csv", "mode_shapes.csv", "rest.csv"];
    if !args.no_plots {
        plot::draw_shapes(&analysis, &staging.path("mode_shapes.svg"))?;
        files.push("mode_shapes.svg");
    }
    if args.report {
        let data = super::report::modes_data(&analysis, &model.param_values());
        super::report::write_page(&data, &staging.path(super::report::FILE))?;
        files.push(super::report::FILE);
    }
    let dest = staging.dest().display().to_string();
    staging.commit()?;
    if args.quiet {
        return Ok(String::new());
    }
    let mut text = report(&analysis);
    let _ = writeln!(text, "\nwrote {dest}/: {}", files.join(", "));
    Ok(text)
}

/// Sets the parameters and the phase, finds the rest state from `guess`,
/// linearizes there and solves for the modes.
pub fn analyse(
    model: &mut Model,
    settings: &[Setting],
    phase: usize,
    guess: &[f64],
) -> Result<Analysis> {
    let info = model.shared_info().clone();
    apply(model, settings)?;
    model.set_phase(phase);
    let phase_name = info.phases.get(phase).map_or("main", |p| p.name.as_str());
    let rest = match rest_state(model, 0.0, guess, &EquilibriumOptions::default()) {
        Ok(rest) => rest,
        Err(e) => bail!(
            "cannot find the static equilibrium of `{}` in phase `{phase_name}`: {e}{}",
            info.name,
            unbalanced(model, guess)
        ),
    };
    let mut rest_outputs = vec![0.0; info.outputs.len()];
    model.outputs(0.0, &rest.q, &vec![0.0; rest.q.len()], &mut rest_outputs);
    let lin = linearize(model, 0.0, &rest.q);
    let modes = lin.damped_modes().map_err(|e| {
        anyhow!(
            "cannot compute the modes of `{}` in phase `{phase_name}`: {e}",
            info.name
        )
    })?;
    Ok(Analysis {
        info,
        phase,
        rest_q: rest.q,
        rest_residual: rest.residual,
        rest_outputs,
        modes: modes.modes,
        undamped_eigenvalues: modes.undamped.eigenvalues,
        free: modes.free,
    })
}

/// A hint for a failed equilibrium: the free coordinates on which the
/// potential pushes at the guess without any stiffness to balance it (a
/// coordinate that no state at rest can hold, such as the rocket's travel
/// along the ramp while it is free to move).
fn unbalanced(model: &mut Model, guess: &[f64]) -> String {
    let info = model.shared_info().clone();
    let n = model.dim();
    let frozen = model.frozen().to_vec();
    let mut g = vec![0.0; n];
    model.potential_gradient(0.0, guess, &mut g);
    let mut h = vec![0.0; n * n];
    model.potential_hessian(0.0, guess, &mut h);
    let diag = (0..n).fold(0f64, |m, i| m.max(h[i * n + i].abs()));
    let names: Vec<String> = (0..n)
        .filter(|&i| !frozen.contains(&i))
        .filter(|&i| g[i] != 0.0 && h[i * n + i].abs() <= 1e-12 * diag)
        .map(|i| {
            let c = &info.coordinates[i].name;
            format!("`{c}` (dV/d{c} = {} and no stiffness)", num(g[i]))
        })
        .collect();
    if names.is_empty() {
        String::new()
    } else {
        format!(
            "; nothing holds {} at rest: choose a phase that freezes it",
            names.join(", ")
        )
    }
}

/// The text that `modes` prints.
pub fn report(an: &Analysis) -> String {
    let info = &an.info;
    let mut out = String::new();
    let phase = &info.phases[an.phase.min(info.phases.len() - 1)];
    let frozen: Vec<String> = phase
        .frozen
        .iter()
        .map(|&i| {
            let c = &info.coordinates[i];
            format!("{} = {} {}", c.name, num(an.rest_q[i]), c.unit)
        })
        .collect();
    let _ = writeln!(
        out,
        "model `{}`, phase `{}`{}: linearized at rest (t = 0)",
        info.name,
        phase.name,
        if frozen.is_empty() {
            String::new()
        } else {
            format!(" (frozen: {})", frozen.join(", "))
        }
    );
    let rest: Vec<String> = info
        .coordinates
        .iter()
        .zip(&an.rest_q)
        .map(|(c, v)| format!("{} = {} {}", c.name, num(*v), c.unit))
        .collect();
    let _ = writeln!(
        out,
        "rest: {} (equilibrium residual {:.1e})",
        rest.join(", "),
        an.rest_residual
    );
    let free = &an.free;
    let _ = writeln!(
        out,
        "\nmodes of A x'' + C x' + K x = 0, from (s^2 A + s C + K) x = 0; f_n = |s|/2pi, \
         f_d = Im(s)/2pi, zeta = -Re(s)/|s|;\nper coordinate its share of the mode's \
         kinetic energy, A_ii |x_i|^2 / sum_j A_jj |x_j|^2 [%]; the largest names the mode"
    );
    let mut head = format!(
        "{:>4}  {:<16} {:>9} {:>9} {:>7}",
        "mode", "kind", "f_n [Hz]", "f_d [Hz]", "zeta"
    );
    for &i in free {
        let _ = write!(head, " {:>7}", info.coordinates[i].name);
    }
    let _ = writeln!(out, "{head}  dominant");
    for (k, m) in an.modes.iter().enumerate() {
        let opt = |v: Option<f64>, prec: usize| match v {
            None => "-".to_string(),
            Some(0.0) => "0".to_string(),
            Some(v) => fixed(v, prec),
        };
        let kind = match m.kind {
            ModeKind::RigidBody => "rigid-body mode",
            ModeKind::Oscillatory => "oscillatory",
            ModeKind::Overdamped => "decays (real s)",
            ModeKind::Divergent => "diverges (real s)",
        };
        let mut line = format!(
            "{:>4}  {:<16} {:>9} {:>9} {:>7}",
            k + 1,
            kind,
            opt(m.natural_frequency_hz(), 4),
            opt(m.damped_frequency_hz(), 4),
            opt(m.damping_ratio(), 4),
        );
        for &i in free {
            let _ = write!(line, " {:>7.1}", 100.0 * m.kinetic_share[i]);
        }
        // Coordinates whose share equals the largest one's are named too.
        let top = m.kinetic_share[m.dominant];
        let tied: Vec<&str> = free
            .iter()
            .filter(|&&i| (m.kinetic_share[i] - top).abs() <= 1e-9)
            .map(|&i| info.coordinates[i].name.as_str())
            .collect();
        if tied.len() > 1 {
            let _ = write!(line, "  {} (equal shares)", tied.join(", "));
        } else {
            let _ = write!(line, "  {}", info.coordinates[m.dominant].name);
        }
        if matches!(m.kind, ModeKind::Overdamped | ModeKind::Divergent) {
            let _ = write!(line, " (s = {} 1/s)", num(m.eigenvalue.re));
        }
        let _ = writeln!(out, "{line}");
    }
    let w2 = &an.undamped_eigenvalues;
    let w2_max = w2.iter().fold(0f64, |a, b| a.max(b.abs()));
    let undamped: Vec<String> = w2
        .iter()
        .map(
            |&w| match launcher::core::modes::undamped_frequency_hz(w, w2_max) {
                Some(0.0) => "0 (rigid-body)".to_string(),
                Some(f) => format!("{f:.4}"),
                None => format!("unstable (w^2 = {})", num(w)),
            },
        )
        .collect();
    let _ = writeln!(
        out,
        "undamped natural frequencies (K x = w^2 A x) [Hz]: {}",
        undamped.join(", ")
    );
    let worst = an.modes.iter().map(|m| m.residual).fold(0f64, f64::max);
    let _ = writeln!(out, "largest relative residual of a mode: {worst:.1e}");
    out
}

/// The header and rows of `modes.csv`.
fn write_modes_csv(an: &Analysis, path: &Path) -> Result<()> {
    let info = &an.info;
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create `{}`", path.display()))?;
    let mut header: Vec<String> = [
        "mode",
        "kind",
        "natural_frequency_hz",
        "damped_frequency_hz",
        "damping_ratio",
        "decay_rate_per_s",
        "eigenvalue_re",
        "eigenvalue_im",
        "dominant",
        "residual",
    ]
    .map(String::from)
    .to_vec();
    for &i in &an.free {
        header.push(format!("kinetic_share_{}", info.coordinates[i].name));
    }
    for &i in &an.free {
        header.push(format!("strain_share_{}", info.coordinates[i].name));
    }
    w.write_record(&header)?;
    let opt = |v: Option<f64>| v.map_or(String::new(), exact);
    for (k, m) in an.modes.iter().enumerate() {
        let mut row = vec![
            (k + 1).to_string(),
            m.kind.describe().to_string(),
            opt(m.natural_frequency_hz()),
            opt(m.damped_frequency_hz()),
            opt(m.damping_ratio()),
            exact(m.decay_rate()),
            exact(m.eigenvalue.re),
            exact(m.eigenvalue.im),
            info.coordinates[m.dominant].name.to_string(),
            exact(m.residual),
        ];
        for &i in &an.free {
            row.push(exact(m.kinetic_share[i]));
        }
        for &i in &an.free {
            row.push(
                m.strain_share
                    .as_ref()
                    .map_or(String::new(), |s| exact(s[i])),
            );
        }
        w.write_record(&row)?;
    }
    w.flush()
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    Ok(())
}

/// `mode_shapes.csv`: one row per mode and coordinate.
fn write_shapes_csv(an: &Analysis, path: &Path) -> Result<()> {
    let info = &an.info;
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create `{}`", path.display()))?;
    w.write_record([
        "mode",
        "coordinate",
        "unit",
        "re",
        "im",
        "magnitude",
        "phase_deg",
        "kinetic_share",
        "strain_share",
    ])?;
    for (k, m) in an.modes.iter().enumerate() {
        for &i in &an.free {
            let z = m.shape[i];
            let c = &info.coordinates[i];
            w.write_record([
                (k + 1).to_string(),
                c.name.to_string(),
                c.unit.to_string(),
                exact(z.re),
                exact(z.im),
                exact(z.norm()),
                exact(if z.norm() > 0.0 {
                    z.arg().to_degrees()
                } else {
                    0.0
                }),
                exact(m.kinetic_share[i]),
                m.strain_share
                    .as_ref()
                    .map_or(String::new(), |s| exact(s[i])),
            ])?;
        }
    }
    w.flush()
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    Ok(())
}

/// `rest.csv`: the rest state and every output there.
fn write_rest_csv(an: &Analysis, path: &Path) -> Result<()> {
    let info = &an.info;
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create `{}`", path.display()))?;
    w.write_record(["kind", "name", "value", "unit", "description"])?;
    for (c, v) in info.coordinates.iter().zip(&an.rest_q) {
        w.write_record(["coordinate", &c.name, &exact(*v), &c.unit, &c.description])?;
    }
    for (o, v) in info.outputs.iter().zip(&an.rest_outputs) {
        w.write_record(["output", &o.name, &exact(*v), &o.unit, &o.description])?;
    }
    w.flush()
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    Ok(())
}
