//! What can go wrong while integrating, and interpolation out of range.
//!
//! The variants carry the numbers needed to reproduce a failure; the state
//! arrays are `[f64; N]`, so building an error never allocates. This module
//! depends on nothing else in the crate.

/// What was found non-finite by [`SimError::NonFinite`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A coordinate of the state.
    Position,
    /// A rate of the state.
    Rate,
    /// A row of the mass matrix returned by the model.
    MassMatrix,
    /// An entry of the right-hand side `S` returned by the model.
    RightHandSide,
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Quantity::Position => "position",
            Quantity::Rate => "rate",
            Quantity::MassMatrix => "mass-matrix row",
            Quantity::RightHandSide => "right-hand side",
        })
    }
}

/// Everything that can stop an integration.
///
/// The variants carry the numbers needed to reproduce the failure; the state
/// arrays are `[f64; N]`, so building an error never allocates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError<const N: usize> {
    /// A NaN or infinity in the state or in what the model returned.
    #[error("non-finite {quantity} of coordinate `{name}` (index {index}) at t = {t}; q = {q:?}, qd = {qd:?}")]
    NonFinite {
        /// Time of the evaluation.
        t: f64,
        /// Index of the coordinate (row of `A`, entry of `S`, of `q` or `qd`).
        index: usize,
        /// Name of that coordinate.
        name: &'static str,
        /// Which quantity was not finite.
        quantity: Quantity,
        /// Coordinates at the evaluation.
        q: [f64; N],
        /// Rates at the evaluation.
        qd: [f64; N],
    },
    /// A coordinate or a rate went far outside its sampling range (see
    /// [`crate::SimOptions::divergence`]): the integration diverges.
    #[error(
        "the solution diverged at t = {t}: the {quantity} of `{name}` (index {index}) reached \
         {value:e}, far outside its sampling range [{}, {}]; q = {q:?}, qd = {qd:?}",
        range.0,
        range.1
    )]
    Diverged {
        /// Time of the state.
        t: f64,
        /// Index of the coordinate.
        index: usize,
        /// Its name.
        name: &'static str,
        /// Whether the coordinate itself or its rate diverged.
        quantity: Quantity,
        /// The value reached.
        value: f64,
        /// The sampling range of the coordinate (or of its rate).
        range: (f64, f64),
        /// Coordinates there.
        q: [f64; N],
        /// Rates there.
        qd: [f64; N],
    },
    /// The adaptive step size fell below what the time resolution allows.
    #[error("step size underflow at t = {t}: h = {h:e}")]
    StepSizeUnderflow {
        /// Time at the start of the failed step.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// Neither Cholesky nor LU could solve `A q'' = S`.
    #[error("singular mass matrix at t = {t}; q = {q:?}, qd = {qd:?}")]
    SingularMassMatrix {
        /// Time of the evaluation.
        t: f64,
        /// Coordinates at the evaluation.
        q: [f64; N],
        /// Rates at the evaluation.
        qd: [f64; N],
    },
    /// The end time is before the start time, or one of them is not finite.
    #[error("end time {t_end} is before start time {t0} (or not finite)")]
    EndBeforeStart {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// A stop time that is not finite or lies before the current time.
    #[error("stop time {stop} is before the current time {t} (or not finite)")]
    InvalidStopTime {
        /// Current time of the stepper.
        t: f64,
        /// The stop time asked for.
        stop: f64,
    },
    /// Tolerances must be finite, non-negative and not both zero.
    #[error("invalid tolerances rtol = {rtol}, atol = {atol} (need finite, >= 0, not both 0)")]
    InvalidTolerance {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// A step size (fixed, initial or maximum) that is not finite and positive.
    #[error("invalid step size {name} = {h} (need finite and > 0)")]
    InvalidStepSize {
        /// Which option (`"h"`, `"h_init"`, `"h_max"`).
        name: &'static str,
        /// The value given.
        h: f64,
    },
    /// Any other option out of its range.
    #[error("invalid option {name} = {value}: {expected}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The run took more steps than allowed.
    #[error("too many steps ({steps}) before reaching the end, at t = {t}")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// Steps taken.
        steps: usize,
    },
}

/// Interpolation asked outside the last step.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("cannot interpolate at t = {t}: the last step covers [{start}, {end}]")]
pub struct OutOfRange {
    /// Requested time.
    pub t: f64,
    /// Start of the interval covered.
    pub start: f64,
    /// End of the interval covered.
    pub end: f64,
}
