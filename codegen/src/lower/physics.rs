//! Physics checks of a lowered model at given parameter values and a given
//! state: masses, inertia tensors, the gravity direction and the mass matrix.
//! Each problem is located where the mistake is written (the body's mass,
//! the inertia entry, `direction`) and says the value it has.
//!
//! The build runs them with the default parameters at the spec's start state
//! ([`super::Lowered::check_physics`]); the runtime can run the same checks
//! with the values of a run.

use std::collections::{BTreeMap, BTreeSet};

use crate::cas::{Cas, Id, Sym, SymKind};
use crate::mechanics::{Kinematics, Mat3, State, Vec3};
use crate::spec::{Loc, Spec, SpecError};

/// The expressions the physics checks evaluate, for one phase.
#[derive(Debug, Clone)]
pub struct PhaseTerms {
    /// Index of the phase in the spec.
    pub phase: usize,
    /// Per body, in spec order: mass and inertia tensor (about the centre,
    /// body axes).
    pub bodies: Vec<(Id, Mat3)>,
    /// The properties of the beams: (beam, key (`length`, `EI_v`, ...),
    /// value).
    pub beam_properties: Vec<(usize, &'static str, Id)>,
    /// Gravity: acceleration and direction.
    pub gravity: Option<(Id, Vec3)>,
    /// The mass matrix.
    pub mass: Vec<Vec<Id>>,
    /// Coordinates frozen in the phase.
    pub frozen: BTreeSet<usize>,
}

/// Where the checks evaluate the model.
#[derive(Debug, Clone, Copy)]
pub struct At<'a> {
    /// Parameter values, in spec order.
    pub params: &'a [f64],
    /// Coordinates.
    pub q: &'a [f64],
    /// Time.
    pub t: f64,
    /// How messages name the values: "with the default parameters",
    /// "with the parameters of the run".
    pub wording: &'a str,
}

/// The properties of a beam that are checked, by their keys in
/// [`crate::spec::Beam::property`]: the length and the stiffnesses must be
/// positive, the mass per length and the polar mass moment not negative (0
/// leaves the mass matrix singular, which its own check reports).
pub const BEAM_PROPERTIES: [&str; 6] = ["length", "mass_per_length", "EI_v", "EI_w", "GJ", "polar"];

/// Relative tolerance of the checks: inequalities that hold exactly for a
/// real body may fail by rounding (a thin rod: `xx + yy = zz`).
const TOL: f64 = 1e-9;

struct Checker<'a> {
    spec: &'a Spec,
    cas: &'a Cas,
    state: &'a State,
    values: BTreeMap<Sym, f64>,
    wording: &'a str,
}

impl Checker<'_> {
    fn env(&self) -> impl Fn(Sym) -> f64 + '_ {
        |s| self.values.get(&s).copied().unwrap_or(0.0)
    }

    fn eval(&self, ids: &[Id]) -> Vec<f64> {
        self.cas.eval_many(ids, &self.env())
    }

    /// " (m = 1, c = 0)": the parameters and coordinates `id` depends on,
    /// with their values (nothing when `id` is one of them: its value is
    /// said already).
    fn inputs(&self, id: Id) -> String {
        if matches!(self.cas.node(id), crate::cas::Node::Sym(_)) {
            return String::new();
        }
        let parts: Vec<String> = self
            .cas
            .free_symbols(id)
            .into_iter()
            .filter(|&s| matches!(self.cas.sym_kind(s), SymKind::Param | SymKind::Coord(_)))
            .map(|s| {
                format!(
                    "{} = {}",
                    self.cas.sym_name(s),
                    num(self.values.get(&s).copied().unwrap_or(0.0))
                )
            })
            .collect();
        if parts.is_empty() {
            String::new()
        } else {
            format!(" ({})", parts.join(", "))
        }
    }

    /// The beams' lengths, masses and stiffnesses; `true` when all are
    /// physical.
    fn beams(&self, terms: &PhaseTerms, out: &mut Vec<SpecError>) -> bool {
        let mut ok = true;
        for &(k, key, id) in &terms.beam_properties {
            let Some(beam) = self.spec.beams.get(k) else {
                continue;
            };
            let unused = match key {
                "EI_v" => beam.vertical == 0,
                "EI_w" => beam.lateral == 0,
                "GJ" | "polar" => beam.torsion == 0,
                _ => false,
            };
            if unused {
                continue;
            }
            let v = self.eval(&[id])[0];
            let (what, positive) = match key {
                "length" => ("the length", true),
                "mass_per_length" => ("the mass per length", false),
                "EI_v" => ("the bending stiffness in the vertical plane (`EI`)", true),
                "EI_w" => ("the bending stiffness in the lateral plane (`EI`)", true),
                "GJ" => ("the torsional stiffness (`GJ`)", true),
                _ => ("the polar mass moment per length", false),
            };
            let why = if !v.is_finite() {
                "it must be finite (a division by zero?)"
            } else if positive && v <= 0.0 {
                "it must be positive"
            } else if !positive && v < 0.0 {
                "it cannot be negative"
            } else {
                continue;
            };
            ok = false;
            let name = beam.property(key);
            let loc = (self.spec.definitions.iter())
                .find(|d| d.name.text == name)
                .map_or(beam.loc, |d| d.expr.loc);
            out.push(
                self.err(
                    loc,
                    format!(
                        "{what} of beam `{}` is {}{} {}{}: {why}",
                        beam.name.text,
                        num(v),
                        self.in_phase(terms.phase),
                        self.wording,
                        self.inputs(id)
                    ),
                )
                .with_label(format!("= {}", num(v))),
            );
        }
        ok
    }

    fn in_phase(&self, phase: usize) -> String {
        match self.spec.phases.get(phase) {
            Some(p) if !p.implicit => format!(" in phase `{}`", p.name.text),
            _ => String::new(),
        }
    }

    fn err(&self, loc: Loc, msg: String) -> SpecError {
        self.spec.error(loc, msg)
    }

    /// Masses and inertias of every body; `true` when all are physical.
    fn bodies(&self, terms: &PhaseTerms, out: &mut Vec<SpecError>) -> bool {
        let mut ok = true;
        for (k, (mass, inertia)) in terms.bodies.iter().enumerate() {
            let Some(body) = self.spec.bodies.get(k) else {
                continue;
            };
            let name = &body.name.text;
            let ph = self.in_phase(terms.phase);
            let m = self.eval(&[*mass])[0];
            if !m.is_finite() || m < 0.0 {
                ok = false;
                let why = if m.is_finite() {
                    "a mass cannot be negative"
                } else {
                    "a mass must be finite (a division by zero?)"
                };
                out.push(
                    self.err(
                        body.mass.loc,
                        format!(
                            "the mass of body `{name}` is `{}` = {}{ph} {}{}: {why}",
                            body.mass,
                            num(m),
                            self.wording,
                            self.inputs(*mass)
                        ),
                    )
                    .with_label(format!("= {}", num(m))),
                );
            }
            let entries = body.inertia.matrix();
            let flat: Vec<Id> = inertia.iter().flatten().copied().collect();
            let j = self.eval(&flat);
            let jm = |a: usize, b: usize| j[3 * a + b];
            // Every entry finite.
            if let Some(i) = (0..9).find(|&i| !j[i].is_finite()) {
                ok = false;
                let (a, b) = (i / 3, i % 3);
                let e = entries[a][b];
                out.push(self.err(
                    e.loc,
                    format!(
                        "the inertia `{}` of body `{name}` is `{e}` = {}{ph} {}{}: an inertia \
                         must be finite",
                        KEYS[a][b],
                        num(j[i]),
                        self.wording,
                        self.inputs(inertia[a][b])
                    ),
                ));
                continue;
            }
            let scale = (0..9).map(|i| j[i].abs()).fold(0.0, f64::max);
            let tol = TOL * scale;
            // Moments about the axes: never negative.
            if let Some(a) = (0..3).find(|&a| jm(a, a) < -tol) {
                ok = false;
                let e = entries[a][a];
                out.push(
                    self.err(
                        e.loc,
                        format!(
                            "the inertia `{}` of body `{name}` is `{e}` = {}{ph} {}{}: a moment \
                             of inertia cannot be negative",
                            KEYS[a][a],
                            num(jm(a, a)),
                            self.wording,
                            self.inputs(inertia[a][a])
                        ),
                    )
                    .with_label(format!("= {}", num(jm(a, a)))),
                );
                continue;
            }
            // The triangle inequalities: J_xx + J_yy - J_zz = 2 sum m z^2.
            if let Some(c) = (0..3).find(|&c| {
                let (a, b) = ((c + 1) % 3, (c + 2) % 3);
                jm(a, a) + jm(b, b) < jm(c, c) - tol
            }) {
                ok = false;
                let (a, b) = ((c + 1) % 3, (c + 2) % 3);
                let (a, b) = (a.min(b), a.max(b));
                out.push(
                    self.err(
                        entries[c][c].loc,
                        format!(
                            "no body has the inertia of body `{name}`{ph} {}: {} + {} = {} is \
                             less than {} = {} (for every body {} + {} - {} = 2 * sum of m {}^2 \
                             >= 0)",
                            self.wording,
                            KEYS[a][a],
                            KEYS[b][b],
                            num(jm(a, a) + jm(b, b)),
                            KEYS[c][c],
                            num(jm(c, c)),
                            KEYS[a][a],
                            KEYS[b][b],
                            KEYS[c][c],
                            ["x", "y", "z"][c]
                        ),
                    )
                    .with_label("too large for the other two moments")
                    .with_help(
                        "each moment of inertia about a body's axis is at most the sum of the \
                         other two",
                    ),
                );
                continue;
            }
            // The whole tensor, about every axis: the principal moments are
            // non-negative and obey the triangle inequalities.
            let mut sym = j.clone();
            let (mut lambda, _) = eigen(&mut sym, 3);
            lambda.sort_by(f64::total_cmp);
            let bad = lambda.iter().any(|&l| l < -tol) || {
                let s: f64 = lambda.iter().sum();
                lambda.iter().any(|&l| s - l < l - tol)
            };
            if bad {
                ok = false;
                let (a, b) = [(0, 1), (0, 2), (1, 2)]
                    .into_iter()
                    .max_by(|x, y| jm(x.0, x.1).abs().total_cmp(&jm(y.0, y.1).abs()))
                    .unwrap_or((0, 1));
                let moments: Vec<String> = lambda.iter().map(|&l| num(l)).collect();
                let what = if lambda.iter().any(|&l| l < -tol) {
                    "negative moments of inertia about some axes"
                } else {
                    "moments no body has (one is larger than the sum of the other two)"
                };
                out.push(
                    self.err(
                        entries[a][b].loc,
                        format!(
                            "no body has the inertia tensor of body `{name}`{ph} {}: its \
                             principal moments are {} ({what}); `{}` = {} is too large for \
                             `{}` = {} and `{}` = {}",
                            self.wording,
                            moments.join(", "),
                            KEYS[a][b],
                            num(jm(a, b)),
                            KEYS[a][a],
                            num(jm(a, a)),
                            KEYS[b][b],
                            num(jm(b, b)),
                        ),
                    )
                    .with_label("too large")
                    .with_help(
                        "`xy`, `xz` and `yz` are the entries J[0][1], J[0][2], J[1][2] of the \
                         tensor (the negated products of inertia); the tensor must be positive \
                         semi-definite with principal moments that obey the triangle \
                         inequalities",
                    ),
                );
            }
        }
        ok
    }

    /// A direction of unit length here that depends on parameters must
    /// stay so when a run sets other values (`--set`, a study's draws):
    /// each parameter it depends on is moved to the ends of its sampling
    /// `range`, or by a tenth of its value (at least 0.1) either way,
    /// within its bounds.
    fn gravity_for_other_values(
        &self,
        dir: &Vec3,
        g: &crate::spec::Gravity,
        terms: &PhaseTerms,
        out: &mut Vec<SpecError>,
    ) {
        let mut used = BTreeSet::new();
        for &x in dir.iter() {
            used.extend(self.cas.free_symbols(x));
        }
        for s in used {
            let name = self.cas.sym_name(s);
            let Some(p) = self.spec.parameters.iter().find(|p| p.name.text == name) else {
                continue;
            };
            let v = self.values.get(&s).copied().unwrap_or(p.value);
            let step = 0.1 * v.abs().max(1.0);
            let trials = match &p.range {
                Some(r) => vec![r.lo, r.hi],
                None => vec![v - step, v + step],
            };
            for x in trials
                .into_iter()
                .filter(|&x| p.bounds.problem(x).is_none())
            {
                let env = |t: Sym| {
                    if t == s {
                        x
                    } else {
                        self.values.get(&t).copied().unwrap_or(0.0)
                    }
                };
                let d = self.cas.eval_many(&dir[..], &env);
                let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
                if len.is_finite() && (len - 1.0).abs() > 1e-9 {
                    out.push(
                        self.err(
                            g.direction_loc.unwrap_or(g.loc),
                            format!(
                                "the gravity direction has unit length{} only at `{name}` = {}: \
                                 at `{name}` = {} (a value a run may set) its length is {}; a \
                                 direction must be a unit vector for every value of the \
                                 parameters",
                                self.in_phase(terms.phase),
                                num(v),
                                num(x),
                                num(len)
                            ),
                        )
                        .with_label(format!("length {} at {name} = {}", num(len), num(x)))
                        .with_help(
                            "write the direction so that it is a unit vector whatever the \
                             parameters (such as [\"sin(a)\", 0, \"cos(a)\"]), and the \
                             magnitude in `acceleration`",
                        ),
                    );
                    return;
                }
            }
        }
    }

    fn gravity(&self, terms: &PhaseTerms, out: &mut Vec<SpecError>) {
        let (Some((_, dir)), Some(g)) = (&terms.gravity, &self.spec.gravity) else {
            return;
        };
        let d = self.eval(dir);
        let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (len - 1.0).abs() <= 1e-9 {
            self.gravity_for_other_values(dir, g, terms, out);
            return;
        }
        let shown: Vec<String> = d.iter().map(|&x| num(x)).collect();
        let varying = dir.iter().any(|&x| !self.cas.free_symbols(x).is_empty());
        let wording = if varying {
            format!(" {}", self.wording)
        } else {
            String::new()
        };
        out.push(
            self.err(
                g.direction_loc.unwrap_or(g.loc),
                format!(
                    "the gravity direction [{}] has length {}{}{wording}: expected a unit vector \
                     (the magnitude of gravity is `acceleration` = `{}`)",
                    shown.join(", "),
                    num(len),
                    self.in_phase(terms.phase),
                    g.acceleration
                ),
            )
            .with_label(format!("length {}", num(len)))
            .with_help(
                "give the direction as a unit vector, such as [0, 0, 1] (down), and the \
                 magnitude in `acceleration`",
            ),
        );
    }

    /// The mass matrix is positive definite on the coordinates that are not
    /// frozen; when it is singular, the error says along which combination
    /// of coordinates no mass moves (the null vector).
    /// The bodies that move (change position or attitude) when the free
    /// coordinates move along `v` from the state checked.
    fn moving_bodies(&self, kin: &Kinematics, free: &[usize], v: &[f64]) -> Vec<usize> {
        let roots: Vec<Id> = kin
            .bodies
            .iter()
            .flat_map(|p| p.pos.iter().chain(p.rot.iter().flatten()).copied())
            .collect();
        let at = |step: f64| {
            let mut values = self.values.clone();
            for (x, &i) in free.iter().enumerate() {
                if let Some(&s) = self.state.coords.get(i) {
                    let q = values.get(&s).copied().unwrap_or(0.0);
                    values.insert(s, q + step * v[x]);
                }
            }
            self.cas
                .eval_many(&roots, &|s| values.get(&s).copied().unwrap_or(0.0))
        };
        let h = 1e-6;
        let (a, b) = (at(-h), at(h));
        (0..kin.bodies.len())
            .filter(|&k| (12 * k..12 * k + 12).any(|i| ((b[i] - a[i]) / (2.0 * h)).abs() > 1e-6))
            .collect()
    }

    fn mass_matrix(&self, terms: &PhaseTerms, kin: &Kinematics, out: &mut Vec<SpecError>) {
        let free: Vec<usize> = (0..terms.mass.len())
            .filter(|i| !terms.frozen.contains(i))
            .collect();
        let n = free.len();
        if n == 0 {
            return;
        }
        let roots: Vec<Id> = free
            .iter()
            .flat_map(|&i| free.iter().map(move |&j| terms.mass[i][j]))
            .collect();
        let a = self.eval(&roots);
        let coord = |x: usize| &self.spec.coordinates[free[x]];
        let ph = self.in_phase(terms.phase);
        let at = format!("at the start state {}", self.wording);
        if let Some(i) = (0..n * n).find(|&i| !a[i].is_finite()) {
            let (r, c) = (i / n, i % n);
            out.push(self.err(
                coord(r).name.loc,
                format!(
                    "the mass matrix{ph} is not finite {at}: its entry for `{}` and `{}` is {} \
                     (a position, a rotation or a mass is infinite there: a division by zero?)",
                    coord(r).name.text,
                    coord(c).name.text,
                    num(a[i])
                ),
            ));
            return;
        }
        let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
        let mut m = a.clone();
        let (lambda, vectors) = eigen(&mut m, n);
        let lmin = lambda.iter().copied().fold(f64::INFINITY, f64::min);
        if lmin > TOL * scale {
            return;
        }
        if lmin < -TOL * scale {
            let k = (0..n)
                .min_by(|&x, &y| lambda[x].total_cmp(&lambda[y]))
                .expect("n > 0");
            let v = readable((0..n).map(|r| vectors[r * n + k]).collect());
            let moving: Vec<usize> = (0..n).filter(|&x| v[x] != 0.0).collect();
            let names: Vec<&str> = moving.iter().map(|&x| coord(x).name.as_str()).collect();
            out.push(
                self.err(
                    coord(moving[0]).name.loc,
                    format!(
                        "the mass matrix{ph} is not positive definite {at}: moving {} gives a \
                         negative kinetic energy (eigenvalue {})",
                        proportion(&names, &moving, &v),
                        num(lmin),
                    ),
                )
                .with_help("check the masses and inertias of the bodies that move with it"),
            );
            return;
        }
        // Every direction of rates that moves no mass, as a basis of the null
        // space in reduced row echelon form (each direction as plain as can
        // be: `theta` alone, `x : y = 1 : -1`).
        let null: Vec<Vec<f64>> = (0..n)
            .filter(|&k| lambda[k] <= TOL * scale)
            .map(|k| (0..n).map(|r| vectors[r * n + k]).collect())
            .collect();
        for v in echelon(null, n) {
            let v = readable(v);
            let moving: Vec<usize> = (0..n).filter(|&x| v[x] != 0.0).collect();
            let Some(&first) = moving.first() else {
                continue;
            };
            let names: Vec<&str> = moving.iter().map(|&x| coord(x).name.as_str()).collect();
            // The bodies this moves: when they all lack a mass, the mistake
            // is there.
            let bodies = self.moving_bodies(kin, &free, &v);
            let masses = self.eval(
                &bodies
                    .iter()
                    .map(|&k| terms.bodies[k].0)
                    .collect::<Vec<_>>(),
            );
            if !bodies.is_empty() && masses.iter().all(|&m| m == 0.0) {
                let k = bodies[0];
                let body = &self.spec.bodies[k];
                let others = if bodies.len() > 1 {
                    let list: Vec<String> = bodies[1..]
                        .iter()
                        .map(|&j| format!("`{}`", self.spec.bodies[j].name.text))
                        .collect();
                    format!(" (as are {}, which move with it)", list.join(", "))
                } else {
                    String::new()
                };
                let what = if names.len() == 1 {
                    format!("the rate of `{}`", names[0])
                } else {
                    format!("moving {}", proportion(&names, &moving, &v))
                };
                out.push(
                    self.err(
                        body.mass.loc,
                        format!(
                            "the mass of body `{}` is `{}` = 0{ph} {}{}{others}: the mass \
                             matrix is singular, because {what} moves this body and no mass",
                            body.name.text,
                            body.mass,
                            self.wording,
                            self.inputs(terms.bodies[k].0),
                        ),
                    )
                    .with_label("= 0")
                    .with_help(
                        "give the body a mass, or freeze the coordinates that only it follows",
                    ),
                );
                continue;
            }
            let msg = if moving.len() == 1 {
                format!(
                    "the mass matrix{ph} is singular {at}: the rate of coordinate `{}` moves no \
                     mass there (a body that moves with it needs a mass, or an inertia if it \
                     only turns it; or freeze the coordinate in this phase)",
                    names[0]
                )
            } else {
                let together = if moving.len() == 2 {
                    // The combination that motion along v leaves unchanged.
                    let (x, y) = (moving[0], moving[1]);
                    format!(
                        ": the positions depend on `{}` and `{}` only through `{}`",
                        names[0],
                        names[1],
                        combination(&[(v[y], names[0]), (-v[x], names[1])])
                    )
                } else {
                    String::new()
                };
                format!(
                    "the mass matrix{ph} is singular {at}: moving the coordinates in the \
                     proportion {} moves no mass{together}",
                    proportion(&names, &moving, &v)
                )
            };
            out.push(
                self.err(coord(first).name.loc, msg)
                    .with_help(if moving.len() > 1 {
                        "use one coordinate for the combination that moves the bodies, or give the \
                     motion along this direction a mass or an inertia"
                    } else {
                        "check the masses, inertias and positions of the bodies that move with it"
                    }),
            );
        }
    }
}

/// `v` scaled so that its smallest non-negligible component is 1 in
/// magnitude and its first one positive, negligible components zero.
fn readable(mut v: Vec<f64>) -> Vec<f64> {
    let big = v.iter().map(|x| x.abs()).fold(0.0, f64::max);
    if big == 0.0 {
        return v;
    }
    for x in &mut v {
        if x.abs() < 1e-6 * big {
            *x = 0.0;
        }
    }
    let small = v
        .iter()
        .map(|x| x.abs())
        .filter(|&x| x > 0.0)
        .fold(f64::INFINITY, f64::min);
    let sign = v.iter().find(|&&x| x != 0.0).map_or(1.0, |x| x.signum());
    for x in &mut v {
        *x *= sign / small;
    }
    v
}

/// The reduced row echelon form of the rows `rows` (vectors of length `n`),
/// without the rows that vanish.
fn echelon(mut rows: Vec<Vec<f64>>, n: usize) -> Vec<Vec<f64>> {
    let mut r = 0;
    for c in 0..n {
        if r == rows.len() {
            break;
        }
        let Some(p) =
            (r..rows.len()).max_by(|&x, &y| rows[x][c].abs().total_cmp(&rows[y][c].abs()))
        else {
            break;
        };
        if rows[p][c].abs() < 1e-9 {
            continue;
        }
        rows.swap(r, p);
        let pivot = rows[r][c];
        for x in &mut rows[r] {
            *x /= pivot;
        }
        for i in 0..rows.len() {
            if i != r {
                let f = rows[i][c];
                if f != 0.0 {
                    for j in 0..n {
                        rows[i][j] -= f * rows[r][j];
                    }
                }
            }
        }
        r += 1;
    }
    rows.truncate(r);
    rows
}

/// "x : y = 1 : -1"
fn proportion(names: &[&str], moving: &[usize], v: &[f64]) -> String {
    if names.len() == 1 {
        return format!("`{}`", names[0]);
    }
    let vals: Vec<String> = moving.iter().map(|&x| num(v[x])).collect();
    format!("{} = {}", names.join(" : "), vals.join(" : "))
}

/// `a*x + b*y` with the signs and unit factors written as a person would:
/// `x + y`, `x - 2*y`; scaled so that the first factor is positive and the
/// smallest is 1 in magnitude.
fn combination(terms: &[(f64, &str)]) -> String {
    let flip = terms.first().is_some_and(|t| t.0 < 0.0);
    let big = terms
        .iter()
        .map(|t| t.0.abs())
        .filter(|&c| c > 0.0)
        .fold(f64::INFINITY, f64::min);
    let mut out = String::new();
    for (i, &(c, name)) in terms.iter().enumerate() {
        let c = if flip { -c } else { c } / big;
        let sign = if c < 0.0 { "-" } else { "+" };
        let mag = c.abs();
        let factor = if (mag - 1.0).abs() < 1e-9 {
            String::new()
        } else {
            format!("{}*", num(mag))
        };
        if i == 0 {
            out.push_str(&format!("{}{factor}{name}", if c < 0.0 { "-" } else { "" }));
        } else {
            out.push_str(&format!(" {sign} {factor}{name}"));
        }
    }
    out
}

const KEYS: [[&str; 3]; 3] = [["xx", "xy", "xz"], ["xy", "yy", "yz"], ["xz", "yz", "zz"]];

/// A number for a message: up to 6 significant digits, no trailing zeros.
pub(crate) fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let mag = x.abs().log10().floor();
    if !(-4.0..15.0).contains(&mag) {
        let s = format!("{x:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        return format!("{m}e{e}");
    }
    let decimals = (5.0 - mag).max(0.0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Eigenvalues and eigenvectors (columns of the returned row-major matrix)
/// of the symmetric `n` x `n` matrix `a` (row-major, destroyed) by cyclic
/// Jacobi rotations.
pub(crate) fn eigen(a: &mut [f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum();
        let total: f64 = a.iter().map(|x| x * x).sum();
        if off <= 1e-30 * total || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// Runs every check of every phase; the errors of all, the same one
/// reported once.
pub(crate) fn check(
    spec: &Spec,
    cas: &Cas,
    params: &[Sym],
    state: &State,
    terms: &[PhaseTerms],
    kinematics: &[Kinematics],
    at: &At<'_>,
) -> Result<(), SpecError> {
    let mut values = BTreeMap::new();
    for (s, v) in params.iter().zip(at.params) {
        values.insert(*s, *v);
    }
    for (i, s) in state.coords.iter().enumerate() {
        values.insert(*s, at.q.get(i).copied().unwrap_or(0.0));
    }
    for s in &state.rates {
        values.insert(*s, 0.0);
    }
    values.insert(state.time, at.t);
    let c = Checker {
        spec,
        cas,
        state,
        values,
        wording: at.wording,
    };
    let mut out = Vec::new();
    let mut reported: BTreeSet<(usize, usize, u32)> = BTreeSet::new();
    for (t, kin) in terms.iter().zip(kinematics) {
        let mut found = Vec::new();
        let bodies_ok = c.bodies(t, &mut found) & c.beams(t, &mut found);
        c.gravity(t, &mut found);
        if bodies_ok && found.is_empty() {
            c.mass_matrix(t, kin, &mut found);
        }
        // One error per place: a negative mass fails in every phase.
        for e in found {
            if reported.insert((e.line, e.col, e.loc().instance)) {
                out.push(e);
            }
        }
    }
    match SpecError::merge(out) {
        None => Ok(()),
        Some(e) => Err(e.with_source(&spec.text).with_instances(&spec.instances)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_finds_eigenpairs() {
        let a0 = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let mut a = a0;
        let (l, v) = eigen(&mut a, 3);
        for k in 0..3 {
            for r in 0..3 {
                let av: f64 = (0..3).map(|c| a0[r * 3 + c] * v[c * 3 + k]).sum();
                assert!((av - l[k] * v[r * 3 + k]).abs() < 1e-12);
            }
        }
        let mut s = [1.0, 1.0, 1.0, 1.0];
        let (l, _) = eigen(&mut s, 2);
        let mut l = l;
        l.sort_by(f64::total_cmp);
        assert!(l[0].abs() < 1e-15 && (l[1] - 2.0).abs() < 1e-15);
    }

    #[test]
    fn numbers_and_combinations_read_well() {
        assert_eq!(num(9.81), "9.81");
        assert_eq!(num(-66.0), "-66");
        assert_eq!(num(1.0 / 3.0), "0.333333");
        assert_eq!(num(1e-7), "1e-7");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(combination(&[(-1.0, "x"), (-1.0, "y")]), "x + y");
        assert_eq!(combination(&[(1.0, "x"), (-2.0, "y")]), "x - 2*y");
        assert_eq!(combination(&[(-2.0, "x"), (-1.0, "y")]), "2*x + y");
    }
}
