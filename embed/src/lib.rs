//! The generated models behind a trait object whose size is known only at
//! run time, for the forms other tools take: the C interface
//! (`launcher-capi`), the Python module (`launcher-py`) and the FMI 3.0 FMU
//! (`launcher-fmu`).
//!
//! A generated model implements `launcher_core::Model<N>` for a fixed `N`
//! known at compile time. A C caller, a Python program or an FMU importer
//! sees a model with `n` coordinates at run time; [`DynModel`] is that view:
//! slices instead of arrays, a length check on every call, errors instead of
//! panics. [`Typed`] implements it for any `Model<N>` that is [`Send`] and
//! [`Sync`]; a spec read at run time plugs in through [`spec`]
//! (`spec::from_source(text, "my_model.toml")`), derived in-process.
//!
//! Everything that integrates (the launch scenario, the stages of a
//! co-simulation step) is generic code over `Model<N>` reached through the
//! trait object; see [`launch`] for the scenario.
//!
//! ```
//! use launcher_embed::{builtin, LaunchOptions};
//!
//! let mut m = builtin("launcher").unwrap();
//! m.set_param("b_cil", 2e5).unwrap();
//! let n = m.n();
//! let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
//! m.initial_state(&mut q, &mut qd).unwrap();
//! let (mut a, mut s) = (vec![0.0; n * n], vec![0.0; n]);
//! m.mass_matrix_rhs(0.0, &q, &qd, &mut a, &mut s).unwrap();
//! assert_eq!(a[1], a[n]); // A is symmetric
//!
//! let run = m.launch(&LaunchOptions::default()).unwrap();
//! let exit = run.transition_event().unwrap();
//! assert_eq!(exit.name, "exit");
//! assert!(exit.t > 0.1 && exit.t < 0.2);
//! ```

#![warn(missing_docs)]

pub mod launch;
pub mod spec;

use launcher_core::{
    equilibrium, Equilibrium, EquilibriumError, EquilibriumOptions, Model, ModelInfo, State,
};

pub use launch::{Launch, LaunchEvent, LaunchOptions, Peak, Peaks};

/// Everything that can go wrong when a model is used through [`DynModel`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// No built-in model of that name.
    #[error("unknown model `{name}` (known models: {known})")]
    UnknownModel {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// The model has no parameter of that name.
    #[error("unknown parameter `{name}` of model `{model}` (the model has: {known})")]
    UnknownParameter {
        /// Model name.
        model: &'static str,
        /// The name asked for.
        name: String,
        /// The model's parameter names, comma-separated.
        known: String,
    },
    /// The run has no series (coordinate or output) of that name.
    #[error("unknown series `{name}` (coordinates: {coordinates}; outputs: {outputs})")]
    UnknownSeries {
        /// The name asked for.
        name: String,
        /// The coordinate names, comma-separated.
        coordinates: String,
        /// The output names, comma-separated.
        outputs: String,
    },
    /// A buffer of the wrong length.
    #[error("`{what}` has {got} values, expected {expected}")]
    Length {
        /// Which argument.
        what: &'static str,
        /// Length needed.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A value outside what is accepted.
    #[error("invalid {what} = {value}: expected {expected}")]
    Invalid {
        /// Which argument or option.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The static equilibrium could not be found.
    #[error("cannot find the static equilibrium of `{model}` in phase `{phase}`: {message}")]
    Equilibrium {
        /// Model name.
        model: &'static str,
        /// Phase name.
        phase: &'static str,
        /// What the solver reported.
        message: String,
    },
    /// A spec read at run time could not be derived (every error of the
    /// text, each as `file:line:col: message`), or has more coordinates
    /// than run.
    #[error("{0}")]
    Spec(String),
    /// Evaluating or integrating the model failed (a NaN, a singular mass
    /// matrix, a step-size underflow, too many steps).
    #[error("{0}")]
    Numeric(String),
}

/// A model with `n` generalized coordinates, `n` known at run time.
///
/// Matrices are row-major: `a[i * n + k]` is `A[i][k]`. Every slice must
/// have the length the method names, or the call returns
/// [`Error::Length`] and writes nothing. The phase is part of the model's
/// state, as for `Model<N>`; every evaluation uses the equations of the
/// current phase.
pub trait DynModel: Send + Sync {
    /// Static description: names, units, phases, events.
    fn info(&self) -> &'static ModelInfo;
    /// Number of generalized coordinates.
    fn n(&self) -> usize;
    /// Number of outputs.
    fn n_outputs(&self) -> usize {
        self.info().outputs.len()
    }
    /// Number of events.
    fn n_events(&self) -> usize {
        self.info().events.len()
    }
    /// Current value of the parameter `name`.
    fn param(&self, name: &str) -> Option<f64>;
    /// Sets the parameter `name` (any finite value).
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), Error>;
    /// Index of the current phase in `info().phases`.
    fn phase(&self) -> usize;
    /// Switches to phase `phase` (an index in `info().phases`).
    fn set_phase(&mut self, phase: usize) -> Result<(), Error>;
    /// The spec's initial guess of the coordinates and its initial rates.
    fn initial_state(&self, q: &mut [f64], qd: &mut [f64]) -> Result<(), Error>;
    /// Mass matrix `A(q)` (`n * n`, row-major) and right-hand side
    /// `S(q, q', t)` (`n`) of `A q'' = S`.
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        a: &mut [f64],
        s: &mut [f64],
    ) -> Result<(), Error>;
    /// Accelerations `q''`, the solution of `A q'' = S`.
    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<(), Error>;
    /// Named outputs (`n_outputs()` values).
    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) -> Result<(), Error>;
    /// Event functions (`n_events()` values).
    fn events(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) -> Result<(), Error>;
    /// Kinetic and potential energy `(T, V)`.
    fn energies(&self, t: f64, q: &[f64], qd: &[f64]) -> Result<(f64, f64), Error>;
    /// Static equilibrium in the current phase, from the guess `q_guess`,
    /// written into `q`; returns the residual (max-norm of `dV/dq`).
    fn equilibrium(&self, t: f64, q_guess: &[f64], q: &mut [f64]) -> Result<f64, Error>;
    /// Integrates from `(t0, q, qd)` towards `t_end` with Dormand-Prince
    /// 5(4), applying the phase transitions of the events on the way; stops
    /// at `t_end`, at a terminal event, or right after a transition that
    /// changed the phase. `q` and `qd` are updated to where it stopped.
    fn advance(
        &mut self,
        t0: f64,
        q: &mut [f64],
        qd: &mut [f64],
        t_end: f64,
        options: &AdvanceOptions,
    ) -> Result<Advance, Error>;
    /// Runs the launch scenario (see [`launch`]) with the current
    /// parameters; the model is left in the phase the run ended in.
    fn launch(&mut self, options: &LaunchOptions) -> Result<Launch, Error>;
}

/// Options of [`DynModel::advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdvanceOptions {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step to try (a previous [`Advance::h_next`]); `None` for the
    /// automatic choice.
    pub h_init: Option<f64>,
}

/// Where [`DynModel::advance`] stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// Time reached.
    pub t: f64,
    /// Why it stopped there.
    pub stop: AdvanceStop,
    /// The step the integrator would try next (for the next call's
    /// `h_init`); `None` after a transition, where the step is chosen
    /// afresh.
    pub h_next: Option<f64>,
}

/// Why [`DynModel::advance`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdvanceStop {
    /// The end time was reached.
    EndTime,
    /// An event changed the phase (the transition is applied: the model is
    /// in phase `to`, the rates frozen there are zero).
    PhaseChange {
        /// Index of the event that fired first.
        event: usize,
        /// Phase before.
        from: usize,
        /// Phase after.
        to: usize,
    },
    /// A terminal event fired; its transition is not applied.
    Terminal {
        /// Index of the event.
        event: usize,
    },
}

/// A `Model<N>` seen as a [`DynModel`].
#[derive(Debug, Clone)]
pub struct Typed<M, const N: usize> {
    model: M,
}

impl<M: Model<N>, const N: usize> Typed<M, N> {
    /// Wraps `model`.
    pub fn new(model: M) -> Self {
        Self { model }
    }
    /// The wrapped model.
    pub fn get(&self) -> &M {
        &self.model
    }
    /// The wrapped model, mutably.
    pub fn get_mut(&mut self) -> &mut M {
        &mut self.model
    }
}

/// Names of the built-in models (generated from `model-spec/`).
pub fn builtin_names() -> &'static [&'static str] {
    &launcher::models::NAMES
}

/// A fresh built-in model called `name`, with its default parameters, in
/// its first phase.
pub fn builtin(name: &str) -> Result<Box<dyn DynModel>, Error> {
    launcher::with_model!(name, |m| Box::new(Typed::new(m)) as Box<dyn DynModel>).ok_or_else(|| {
        Error::UnknownModel {
            name: name.to_string(),
            known: builtin_names().join(", "),
        }
    })
}

/// Checks the length of `v`.
pub(crate) fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), Error> {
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

/// `v` as an array of `N`, or a length error.
pub(crate) fn array<const N: usize>(what: &'static str, v: &[f64]) -> Result<[f64; N], Error> {
    v.try_into().map_err(|_| Error::Length {
        what,
        expected: N,
        got: v.len(),
    })
}

/// The static equilibrium as the launch scenario finds it: Newton's method
/// as tight as rounding allows (a rest state slightly off shows up as a
/// spurious oscillation), accepted if it meets the runtime's default
/// tolerance; failing that, the default options.
pub(crate) fn rest<const N: usize, M: Model<N> + ?Sized>(
    model: &M,
    t: f64,
    q_guess: &[f64; N],
) -> Result<Equilibrium<N>, Error> {
    let default = EquilibriumOptions::default();
    let tight = EquilibriumOptions {
        tol: 0.0,
        rtol: 0.0,
        ..default
    };
    match equilibrium(model, t, q_guess, &tight) {
        Ok(e) => Ok(e),
        Err(EquilibriumError::NotConverged {
            iterations,
            residual,
            q,
        }) if residual <= default.tol => Ok(Equilibrium {
            q,
            iterations,
            residual,
        }),
        Err(_) => equilibrium(model, t, q_guess, &default),
    }
    .map_err(|e| {
        let info = model.info();
        Error::Equilibrium {
            model: info.name,
            phase: info.phases.get(model.phase()).map_or("main", |p| p.name),
            message: e.to_string(),
        }
    })
}

impl<M: Model<N> + Send + Sync, const N: usize> DynModel for Typed<M, N> {
    fn info(&self) -> &'static ModelInfo {
        self.model.info()
    }
    fn n(&self) -> usize {
        N
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.model.param(name)
    }
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), Error> {
        if !value.is_finite() {
            return Err(Error::Invalid {
                what: "parameter value",
                value,
                expected: "a finite number",
            });
        }
        self.model
            .set_param(name, value)
            .map_err(|e| Error::UnknownParameter {
                model: self.model.info().name,
                name: e.name,
                known: e.known,
            })
    }
    fn phase(&self) -> usize {
        self.model.phase()
    }
    fn set_phase(&mut self, phase: usize) -> Result<(), Error> {
        let n = self.model.info().phases.len().max(1);
        if phase >= n {
            return Err(Error::Invalid {
                what: "phase",
                value: phase as f64,
                expected: "an index of the model's phases",
            });
        }
        self.model.set_phase(phase);
        Ok(())
    }
    fn initial_state(&self, q: &mut [f64], qd: &mut [f64]) -> Result<(), Error> {
        check_len("q", q, N)?;
        check_len("qd", qd, N)?;
        let (q0, qd0) = self.model.initial_state();
        q.copy_from_slice(&q0);
        qd.copy_from_slice(&qd0);
        Ok(())
    }
    fn mass_matrix_rhs(
        &self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        a: &mut [f64],
        s: &mut [f64],
    ) -> Result<(), Error> {
        let (q, qd) = (array::<N>("q", q)?, array::<N>("qd", qd)?);
        check_len("a", a, N * N)?;
        check_len("s", s, N)?;
        let mut am = [[0.0; N]; N];
        let mut sv = [0.0; N];
        self.model.mass_matrix_rhs(t, &q, &qd, &mut am, &mut sv);
        for (row, out) in am.iter().zip(a.chunks_exact_mut(N.max(1))) {
            out.copy_from_slice(row);
        }
        s.copy_from_slice(&sv);
        Ok(())
    }
    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], qdd: &mut [f64]) -> Result<(), Error> {
        let y = State::new(array::<N>("q", q)?, array::<N>("qd", qd)?);
        check_len("qdd", qdd, N)?;
        let x = launcher_core::accelerations(&self.model, t, &y)
            .map_err(|e| Error::Numeric(e.to_string()))?;
        qdd.copy_from_slice(&x);
        Ok(())
    }
    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) -> Result<(), Error> {
        let (q, qd) = (array::<N>("q", q)?, array::<N>("qd", qd)?);
        check_len("outputs", out, self.n_outputs())?;
        self.model.outputs(t, &q, &qd, out);
        Ok(())
    }
    fn events(&self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) -> Result<(), Error> {
        let (q, qd) = (array::<N>("q", q)?, array::<N>("qd", qd)?);
        check_len("events", out, self.n_events())?;
        self.model.events(t, &q, &qd, out);
        Ok(())
    }
    fn energies(&self, t: f64, q: &[f64], qd: &[f64]) -> Result<(f64, f64), Error> {
        let (q, qd) = (array::<N>("q", q)?, array::<N>("qd", qd)?);
        Ok((
            self.model.kinetic_energy(t, &q, &qd),
            self.model.potential_energy(t, &q),
        ))
    }
    fn equilibrium(&self, t: f64, q_guess: &[f64], q: &mut [f64]) -> Result<f64, Error> {
        let guess = array::<N>("q_guess", q_guess)?;
        check_len("q", q, N)?;
        let e = rest(&self.model, t, &guess)?;
        q.copy_from_slice(&e.q);
        Ok(e.residual)
    }
    fn advance(
        &mut self,
        t0: f64,
        q: &mut [f64],
        qd: &mut [f64],
        t_end: f64,
        options: &AdvanceOptions,
    ) -> Result<Advance, Error> {
        let y0 = State::new(array::<N>("q", q)?, array::<N>("qd", qd)?);
        let (advance, y) = launch::advance(&mut self.model, t0, y0, t_end, options)?;
        q.copy_from_slice(&y.q);
        qd.copy_from_slice(&y.qd);
        Ok(advance)
    }
    fn launch(&mut self, options: &LaunchOptions) -> Result<Launch, Error> {
        launch::run(&mut self.model, options)
    }
}
