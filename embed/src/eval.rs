//! The model's evaluations for a caller whose buffers come from outside
//! (a C array, a Python list, an FMU importer): every length is checked
//! before the model is called, and a wrong one is an [`Error::Length`]
//! that writes nothing, where [`Model`] itself would panic. Phases and
//! parameters are checked the same way.
//!
//! Matrices are row by row: `a[i * n + k]` is `A[i][k]`.

use launcher::core::{rest_state, EquilibriumOptions, Model, ParamError};

use crate::Error;

/// Checks the length of `v`.
pub fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), Error> {
    if v.len() == expected {
        Ok(())
    } else {
        Err(Error::Length {
            what,
            expected,
            got: v.len(),
        })
    }
}

fn check_state(model: &Model, q: &[f64], qd: &[f64]) -> Result<(), Error> {
    check_len("q", q, model.dim())?;
    check_len("qd", qd, model.dim())
}

/// The value of the parameter `name`.
pub fn param(model: &Model, name: &str) -> Result<f64, Error> {
    model
        .param(name)
        .ok_or_else(|| ParamError::unknown(model.info(), name).into())
}

/// Index of the phase called `name`.
pub fn phase_index(model: &Model, name: &str) -> Result<usize, Error> {
    let info = model.info();
    info.phase_index(name).ok_or_else(|| {
        let known: Vec<&str> = info.phases.iter().map(|p| p.name.as_str()).collect();
        Error::UnknownPhase {
            name: name.to_string(),
            model: info.name.clone(),
            known: known.join(", "),
        }
    })
}

/// Puts the model in phase `phase` ([`Model::set_phase`]: every group in
/// its first phase, then `phase`'s group in `phase`).
pub fn set_phase(model: &mut Model, phase: usize) -> Result<(), Error> {
    let count = model.info().phases.len();
    if phase >= count {
        return Err(Error::Invalid {
            what: "phase",
            value: phase as f64,
            expected: format!("an index of the model's {count} phases"),
        });
    }
    model.set_phase(phase);
    Ok(())
}

/// The spec's start guess of the coordinates and its start rates.
pub fn initial_state(model: &Model, q: &mut [f64], qd: &mut [f64]) -> Result<(), Error> {
    check_state(model, q, qd)?;
    let (q0, qd0) = model.initial_state();
    q.copy_from_slice(&q0);
    qd.copy_from_slice(&qd0);
    Ok(())
}

/// Mass matrix `A(q)` (`n * n`) and right-hand side `S(q, q', t)` (`n`)
/// of `A q'' = S`, in the current phase.
pub fn mass_matrix_rhs(
    model: &mut Model,
    t: f64,
    q: &[f64],
    qd: &[f64],
    a: &mut [f64],
    s: &mut [f64],
) -> Result<(), Error> {
    check_state(model, q, qd)?;
    let n = model.dim();
    check_len("a", a, n * n)?;
    check_len("s", s, n)?;
    model.mass_matrix_rhs(t, q, qd, a, s);
    Ok(())
}

/// The accelerations `q''` solving `A q'' = S`.
pub fn accelerations(
    model: &mut Model,
    t: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &mut [f64],
) -> Result<(), Error> {
    check_state(model, q, qd)?;
    check_len("qdd", qdd, model.dim())?;
    model.accelerations(t, q, qd, qdd).map_err(|e| {
        let info = model.info();
        Error::Numeric(format!("{}", e.at(info, t, q, qd)))
    })?;
    Ok(())
}

/// The named outputs ([`Model::n_outputs`] values).
pub fn outputs(
    model: &mut Model,
    t: f64,
    q: &[f64],
    qd: &[f64],
    out: &mut [f64],
) -> Result<(), Error> {
    check_state(model, q, qd)?;
    check_len("outputs", out, model.n_outputs())?;
    model.outputs(t, q, qd, out);
    Ok(())
}

/// The event functions ([`Model::n_events`] values).
pub fn events(
    model: &mut Model,
    t: f64,
    q: &[f64],
    qd: &[f64],
    out: &mut [f64],
) -> Result<(), Error> {
    check_state(model, q, qd)?;
    check_len("events", out, model.n_events())?;
    model.events(t, q, qd, out);
    Ok(())
}

/// Kinetic and potential energy `(T, V)`.
pub fn energies(model: &mut Model, t: f64, q: &[f64], qd: &[f64]) -> Result<(f64, f64), Error> {
    check_state(model, q, qd)?;
    Ok((model.kinetic_energy(t, q, qd), model.potential_energy(t, q)))
}

/// The static equilibrium in the current phase from the guess `q_guess`,
/// written into `q`, found as the launch scenario finds its rest state
/// ([`rest_state`]); returns the residual (max-norm of `dV/dq`).
pub fn equilibrium(
    model: &mut Model,
    t: f64,
    q_guess: &[f64],
    q: &mut [f64],
) -> Result<f64, Error> {
    check_len("q_guess", q_guess, model.dim())?;
    check_len("q", q, model.dim())?;
    let e = rest_state(model, t, q_guess, &EquilibriumOptions::default()).map_err(|e| {
        let info = model.info();
        Error::Numeric(format!(
            "cannot find the static equilibrium of `{}` in phase `{}`: {e}",
            info.name,
            info.phase_name(model.phase())
        ))
    })?;
    q.copy_from_slice(&e.q);
    Ok(e.residual)
}
