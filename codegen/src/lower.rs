//! Lowering: a validated spec to CAS expressions, one set per phase, then
//! Lagrange's equations and a model ready for emission.

use std::collections::{BTreeMap, BTreeSet};

use crate::cas::{Cas, Func, Id, Sym, SymKind};
use crate::emit::{GenModel, PhaseGen};
use crate::mechanics::{
    self, Axis, BodyDef, FrameDef, Kinematics, Mat3, PointForce, Rotation, State, System, Vec3,
    VectorFrame,
};
use crate::spec::SpecError;
use crate::spec::{self as ast, BinOp, Expr, ExprKind, Loc, Spec};

mod beam;
mod groups;
mod physics;

pub use physics::{At, PhaseTerms};

/// A model lowered into one CAS arena.
#[derive(Debug, Clone)]
pub struct Lowered {
    /// The arena holding every expression.
    pub cas: Cas,
    /// The state symbols.
    pub state: State,
    /// Parameter symbols, in spec order.
    pub params: Vec<Sym>,
    /// The model, ready for emission.
    pub model: GenModel,
    /// Per phase: the kinematics of frames and bodies.
    pub kinematics: Vec<Kinematics>,
    /// Per phase: the expressions of the physics checks (masses, inertias,
    /// gravity, the mass matrix); see [`Lowered::check_physics`].
    pub physics: Vec<PhaseTerms>,
    /// Where a run starts, as the spec says: the coordinates with a start
    /// value, the guesses of the equilibrium search for the others, the
    /// rates (see [`ast::Coordinate`] for the rule).
    pub start: ast::StartState,
}

impl Lowered {
    /// The physics checks of every phase at `at`: every mass finite and not
    /// negative, every inertia tensor one a body can have (moments not
    /// negative, the triangle inequalities, positive semi-definite about
    /// every axis), the gravity direction a unit vector, and the mass matrix
    /// positive definite on the coordinates a phase does not freeze. Each
    /// error is located at the mistake (a body's mass, an inertia entry,
    /// `direction`, a coordinate) and says the value it has; a singular mass
    /// matrix names the combination of coordinates that moves no mass.
    ///
    /// Lowering runs them with the default parameters at the spec's start
    /// state; a run can call them again with its own parameter values
    /// (`spec` must be the spec this model was lowered from).
    pub fn check_physics(&self, spec: &Spec, at: &At<'_>) -> Result<(), SpecError> {
        // The switches of a spec with groups, not given: as at the start.
        let mut all: Vec<f64> = at.params.to_vec();
        all.extend(
            self.model
                .info
                .params
                .iter()
                .skip(all.len())
                .map(|p| p.default),
        );
        let at = &At {
            params: &all,
            ..*at
        };
        physics::check(
            spec,
            &self.cas,
            &self.params,
            &self.state,
            &self.physics,
            &self.kinematics,
            at,
        )
    }
}

struct Lowerer<'s> {
    spec: &'s Spec,
    cas: Cas,
    state: State,
    params: BTreeMap<String, Sym>,
    formulation: Option<mechanics::Formulation>,
    chains: Chains,
    /// The switches of the contacts (springs acting in compression only),
    /// in the order of [`Spec::contacts`].
    contacts: Vec<Sym>,
}

/// Whether a phase whose frames form chains (rotation angles that combine
/// coordinates with constant coefficients, [`mechanics::ChainMap`]) is
/// derived in the chain's absolute angles ([`mechanics::derive_chain`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Chains {
    /// Both derivations are made and the one with fewer operations in its
    /// mass matrix and right-hand side ([`mechanics::dag_ops`]) is kept;
    /// a phase with no chain is derived directly, as before.
    #[default]
    Cheaper,
    /// Always directly in the coordinates.
    Direct,
    /// In the absolute angles wherever there is a chain.
    Absolute,
}

/// Per-phase lowering context.
struct PhaseCtx<'p> {
    phase: &'p ast::Phase,
    /// In a spec with groups: every phase with its switch (the phase's own
    /// substitutions are then not used: see `groups`).
    grouped: &'p [(Id, &'p ast::Phase)],
    defs: BTreeMap<String, Id>,
    /// Definitions being lowered (cycle guard; the validator rejects cycles).
    active: BTreeSet<String>,
    kin: Option<Kinematics>,
}

/// The term that takes a contact's energy term `e` away while it is
/// lifted: `if s > 0 { 0 } else { -e }` with its switch `s`. The contact's
/// terms are then `e` in contact and `e - e = 0` lifted. In contact the
/// added term and everything made of it (its derivatives hold the very
/// nodes of `e`'s, with their sign) are exact zeros, which change no sum
/// they join, so the equations compute what those of the spring and damper
/// acting both ways compute, to the last bit (`s e` or `(s - 1) e` would
/// not: their products share factors with `e`'s, and common
/// subexpressions may then be formed of them in another order).
fn lifted(cas: &mut Cas, s: Sym, e: Id) -> Id {
    let s = cas.sym(s);
    let zero = cas.zero();
    let minus = cas.neg(e);
    cas.if_pos(s, zero, minus)
}

fn err(spec: &Spec, loc: Loc, msg: impl Into<String>) -> SpecError {
    spec.error(loc, msg)
}

impl<'s> Lowerer<'s> {
    /// The gravity direction is one direction for the whole run: an entry
    /// that depends on the time or on a coordinate (directly, through a
    /// definition, or through a phase's substitution) is refused at the
    /// entry. Parameters are fine: the run checks their values.
    fn constant_direction(
        &self,
        d: &[Id; 3],
        written: &[Expr],
        phase: &ast::Phase,
    ) -> Result<(), SpecError> {
        for (k, (&e, w)) in d.iter().zip(written).enumerate() {
            let free = self.cas.free_symbols(e);
            let coords = self.state.coords.iter().enumerate();
            let on: Vec<String> = std::iter::once(("t".to_string(), self.state.time))
                .chain(coords.map(|(i, &c)| (self.spec.coordinates[i].name.text.clone(), c)))
                .filter(|(_, s)| free.contains(s))
                .map(|(n, _)| format!("`{n}`"))
                .collect();
            if !on.is_empty() {
                let axis = ["x", "y", "z"][k];
                let in_phase = if self.spec.phases.len() < 2 {
                    String::new()
                } else {
                    format!(" in phase `{}`", phase.name.text)
                };
                return Err(err(
                    self.spec,
                    w.loc,
                    format!(
                        "the {axis} entry of the gravity direction depends on {}{in_phase}: \
                         gravity has one direction for the whole run, expected an expression \
                         of parameters and numbers",
                        on.join(" and ")
                    ),
                ));
            }
        }
        Ok(())
    }

    fn expr(&mut self, cx: &mut PhaseCtx<'_>, e: &Expr) -> Result<Id, SpecError> {
        let cas = &mut self.cas;
        Ok(match &e.kind {
            ExprKind::Num(v) => cas.num(*v),
            ExprKind::Ident(name) => return self.ident(cx, name, e.loc),
            ExprKind::Neg(a) => {
                let a = self.expr(cx, a)?;
                self.cas.neg(a)
            }
            ExprKind::Binary(op, a, b) => {
                if op.is_comparison() {
                    return Err(err(
                        self.spec,
                        e.loc,
                        "a comparison is only allowed as the condition of if(cond, a, b)",
                    ));
                }
                let a = self.expr(cx, a)?;
                let b = self.expr(cx, b)?;
                let cas = &mut self.cas;
                match op {
                    BinOp::Add => cas.add(a, b),
                    BinOp::Sub => cas.sub(a, b),
                    BinOp::Mul => cas.mul(a, b),
                    BinOp::Div => cas.div(a, b),
                    BinOp::Pow => cas.pow(a, b),
                    _ => unreachable_comparison(cas),
                }
            }
            ExprKind::Call(name, args) => return self.call(cx, name, args, e.loc),
            ExprKind::Field(place, field) => return self.field(cx, place, field, e.loc),
        })
    }

    fn ident(&mut self, cx: &mut PhaseCtx<'_>, name: &str, loc: Loc) -> Result<Id, SpecError> {
        if !cx.grouped.is_empty() {
            return self.switched_ident(cx, name, loc);
        }
        // A phase's substitution wins over everything it names.
        if let Some(sub) = cx.phase.substitution(name) {
            if let Some(&id) = cx.defs.get(name) {
                return Ok(id);
            }
            if !cx.active.insert(name.to_string()) {
                return Err(err(
                    self.spec,
                    loc,
                    format!("`{name}` is defined in terms of itself"),
                ));
            }
            let sub = sub.clone();
            let id = self.expr(cx, &sub)?;
            cx.active.remove(name);
            cx.defs.insert(name.to_string(), id);
            return Ok(id);
        }
        self.plain_ident(cx, name, loc, name)
    }

    /// In a spec with groups: a name the phases substitute, blended by
    /// their switches (`groups`); any other name as it is.
    fn switched_ident(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        name: &str,
        loc: Loc,
    ) -> Result<Id, SpecError> {
        let subs: Vec<(Id, Expr)> = cx
            .grouped
            .iter()
            .filter_map(|(s, p)| p.substitution(name).map(|e| (*s, e.clone())))
            .collect();
        if subs.is_empty() {
            return self.plain_ident(cx, name, loc, name);
        }
        if let Some(&id) = cx.defs.get(name) {
            return Ok(id);
        }
        if !cx.active.insert(name.to_string()) {
            return Err(err(
                self.spec,
                loc,
                format!("`{name}` is defined in terms of itself"),
            ));
        }
        let plain = self.plain_ident(cx, name, loc, &format!("{name} (plain)"))?;
        let one = self.cas.one();
        let mut rest = vec![one];
        let mut terms = Vec::new();
        for (s, e) in &subs {
            rest.push(self.cas.neg(*s));
            let v = self.expr(cx, e)?;
            terms.push(self.cas.mul(*s, v));
        }
        let rest = self.cas.sum(&rest);
        terms.push(self.cas.mul(rest, plain));
        let id = self.cas.sum(&terms);
        cx.active.remove(name);
        cx.defs.insert(name.to_string(), id);
        Ok(id)
    }

    /// A name without substitution; a definition's value is kept under
    /// `key`.
    fn plain_ident(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        name: &str,
        loc: Loc,
        key: &str,
    ) -> Result<Id, SpecError> {
        match self.spec.symbol(name) {
            Some(ast::Symbol::Time) => Ok(self.cas.sym(self.state.time)),
            Some(ast::Symbol::Pi) => Ok(self.cas.num(std::f64::consts::PI)),
            Some(ast::Symbol::Parameter(_)) => {
                let s = self.params[name];
                Ok(self.cas.sym(s))
            }
            Some(ast::Symbol::Coordinate(_)) => {
                let i = self.spec.coordinate_index(name).unwrap_or(0);
                Ok(self.cas.sym(self.state.coords[i]))
            }
            Some(ast::Symbol::Definition(d)) => {
                if let Some(&id) = cx.defs.get(key) {
                    return Ok(id);
                }
                if !cx.active.insert(key.to_string()) {
                    return Err(err(
                        self.spec,
                        loc,
                        format!("`{name}` is defined in terms of itself"),
                    ));
                }
                let e = d.expr.clone();
                let id = self.expr(cx, &e)?;
                cx.active.remove(key);
                cx.defs.insert(key.to_string(), id);
                Ok(id)
            }
            None => Err(err(self.spec, loc, format!("unknown symbol `{name}`"))),
        }
    }

    fn call(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        name: &str,
        args: &[Expr],
        loc: Loc,
    ) -> Result<Id, SpecError> {
        if name == "if" {
            let (cond, a, b) = match args {
                [c, a, b] => (c, a, b),
                _ => return Err(err(self.spec, loc, "if() takes three arguments")),
            };
            let (op, l, r) = match &cond.kind {
                ExprKind::Binary(op, l, r) if op.is_comparison() => (*op, l, r),
                _ => {
                    return Err(err(
                        self.spec,
                        cond.loc,
                        "the condition of if() must be a comparison (<, >, <=, >=)",
                    ))
                }
            };
            let l = self.expr(cx, l)?;
            let r = self.expr(cx, r)?;
            let a = self.expr(cx, a)?;
            let b = self.expr(cx, b)?;
            let cas = &mut self.cas;
            return Ok(match op {
                BinOp::Gt => {
                    let c = cas.sub(l, r);
                    cas.if_pos(c, a, b)
                }
                BinOp::Lt => {
                    let c = cas.sub(r, l);
                    cas.if_pos(c, a, b)
                }
                // l >= r  <=>  not (r - l > 0)
                BinOp::Ge => {
                    let c = cas.sub(r, l);
                    cas.if_pos(c, b, a)
                }
                // l <= r  <=>  not (l - r > 0)
                _ => {
                    let c = cas.sub(l, r);
                    cas.if_pos(c, b, a)
                }
            });
        }
        let mut v = Vec::with_capacity(args.len());
        for a in args {
            v.push(self.expr(cx, a)?);
        }
        let arity = |n: usize| -> Result<(), SpecError> {
            if v.len() == n {
                Ok(())
            } else {
                Err(err(
                    self.spec,
                    loc,
                    format!("{name}() takes {n} argument(s), found {}", v.len()),
                ))
            }
        };
        let f1 = |f: Func| (f, 1usize);
        let unary = match name {
            "sin" => Some(f1(Func::Sin)),
            "cos" => Some(f1(Func::Cos)),
            "tan" => Some(f1(Func::Tan)),
            "asin" => Some(f1(Func::Asin)),
            "acos" => Some(f1(Func::Acos)),
            "atan" => Some(f1(Func::Atan)),
            "exp" => Some(f1(Func::Exp)),
            "ln" | "log" => Some(f1(Func::Ln)),
            "abs" => Some(f1(Func::Abs)),
            "sign" => Some(f1(Func::Sign)),
            _ => None,
        };
        if let Some((f, n)) = unary {
            arity(n)?;
            return Ok(self.cas.func(f, v[0]));
        }
        match name {
            "sqrt" => {
                arity(1)?;
                Ok(self.cas.sqrt(v[0]))
            }
            "pow" => {
                arity(2)?;
                Ok(self.cas.pow(v[0], v[1]))
            }
            "atan2" => {
                arity(2)?;
                Ok(self.cas.atan2(v[0], v[1]))
            }
            "min" | "max" if v.len() >= 2 => {
                let mut acc = v[0];
                for &x in &v[1..] {
                    acc = if name == "min" {
                        self.cas.min(acc, x)
                    } else {
                        self.cas.max(acc, x)
                    };
                }
                Ok(acc)
            }
            "dot" => {
                arity(1)?;
                let st = &self.state;
                self.cas
                    .time_derivative(v[0], &st.coords, &st.rates, st.time)
                    .ok_or_else(|| {
                        err(
                            self.spec,
                            loc,
                            "dot() of an expression that already contains a rate would need accelerations; only positional expressions can be differentiated",
                        )
                    })
            }
            _ => Err(err(self.spec, loc, format!("unknown function `{name}`"))),
        }
    }

    fn field(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        place: &str,
        field: &str,
        loc: Loc,
    ) -> Result<Id, SpecError> {
        let Some(kin) = cx.kin.as_ref() else {
            return Err(err(
                self.spec,
                loc,
                "field access is only allowed in outputs and events",
            ));
        };
        let pose = if let Some(k) = self.spec.bodies.iter().position(|b| b.name.text == place) {
            kin.bodies[k].clone()
        } else if let Some(k) = self.spec.frames.iter().position(|b| b.name.text == place) {
            kin.frames[k].clone()
        } else {
            return Err(err(
                self.spec,
                loc,
                format!("unknown body or frame `{place}`"),
            ));
        };
        let cas = &mut self.cas;
        let st = &self.state;
        let r = pose.rot;
        let what = format!("{place}.{field}");
        let mech = |e: mechanics::MechanicsError| err(self.spec, loc, e.to_string());
        Ok(match field {
            "x" => pose.pos[0],
            "y" => pose.pos[1],
            "z" => pose.pos[2],
            "vx" | "vy" | "vz" => {
                let i = match field {
                    "vx" => 0,
                    "vy" => 1,
                    _ => 2,
                };
                mechanics::dt(cas, st, pose.pos[i], &what).map_err(mech)?
            }
            "wx" | "wy" | "wz" => {
                let w = mechanics::mat_vec(cas, &r, &pose.omega_body);
                match field {
                    "wx" => w[0],
                    "wy" => w[1],
                    _ => w[2],
                }
            }
            // In the body's (frame's) own axes.
            "wx_body" => pose.omega_body[0],
            "wy_body" => pose.omega_body[1],
            "wz_body" => pose.omega_body[2],
            "pitch" => {
                // Elevation of the x axis above the horizontal (z down).
                let ex2 = cas.powi(r[0][0], 2);
                let ey2 = cas.powi(r[1][0], 2);
                let h2 = cas.add(ex2, ey2);
                let h = cas.sqrt(h2);
                let mz = cas.neg(r[2][0]);
                cas.atan2(mz, h)
            }
            "yaw" => cas.atan2(r[1][0], r[0][0]),
            "roll" => cas.atan2(r[2][1], r[2][2]),
            _ => return Err(err(self.spec, loc, format!("unknown field `{field}`"))),
        })
    }

    fn vec3(&mut self, cx: &mut PhaseCtx<'_>, v: &ast::Vec3) -> Result<Vec3, SpecError> {
        Ok([
            self.expr(cx, &v[0])?,
            self.expr(cx, &v[1])?,
            self.expr(cx, &v[2])?,
        ])
    }

    fn rotation(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        r: &ast::Rotation,
    ) -> Result<Rotation, SpecError> {
        Ok(match r {
            ast::Rotation::Sequence(seq) => {
                let mut out = Vec::with_capacity(seq.len());
                for ar in seq {
                    let axis = match ar.axis {
                        ast::Axis::X => Axis::X,
                        ast::Axis::Y => Axis::Y,
                        ast::Axis::Z => Axis::Z,
                    };
                    out.push((axis, self.expr(cx, &ar.angle)?));
                }
                Rotation::Sequence(out)
            }
            ast::Rotation::Matrix(m) => {
                let mut out: Mat3 = [[self.cas.zero(); 3]; 3];
                for i in 0..3 {
                    for j in 0..3 {
                        out[i][j] = self.expr(cx, &m[i][j])?;
                    }
                }
                Rotation::Matrix(out)
            }
        })
    }

    /// Applies a small-angle expansion to a rotation and a position vector.
    fn small(
        &mut self,
        sa: &Option<ast::SmallAngle>,
        rot: Rotation,
        pos: Vec3,
    ) -> Result<(Rotation, Vec3), SpecError> {
        let Some(sa) = sa else {
            return Ok((rot, pos));
        };
        let small: BTreeSet<Sym> = sa
            .coordinates
            .iter()
            .filter_map(|n| self.spec.coordinate_index(&n.text))
            .map(|i| self.state.coords[i])
            .collect();
        let order = sa.order as usize;
        let m = match rot {
            Rotation::Matrix(m) => m,
            Rotation::Sequence(seq) => {
                let mut m = {
                    let (z, o) = (self.cas.zero(), self.cas.one());
                    [[o, z, z], [z, o, z], [z, z, o]]
                };
                for (axis, angle) in seq {
                    let e = mechanics::elementary(&mut self.cas, axis, angle);
                    m = mechanics::mat_mul(&mut self.cas, &m, &e);
                }
                m
            }
        };
        let spec = self.spec;
        let expand = |cas: &mut Cas, id: Id| {
            cas.small_angle(id, &small, order)
                .map_err(|e| err(spec, sa.loc, e.to_string()))
        };
        let mut out = m;
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = expand(&mut self.cas, m[i][j])?;
            }
        }
        let mut p = pos;
        for k in 0..3 {
            p[k] = expand(&mut self.cas, pos[k])?;
        }
        Ok((Rotation::Matrix(out), p))
    }

    /// A point of a body, a frame or the ground, in ground coordinates.
    fn endpoint(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        kin: &Kinematics,
        end: &ast::Endpoint,
    ) -> Result<Vec3, SpecError> {
        let point = self.vec3(cx, &end.point)?;
        let pose = if let Some(k) = self.spec.body_index(&end.place.text) {
            &kin.bodies[k]
        } else if let Some(k) = self.place_frame(&end.place.text) {
            &kin.frames[k]
        } else {
            return Ok(point); // ground
        };
        let arm = mechanics::mat_vec(&mut self.cas, &pose.rot, &point);
        Ok(mechanics::vec_add(&mut self.cas, &pose.pos, &arm))
    }

    /// Springs and dampers between two points, and drag: terms of V, R and
    /// point forces from the positions and velocities of body points.
    fn two_point_elements(
        &mut self,
        cx: &mut PhaseCtx<'_>,
        kin: &Kinematics,
        sys: &mut System,
    ) -> Result<(), SpecError> {
        let spec = self.spec;
        for s in &spec.springs {
            let ast::Stretch::Between(ends) = &s.stretch else {
                continue;
            };
            let k = self.expr(cx, &s.stiffness)?;
            let rest = self.expr(cx, &s.rest_length)?;
            let preload = self.expr(cx, &s.preload)?;
            let a = self.endpoint(cx, kin, &ends[0])?;
            let b = self.endpoint(cx, kin, &ends[1])?;
            let cas = &mut self.cas;
            let d = [
                cas.sub(b[0], a[0]),
                cas.sub(b[1], a[1]),
                cas.sub(b[2], a[2]),
            ];
            let d2 = mechanics::dot(cas, &d, &d);
            let length = cas.sqrt(d2);
            // V = 1/2 k (L - L0)^2 + F0 (L - L0); with L0 = 0 the first term
            // is 1/2 k d.d, free of the square root.
            let elastic = if cas.is_const(rest, 0.0) {
                cas.product(&[k, d2])
            } else {
                let e = cas.sub(length, rest);
                let e2 = cas.powi(e, 2);
                cas.product(&[k, e2])
            };
            let elastic = cas.scale(0.5, elastic);
            let e = cas.sub(length, rest);
            let pre = cas.mul(preload, e);
            sys.potentials.push(cas.add(elastic, pre));
        }
        for dm in &spec.dampers {
            let ast::Stretch::Between(ends) = &dm.stretch else {
                continue;
            };
            let c = self.expr(cx, &dm.coefficient)?;
            let a = self.endpoint(cx, kin, &ends[0])?;
            let b = self.endpoint(cx, kin, &ends[1])?;
            let what = format!("damper `{}`", dm.name.text);
            let cas = &mut self.cas;
            let d = [
                cas.sub(b[0], a[0]),
                cas.sub(b[1], a[1]),
                cas.sub(b[2], a[2]),
            ];
            let st = &self.state;
            let v = mechanics::velocity(cas, st, &d, &what)
                .map_err(|e| err(spec, dm.name.loc, e.to_string()))?;
            // R = 1/2 c L'^2 with L' = d.d' / L.
            let num = mechanics::dot(cas, &d, &v);
            let d2 = mechanics::dot(cas, &d, &d);
            let num2 = cas.powi(num, 2);
            let r = cas.div(num2, d2);
            let r = cas.mul(c, r);
            sys.dissipations.push(cas.scale(0.5, r));
        }
        for dr in &spec.drags {
            let Some(body) = spec.body_index(&dr.body.text) else {
                continue;
            };
            let c = self.expr(cx, &dr.coefficient)?;
            let point = self.vec3(cx, &dr.point)?;
            let wind = self.vec3(cx, &dr.wind)?;
            let what = format!("drag `{}`", dr.name.text);
            let pose = &kin.bodies[body];
            let cas = &mut self.cas;
            let arm = mechanics::mat_vec(cas, &pose.rot, &point);
            let p = mechanics::vec_add(cas, &pose.pos, &arm);
            let st = &self.state;
            let v = mechanics::velocity(cas, st, &p, &what)
                .map_err(|e| err(spec, dr.name.loc, e.to_string()))?;
            let rel = [
                cas.sub(v[0], wind[0]),
                cas.sub(v[1], wind[1]),
                cas.sub(v[2], wind[2]),
            ];
            let factor = match dr.law {
                ast::DragLaw::Linear => c,
                ast::DragLaw::Quadratic => {
                    // |v| as if(v.v > 0, sqrt(v.v), 0): the same value, and
                    // derivatives that stay finite in still air (those of
                    // sqrt(v.v) are 0/0 there).
                    let vv = mechanics::dot(cas, &rel, &rel);
                    let root = cas.sqrt(vv);
                    let zero = cas.zero();
                    let speed = cas.if_pos(vv, root, zero);
                    cas.mul(c, speed)
                }
            };
            let vector = rel.map(|x| {
                let f = cas.mul(factor, x);
                cas.neg(f)
            });
            sys.point_forces.push(PointForce {
                body,
                point,
                vector,
                frame: VectorFrame::Ground,
            });
        }
        Ok(())
    }

    fn place_frame(&self, name: &str) -> Option<usize> {
        self.spec.frames.iter().position(|f| f.name.text == name)
    }

    /// The switch of the contact that `which` picks, if any.
    fn contact_switch(&self, which: impl Fn(&ast::Contact) -> bool) -> Option<Sym> {
        let k = self.spec.contacts.iter().position(which)?;
        self.contacts.get(k).copied()
    }

    fn phase(
        &mut self,
        phase: &ast::Phase,
        grouped: &[(Id, &ast::Phase)],
        moving: &[Option<Id>],
    ) -> Result<(PhaseGen, Kinematics, PhaseTerms), SpecError> {
        let spec = self.spec;
        let mut cx = PhaseCtx {
            phase,
            grouped,
            defs: BTreeMap::new(),
            active: BTreeSet::new(),
            kin: None,
        };
        let mut sys = System {
            frames: Vec::new(),
            bodies: Vec::new(),
            gravity: None,
            potentials: Vec::new(),
            dissipations: Vec::new(),
            coordinate_forces: Vec::new(),
            point_forces: Vec::new(),
            frozen: if grouped.is_empty() {
                phase
                    .frozen
                    .iter()
                    .filter_map(|n| spec.coordinate_index(&n.text))
                    .collect()
            } else {
                BTreeSet::new()
            },
            kinetic: Vec::new(),
        };
        for f in &spec.frames {
            let origin = self.vec3(&mut cx, &f.origin)?;
            let rot = self.rotation(&mut cx, &f.rotation)?;
            let (rotation, origin) = self.small(&f.small_angle, rot, origin)?;
            sys.frames.push(FrameDef {
                parent: self.place_frame(&f.parent.text),
                origin,
                rotation,
            });
        }
        for b in &spec.bodies {
            let mass = self.expr(&mut cx, &b.mass)?;
            let mut inertia: Mat3 = [[self.cas.zero(); 3]; 3];
            let im = b.inertia.matrix();
            for i in 0..3 {
                for j in 0..3 {
                    inertia[i][j] = self.expr(&mut cx, im[i][j])?;
                }
            }
            let position = self.vec3(&mut cx, &b.position)?;
            let rot = self.rotation(&mut cx, &b.rotation)?;
            let (rotation, position) = self.small(&b.small_angle, rot, position)?;
            sys.bodies.push(BodyDef {
                frame: self.place_frame(&b.frame.text),
                mass,
                inertia,
                position,
                rotation,
            });
        }
        if let Some(g) = &spec.gravity {
            let a = self.expr(&mut cx, &g.acceleration)?;
            let d = self.vec3(&mut cx, &g.direction)?;
            self.constant_direction(&d, &g.direction, phase)?;
            sys.gravity = Some((a, d));
        }
        for (i, s) in spec.springs.iter().enumerate() {
            // Two-point springs need the kinematics: below.
            let ast::Stretch::Deflection(deflection) = &s.stretch else {
                continue;
            };
            let k = self.expr(&mut cx, &s.stiffness)?;
            let d = self.expr(&mut cx, deflection)?;
            let p = self.expr(&mut cx, &s.preload)?;
            let switch = self.contact_switch(|c| c.spring == i);
            let cas = &mut self.cas;
            let x = cas.add(p, d);
            let x2 = cas.powi(x, 2);
            let e = cas.product(&[k, x2]);
            let e = cas.scale(0.5, e);
            sys.potentials.push(e);
            if let Some(s) = switch {
                sys.potentials.push(lifted(cas, s, e));
            }
        }
        for p in &spec.potentials {
            let e = self.expr(&mut cx, &p.expr)?;
            sys.potentials.push(e);
        }
        for (i, d) in spec.dampers.iter().enumerate() {
            let ast::Stretch::Deflection(deflection) = &d.stretch else {
                continue;
            };
            let switch = self.contact_switch(|c| c.damper == Some(i));
            let b = self.expr(&mut cx, &d.coefficient)?;
            let x = self.expr(&mut cx, deflection)?;
            let st = &self.state;
            let xd = self
                .cas
                .time_derivative(x, &st.coords, &st.rates, st.time)
                .ok_or_else(|| err(spec, d.name.loc, "a damper's deflection must be positional"))?;
            let cas = &mut self.cas;
            let x2 = cas.powi(xd, 2);
            let e = cas.product(&[b, x2]);
            let e = cas.scale(0.5, e);
            sys.dissipations.push(e);
            if let Some(s) = switch {
                sys.dissipations.push(lifted(cas, s, e));
            }
        }
        for d in &spec.dissipations {
            let e = self.expr(&mut cx, &d.expr)?;
            sys.dissipations.push(e);
        }
        for f in &spec.forces {
            match &f.kind {
                ast::ForceKind::Coordinate { coordinate, value } => {
                    let i = spec.coordinate_index(&coordinate.text).ok_or_else(|| {
                        err(
                            spec,
                            coordinate.loc,
                            format!("unknown coordinate `{coordinate}`"),
                        )
                    })?;
                    let v = self.expr(&mut cx, value)?;
                    sys.coordinate_forces.push((i, v));
                }
                ast::ForceKind::Point {
                    body,
                    point,
                    vector,
                    frame,
                } => {
                    let bi = spec
                        .bodies
                        .iter()
                        .position(|b| b.name.text == body.text)
                        .ok_or_else(|| err(spec, body.loc, format!("unknown body `{body}`")))?;
                    let point = self.vec3(&mut cx, point)?;
                    let vector = self.vec3(&mut cx, vector)?;
                    let vf = if frame.text == ast::GROUND {
                        VectorFrame::Ground
                    } else if let Some(k) = self.place_frame(&frame.text) {
                        VectorFrame::Frame(k)
                    } else if let Some(k) =
                        spec.bodies.iter().position(|b| b.name.text == frame.text)
                    {
                        VectorFrame::Body(k)
                    } else {
                        return Err(err(
                            spec,
                            frame.loc,
                            format!("unknown frame or body `{frame}`"),
                        ));
                    };
                    sys.point_forces.push(PointForce {
                        body: bi,
                        point,
                        vector,
                        frame: vf,
                    });
                }
            }
        }
        let mech = |e: mechanics::MechanicsError| err(spec, phase.name.loc, e.to_string());
        let kin = mechanics::kinematics(&mut self.cas, &self.state, &sys).map_err(mech)?;
        self.two_point_elements(&mut cx, &kin, &mut sys)?;
        self.beams(&mut cx, &kin, &mut sys)?;
        let mut eq = self.derive(&sys, &kin).map_err(mech)?;
        if !grouped.is_empty() {
            eq = groups::switch_frozen(&mut self.cas, &self.state, eq, moving);
        }
        check_mass_matrix(spec, &self.cas, &eq, &sys.frozen, phase)?;
        let mut beam_properties = Vec::new();
        for (k, beam) in spec.beams.iter().enumerate() {
            for key in physics::BEAM_PROPERTIES {
                let name = beam.property(key);
                if spec.symbol(&name).is_some() {
                    let id = self.ident(&mut cx, &name, beam.name.loc)?;
                    beam_properties.push((k, key, id));
                }
            }
        }
        let terms = PhaseTerms {
            phase: spec.phase_index(&phase.name.text).unwrap_or(0),
            beam_properties,
            bodies: sys.bodies.iter().map(|b| (b.mass, b.inertia)).collect(),
            gravity: sys.gravity,
            mass: eq.mass.clone(),
            frozen: sys.frozen.clone(),
        };
        cx.kin = Some(kin.clone());
        let mut outputs = Vec::with_capacity(spec.outputs.len());
        for o in &spec.outputs {
            outputs.push(self.expr(&mut cx, &o.expr)?);
        }
        let mut events = Vec::with_capacity(spec.events.len());
        for e in &spec.events {
            events.push(self.expr(&mut cx, &e.when)?);
        }
        let (name, description) = if grouped.is_empty() {
            (
                phase.name.text.clone(),
                phase.description.clone().unwrap_or_default(),
            )
        } else {
            (
                "switched".to_string(),
                "every combination of the groups' phases, through the switches".to_string(),
            )
        };
        let gravity_direction = sys
            .gravity
            .as_ref()
            .map(|(_, d)| *d)
            .filter(|d| d.iter().any(|&x| !self.cas.free_symbols(x).is_empty()));
        Ok((
            PhaseGen {
                name,
                description,
                frozen: sys.frozen.iter().copied().collect(),
                eq,
                outputs,
                events,
                gravity_direction,
            },
            kin,
            terms,
        ))
    }
}

impl Lowerer<'_> {
    /// Lagrange's equations of one phase: directly in the coordinates, or
    /// in the absolute angles of its chains where that has fewer operations
    /// (see [`Chains`]). The trial is made on a copy of the arena, so that a
    /// phase derived directly leaves the arena exactly as it was before
    /// chains were recognised (the same node ids, the same generated code).
    fn derive(
        &mut self,
        sys: &mechanics::System,
        kin: &Kinematics,
    ) -> Result<mechanics::Equations, mechanics::MechanicsError> {
        let st = &self.state;
        let map = match self.chains {
            Chains::Direct => None,
            _ => mechanics::ChainMap::of(&self.cas, st, sys, kin),
        };
        let direct = |cas: &mut Cas, formulation: Option<mechanics::Formulation>| {
            let f = formulation.unwrap_or_else(|| mechanics::Formulation::for_system(cas, st, sys));
            mechanics::derive_with(cas, st, sys, kin, f)
        };
        let Some(map) = map else {
            return direct(&mut self.cas, self.formulation);
        };
        let mut trial = self.cas.clone();
        let chained = mechanics::derive_chain(&mut trial, st, sys, &map, self.formulation);
        if self.chains == Chains::Absolute {
            self.cas = trial;
            return chained;
        }
        let eq = direct(&mut self.cas, self.formulation)?;
        // The direct derivation stands where the other fails.
        let Ok(chained) = chained else {
            return Ok(eq);
        };
        let ops_direct = mechanics::dag_ops(&self.cas, st, &mechanics::mass_rhs_roots(&eq));
        let ops_chain = mechanics::dag_ops(&trial, st, &mechanics::mass_rhs_roots(&chained));
        if ops_chain < ops_direct {
            self.cas = trial;
            Ok(chained)
        } else {
            Ok(eq)
        }
    }
}

fn unreachable_comparison(cas: &mut Cas) -> Id {
    // Comparisons are rejected before this point; NaN keeps the
    // function total without a panic.
    cas.num(f64::NAN)
}

/// Structural checks of the mass matrix: every coordinate that is not
/// frozen must carry inertia (a non-zero diagonal entry).
fn check_mass_matrix(
    spec: &Spec,
    cas: &Cas,
    eq: &mechanics::Equations,
    frozen: &BTreeSet<usize>,
    phase: &ast::Phase,
) -> Result<(), SpecError> {
    for (i, c) in spec.coordinates.iter().enumerate() {
        if frozen.contains(&i) {
            continue;
        }
        if cas.is_const(eq.mass[i][i], 0.0) {
            let in_phase = if phase.implicit {
                String::new()
            } else {
                format!(" in phase `{}`", phase.name.text)
            };
            return Err(err(
                spec,
                c.name.loc,
                format!(
                    "the mass matrix is singular{in_phase}: no kinetic energy depends on the rate of coordinate `{}` (give a body that moves with it a mass or inertia, or freeze it in this phase)",
                    c.name.text
                ),
            ));
        }
    }
    Ok(())
}

/// Lowers a validated spec: every phase's equations, outputs and events.
pub fn lower(spec: &Spec, source: &str) -> Result<Lowered, SpecError> {
    lower_with(spec, source, None)
}

/// Like [`lower`], with the formulation of the kinetic terms forced
/// (`None`: the cheaper exact one). Forcing
/// [`mechanics::Formulation::Jacobian`] where it does not hold gives wrong
/// equations; this exists to compare the two.
pub fn lower_with(
    spec: &Spec,
    source: &str,
    formulation: Option<mechanics::Formulation>,
) -> Result<Lowered, SpecError> {
    lower_with_chains(spec, source, formulation, Chains::Cheaper)
}

/// Like [`lower_with`], with the choice of how chains of frames are derived
/// forced (both choices give the same equations to rounding; this exists to
/// compare them).
pub fn lower_with_chains(
    spec: &Spec,
    source: &str,
    formulation: Option<mechanics::Formulation>,
    chains: Chains,
) -> Result<Lowered, SpecError> {
    let mut cas = Cas::new();
    let mut params = BTreeMap::new();
    let mut param_syms = Vec::new();
    for p in &spec.parameters {
        let s = cas.symbol(&p.name.text, SymKind::Param);
        params.insert(p.name.text.clone(), s);
        param_syms.push(s);
    }
    let coords: Vec<Sym> = spec
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| cas.symbol(&c.name.text, SymKind::Coord(i)))
        .collect();
    let rates: Vec<Sym> = spec
        .coordinates
        .iter()
        .enumerate()
        .map(|(i, c)| cas.symbol(&format!("{}_dot", c.name.text), SymKind::Rate(i)))
        .collect();
    let time = cas.symbol(ast::TIME, SymKind::Time);
    let mut lw = Lowerer {
        spec,
        cas,
        state: State {
            coords,
            rates,
            time,
        },
        params,
        formulation,
        chains,
        contacts: Vec::new(),
    };
    // The contacts' switches come after the phases' (their symbols first
    // used where the springs are lowered).
    lw.contacts = (spec.contacts.iter())
        .map(|c| lw.cas.symbol(&c.switch, SymKind::Param))
        .collect();
    let contact_params: Vec<launcher_core::ParamInfo> = (spec.contacts.iter())
        .enumerate()
        .map(|(k, c)| {
            let spring = &spec.springs[c.spring];
            launcher_core::ParamInfo {
                description: format!(
                    "contact switch of `{}`: 1 in contact, 0 lifted (set by its lift-off and \
                     touchdown)",
                    spring.name.text
                ),
                bounds: launcher_core::Bounds {
                    min: Some(0.0),
                    max: Some(1.0),
                    positive: false,
                    exponent: false,
                },
                line: spring.name.loc.line as u32,
                contact_of: Some(k),
                ..launcher_core::ParamInfo::new(&c.switch, 1.0)
            }
        })
        .collect();
    let mut phases = Vec::with_capacity(spec.phases.len());
    let mut kins = Vec::with_capacity(spec.phases.len());
    let mut physics = Vec::with_capacity(spec.phases.len());
    let mut switch_params: Vec<launcher_core::ParamInfo> = Vec::new();
    let mut group_of = vec![0; spec.phases.len()];
    let n_params = spec.parameters.len();
    if spec.is_grouped() {
        // One set of equations, written with the switches (see `groups`).
        let groups = spec.groups();
        let initial = spec.initial_phases();
        for (g, members) in groups.iter().enumerate() {
            for &p in members {
                group_of[p] = g;
            }
        }
        let mut grouped = Vec::with_capacity(spec.phases.len());
        for (i, ph) in spec.phases.iter().enumerate() {
            let name = spec.switch_name(i);
            let s = lw.cas.symbol(&name, SymKind::Param);
            lw.params.insert(name.clone(), s);
            param_syms.push(s);
            let group = match &ph.group {
                Some(g) => format!("group `{}`", g.text),
                None => "the phases without a group".to_string(),
            };
            switch_params.push(launcher_core::ParamInfo {
                description: format!(
                    "switch of phase `{}` ({group}): 1 while it is current, 0 otherwise (set by the events)",
                    ph.name.text
                ),
                bounds: launcher_core::Bounds {
                    min: Some(0.0),
                    max: Some(1.0),
                    positive: false,
                    exponent: false,
                },
                line: ph.name.loc.line as u32,
                switch_of: Some(i),
                ..launcher_core::ParamInfo::new(&name, if initial.contains(&i) { 1.0 } else { 0.0 })
            });
            let sw = lw.cas.sym(s);
            grouped.push((sw, ph));
        }
        let one = lw.cas.one();
        let moving: Vec<Option<Id>> = spec
            .coordinates
            .iter()
            .map(|c| {
                let mut factors = Vec::new();
                for members in &groups {
                    let mut terms = vec![one];
                    for &p in members {
                        if spec.phases[p].is_frozen(&c.name.text) {
                            terms.push(lw.cas.neg(grouped[p].0));
                        }
                    }
                    if terms.len() > 1 {
                        factors.push(lw.cas.sum(&terms));
                    }
                }
                (!factors.is_empty()).then(|| lw.cas.product(&factors))
            })
            .collect();
        let (p, k, t) = lw.phase(&spec.phases[0], &grouped, &moving)?;
        phases.push(p);
        kins.push(k);
        physics.push(t);
    } else {
        for ph in &spec.phases {
            let (p, k, t) = lw.phase(ph, &[], &[])?;
            phases.push(p);
            kins.push(k);
            physics.push(t);
        }
    }
    for (&sym, c) in lw.contacts.iter().zip(&spec.contacts) {
        lw.params.insert(c.switch.clone(), sym);
        param_syms.push(sym);
    }
    let mut info = model_info(spec, source, switch_params, &group_of, n_params);
    let first = info.params.len();
    info.params.extend(contact_params);
    info.contacts = (spec.contacts.iter())
        .enumerate()
        .map(|(k, c)| launcher_core::ContactInfo {
            name: spec.springs[c.spring].name.text.clone(),
            switch: first + k,
            liftoff: c.liftoff,
            touchdown: c.touchdown,
        })
        .collect();
    let model = GenModel { info, phases };
    let lowered = Lowered {
        cas: lw.cas,
        state: lw.state,
        params: param_syms,
        model,
        kinematics: kins,
        physics,
        start: spec.start_state(),
    };
    // Physics that is wrong fails the build, located where it is written.
    let defaults: Vec<f64> = spec.parameters.iter().map(|p| p.value).collect();
    let q = lowered.start.search_from();
    lowered.check_physics(
        spec,
        &At {
            params: &defaults,
            q: &q,
            t: 0.0,
            wording: "with the default parameters",
        },
    )?;
    Ok(lowered)
}

/// The runtime's description of the model of `spec`: every name, unit,
/// bound, range, start value, phase (with its group and switch), event and
/// output, in one value (`source` names the spec in messages).
fn model_info(
    spec: &Spec,
    source: &str,
    switch_params: Vec<launcher_core::ParamInfo>,
    group_of: &[usize],
    n_params: usize,
) -> launcher_core::ModelInfo {
    use launcher_core as rt;
    let text = |s: &Option<String>| s.clone().unwrap_or_default();
    let grouped = !switch_params.is_empty();
    rt::ModelInfo {
        name: spec.name.text.clone(),
        description: text(&spec.description),
        source: source.to_string(),
        params: spec
            .parameters
            .iter()
            .map(|p| rt::ParamInfo {
                name: p.name.text.clone(),
                default: p.value,
                unit: text(&p.unit),
                description: text(&p.description),
                bounds: p.bounds,
                line: p.name.loc.line as u32,
                switch_of: None,
                contact_of: None,
            })
            .chain(switch_params)
            .collect(),
        definitions: spec
            .definitions
            .iter()
            .map(|d| rt::DefinitionInfo {
                name: d.name.text.clone(),
                expr: crate::spec::excerpt(&d.expr.to_string()),
                line: d.name.loc.line as u32,
                uses: (d.expr.symbols().into_iter())
                    .filter(|s| spec.parameter(s).is_some())
                    .map(str::to_string)
                    .collect(),
            })
            .collect(),
        coordinates: spec
            .coordinates
            .iter()
            .map(|c| rt::CoordInfo {
                name: c.name.text.clone(),
                unit: text(&c.unit),
                description: text(&c.description),
                sign: text(&c.sign),
                range: (c.range.lo, c.range.hi),
                rate_range: (c.rate_range.lo, c.rate_range.hi),
                guess: c.initial,
                start: c.start,
                start_rate: c.rate_initial,
            })
            .collect(),
        outputs: spec
            .outputs
            .iter()
            .map(|o| rt::OutputInfo {
                name: o.name.text.clone(),
                unit: text(&o.unit),
                description: text(&o.description),
                sign: text(&o.sign),
            })
            .collect(),
        events: spec
            .events
            .iter()
            .map(|e| rt::EventInfo {
                name: e.name.text.clone(),
                description: text(&e.description),
                direction: match e.direction {
                    ast::Direction::Rising => rt::Direction::Rising,
                    ast::Direction::Falling => rt::Direction::Falling,
                    ast::Direction::Either => rt::Direction::Either,
                },
                from_phase: e.from.as_ref().and_then(|n| spec.phase_index(&n.text)),
                to_phase: e.to.as_ref().and_then(|n| spec.phase_index(&n.text)),
                terminal: e.terminal,
            })
            .collect(),
        phases: spec
            .phases
            .iter()
            .enumerate()
            .map(|(i, ph)| rt::PhaseInfo {
                name: ph.name.text.clone(),
                description: text(&ph.description),
                frozen: spec
                    .coordinates
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| ph.is_frozen(&c.name.text))
                    .map(|(k, _)| k)
                    .collect(),
                group: group_of.get(i).copied().unwrap_or(0),
                switch: grouped.then_some(n_params + i),
            })
            .collect(),
        plots: spec
            .plots
            .iter()
            .map(|p| rt::PlotInfo {
                series: p.series.iter().map(|n| n.text.clone()).collect(),
                title: text(&p.title),
                file: p.file.as_ref().map_or_else(String::new, |f| f.text.clone()),
                until: (p.until.as_ref())
                    .and_then(|u| spec.events.iter().position(|e| e.name.text == u.text)),
            })
            .collect(),
        param_groups: spec
            .groups
            .iter()
            .map(|g| rt::ParamGroupInfo {
                name: g.name.text.clone(),
                description: text(&g.description),
                members: (g.members.iter())
                    .filter_map(|m| spec.parameters.iter().position(|p| p.name.text == m.text))
                    .collect(),
                line: g.name.loc.line as u32,
            })
            .collect(),
        contacts: Vec::new(),
    }
}

/// Loads, lowers and emits one spec file; returns the generated source and
/// the operation counts.
pub fn generate(
    path: &std::path::Path,
    source_label: &str,
) -> Result<(String, crate::emit::Stats, Lowered), SpecError> {
    let spec = crate::spec::load(path)?;
    let lowered = lower(&spec, source_label)?;
    let (code, stats) = crate::emit::emit_model(&lowered.cas, &lowered.model);
    Ok((code, stats, lowered))
}
