//! Model verification: checks a model's generated functions against its own
//! derivation, and the derivation against physics, at random states.
//!
//! A designer runs this after editing a spec. [`verify_model`] checks a
//! compiled model (its generated code and the spec it was generated from);
//! [`verify_spec`] checks a spec that has not been compiled, on the model
//! derived from it in-process ([`crate::spec_model`], its tapes
//! interpreted); [`verify_builtin`] checks one of the models in
//! [`crate::models`].
//!
//! # Samples
//!
//! In every phase, [`VerifyOptions::samples`] random states are drawn from a
//! seeded generator (the same seed gives the same states): each coordinate
//! uniformly in its `range`, each rate in its `rate_range`, the rates of the
//! coordinates frozen in the phase set to zero, the time in `[0, 1]`. The
//! parameters stay at their defaults, unless [`VerifyOptions::param_ranges`]
//! names some (see [`param_ranges`] for the ranges declared in a spec): those
//! are drawn uniformly in their range at every sample. The model's parameters
//! and phase are restored afterwards.
//!
//! A model whose phases form groups (a spec whose `[[phase]]` tables name a
//! `group`) has one set of equations for every combination of the groups'
//! phases, written with the switch parameters `in_<phase>`
//! ([`launcher_core::phases`]). At every sample a group state is drawn too:
//! each group in one of its phases, uniformly, from a generator of its own
//! seeded by [`VerifyOptions::seed`] (the same seed gives the same states,
//! and drawing them leaves the other draws as they are). Every
//! side compared is put in that state: the generated model and the model
//! of the tapes through [`Model::set_phase`] and [`Model::fire`] (the
//! fewest events that take each group there from its first phase), the CAS
//! interpreter through the switches (1 for the current phases, 0 for the
//! others). The coordinates frozen are those the state's phases freeze:
//! their rates are zero and their Jacobian columns skipped. A phase that no
//! chain of its group's events enters is entered by `set_phase`, which puts
//! every other group back in its first phase: the first group (in spec
//! order) that draws such a phase is put there, a later one stays in its
//! first phase. [`group_states`] lists the states a verification samples,
//! the report the distinct ones ([`Report::group_states`]), and a failure
//! names the state of its worst sample ([`Failure::phases`]). Where a model
//! has no more combinations than samples, every combination is sampled, in
//! rounds, each round in a random order of its own: the 200 samples of the
//! default options see all 3^4 = 81 states of the burst of four rockets,
//! each two or three times. A model with more combinations gets a state
//! drawn at random at every sample.
//!
//! # Checks
//!
//! Each check runs per phase (for a model with groups, once over the group
//! states sampled) and reports the sample at which it failed worst.
//!
//! Every tolerance has an absolute floor from the rounding-error magnitudes
//! of the terms that form what is compared: `16 u M`, with `u` the unit
//! roundoff and `M` the magnitude of an evaluation (`|value|` plus the
//! magnitudes of the operands weighted by the absolute partial derivatives,
//! [`codegen::tape::Op::magnitude`] on the tapes,
//! [`Cas::eval_many_with_magnitude`] on the CAS interpreter). An entry that
//! is zero in exact arithmetic but formed of terms that cancel (a row of `S`
//! in a phase that freezes the coordinates it couples to) is rounding noise
//! of the size of those terms, and passes; a wrong formula changes a value
//! by the size of its terms and still fails.
//!
//! - [`MASS_MATRIX_SYMMETRIC`]: `|A_ij - A_ji| <= 1e-12 max(|A_ij|, sqrt(|A_ii A_jj|))`
//!   plus the floor.
//! - [`MASS_MATRIX_POSITIVE_DEFINITE`]: the Cholesky decomposition of `A`
//!   exists; on failure the detail gives the smallest eigenvalue, its
//!   eigenvector and the largest eigenvalue.
//! - [`GENERATED_EQUALS_TAPE`] (compiled models only): every generated
//!   function equals the tape it was written from, bit for bit (two NaNs
//!   are equal). The tapes are made again from the spec the model is
//!   checked against, and the interpreter performs the operations of the
//!   generated code in its order ([`codegen::tape`]), so any difference is
//!   a stale build (the spec edited since) or a code generator bug.
//! - [`TAPE_EQUALS_INTERPRETER`]: every tape equals the CAS interpreter on
//!   the same expressions, which checks common subexpression elimination
//!   and the lowering into instructions against what the expressions mean.
//!   The tape computes `a / (b c)` where the interpreter computes
//!   `a b^-1 c^-1`, so the two differ by rounding, bounded to first order by
//!   `eps M` with `M` the larger of the rounding-error magnitudes of the two
//!   evaluations (large where terms cancel or a nearly cancelled value is
//!   divided by). The tolerance is `1e-12 M`
//!   ([`VerifyOptions::interpreter_tol`], about 4500 times the first-order
//!   bound). Two NaNs are equal.
//! - [`JACOBIANS_MATCH_DIFFERENCES`]: `dS/dq` and `dS/dq'` against central
//!   differences of `S`, `dV/dq` against central differences of `V`, and
//!   the Hessian against central differences of `dV/dq`; the columns of
//!   frozen coordinates are skipped. The differences are taken on a ladder
//!   of three steps, `1e-6`, `1e-4` and `1e-2` times `max(w, |x|)` with `w`
//!   the width of the variable's sampling range, and each entry is compared
//!   with the rung whose estimated error is the smallest: the rounding
//!   error `16 u M_i / h` (`M_i` the magnitude of `f_i`: a long expression
//!   whose terms cancel has a large one, and the smallest step would be off
//!   by 1e-4 there) plus the truncation error, estimated from the distance
//!   to the next smaller rung (it goes as `h^2`). The tolerance is
//!   `1e-6 (|J_ik| + s_i / w_k)`, where `s_i = |f_i| + sum_k |J_ik| w_k` is
//!   the size of `f_i` and of its variation over the sampling box (an entry
//!   is compared to the size of its row, not to itself: an entry that is
//!   zero must be zero to `1e-6` of the row), plus that estimated error and
//!   the floor of `J_ik` itself. The estimate depends on `f` alone, never
//!   on the derivative checked: a wrong derivative is as wrong against
//!   every rung.
//! - [`ENERGY_BALANCE`]: where neither `T` nor `V` depends on `t` explicitly
//!   (`T` is then a quadratic form in `q'`), Lagrange's equations imply
//!   `d(T+V)/dt = Q.q' - q'.dR/dq'`. With `q''` solved from `A q'' = S` and
//!   `d(T+V)/dt = sum_i (dE/dq_i q'_i + dE/dq'_i q''_i)` (derivatives by the
//!   CAS, values by the interpreter), both sides must agree to `1e-9` of the
//!   largest term (the solve contributes `sum_i |q'_i| (|A| |q''|)_i` to the
//!   scale: the residual of a backward-stable solve is relative to it),
//!   plus the floor of every term (the errors of `S` and `A` enter through
//!   `q''` as `q'.(dS - dA q'')`, `T` being quadratic in `q'`).
//!   Skipped, with a note, when `T` or `V` depends on `t`.
//! - [`DISSIPATION_NONNEGATIVE`]: the dissipated power `q'.dR/dq' >=
//!   -1e-9 sum_i |q'_i dR/dq'_i|` less the floor of the terms. A damper with
//!   the wrong sign violates it (the free motion then gains energy).
//!
//! For a compiled model the symmetry, definiteness and Jacobian checks use
//! the generated functions; for a spec alone they use the in-process model.
//! The energy and dissipation checks use the CAS interpreter with
//! derivatives taken by the CAS (`dT/dq`, `dT/dq'`, `dR/dq'` are not
//! generated): the tape checks tie the generated code to the same
//! expressions.

use std::fmt;

use codegen::cas::{Cas, Id, Sym};
use codegen::emit::{Function, GenModel};
use codegen::lower::Lowered;
use codegen::spec::Spec;
use codegen::tape::Inputs;
use std::cell::RefCell;

use launcher_core::Model;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt as _, SeedableRng as _};

use crate::spec_model::{Compiled, SpecEquations};

/// Name of the mass matrix symmetry check.
pub const MASS_MATRIX_SYMMETRIC: &str = "mass_matrix_symmetric";
/// Name of the mass matrix positive definiteness check.
pub const MASS_MATRIX_POSITIVE_DEFINITE: &str = "mass_matrix_positive_definite";
/// Name of the check of the generated code against its tapes.
pub const GENERATED_EQUALS_TAPE: &str = "generated_equals_tape";
/// Name of the check of the tapes against the CAS interpreter.
pub const TAPE_EQUALS_INTERPRETER: &str = "tape_equals_interpreter";
/// Name of the check of the Jacobians against central differences.
pub const JACOBIANS_MATCH_DIFFERENCES: &str = "jacobians_match_differences";
/// Name of the energy balance check.
pub const ENERGY_BALANCE: &str = "energy_balance";
/// Name of the check that dissipation never feeds energy in.
pub const DISSIPATION_NONNEGATIVE: &str = "dissipation_nonnegative";
/// Name of the check, before all others, that a compiled model was
/// generated from the spec it is verified against.
pub const MODEL_MATCHES_SPEC: &str = "model_matches_spec";

/// The seven checks, in the order a report lists them within a phase.
pub const CHECKS: [&str; 7] = [
    MASS_MATRIX_SYMMETRIC,
    MASS_MATRIX_POSITIVE_DEFINITE,
    GENERATED_EQUALS_TAPE,
    TAPE_EQUALS_INTERPRETER,
    JACOBIANS_MATCH_DIFFERENCES,
    ENERGY_BALANCE,
    DISSIPATION_NONNEGATIVE,
];

/// Sampling and tolerances of a verification (see the [module
/// documentation](self) for what each tolerance bounds).
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyOptions {
    /// Random states per phase.
    pub samples: usize,
    /// Seed of the random states.
    pub seed: u64,
    /// Parameters drawn uniformly in `[lo, hi]` at every sample, as
    /// `(name, lo, hi)`; the others stay at their defaults. Unknown names
    /// are ignored. Empty by default.
    pub param_ranges: Vec<(String, f64, f64)>,
    /// Relative tolerance of [`MASS_MATRIX_SYMMETRIC`].
    pub symmetry_tol: f64,
    /// Tolerance of [`TAPE_EQUALS_INTERPRETER`], relative to the
    /// rounding-error magnitude of an expression.
    pub interpreter_tol: f64,
    /// Smallest step of the ladder of central differences, relative to a
    /// variable's range (the others are 100 and 10,000 times it).
    pub difference_step: f64,
    /// Relative tolerance of [`JACOBIANS_MATCH_DIFFERENCES`].
    pub difference_tol: f64,
    /// Relative tolerance of [`ENERGY_BALANCE`].
    pub energy_tol: f64,
    /// Relative tolerance of [`DISSIPATION_NONNEGATIVE`].
    pub dissipation_tol: f64,
    /// Show a progress bar of the samples on stderr when it is a terminal
    /// (nothing is drawn otherwise); default false.
    pub progress: bool,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        VerifyOptions {
            samples: 200,
            seed: 0x5eed_1a0c,
            param_ranges: Vec::new(),
            symmetry_tol: 1e-12,
            interpreter_tol: 1e-12,
            difference_step: 1e-6,
            difference_tol: 1e-6,
            energy_tol: 1e-9,
            dissipation_tol: 1e-9,
            progress: false,
        }
    }
}

impl VerifyOptions {
    /// These options with every parameter that declares a `range` in `spec`
    /// sampled in it.
    pub fn sampling_params_of(mut self, spec: &Spec) -> Self {
        self.param_ranges = param_ranges(spec);
        self
    }
}

/// The parameters of `spec` that declare a `range`, as `(name, lo, hi)`.
pub fn param_ranges(spec: &Spec) -> Vec<(String, f64, f64)> {
    let ranged = spec
        .parameters
        .iter()
        .filter_map(|p| Some((p, p.range.as_ref()?)));
    ranged
        .map(|(p, r)| (p.name.text.clone(), r.lo, r.hi))
        .collect()
}

/// The sample at which a check failed worst.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Coordinates.
    pub q: Vec<f64>,
    /// Rates.
    pub qd: Vec<f64>,
    /// Time.
    pub t: f64,
    /// Values of the sampled parameters (empty when none is sampled).
    pub params: Vec<(String, f64)>,
    /// For a model whose phases form groups, the group state of the
    /// sample: the current phase of every group, by group (empty for a
    /// model without groups).
    pub phases: Vec<String>,
    /// What was compared: expected, found, difference, tolerance (and for
    /// the mass matrix its smallest eigenvalue).
    pub detail: String,
}

/// The outcome of one check in one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckResult {
    /// Name of the check (one of [`CHECKS`] or [`MODEL_MATCHES_SPEC`]).
    pub name: &'static str,
    /// Phase in which it ran.
    pub phase: String,
    /// Whether every sample passed (a skipped check passes).
    pub passed: bool,
    /// Whether the check did not apply (`note` says why).
    pub skipped: bool,
    /// Samples evaluated.
    pub samples: usize,
    /// Samples that failed.
    pub failed: usize,
    /// Largest ratio of a difference to its tolerance over the samples
    /// (above 1 for a failure; 0 for the positive definiteness check when it
    /// passes).
    pub margin: f64,
    /// Why the check was skipped.
    pub note: Option<String>,
    /// The worst failing sample, if any failed.
    pub worst: Option<Failure>,
}

/// The outcome of a verification.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Model name.
    pub model: String,
    /// Coordinate names (to print states).
    pub coordinates: Vec<String>,
    /// Every check in every phase.
    pub checks: Vec<CheckResult>,
    /// For a model whose phases form groups, the group states sampled;
    /// `None` for a model without groups.
    pub group_states: Option<GroupStates>,
}

/// The group states a verification of a model whose phases form groups
/// sampled (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupStates {
    /// The distinct states sampled, each the current phase of every
    /// group by group, in the order of the phases in the spec.
    pub sampled: Vec<Vec<String>>,
    /// Number of combinations of the groups' phases (saturating).
    pub combinations: u128,
}

impl Report {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// The checks that failed.
    pub fn failures(&self) -> impl Iterator<Item = &CheckResult> {
        self.checks.iter().filter(|c| !c.passed)
    }
}

/// One line per check (`PASS`, `FAIL` or `SKIP`, the check, the phase, the
/// samples), and under a failure the state it failed worst at and the
/// numbers compared.
impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let failed = self.failures().count();
        let verdict = match failed {
            0 => "passed".to_string(),
            k => format!("{k} FAILED"),
        };
        writeln!(f, "{}: {} checks, {verdict}", self.model, self.checks.len())?;
        if let Some(g) = &self.group_states {
            writeln!(
                f,
                "group states: {} of {} combinations of the groups' phases sampled",
                g.sampled.len(),
                g.combinations
            )?;
        }
        let state = |v: &[f64]| {
            let named = self.coordinates.iter().zip(v);
            let named: Vec<String> = named.map(|(n, x)| format!("{n} = {x:.6e}")).collect();
            format!("[{}]", named.join(", "))
        };
        for c in &self.checks {
            let tag = ["FAIL", "PASS", "SKIP", "SKIP"]
                [usize::from(c.passed) + 2 * usize::from(c.skipped)];
            write!(f, "{tag} {} [phase {}]: ", c.name, c.phase)?;
            match (&c.note, c.failed) {
                (Some(note), _) => write!(f, "{note}")?,
                (None, 0) if c.margin > 0.0 => write!(
                    f,
                    "{} samples, worst {:.2e} of tolerance",
                    c.samples, c.margin
                )?,
                (None, 0) => write!(f, "{} samples", c.samples)?,
                (None, k) => write!(f, "{k} of {} samples failed", c.samples)?,
            }
            writeln!(f)?;
            if let Some(w) = &c.worst {
                writeln!(f, "    worst at t = {:.6e}", w.t)?;
                if !w.phases.is_empty() {
                    writeln!(f, "    in phases: {}", w.phases.join(", "))?;
                }
                writeln!(f, "    q  = {}", state(&w.q))?;
                writeln!(f, "    q' = {}", state(&w.qd))?;
                if !w.params.is_empty() {
                    let p: Vec<String> = w
                        .params
                        .iter()
                        .map(|(n, v)| format!("{n} = {v:.6e}"))
                        .collect();
                    writeln!(f, "    parameters: {}", p.join(", "))?;
                }
                for line in w.detail.lines() {
                    writeln!(f, "    {line}")?;
                }
            }
        }
        Ok(())
    }
}

/// Checks the generated functions of `model` against `lowered`, the spec it
/// was generated from: all seven [`CHECKS`] in every phase (see the [module
/// documentation](self)). A model that was not generated from `lowered`
/// (other coordinates, phases, parameters, outputs or events) gives a report
/// with the single failed check [`MODEL_MATCHES_SPEC`]. The model's
/// parameters and phase are restored.
pub fn verify_model(model: &mut Model, lowered: &Lowered, opts: &VerifyOptions) -> Report {
    let (info, gm) = (model.shared_info().clone(), &lowered.model.info);
    let list = |i: &launcher_core::ModelInfo| {
        [
            names(i.coordinates.iter().map(|c| c.name.as_str())),
            names(i.phases.iter().map(|c| c.name.as_str())),
            names(i.params.iter().map(|c| c.name.as_str())),
            names(i.outputs.iter().map(|c| c.name.as_str())),
            names(i.events.iter().map(|c| c.name.as_str())),
        ]
    };
    let (ours, theirs) = (list(&info), list(gm));
    if ours != theirs {
        let what = ["coordinates", "phases", "parameters", "outputs", "events"];
        let differ = (0..5).filter(|&k| ours[k] != theirs[k]);
        let lines: Vec<String> = differ
            .map(|k| format!("{}: model [{}], spec [{}]", what[k], ours[k], theirs[k]))
            .collect();
        let mut w = Worst::default();
        w.see(f64::INFINITY, || {
            format!(
                "model `{}` was not generated from spec `{}`:\n{}",
                info.name,
                gm.name,
                lines.join("\n")
            )
        });
        let mut c = CheckResult::new(MODEL_MATCHES_SPEC, "-", None);
        c.add(&Sample::default(), w);
        return Report {
            model: gm.name.clone(),
            coordinates: vec![],
            checks: vec![c],
            group_states: None,
        };
    }
    let saved = model.params().to_vec();
    let phase = model.phase();
    let report = run(lowered, opts, Some(&mut Gen(RefCell::new(&mut *model))));
    model.equations_mut().set_params(&saved);
    model.set_phase(phase);
    report
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    it.collect::<Vec<_>>().join(", ")
}

/// Checks a spec on the model derived from it in-process (no generated
/// code): every check but [`GENERATED_EQUALS_TAPE`], in every phase.
pub fn verify_spec(lowered: &Lowered, opts: &VerifyOptions) -> Report {
    run(lowered, opts, None)
}

/// Verifies the built-in model called `name` (one of
/// [`crate::models::NAMES`]) against the spec embedded in
/// [`crate::models::SPECS`]; `None` for an unknown name.
pub fn verify_builtin(name: &str, opts: &VerifyOptions) -> Option<Report> {
    let (_, path, source) = crate::models::SPECS.iter().find(|(n, ..)| *n == name)?;
    // The build script generated the model from this very text.
    let spec = codegen::spec::parse(source, path).unwrap_or_else(|e| panic!("{e}"));
    let lowered = codegen::lower::lower(&spec, path).unwrap_or_else(|e| panic!("{e}"));
    crate::models::open(name).map(|mut m| verify_model(&mut m, &lowered, opts))
}

/// One random state with its parameter values.
#[derive(Default)]
struct Sample {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// Every parameter, in spec order.
    p: Vec<f64>,
    /// The sampled parameters, by name.
    shown: Vec<(String, f64)>,
    /// The group state, the current phase of every group by name (empty
    /// for a model without groups).
    phases: Vec<String>,
}

/// The functions of a model: generated (behind a trait object, so that
/// the verifier is compiled once, not once per model), or the
/// interpreter's. `values` flattens them as [`Offsets`] says.
trait Funcs {
    fn values(&self, s: &Sample) -> Vec<f64>;
    fn rhs(&self, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64>;
    fn grad(&self, s: &Sample, q: &[f64]) -> Vec<f64>;
    fn potential(&self, s: &Sample, q: &[f64]) -> f64;
    fn set_phase(&mut self, _phase: usize) {}
    fn fire(&mut self, _event: usize) {}
    fn set_param(&mut self, _name: &str, _value: f64) {}
}

/// A model's own functions (its equations, without the model's handling
/// of frozen coordinates), through a cell: the checks evaluate through
/// `&self`.
struct Gen<'m>(RefCell<&'m mut Model>);

impl Funcs for Gen<'_> {
    fn values(&self, s: &Sample) -> Vec<f64> {
        let mut m = self.0.borrow_mut();
        let n = m.dim();
        let (n_out, n_ev) = (m.n_outputs(), m.n_events());
        let eq = m.equations_mut();
        let (t, q, qd) = (s.t, &s.q[..], &s.qd[..]);
        let mut v = Vec::new();
        let mut mat = |f: &mut dyn FnMut(&mut [f64])| {
            let mut a = vec![f64::NAN; n * n];
            f(&mut a);
            v.extend(a);
        };
        mat(&mut |a| eq.mass_matrix(t, q, a));
        let mut vector = vec![f64::NAN; n];
        eq.rhs(t, q, qd, &mut vector);
        v.extend(&vector);
        eq.potential_gradient(t, q, &mut vector);
        v.extend(&vector);
        let mut a = vec![f64::NAN; n * n];
        eq.potential_hessian(t, q, &mut a);
        v.extend(&a);
        eq.rhs_jacobian_q(t, q, qd, &mut a);
        v.extend(&a);
        eq.rhs_jacobian_qd(t, q, qd, &mut a);
        v.extend(&a);
        v.extend([
            eq.kinetic_energy(t, q, qd),
            eq.potential_energy(t, q),
            eq.dissipation(t, q, qd),
        ]);
        let mut f = vec![f64::NAN; n];
        eq.generalized_forces(t, q, qd, &mut f);
        let (mut out, mut ev) = (vec![f64::NAN; n_out], vec![f64::NAN; n_ev]);
        eq.outputs(t, q, qd, &mut out);
        eq.events(t, q, qd, &mut ev);
        let (mut a, mut b) = (vec![f64::NAN; n * n], vec![f64::NAN; n]);
        eq.mass_matrix_rhs(t, q, qd, &mut a, &mut b);
        v.extend(f.into_iter().chain(out).chain(ev).chain(a).chain(b));
        v
    }
    fn rhs(&self, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let mut m = self.0.borrow_mut();
        let mut out = vec![f64::NAN; m.dim()];
        m.equations_mut().rhs(s.t, q, qd, &mut out);
        out
    }
    fn grad(&self, s: &Sample, q: &[f64]) -> Vec<f64> {
        let mut m = self.0.borrow_mut();
        let mut out = vec![f64::NAN; m.dim()];
        m.equations_mut().potential_gradient(s.t, q, &mut out);
        out
    }
    fn potential(&self, s: &Sample, q: &[f64]) -> f64 {
        self.0.borrow_mut().equations_mut().potential_energy(s.t, q)
    }
    fn set_phase(&mut self, phase: usize) {
        self.0.get_mut().set_phase(phase);
    }
    fn fire(&mut self, event: usize) {
        self.0.get_mut().fire(event);
    }
    fn set_param(&mut self, name: &str, value: f64) {
        // The sampled values are the spec's sampling ranges, inside its
        // bounds; the switches are the phase machine's.
        let m = self.0.get_mut();
        if let Some(k) = m.info().param_index(name) {
            m.equations_mut().set_param(k, value);
        }
    }
}

/// Where each function starts in a flattened vector of values (row-major
/// matrices): the generated functions in [`Gen::values`] order up to
/// `generated`, then (interpreter only) `dT/dq`, `dT/dq'`, `dR/dq'`.
#[derive(Debug, Clone, Copy, Default)]
struct Offsets {
    n: usize,
    a: usize,
    s: usize,
    grad: usize,
    hess: usize,
    jq: usize,
    jqd: usize,
    /// `T`, `V`, `R`.
    energies: usize,
    forces: usize,
    generated: usize,
    tq: usize,
    tqd: usize,
    rqd: usize,
}

/// The interpreter's roots of one phase.
struct PhaseRoots {
    /// Every root, flattened as `at` says.
    all: Vec<Id>,
    /// What each generated entry is (`rhs[2]`, `output tip`).
    labels: Vec<String>,
    at: Offsets,
    /// Why the energy balance does not apply, if it does not.
    time_dependent: Option<String>,
}

fn phase_roots(cas: &mut Cas, lw: &Lowered, phase: usize) -> PhaseRoots {
    let (ph, st, n) = (&lw.model.phases[phase], &lw.state, lw.state.coords.len());
    let (eq, gm) = (&ph.eq, &lw.model);
    let (mut all, mut labels) = (Vec::new(), Vec::new());
    let mut put = |ids: &[Id], label: &dyn Fn(usize) -> String| {
        labels.extend((0..ids.len()).map(label));
        all.extend(ids);
        all.len() - ids.len()
    };
    let mat = |name: &'static str| move |k: usize| format!("{name}[{}][{}]", k / n, k % n);
    let vec = |name: &'static str| move |k: usize| format!("{name}[{k}]");
    let mut at = Offsets {
        n,
        a: put(&eq.mass.concat(), &mat("mass_matrix")),
        s: put(&eq.rhs, &vec("rhs")),
        grad: put(&eq.potential_gradient, &vec("potential_gradient")),
        hess: put(&eq.potential_hessian.concat(), &mat("potential_hessian")),
        jq: put(&eq.rhs_jacobian_q.concat(), &mat("rhs_jacobian_q")),
        jqd: put(&eq.rhs_jacobian_qd.concat(), &mat("rhs_jacobian_qd")),
        ..Offsets::default()
    };
    let e = ["kinetic_energy", "potential_energy", "dissipation"];
    at.energies = put(&[eq.kinetic, eq.potential, eq.dissipation], &|k| {
        e[k].into()
    });
    at.forces = put(&eq.forces, &vec("generalized_forces"));
    put(&ph.outputs, &|k| {
        format!("output {}", gm.info.outputs[k].name)
    });
    put(&ph.events, &|k| format!("event {}", gm.info.events[k].name));
    put(&eq.mass.concat(), &mat("mass_matrix_rhs: a"));
    put(&eq.rhs, &vec("mass_matrix_rhs: s"));
    at.generated = all.len();
    let mut derivs = |e: Id, by: &[Sym]| {
        all.extend(by.iter().map(|&s| cas.diff(e, s)));
        all.len() - by.len()
    };
    (at.tq, at.tqd) = (
        derivs(eq.kinetic, &st.coords),
        derivs(eq.kinetic, &st.rates),
    );
    at.rqd = derivs(eq.dissipation, &st.rates);
    let explicit: Vec<&str> = [("T", eq.kinetic), ("V", eq.potential)]
        .into_iter()
        .filter(|(_, e)| cas.free_symbols(*e).contains(&st.time))
        .map(|(n, _)| n)
        .collect();
    let verb = ["depend", "depends"][usize::from(explicit.len() == 1)];
    let what = explicit.join(" and ");
    let time_dependent = (!what.is_empty())
        .then(|| format!("skipped: {what} {verb} on t explicitly, T + V is not conserved"));
    PhaseRoots {
        all,
        labels,
        at,
        time_dependent,
    }
}

/// The CAS interpreter over a lowered spec, in one phase.
struct Interp<'a> {
    cas: &'a Cas,
    lw: &'a Lowered,
    roots: &'a PhaseRoots,
    /// One past the largest symbol index of the state and parameters.
    slots: usize,
}

impl Interp<'_> {
    /// The values of the symbols at a state, by symbol index.
    fn env(&self, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let st = &self.lw.state;
        let mut env = vec![f64::NAN; self.slots];
        for (syms, vals) in [(&st.coords, q), (&st.rates, qd), (&self.lw.params, &s.p)] {
            for (sym, x) in syms.iter().zip(vals) {
                env[sym.0 as usize] = *x;
            }
        }
        env[st.time.0 as usize] = s.t;
        env
    }

    fn eval(&self, roots: &[Id], s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let env = self.env(s, q, qd);
        let env = |sym: Sym| env.get(sym.0 as usize).copied().unwrap_or(f64::NAN);
        self.cas.eval_many(roots, &env)
    }

    /// Every root at the sample, with its rounding-error magnitude
    /// ([`Cas::eval_many_with_magnitude`]).
    fn values_with_magnitude(&self, s: &Sample) -> (Vec<f64>, Vec<f64>) {
        let env = self.env(s, &s.q, &s.qd);
        let env = |sym: Sym| env.get(sym.0 as usize).copied().unwrap_or(f64::NAN);
        self.cas.eval_many_with_magnitude(&self.roots.all, &env)
    }
}

impl Funcs for Interp<'_> {
    fn values(&self, s: &Sample) -> Vec<f64> {
        self.eval(&self.roots.all, s, &s.q, &s.qd)
    }
    fn rhs(&self, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let at = self.roots.at;
        self.eval(&self.roots.all[at.s..at.s + at.n], s, q, qd)
    }
    fn grad(&self, s: &Sample, q: &[f64]) -> Vec<f64> {
        let at = self.roots.at;
        self.eval(&self.roots.all[at.grad..at.grad + at.n], s, q, &s.qd)
    }
    fn potential(&self, s: &Sample, q: &[f64]) -> f64 {
        self.eval(&[self.roots.all[self.roots.at.energies + 1]], s, q, &s.qd)[0]
    }
}

/// The seeded generator of the samples (xoshiro256++: small, fast,
/// reproducible on every platform).
struct Rng(Xoshiro256PlusPlus);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(Xoshiro256PlusPlus::seed_from_u64(seed))
    }
    fn uniform(&mut self, (lo, hi): (f64, f64)) -> f64 {
        lo + (hi - lo) * self.0.random::<f64>()
    }
    /// An index below `n`, uniformly.
    fn index(&mut self, n: usize) -> usize {
        self.0.random_range(0..n)
    }
}

/// The tapes of the spec: values by the in-process model, magnitudes by
/// the plain walk of the tapes (the same operations).
struct Tapes {
    model: RefCell<Model>,
}

/// The functions in the order [`Gen::values`] flattens them.
const ORDER: [Function; 13] = [
    Function::MassMatrix,
    Function::Rhs,
    Function::PotentialGradient,
    Function::PotentialHessian,
    Function::RhsJacobianQ,
    Function::RhsJacobianQd,
    Function::KineticEnergy,
    Function::PotentialEnergy,
    Function::Dissipation,
    Function::GeneralizedForces,
    Function::Outputs,
    Function::Events,
    Function::MassMatrixRhs,
];

impl Tapes {
    /// The values of every tape and their rounding-error magnitudes.
    fn values_with_magnitude(&self, s: &Sample) -> (Vec<f64>, Vec<f64>) {
        let m = self.model.borrow();
        let eq = spec(&m);
        let inputs = Inputs {
            params: launcher_core::Equations::params(eq),
            pre: eq.pre(),
            t: s.t,
            q: &s.q,
            qd: &s.qd,
        };
        let (mut v, mut mag) = (Vec::new(), Vec::new());
        for f in ORDER {
            let tape = eq.compiled().tape(eq.equation_set(), f);
            let (mut a, mut b) = (vec![f64::NAN; tape.outputs], vec![f64::NAN; tape.outputs]);
            tape.eval_with_magnitude(&inputs, &mut a, &mut b);
            v.extend(a);
            mag.extend(b);
        }
        (v, mag)
    }

    fn eval(&self, f: Function, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let mut m = self.model.borrow_mut();
        let eq = spec_mut(&mut m);
        let len = eq.compiled().tape(eq.equation_set(), f).outputs;
        let mut out = vec![f64::NAN; len];
        eq.eval(f, s.t, q, qd, &mut out);
        out
    }
}

/// The equations of a model made from a spec in-process.
fn spec(m: &Model) -> &SpecEquations {
    m.equations()
        .as_any()
        .downcast_ref()
        .expect("the verifier's own model of the spec")
}

/// [`spec`], mutably.
fn spec_mut(m: &mut Model) -> &mut SpecEquations {
    m.equations_mut()
        .as_any_mut()
        .downcast_mut()
        .expect("the verifier's own model of the spec")
}

impl Funcs for Tapes {
    fn values(&self, s: &Sample) -> Vec<f64> {
        ORDER
            .iter()
            .flat_map(|&f| self.eval(f, s, &s.q, &s.qd))
            .collect()
    }
    fn rhs(&self, s: &Sample, q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.eval(Function::Rhs, s, q, qd)
    }
    fn grad(&self, s: &Sample, q: &[f64]) -> Vec<f64> {
        self.eval(Function::PotentialGradient, s, q, &s.qd)
    }
    fn potential(&self, s: &Sample, q: &[f64]) -> f64 {
        self.eval(Function::PotentialEnergy, s, q, &s.qd)[0]
    }
    fn set_phase(&mut self, phase: usize) {
        self.model.get_mut().set_phase(phase);
    }
    fn fire(&mut self, event: usize) {
        self.model.get_mut().fire(event);
    }
    fn set_param(&mut self, name: &str, value: f64) {
        let m = self.model.get_mut();
        if let Some(k) = m.info().param_index(name) {
            m.equations_mut().set_param(k, value);
        }
    }
}

/// The worst entry of one sample: its ratio of difference to tolerance and,
/// when that is a failure, what was compared.
#[derive(Default)]
struct Worst {
    ratio: f64,
    detail: Option<String>,
}

impl Worst {
    fn see(&mut self, ratio: f64, detail: impl FnOnce() -> String) {
        let r = if ratio.is_nan() { f64::INFINITY } else { ratio };
        if r > self.ratio {
            self.ratio = r;
            self.detail = (r > 1.0).then(detail);
        }
    }

    /// Compares `found` with `expected`: `what` names the entry and the two
    /// sources; two NaNs are equal.
    fn compare(&mut self, what: &dyn Fn() -> String, found: f64, expected: f64, tol: f64) {
        if found == expected || (found.is_nan() && expected.is_nan()) {
            return;
        }
        let diff = (found - expected).abs();
        self.see(diff / tol, || {
            format!(
                "{}: {expected:e} vs {found:e}, difference {diff:e}, tolerance {tol:e}",
                what()
            )
        });
    }
}

impl Worst {
    /// Compares `found` with `expected` bit for bit (two NaNs are equal).
    fn compare_bits(&mut self, what: &dyn Fn() -> String, found: f64, expected: f64) {
        if found.to_bits() == expected.to_bits() || (found.is_nan() && expected.is_nan()) {
            return;
        }
        self.see(f64::INFINITY, || {
            format!(
                "{}: {expected:e} ({:#018x}) vs {found:e} ({:#018x})",
                what(),
                expected.to_bits(),
                found.to_bits()
            )
        });
    }
}

impl CheckResult {
    fn new(name: &'static str, phase: &str, skipped: Option<String>) -> Self {
        CheckResult {
            name,
            phase: phase.to_string(),
            passed: true,
            skipped: skipped.is_some(),
            samples: 0,
            failed: 0,
            margin: 0.0,
            note: skipped,
            worst: None,
        }
    }

    /// Accounts for one sample.
    fn add(&mut self, s: &Sample, w: Worst) {
        self.samples += 1;
        self.failed += usize::from(w.ratio > 1.0);
        if w.ratio > self.margin {
            self.margin = w.ratio;
            if let Some(detail) = w.detail {
                let (params, phases) = (s.shown.clone(), s.phases.clone());
                let (q, qd, t) = (s.q.clone(), s.qd.clone(), s.t);
                self.worst = Some(Failure {
                    q,
                    qd,
                    t,
                    params,
                    phases,
                    detail,
                });
                self.passed = false;
            }
        }
    }
}

fn run(lw: &Lowered, opts: &VerifyOptions, mut gen: Option<&mut dyn Funcs>) -> Report {
    let (gm, st, n) = (&lw.model, &lw.state, lw.state.coords.len());
    let info = &gm.info;
    let mut cas = lw.cas.clone();
    let roots: Vec<PhaseRoots> = (0..gm.phases.len())
        .map(|p| phase_roots(&mut cas, lw, p))
        .collect();
    let mut tapes = Tapes {
        model: RefCell::new(std::sync::Arc::new(Compiled::new(lw.clone())).model()),
    };
    let syms = st
        .coords
        .iter()
        .chain(&st.rates)
        .chain(&lw.params)
        .chain([&st.time]);
    let slots = syms.map(|s| s.0 as usize + 1).max().unwrap_or(0);
    let position = |name: &String| info.params.iter().position(|p| &p.name == name);
    let sampled: Vec<(usize, f64, f64)> = (opts.param_ranges.iter())
        .filter_map(|(name, lo, hi)| Some((position(name)?, *lo, *hi)))
        .collect();
    let widths = |r: fn(&launcher_core::CoordInfo) -> (f64, f64)| -> Vec<f64> {
        info.coordinates.iter().map(|c| r(c).1 - r(c).0).collect()
    };
    let (wq, wqd) = (widths(|c| c.range), widths(|c| c.rate_range));
    let index = |name: &str| CHECKS.iter().position(|&c| c == name).unwrap_or(0);
    let [sym, pd, gen_tape, tape_interp, jac, en, dis] = CHECKS.map(index);
    // A model whose phases form groups: the group state of every sample.
    let plan = GroupPlan::new(gm);
    let entries = plan.as_ref().map_or_else(Vec::new, |g| g.draw(opts));
    // Per phase of the groups, its switch among the parameters.
    let switches: Vec<Option<usize>> = if info.has_groups() {
        info.phases.iter().map(|p| p.switch).collect()
    } else {
        Vec::new()
    };
    let mut checks = Vec::new();
    let total = opts.samples as u64 * gm.phases.len() as u64;
    let bar = if opts.progress {
        indicatif::ProgressBar::with_draw_target(
            Some(total),
            indicatif::ProgressDrawTarget::stderr(),
        )
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "verify {msg} [{bar:40}] {pos}/{len} samples, {elapsed} (eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(info.name.clone());
    for (pi, (phase, pr)) in gm.phases.iter().zip(&roots).enumerate() {
        if let Some(g) = gen.as_deref_mut() {
            g.set_phase(pi);
        }
        tapes.set_phase(pi);
        let interp = Interp {
            cas: &cas,
            lw,
            roots: pr,
            slots,
        };
        let at = pr.at;
        let mut res = CHECKS.map(|c| CheckResult::new(c, &phase.name, None));
        res[en].note.clone_from(&pr.time_dependent);
        res[en].skipped = pr.time_dependent.is_some();
        let mut rng = Rng::new(opts.seed ^ (pi as u64).wrapping_mul(0xA076_1D64_78BD_642F));
        for sample in 0..opts.samples {
            if sample % 64 == 0 {
                bar.set_position((pi * opts.samples + sample) as u64);
            }
            // Phases in groups share one set of equations: every side is
            // put in the sample's group state, and the coordinates frozen
            // are that state's.
            let entry = entries.get(sample);
            if let Some(e) = entry {
                for f in [gen.as_deref_mut(), Some(&mut tapes as &mut dyn Funcs)]
                    .into_iter()
                    .flatten()
                {
                    f.set_phase(e.start);
                    for &event in &e.fire {
                        f.fire(event);
                    }
                }
            }
            let frozen = entry.map_or(&phase.frozen, |e| &e.frozen);
            let free: Vec<usize> = (0..n).filter(|i| !frozen.contains(i)).collect();
            let mut p: Vec<f64> = info.params.iter().map(|p| p.default).collect();
            let mut shown = Vec::new();
            for &(k, lo, hi) in &sampled {
                p[k] = rng.uniform((lo, hi));
                shown.push((info.params[k].name.clone(), p[k]));
                if let Some(g) = gen.as_deref_mut() {
                    g.set_param(&info.params[k].name, p[k]);
                }
                tapes.set_param(&info.params[k].name, p[k]);
            }
            if let Some(e) = entry {
                for (ph, k) in switches.iter().enumerate() {
                    if let Some(k) = *k {
                        p[k] = if e.phases.contains(&ph) { 1.0 } else { 0.0 };
                    }
                }
            }
            let q = info
                .coordinates
                .iter()
                .map(|c| rng.uniform(c.range))
                .collect();
            let mut qd: Vec<f64> = info
                .coordinates
                .iter()
                .map(|c| rng.uniform(c.rate_range))
                .collect();
            for &f in frozen {
                qd[f] = 0.0;
            }
            let s = Sample {
                t: rng.uniform((0.0, 1.0)),
                q,
                qd,
                p,
                shown,
                phases: entry.map_or_else(Vec::new, |e| plan_names(gm, &e.phases)),
            };
            let g = gen.as_deref();
            let funcs: &dyn Funcs = g.unwrap_or(&tapes);
            let (iv, im) = interp.values_with_magnitude(&s);
            let tv = tapes.values(&s);
            let (mv, mag) = tapes.values_with_magnitude(&s);
            let gv = g.map(|g| g.values(&s));
            let pv = gv.as_deref().unwrap_or(&tv);
            let a = DMatrix::from_fn(n, n, |i, j| pv[at.a + i * n + j]);
            res[sym].add(&s, symmetry(&a, &mag[at.a..at.a + n * n], opts));
            res[pd].add(&s, positive_definite(&a, lw));
            if let Some(gv) = &gv {
                let mut w = Worst::default();
                for (k, label) in pr.labels.iter().enumerate() {
                    let what = || {
                        format!(
                            "{label} (tape vs generated: a stale build, or a code generator bug?)"
                        )
                    };
                    w.compare_bits(&what, gv[k], tv[k]);
                }
                res[gen_tape].add(&s, w);
            }
            let mut w = Worst::default();
            for (k, label) in pr.labels.iter().enumerate() {
                let what = || {
                    format!(
                        "{label} (interpreter vs tape; magnitude {:e}; a code generator bug?)",
                        mag[k]
                    )
                };
                // The plain walk and the interpreter's program agree bit
                // for bit; a difference is a bug of the interpreter.
                w.compare_bits(
                    &|| format!("{label} (program vs plain walk of the tape)"),
                    tv[k],
                    mv[k],
                );
                let scale = mag[k].max(im[k]);
                w.compare(&what, tv[k], iv[k], opts.interpreter_tol * scale);
            }
            res[tape_interp].add(&s, w);
            res[jac].add(
                &s,
                differences(funcs, &s, (pv, &mag), at, &free, (&wq, &wqd), lw, opts),
            );
            if pr.time_dependent.is_none() {
                res[en].add(&s, energy((&iv, &im), &s, at, opts));
            }
            res[dis].add(&s, dissipation((&iv, &im), &s, at, opts));
        }
        checks.extend(
            res.into_iter()
                .filter(|c| c.name != GENERATED_EQUALS_TAPE || gen.is_some()),
        );
    }
    bar.finish_and_clear();
    let coordinates = info.coordinates.iter().map(|c| c.name.clone()).collect();
    let group_states = plan.map(|g| {
        let distinct: std::collections::BTreeSet<&[usize]> =
            entries.iter().map(|e| &e.phases[..]).collect();
        GroupStates {
            sampled: distinct.into_iter().map(|s| plan_names(gm, s)).collect(),
            combinations: g.combinations(),
        }
    });
    Report {
        model: info.name.clone(),
        coordinates,
        checks,
        group_states,
    }
}

/// The group states [`verify_model`] and [`verify_spec`] sample with
/// `opts` (one per sample, in order; empty for a model without groups):
/// each the current phase of every group, by group (see the [module
/// documentation](self)).
pub fn group_states(lowered: &Lowered, opts: &VerifyOptions) -> Vec<Vec<String>> {
    let gm = &lowered.model;
    GroupPlan::new(gm).map_or_else(Vec::new, |g| {
        let entries = g.draw(opts);
        entries.iter().map(|e| plan_names(gm, &e.phases)).collect()
    })
}

/// The names of the phases `phases` of a model with groups.
fn plan_names(gm: &GenModel, phases: &[usize]) -> Vec<String> {
    phases
        .iter()
        .map(|&p| gm.info.phase_name(p).to_string())
        .collect()
}

/// Salt of the generator of the group states: a stream of its own, so that
/// the states leave the other draws as they are.
const GROUP_STREAM: u64 = 0x6a09_e667_f3bc_c909;

/// How the group states of a model whose phases form groups are drawn and
/// entered through [`Model::set_phase`] and [`Model::fire`].
struct GroupPlan<'g> {
    info: &'g launcher_core::ModelInfo,
    /// Per group, its phases in order (the first is where it starts).
    members: Vec<Vec<usize>>,
    /// Per phase, the events that take its group there from its first
    /// phase (the fewest; `None` when no chain of events does).
    paths: Vec<Option<Vec<usize>>>,
}

/// One sample's group state and how it is entered.
struct Entry {
    /// Per group, its current phase.
    phases: Vec<usize>,
    /// The phase to [`Model::set_phase`] to first.
    start: usize,
    /// The events to [`Model::fire`] then, in order.
    fire: Vec<usize>,
    /// The coordinates frozen in the state, ascending.
    frozen: Vec<usize>,
}

impl<'g> GroupPlan<'g> {
    fn new(gm: &'g GenModel) -> Option<Self> {
        let info = &gm.info;
        if !info.has_groups() {
            return None;
        }
        let group: Vec<usize> = info.phases.iter().map(|p| p.group).collect();
        let mut members = vec![Vec::new(); info.group_count()];
        for (p, &g) in group.iter().enumerate() {
            members[g].push(p);
        }
        let mut paths: Vec<Option<Vec<usize>>> = vec![None; group.len()];
        for m in members.iter().filter(|m| !m.is_empty()) {
            paths[m[0]] = Some(Vec::new());
            let mut queue = std::collections::VecDeque::from([m[0]]);
            while let Some(p) = queue.pop_front() {
                let here = paths[p].clone().unwrap_or_default();
                for (k, e) in info.events.iter().enumerate() {
                    // An event is watched while its `from` is current, or
                    // always without one.
                    let Some(to) = e.to_phase.filter(|&to| group.get(to) == Some(&group[p])) else {
                        continue;
                    };
                    if paths[to].is_none() && e.from_phase.is_none_or(|f| f == p) {
                        paths[to] = Some([&here[..], &[k]].concat());
                        queue.push_back(to);
                    }
                }
            }
        }
        Some(GroupPlan {
            info,
            members,
            paths,
        })
    }

    /// Number of combinations of the groups' phases (saturating).
    fn combinations(&self) -> u128 {
        (self.members.iter()).fold(1u128, |c, m| c.saturating_mul(m.len() as u128))
    }

    /// The state of every sample, entered as [`GroupPlan::enter`] says:
    /// where there are no more combinations than samples, every
    /// combination in turn, each round in a random order of its own;
    /// else each group in one of its phases, uniformly.
    fn draw(&self, opts: &VerifyOptions) -> Vec<Entry> {
        let mut rng = Rng::new(opts.seed ^ GROUP_STREAM);
        let combinations = self.combinations();
        if combinations >= 1 && combinations <= opts.samples as u128 {
            let mut order: Vec<usize> = (0..combinations as usize).collect();
            let mut out = Vec::with_capacity(opts.samples);
            while out.len() < opts.samples {
                // Fisher-Yates.
                for i in (1..order.len()).rev() {
                    order.swap(i, rng.index(i + 1));
                }
                let left = opts.samples - out.len();
                out.extend(
                    order
                        .iter()
                        .take(left)
                        .map(|&k| self.enter(&self.decode(k))),
                );
            }
            return out;
        }
        (0..opts.samples)
            .map(|_| {
                let target: Vec<usize> = (self.members.iter())
                    .map(|m| m[rng.index(m.len())])
                    .collect();
                self.enter(&target)
            })
            .collect()
    }

    /// Combination `k` (below [`GroupPlan::combinations`]): per group a
    /// phase, the first group's the fastest-varying digit.
    fn decode(&self, mut k: usize) -> Vec<usize> {
        (self.members.iter())
            .map(|m| {
                let p = m[k % m.len()];
                k /= m.len();
                p
            })
            .collect()
    }

    /// How `target` (per group a phase) is entered: `set_phase` to the
    /// first group's phase that no chain of events enters (every other
    /// group then starts in its first phase; phase 0 when there is none),
    /// then each other group's events. A later group whose phase no chain
    /// of events enters stays in its first phase.
    fn enter(&self, target: &[usize]) -> Entry {
        let jump = (0..target.len()).find(|&g| self.paths[target[g]].is_none());
        let mut phases = Vec::with_capacity(target.len());
        let mut fire = Vec::new();
        for (g, &p) in target.iter().enumerate() {
            match &self.paths[p] {
                _ if Some(g) == jump => phases.push(p),
                Some(path) => {
                    phases.push(p);
                    fire.extend(path);
                }
                None => phases.push(self.members[g][0]),
            }
        }
        let mut frozen: Vec<usize> = (phases.iter())
            .flat_map(|&p| self.info.phases[p].frozen.iter().copied())
            .collect();
        frozen.sort_unstable();
        frozen.dedup();
        Entry {
            start: jump.map_or(0, |g| target[g]),
            phases,
            fire,
            frozen,
        }
    }
}

/// Compares `A_ij` with `A_ji`; `mag` is the rounding-error magnitude of
/// every entry (row-major), the absolute floor of the tolerance.
fn symmetry(a: &DMatrix<f64>, mag: &[f64], opts: &VerifyOptions) -> Worst {
    let mut w = Worst::default();
    let n = a.nrows();
    for i in 0..n {
        for j in i + 1..a.ncols() {
            let scale = a[(i, j)].abs().max((a[(i, i)] * a[(j, j)]).abs().sqrt());
            let floor = ROUNDING * f64::EPSILON * (mag[i * n + j] + mag[j * n + i]);
            let what = || format!("A[{i}][{j}] vs A[{j}][{i}]");
            w.compare(
                &what,
                a[(j, i)],
                a[(i, j)],
                opts.symmetry_tol * scale + floor,
            );
        }
    }
    w
}

/// How many times its first-order bound (the unit roundoff times the
/// magnitude of an evaluation, [`codegen::tape::Op::magnitude`]) the
/// rounding error of an evaluation may be: the absolute floor of every
/// tolerance is this many units of roundoff of the magnitudes of the
/// terms compared. The bound is of first order and each side may round in
/// another order than the magnitude assumes: 16 leaves room for both, and
/// is still far below any tolerance that a wrong formula could hide in
/// (a sign, a factor or a missing term changes a value by the size of
/// its terms, not by a few units of roundoff of them).
const ROUNDING: f64 = 16.0;

/// Rungs of the ladder of steps of the central differences: the step of
/// rung `j` is `difference_step 100^j` times the variable's scale.
const RUNGS: usize = 3;

fn positive_definite(a: &DMatrix<f64>, lw: &Lowered) -> Worst {
    let mut w = Worst::default();
    if !a.iter().all(|x| x.is_finite()) {
        w.see(f64::INFINITY, || {
            format!("the mass matrix is not finite: A = {a:e}")
        });
    } else if a.clone().cholesky().is_none() {
        let eig = SymmetricEigen::new((a + a.transpose()) * 0.5);
        let (k, lo) = eig.eigenvalues.argmin();
        let hi = eig.eigenvalues.amax();
        let v = eig.eigenvectors.column(k);
        let vector = lw.model.info.coordinates.iter().zip(v.iter());
        let vector: Vec<String> = vector.map(|(c, x)| format!("{} {x:.4}", c.name)).collect();
        let diag: Vec<String> = a.diagonal().iter().map(|x| format!("{x:e}")).collect();
        w.see(1.0 + lo.abs() / hi.max(f64::MIN_POSITIVE), || {
            format!(
                "Cholesky of A failed: smallest eigenvalue {lo:e} (eigenvector [{}]), largest |eigenvalue| {hi:e}\ndiagonal of A: [{}]",
                vector.join(", "),
                diag.join(", ")
            )
        });
    }
    w
}

/// Compares the Jacobians with central differences in the variables
/// `free` (see the module documentation), each entry on the rung of the
/// ladder of steps whose estimated error is the smallest.
#[allow(clippy::too_many_arguments)]
fn differences(
    funcs: &dyn Funcs,
    s: &Sample,
    (pv, mag): (&[f64], &[f64]),
    at: Offsets,
    free: &[usize],
    (wq, wqd): (&[f64], &[f64]),
    lw: &Lowered,
    opts: &VerifyOptions,
) -> Worst {
    let n = at.n;
    let mut w = Worst::default();
    let coord = |k: usize| lw.model.info.coordinates[k].name.clone();
    let rate = |k: usize| format!("{}'", lw.model.info.coordinates[k].name);
    let m = |base: usize| move |i: usize, k: usize| (pv[base + i * n + k], mag[base + i * n + k]);
    // The size of f_i and of its variation over the sampling box.
    let size = |f: f64, mats: &[(usize, &[f64])]| {
        let var = mats
            .iter()
            .flat_map(|&(b, wd)| (0..n).map(move |k| pv[b + k].abs() * wd[k]));
        f.abs() + var.sum::<f64>()
    };
    let s_rows: Vec<f64> = (0..n)
        .map(|i| size(pv[at.s + i], &[(at.jq + i * n, wq), (at.jqd + i * n, wqd)]))
        .collect();
    let g_rows: Vec<f64> = (0..n)
        .map(|i| size(pv[at.grad + i], &[(at.hess + i * n, wq)]))
        .collect();
    let v_row = [size(pv[at.energies + 1], &[(at.grad, wq)])];
    let by_q = |q: &[f64]| funcs.rhs(s, q, &s.qd);
    let by_qd = |qd: &[f64]| funcs.rhs(s, &s.q, qd);
    let grad = |q: &[f64]| funcs.grad(s, q);
    let pot = |q: &[f64]| vec![funcs.potential(s, q)];
    // The rounding-error magnitudes of the functions at the sample (those
    // at the steps are the same to first order in the step).
    let (mag_s, mag_g) = (&mag[at.s..at.s + n], &mag[at.grad..at.grad + n]);
    let mag_v = &mag[at.energies + 1..at.energies + 2];
    let g = |_: usize, k: usize| (pv[at.grad + k], mag[at.grad + k]);
    type Case<'c> = (
        &'c str,
        &'c dyn Fn(usize) -> String,
        &'c dyn Fn(&[f64]) -> Vec<f64>,
        &'c dyn Fn(usize, usize) -> (f64, f64),
        [&'c [f64]; 4],
    );
    let cases: [Case; 4] = [
        (
            "rhs_jacobian_q",
            &coord,
            &by_q,
            &m(at.jq),
            [&s.q, wq, &s_rows, mag_s],
        ),
        (
            "rhs_jacobian_qd",
            &rate,
            &by_qd,
            &m(at.jqd),
            [&s.qd, wqd, &s_rows, mag_s],
        ),
        (
            "potential_hessian",
            &coord,
            &grad,
            &m(at.hess),
            [&s.q, wq, &g_rows, mag_g],
        ),
        (
            "potential_gradient",
            &coord,
            &pot,
            &g,
            [&s.q, wq, &v_row, mag_v],
        ),
    ];
    for (what, var, f, jac, [x, widths, rows, fmag]) in cases {
        for &k in free {
            let h0 = opts.difference_step * widths[k].max(x[k].abs());
            let ladder = Ladder::new(f, fmag, x, k, h0);
            for (i, row) in rows.iter().enumerate() {
                let (got, got_mag) = jac(i, k);
                let (h, diff, error) = ladder.best(i);
                let tol = opts.difference_tol * (got.abs() + row / widths[k])
                    + error
                    + ROUNDING * 0.5 * f64::EPSILON * got_mag;
                let entry = if what == "potential_gradient" {
                    format!("[{k}]")
                } else {
                    format!("[{i}][{k}]")
                };
                let name = || {
                    let v = var(k);
                    format!(
                        "{what}{entry} (d/d{v}; central difference with step {h:e}, its estimated error {error:e}, vs derivative)"
                    )
                };
                w.compare(&name, got, diff, tol);
            }
        }
    }
    w
}

/// Central differences of a function in one variable on a ladder of
/// steps `h_j = h_0 100^j` ([`RUNGS`] of them), with the rounding-error
/// bound of each from the magnitudes of the function's evaluation.
struct Ladder {
    /// Per rung, its step.
    steps: Vec<f64>,
    /// Per rung, per output, the central difference.
    diffs: Vec<Vec<f64>>,
    /// Per rung, per output, the bound of its rounding error:
    /// [`ROUNDING`] times `u M / h` (`u` the unit roundoff, `M` the
    /// magnitude of the evaluation at the sample: the rounding errors of
    /// the two evaluations are each at most `u M` to first order, and
    /// their difference is divided by `2 h`).
    rounding: Vec<Vec<f64>>,
}

impl Ladder {
    fn new(f: &dyn Fn(&[f64]) -> Vec<f64>, mag: &[f64], x: &[f64], k: usize, h0: f64) -> Self {
        let mut ladder = Ladder {
            steps: Vec::with_capacity(RUNGS),
            diffs: Vec::with_capacity(RUNGS),
            rounding: Vec::with_capacity(RUNGS),
        };
        let mut h = h0;
        for _ in 0..RUNGS {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[k] += h;
            xm[k] -= h;
            // The step actually taken, as the variable holds it.
            let step = 0.5 * (xp[k] - xm[k]);
            let (fp, fm) = (f(&xp), f(&xm));
            let diff = fp.iter().zip(&fm).map(|(p, m)| (p - m) / (2.0 * step));
            let round = mag.iter().map(|m| ROUNDING * 0.5 * f64::EPSILON * m / step);
            ladder.steps.push(step);
            ladder.diffs.push(diff.collect());
            ladder.rounding.push(round.collect());
            h *= 100.0;
        }
        ladder
    }

    /// For output `i`: the step, the central difference and the estimate
    /// of its error on the rung whose estimate is the smallest. The
    /// truncation error of a central difference goes as `h^2`: that of
    /// rung `j > 0` is bounded by twice its distance from rung `j - 1`
    /// (whose truncation error is a ten-thousandth of it) and the
    /// rounding bounds of both; that of rung 0 by a thousandth of the
    /// estimate of rung 1. Each estimate adds the rung's own rounding bound. A rung
    /// whose difference is not finite (a step out of the function's
    /// domain) is never chosen; when none is finite, rung 0 is compared
    /// with no allowance.
    fn best(&self, i: usize) -> (f64, f64, f64) {
        let d = |j: usize| self.diffs[j][i];
        let r = |j: usize| self.rounding[j][i];
        let apart = |j: usize| (d(j) - d(j - 1)).abs() + r(j) + r(j - 1);
        let estimate = |j: usize| match j {
            0 => apart(1) / 1000.0 + r(0),
            j => 2.0 * apart(j) + r(j),
        };
        let best = (0..RUNGS)
            .map(|j| (j, estimate(j)))
            .filter(|&(j, e)| e.is_finite() && d(j).is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((j, e)) => (self.steps[j], d(j), e),
            None => (self.steps[0], d(0), 0.0),
        }
    }
}

/// The energy balance; `im` holds the rounding-error magnitude of every
/// value of `iv`, from which the absolute floor of the tolerance comes.
fn energy((iv, im): (&[f64], &[f64]), s: &Sample, at: Offsets, opts: &VerifyOptions) -> Worst {
    let n = at.n;
    let mut w = Worst::default();
    let a = DMatrix::from_fn(n, n, |i, j| iv[at.a + i * n + j]);
    let b = DVector::from_fn(n, |i, _| iv[at.s + i]);
    let qdd = match a.clone().cholesky() {
        Some(c) => Some(c.solve(&b)),
        None => a.clone().lu().solve(&b),
    };
    let Some(qdd) = qdd.filter(|x| x.iter().all(|v| v.is_finite())) else {
        w.see(f64::INFINITY, || {
            "A q'' = S has no finite solution".to_string()
        });
        return w;
    };
    let (mut de, mut power, mut largest, mut solve) = (0.0, 0.0, 0f64, 0.0);
    // The rounding of every term, from the magnitudes of what forms it:
    // each product with a rate, and the error of q'' that the errors of S
    // and A carry into dT/dq'.q'' (= q'.(dS - dA q''), T being quadratic
    // in q' here).
    let mut rounding = 0.0;
    for i in 0..n {
        let qd = s.qd[i];
        let (tq, vq, tqd) = (
            iv[at.tq + i] * qd,
            iv[at.grad + i] * qd,
            iv[at.tqd + i] * qdd[i],
        );
        let (fq, rq) = (iv[at.forces + i] * qd, -qd * iv[at.rqd + i]);
        de += tq + vq + tqd;
        power += fq + rq;
        largest = [tq, vq, tqd, fq, rq]
            .iter()
            .fold(largest, |m, t| m.max(t.abs()));
        solve += qd.abs() * (0..n).map(|j| (a[(i, j)] * qdd[j]).abs()).sum::<f64>();
        let of_rates = im[at.tq + i] + im[at.grad + i] + im[at.forces + i] + im[at.rqd + i];
        let of_a: f64 = (0..n).map(|j| im[at.a + i * n + j] * qdd[j].abs()).sum();
        rounding += qd.abs() * (of_rates + im[at.s + i] + of_a) + im[at.tqd + i] * qdd[i].abs();
    }
    let scale = largest.max(solve);
    let floor = ROUNDING * 0.5 * f64::EPSILON * rounding;
    let what = || {
        format!(
            "Q.q' - q'.dR/dq' vs d(T+V)/dt (largest term {scale:e}, rounding of the terms {floor:e}; q'' = {:?})",
            qdd.as_slice()
        )
    };
    w.compare(&what, de, power, opts.energy_tol * scale + floor);
    w
}

/// The sign of the dissipated power; `im` as for [`energy`].
fn dissipation((iv, im): (&[f64], &[f64]), s: &Sample, at: Offsets, opts: &VerifyOptions) -> Worst {
    let mut w = Worst::default();
    let terms: Vec<f64> = (0..at.n).map(|i| s.qd[i] * iv[at.rqd + i]).collect();
    let power: f64 = terms.iter().sum();
    let rounding: f64 = (0..at.n).map(|i| s.qd[i].abs() * im[at.rqd + i]).sum();
    let tol = opts.dissipation_tol * terms.iter().map(|t| t.abs()).sum::<f64>()
        + ROUNDING * 0.5 * f64::EPSILON * rounding;
    if power < 0.0 {
        w.see(-power / tol, || {
            let r = iv[at.energies + 2];
            format!("dissipated power q'.dR/dq' = {power:e} < -{tol:e}: the dissipation R = {r:e} feeds energy into the motion (a damper or dissipation term with the wrong sign?)")
        });
    }
    w
}
