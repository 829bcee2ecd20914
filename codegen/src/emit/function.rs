//! The functions generated for every phase of a model: their names, what
//! they compute and where they store it, in one place.

use crate::cas::Id;

use super::model::PhaseGen;

/// One of the functions generated for each phase (and implemented by
/// `launcher_core::Model`), in emission order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Function {
    /// The mass matrix `A(q)`.
    MassMatrix,
    /// The right-hand side `S(q, q', t)`.
    Rhs,
    /// `A` and `S` in one pass.
    MassMatrixRhs,
    /// `dV/dq`.
    PotentialGradient,
    /// `d2V/dq2`.
    PotentialHessian,
    /// `dS/dq`.
    RhsJacobianQ,
    /// `dS/dq'`.
    RhsJacobianQd,
    /// `T`.
    KineticEnergy,
    /// `V`.
    PotentialEnergy,
    /// The Rayleigh dissipation function `R`.
    Dissipation,
    /// The generalized forces `Q`.
    GeneralizedForces,
    /// The named outputs.
    Outputs,
    /// The event functions.
    Events,
}

/// What a function's outputs are, and under which argument name the
/// phase function receives them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// An `N x N` matrix, stored row by row.
    Matrix(&'static str),
    /// A vector of `N` entries.
    Vector(&'static str),
    /// The outputs or events (one per named output or event), in a slice
    /// `out`.
    Named,
    /// One value, returned.
    Scalar,
}

impl Function {
    /// Every function, in emission order.
    pub const ALL: [Function; 13] = [
        Function::MassMatrix,
        Function::Rhs,
        Function::MassMatrixRhs,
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
    ];

    /// The name of the function (in the generated code and in
    /// `launcher_core::Model`).
    pub fn name(self) -> &'static str {
        match self {
            Function::MassMatrix => "mass_matrix",
            Function::Rhs => "rhs",
            Function::MassMatrixRhs => "mass_matrix_rhs",
            Function::PotentialGradient => "potential_gradient",
            Function::PotentialHessian => "potential_hessian",
            Function::RhsJacobianQ => "rhs_jacobian_q",
            Function::RhsJacobianQd => "rhs_jacobian_qd",
            Function::KineticEnergy => "kinetic_energy",
            Function::PotentialEnergy => "potential_energy",
            Function::Dissipation => "dissipation",
            Function::GeneralizedForces => "generalized_forces",
            Function::Outputs => "outputs",
            Function::Events => "events",
        }
    }

    /// The doc line of the generated phase function (its arguments: `p` the
    /// parameters, `c` the values `precompute` made of them, then `t`, `q`,
    /// `qd` and the output).
    pub fn doc(self) -> &'static str {
        match self {
            Function::MassMatrix => "The mass matrix `A(q)`, into `a`.",
            Function::Rhs => "The right-hand side `S(q, q', t)` of `A q'' = S`, into `s`.",
            Function::MassMatrixRhs => "`A(q)` into `a` and `S(q, q', t)` into `s`, in one pass.",
            Function::PotentialGradient => {
                "The gradient `dV/dq` of the potential energy, into `g`."
            }
            Function::PotentialHessian => {
                "The Hessian `d2V/dq2` of the potential energy, into `j`."
            }
            Function::RhsJacobianQ => "The Jacobian `dS/dq` of the right-hand side, into `j`.",
            Function::RhsJacobianQd => "The Jacobian `dS/dq'` of the right-hand side, into `j`.",
            Function::KineticEnergy => "The kinetic energy `T`.",
            Function::PotentialEnergy => "The potential energy `V`.",
            Function::Dissipation => "The Rayleigh dissipation function `R`.",
            Function::GeneralizedForces => "The generalized forces `Q`, into `f`.",
            Function::Outputs => {
                "The named outputs, into `out` (left as it is if shorter than the outputs)."
            }
            Function::Events => {
                "The event functions, into `out` (left as it is if shorter than the events)."
            }
        }
    }

    /// The function called `name`.
    pub fn from_name(name: &str) -> Option<Function> {
        Function::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The position of the function in [`Function::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// What the function stores: one target, or two for
    /// [`Function::MassMatrixRhs`] (`A`, then `S`).
    pub fn targets(self) -> &'static [Target] {
        match self {
            Function::MassMatrix => &[Target::Matrix("a")],
            Function::Rhs => &[Target::Vector("s")],
            Function::MassMatrixRhs => &[Target::Matrix("a"), Target::Vector("s")],
            Function::PotentialGradient => &[Target::Vector("g")],
            Function::PotentialHessian | Function::RhsJacobianQ | Function::RhsJacobianQd => {
                &[Target::Matrix("j")]
            }
            Function::KineticEnergy | Function::PotentialEnergy | Function::Dissipation => {
                &[Target::Scalar]
            }
            Function::GeneralizedForces => &[Target::Vector("f")],
            Function::Outputs | Function::Events => &[Target::Named],
        }
    }

    /// Whether the function returns one value instead of storing.
    pub fn is_scalar(self) -> bool {
        self.targets() == [Target::Scalar]
    }

    /// Whether the function reads the rates `q'`.
    pub fn reads_rates(self) -> bool {
        !matches!(
            self,
            Function::MassMatrix
                | Function::PotentialGradient
                | Function::PotentialHessian
                | Function::PotentialEnergy
        )
    }

    /// Whether the generated function is marked `#[inline]` (those the
    /// integrators call at every step).
    pub fn inline(self) -> bool {
        matches!(
            self,
            Function::MassMatrix | Function::Rhs | Function::MassMatrixRhs
        )
    }

    /// The expressions the function computes in `phase`, flattened in
    /// output order (matrices row by row).
    pub fn roots(self, phase: &PhaseGen) -> Vec<Id> {
        let eq = &phase.eq;
        let flat = |m: &Vec<Vec<Id>>| -> Vec<Id> { m.iter().flatten().copied().collect() };
        match self {
            Function::MassMatrix => flat(&eq.mass),
            Function::Rhs => eq.rhs.clone(),
            Function::MassMatrixRhs => {
                let mut r = flat(&eq.mass);
                r.extend(eq.rhs.iter().copied());
                r
            }
            Function::PotentialGradient => eq.potential_gradient.clone(),
            Function::PotentialHessian => flat(&eq.potential_hessian),
            Function::RhsJacobianQ => flat(&eq.rhs_jacobian_q),
            Function::RhsJacobianQd => flat(&eq.rhs_jacobian_qd),
            Function::KineticEnergy => vec![eq.kinetic],
            Function::PotentialEnergy => vec![eq.potential],
            Function::Dissipation => vec![eq.dissipation],
            Function::GeneralizedForces => eq.forces.clone(),
            Function::Outputs => phase.outputs.clone(),
            Function::Events => phase.events.clone(),
        }
    }

    /// The place output `k` of the function is stored in, as the text
    /// before the value (`a[1][2] = `, `out[3] = `); empty for a scalar
    /// function, whose value is returned.
    pub fn store_prefix(self, k: usize, n: usize) -> String {
        let mut s = String::new();
        self.write_store_prefix(k, n, &mut s);
        s
    }

    /// Appends [`Function::store_prefix`] to `out`.
    pub fn write_store_prefix(self, k: usize, n: usize, out: &mut String) {
        if let Some(place) = self.store_place(k, n) {
            super::render::write_place(out, place);
        }
    }

    /// The place output `k` of the function is stored in: the array and
    /// its indices (`a`, 1, `Some(2)` for `a[1][2]`; `out`, 3, `None` for
    /// `out[3]`); `None` for a scalar function, whose value is returned.
    pub fn store_place(self, k: usize, n: usize) -> Option<(&'static str, usize, Option<usize>)> {
        let mut k = k;
        for t in self.targets() {
            match *t {
                Target::Matrix(a) if k < n * n => return Some((a, k / n, Some(k % n))),
                Target::Matrix(_) => k -= n * n,
                Target::Vector(v) if k < n => return Some((v, k, None)),
                Target::Vector(_) => k -= n,
                Target::Named => return Some(("out", k, None)),
                Target::Scalar => return None,
            }
        }
        None
    }
}

impl std::fmt::Display for Function {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
