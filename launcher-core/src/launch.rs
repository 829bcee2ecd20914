//! A launch from rest: the static equilibrium in the initial phase, then a
//! run from there with the driver, displacements measured from it.
//!
//! [`launch`] is what a study calls once per parameter set: it sets the
//! phase, finds the rest state ([`rest_state`]) from the model's own guess
//! ([`Model::initial_state`]) or the caller's, starts there with the
//! model's initial rates (or the caller's), and runs [`crate::run`] with
//! the rest state as the reference of displacements. Nothing in it knows
//! what the model is.

use crate::equilibrium::{equilibrium, Equilibrium, EquilibriumError, EquilibriumOptions};
use crate::error::SimError;
use crate::model::{Model, ModelInfo};
use crate::observe::{Observer, Outcome};
use crate::simulate::{run_with_reference, SimOptions};
use crate::state::State;

/// Options of [`launch`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchOptions<const N: usize> {
    /// The run (integrator, end, grid, events, caps).
    pub sim: SimOptions,
    /// Start time (default 0).
    pub t0: f64,
    /// Phase of the rest state and of the start (default 0, the first).
    pub phase: usize,
    /// Guess of the rest state; `None` for the model's
    /// [`Model::initial_state`].
    pub guess: Option<[f64; N]>,
    /// Rates at the start; `None` for the model's [`Model::initial_state`]
    /// (zero unless the spec says otherwise).
    pub rates: Option<[f64; N]>,
    /// Tolerances of the equilibrium (see [`rest_state`]).
    pub equilibrium: EquilibriumOptions,
}

impl<const N: usize> LaunchOptions<N> {
    /// A launch with `sim`, from rest in the first phase, from the model's
    /// own guess and initial rates.
    pub fn new(sim: SimOptions) -> Self {
        Self {
            sim,
            t0: 0.0,
            phase: 0,
            guess: None,
            rates: None,
            equilibrium: EquilibriumOptions::default(),
        }
    }
}

/// What a launch found besides what its observer kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Launch<const N: usize> {
    /// The rest state the run started from.
    pub rest: Equilibrium<N>,
    /// The rates it started with.
    pub rates: [f64; N],
    /// How the run ended.
    pub outcome: Outcome<N>,
}

/// Why a launch failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LaunchError<const N: usize> {
    /// No static equilibrium in the phase of the start.
    #[error("cannot find the static equilibrium of `{model}` in phase `{phase}`: {source}")]
    Equilibrium {
        /// The model's name.
        model: &'static str,
        /// The phase's name.
        phase: &'static str,
        /// What the solver found.
        source: EquilibriumError<N>,
    },
    /// A phase index that the model does not have.
    #[error("the model `{model}` has no phase {phase} (it has {count})")]
    NoSuchPhase {
        /// The model's name.
        model: &'static str,
        /// The index asked for.
        phase: usize,
        /// How many phases the model has.
        count: usize,
    },
    /// An option out of its range (before anything ran).
    #[error("{0}")]
    Options(SimError<N>),
    /// The run from the rest state failed.
    #[error("integration failed: {source}")]
    Run {
        /// The rest state the run started from.
        rest: Equilibrium<N>,
        /// What stopped it.
        source: SimError<N>,
    },
}

/// The last phase of a model, if some event leads into it and a run does
/// not start there: the phase a launch scenario waits for before it runs
/// on for a given time ([`crate::End::AfterPhase`]).
pub fn final_phase(info: &ModelInfo) -> Option<usize> {
    let last = info.phases.len().checked_sub(1)?;
    (last > 0 && info.events.iter().any(|e| e.to_phase == Some(last))).then_some(last)
}

/// The static equilibrium near `guess` in the model's current phase, as
/// tight as rounding allows: Newton's method until it cannot improve (a
/// rest state that is slightly off shows up as a spurious oscillation of
/// the launch), accepted if its residual meets `options.tol`; if that fails
/// in another way, `equilibrium` with `options` as given.
pub fn rest_state<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    t: f64,
    guess: &[f64; N],
    options: &EquilibriumOptions,
) -> Result<Equilibrium<N>, EquilibriumError<N>> {
    let tight = EquilibriumOptions {
        tol: 0.0,
        rtol: 0.0,
        ..*options
    };
    match equilibrium(model, t, guess, &tight) {
        Ok(e) => Ok(e),
        Err(EquilibriumError::NotConverged {
            iterations,
            residual,
            q,
        }) if residual <= options.tol => Ok(Equilibrium {
            q,
            iterations,
            residual,
        }),
        Err(_) => equilibrium(model, t, guess, options),
    }
}

/// Sets `model` to `options.phase`, finds its rest state there
/// ([`rest_state`]) and runs it from rest (see the module docs), handing
/// the rows to `observer`. The model is left in the phase the run ended in.
pub fn launch<const N: usize, M: Model<N> + ?Sized, O: Observer<N> + ?Sized>(
    model: &mut M,
    options: &LaunchOptions<N>,
    observer: &mut O,
) -> Result<Launch<N>, LaunchError<N>> {
    let info = model.info();
    let count = info.phases.len().max(1);
    if options.phase >= count {
        return Err(LaunchError::NoSuchPhase {
            model: info.name,
            phase: options.phase,
            count,
        });
    }
    options
        .sim
        .validate::<N>(options.t0)
        .map_err(LaunchError::Options)?;
    model.set_phase(options.phase);
    let (q_init, qd_init) = model.initial_state();
    let guess = options.guess.unwrap_or(q_init);
    let rates = options.rates.unwrap_or(qd_init);
    let rest = rest_state(&*model, options.t0, &guess, &options.equilibrium).map_err(|source| {
        LaunchError::Equilibrium {
            model: info.name,
            phase: info.phases.get(options.phase).map_or("main", |p| p.name),
            source,
        }
    })?;
    let y0 = State::new(rest.q, rates);
    let outcome = run_with_reference(model, options.t0, y0, &rest.q, &options.sim, observer)
        .map_err(|source| LaunchError::Run { rest, source })?;
    Ok(Launch {
        rest,
        rates,
        outcome,
    })
}
