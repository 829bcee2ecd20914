//! Properties of the CAS on random expression trees over three symbols:
//! sums, differences, products, quotients by positive expressions, integer
//! powers, fractional and negative powers of positive bases, `sin`, `cos`,
//! `exp`, `ln` of positive arguments, `atan`, `sqrt(e^2 + 1)`, `min`, `max`,
//! `atan2`, and sums `r + f sin(a)^2 + f cos(a)^2`.
//!
//! A tree is evaluated directly in `f64` by a reference evaluator written
//! here, and built into the CAS through its simplifying constructors.
//!
//! **Tolerances.** The simplifiers reassociate, fold constants and combine
//! powers, so the two evaluations differ by rounding errors. Those are
//! bounded to first order by `u * M`, where the magnitude `M` of a tree is
//! computed alongside its value: `M(c) = |c|`, `M(x) = |x|` and for an
//! operation `f` of children `a_k`, `M = |f| + sum_k |df/da_k| M(a_k)` (the
//! sizes the rounding errors of the children are relative to, carried through
//! the operation). Values must agree to `1e-9 M`: millions of ulp of slack,
//! while any wrong simplification (a lost term, a wrong exponent) is an
//! error of order `M` itself.

use std::collections::{BTreeMap, BTreeSet};

use codegen::cas::{Cas, Func, Id, Sym, SymKind};
use codegen::spec::{parse_expression, BinOp, Expr, ExprKind};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

const NAMES: [&str; 3] = ["x", "y", "z"];

/// A random expression tree.
#[derive(Debug, Clone)]
enum E {
    Num(f64),
    Var(usize),
    Add(Box<E>, Box<E>),
    Sub(Box<E>, Box<E>),
    Mul(Box<E>, Box<E>),
    /// `a / (1 + b^2)`.
    DivPos(Box<E>, Box<E>),
    Neg(Box<E>),
    /// `a ^ n`, `0 <= n <= 4`.
    PowInt(Box<E>, i32),
    /// `(1 + a^2) ^ p` for a fractional or negative `p`.
    PowPos(Box<E>, f64),
    Sin(Box<E>),
    Cos(Box<E>),
    Exp(Box<E>),
    /// `ln(1 + a^2)`.
    LnPos(Box<E>),
    Atan(Box<E>),
    /// `sqrt(a^2 + 1)`.
    SqrtSq1(Box<E>),
    Min(Box<E>, Box<E>),
    Max(Box<E>, Box<E>),
    /// `atan2(a, c)`.
    Atan2(Box<E>, Box<E>),
    /// `r + f sin(a)^2 + f cos(a)^2`, as one sum of three terms (for the
    /// Pythagorean simplification of sums): `Pyth(a, f, r)`.
    Pyth(Box<E>, Box<E>, Box<E>),
}

fn b(e: E) -> Box<E> {
    Box::new(e)
}

fn leaf() -> impl Strategy<Value = E> {
    prop_oneof![
        (-3.0..3.0f64).prop_map(E::Num),
        (-3i32..=3).prop_map(|k| E::Num(k as f64)),
        (0usize..3).prop_map(E::Var),
        (0usize..3).prop_map(E::Var),
    ]
}

/// Trees of depth at most 4; `smooth` leaves out `min` and `max`.
fn tree(smooth: bool) -> impl Strategy<Value = E> {
    leaf().prop_recursive(4, 32, 2, move |inner| {
        let i = || inner.clone();
        let ops = prop_oneof![
            (i(), i()).prop_map(|(x, y)| E::Add(b(x), b(y))),
            (i(), i()).prop_map(|(x, y)| E::Sub(b(x), b(y))),
            (i(), i()).prop_map(|(x, y)| E::Mul(b(x), b(y))),
            (i(), i()).prop_map(|(x, y)| E::DivPos(b(x), b(y))),
            i().prop_map(|x| E::Neg(b(x))),
            (i(), 0i32..=4).prop_map(|(x, n)| E::PowInt(b(x), n)),
            (
                i(),
                prop::sample::select(vec![-2.0, -1.0, -0.5, 0.5, 1.5, 2.5, 1.0 / 3.0, -1.0 / 3.0])
            )
                .prop_map(|(x, p)| E::PowPos(b(x), p)),
            i().prop_map(|x| E::Sin(b(x))),
            i().prop_map(|x| E::Cos(b(x))),
            i().prop_map(|x| E::Exp(b(x))),
            i().prop_map(|x| E::LnPos(b(x))),
            i().prop_map(|x| E::Atan(b(x))),
            i().prop_map(|x| E::SqrtSq1(b(x))),
            (i(), i(), i()).prop_map(|(a, f, r)| E::Pyth(b(a), b(f), b(r))),
        ];
        if smooth {
            ops.boxed()
        } else {
            prop_oneof![
                8 => ops,
                1 => (i(), i()).prop_map(|(x, y)| E::Min(b(x), b(y))),
                1 => (i(), i()).prop_map(|(x, y)| E::Max(b(x), b(y))),
                1 => (i(), i()).prop_map(|(x, y)| E::Atan2(b(x), b(y))),
            ]
            .boxed()
        }
    })
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [-1.5..1.5f64, -1.5..1.5f64, -1.5..1.5f64]
}

// ---------------------------------------------------------------- reference

/// A value, its magnitude (see the module documentation) and its derivative
/// in one direction (forward-mode dual number), with the derivative's
/// magnitude.
#[derive(Debug, Clone, Copy)]
struct R {
    v: f64,
    m: f64,
    d: f64,
    dm: f64,
}

impl R {
    fn c(v: f64) -> R {
        R {
            v,
            m: v.abs(),
            d: 0.0,
            dm: 0.0,
        }
    }
    /// `f(a)` with `f'(a) = f1` and `f''(a) = f2`.
    fn f(a: R, v: f64, f1: f64, f2: f64) -> R {
        R {
            v,
            m: v.abs() + f1.abs() * a.m,
            d: f1 * a.d,
            dm: (f1 * a.d).abs() + f1.abs() * a.dm + (f2 * a.d).abs() * a.m,
        }
    }
    fn add(a: R, b: R) -> R {
        let v = a.v + b.v;
        R {
            v,
            m: v.abs() + a.m + b.m,
            d: a.d + b.d,
            dm: (a.d + b.d).abs() + a.dm + b.dm,
        }
    }
    fn neg(a: R) -> R {
        R {
            v: -a.v,
            m: a.m,
            d: -a.d,
            dm: a.dm,
        }
    }
    fn mul(a: R, b: R) -> R {
        let v = a.v * b.v;
        let d = a.d * b.v + a.v * b.d;
        R {
            v,
            m: v.abs() + b.v.abs() * a.m + a.v.abs() * b.m,
            d,
            dm: d.abs()
                + (b.v * a.dm).abs()
                + (a.v * b.dm).abs()
                + (a.d * b.m).abs()
                + (b.d * a.m).abs(),
        }
    }
    fn powi(a: R, n: i32) -> R {
        if n == 0 {
            return R::c(1.0);
        }
        let nf = n as f64;
        R::f(
            a,
            a.v.powi(n),
            nf * a.v.powi(n - 1),
            nf * (nf - 1.0) * a.v.powi(n - 2),
        )
    }
    fn powf(a: R, p: f64) -> R {
        R::f(
            a,
            a.v.powf(p),
            p * a.v.powf(p - 1.0),
            p * (p - 1.0) * a.v.powf(p - 2.0),
        )
    }
    /// `1 + a^2`.
    fn one_plus_sq(a: R) -> R {
        R::add(R::c(1.0), R::powi(a, 2))
    }
}

/// Evaluates `e` at `x` with the derivative along `x[dir]` (`dir >= 3`: no
/// derivative); records the branches taken by `min` and `max` and the
/// smallest relative gap between their arguments.
fn eval(e: &E, x: &[f64; 3], dir: usize, br: &mut Vec<bool>, gap: &mut f64) -> R {
    let mut go = |e: &E| eval(e, x, dir, br, gap);
    match e {
        E::Num(c) => R::c(*c),
        E::Var(i) => R {
            v: x[*i],
            m: x[*i].abs(),
            d: if *i == dir { 1.0 } else { 0.0 },
            dm: 0.0,
        },
        E::Add(a, c) => {
            let (a, c) = (go(a), go(c));
            R::add(a, c)
        }
        E::Sub(a, c) => {
            let (a, c) = (go(a), go(c));
            R::add(a, R::neg(c))
        }
        E::Mul(a, c) => {
            let (a, c) = (go(a), go(c));
            R::mul(a, c)
        }
        E::DivPos(a, c) => {
            let (a, c) = (go(a), go(c));
            R::mul(a, R::powi(R::one_plus_sq(c), -1))
        }
        E::Neg(a) => R::neg(go(a)),
        E::PowInt(a, n) => R::powi(go(a), *n),
        E::PowPos(a, p) => R::powf(R::one_plus_sq(go(a)), *p),
        E::Sin(a) => {
            let a = go(a);
            R::f(a, a.v.sin(), a.v.cos(), -a.v.sin())
        }
        E::Cos(a) => {
            let a = go(a);
            R::f(a, a.v.cos(), -a.v.sin(), -a.v.cos())
        }
        E::Exp(a) => {
            let a = go(a);
            let v = a.v.exp();
            R::f(a, v, v, v)
        }
        E::LnPos(a) => {
            let s = R::one_plus_sq(go(a));
            R::f(s, s.v.ln(), 1.0 / s.v, -1.0 / (s.v * s.v))
        }
        E::Atan(a) => {
            let a = go(a);
            let q = 1.0 + a.v * a.v;
            R::f(a, a.v.atan(), 1.0 / q, -2.0 * a.v / (q * q))
        }
        E::SqrtSq1(a) => R::powf(R::one_plus_sq(go(a)), 0.5),
        E::Min(a, c) | E::Max(a, c) => {
            let (a, c) = (go(a), go(c));
            let first = if matches!(e, E::Min(..)) {
                a.v < c.v
            } else {
                a.v > c.v
            };
            br.push(first);
            let scale = a.m + c.m;
            if scale > 0.0 {
                *gap = gap.min((a.v - c.v).abs() / scale);
            }
            let r = if first { a } else { c };
            R {
                m: r.m.max(a.m).max(c.m),
                dm: r.dm.max(a.dm).max(c.dm),
                ..r
            }
        }
        E::Atan2(a, c) => {
            let (a, c) = (go(a), go(c));
            // The branch cut on the negative x axis: a jump of 2 pi.
            br.push(c.v < 0.0 && a.v >= 0.0);
            let q = a.v * a.v + c.v * c.v;
            let v = a.v.atan2(c.v);
            let d = if a.d == 0.0 && c.d == 0.0 {
                0.0
            } else {
                (c.v * a.d - a.v * c.d) / q
            };
            let m = v.abs() + (c.v.abs() * a.m + a.v.abs() * c.m) / q;
            let dm = d.abs()
                + (c.v.abs() * a.dm + a.v.abs() * c.dm) / q
                + 4.0 * (a.m + c.m) * (a.d.abs() + c.d.abs()) / q;
            // On the cut the value depends on the sign of a zero `a`, which
            // the CAS does not keep (`-0` is stored as `0`): a zero gap.
            if c.v < 0.0 {
                *gap = gap.min(a.v.abs() / (a.m + c.m));
            }
            R { v, m, d, dm }
        }
        E::Pyth(a, f, r) => {
            let (a, f, r) = (go(a), go(f), go(r));
            let s2 = R::powi(R::f(a, a.v.sin(), a.v.cos(), -a.v.sin()), 2);
            let c2 = R::powi(R::f(a, a.v.cos(), -a.v.sin(), -a.v.cos()), 2);
            R::add(r, R::add(R::mul(f, s2), R::mul(f, c2)))
        }
    }
}

/// Magnitude of `e` at `x`.
fn r_mag(e: &E, x: &[f64; 3]) -> f64 {
    value(e, x).m
}

fn value(e: &E, x: &[f64; 3]) -> R {
    let mut gap = f64::INFINITY;
    eval(e, x, usize::MAX, &mut Vec::new(), &mut gap)
}

/// Coefficients of `g(eps) = e(eps x, eps y, z)` up to `eps^2` (truncated
/// power series arithmetic, exact to rounding), with their magnitudes (the
/// same series computed with every coefficient and derivative made
/// positive). Smooth trees only.
fn taylor(e: &E, x: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    type S = ([f64; 3], [f64; 3]);
    fn add(a: S, b: S) -> S {
        let mut o = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            o.0[k] = a.0[k] + b.0[k];
            o.1[k] = a.1[k] + b.1[k];
        }
        o
    }
    fn mul(a: S, b: S) -> S {
        let mut o = ([0.0; 3], [0.0; 3]);
        for i in 0..3 {
            for j in 0..3 - i {
                o.0[i + j] += a.0[i] * b.0[j];
                o.1[i + j] += a.1[i] * b.1[j];
            }
        }
        o
    }
    /// `f(a)` from `f(a0)`, `f'(a0)`, `f''(a0)`.
    fn f(a: S, f0: f64, f1: f64, f2: f64) -> S {
        let c = [f0, f1 * a.0[1], f1 * a.0[2] + 0.5 * f2 * a.0[1] * a.0[1]];
        let (g0, g1, g2) = (f0.abs(), f1.abs(), f2.abs());
        let m = [g0, g1 * a.1[1], g1 * a.1[2] + 0.5 * g2 * a.1[1] * a.1[1]];
        (c, m)
    }
    fn cst(v: f64) -> S {
        ([v, 0.0, 0.0], [v.abs(), 0.0, 0.0])
    }
    fn one_plus_sq(a: S) -> S {
        add(cst(1.0), mul(a, a))
    }
    fn powf(a: S, p: f64) -> S {
        let a0 = a.0[0];
        f(
            a,
            a0.powf(p),
            p * a0.powf(p - 1.0),
            p * (p - 1.0) * a0.powf(p - 2.0),
        )
    }
    fn go(e: &E, x: &[f64; 3]) -> S {
        match e {
            E::Num(c) => cst(*c),
            E::Var(2) => cst(x[2]),
            E::Var(i) => ([0.0, x[*i], 0.0], [0.0, x[*i].abs(), 0.0]),
            E::Add(a, c) => add(go(a, x), go(c, x)),
            E::Sub(a, c) => add(go(a, x), mul(cst(-1.0), go(c, x))),
            E::Mul(a, c) => mul(go(a, x), go(c, x)),
            E::DivPos(a, c) => mul(go(a, x), powf(one_plus_sq(go(c, x)), -1.0)),
            E::Neg(a) => mul(cst(-1.0), go(a, x)),
            E::PowInt(a, n) => {
                let a = go(a, x);
                (0..*n).fold(cst(1.0), |acc, _| mul(acc, a))
            }
            E::PowPos(a, p) => powf(one_plus_sq(go(a, x)), *p),
            E::Sin(a) => {
                let a = go(a, x);
                let v = a.0[0];
                f(a, v.sin(), v.cos(), -v.sin())
            }
            E::Cos(a) => {
                let a = go(a, x);
                let v = a.0[0];
                f(a, v.cos(), -v.sin(), -v.cos())
            }
            E::Exp(a) => {
                let a = go(a, x);
                let v = a.0[0].exp();
                f(a, v, v, v)
            }
            E::LnPos(a) => {
                let s = one_plus_sq(go(a, x));
                let v = s.0[0];
                f(s, v.ln(), 1.0 / v, -1.0 / (v * v))
            }
            E::Atan(a) => {
                let a = go(a, x);
                let v = a.0[0];
                let q = 1.0 + v * v;
                f(a, v.atan(), 1.0 / q, -2.0 * v / (q * q))
            }
            E::SqrtSq1(a) => powf(one_plus_sq(go(a, x)), 0.5),
            E::Pyth(a, fa, r) => {
                let (a, fa, r) = (go(a, x), go(fa, x), go(r, x));
                let v = a.0[0];
                let sn = f(a, v.sin(), v.cos(), -v.sin());
                let cs = f(a, v.cos(), -v.sin(), -v.cos());
                add(r, add(mul(fa, mul(sn, sn)), mul(fa, mul(cs, cs))))
            }
            E::Min(..) | E::Max(..) | E::Atan2(..) => panic!("taylor() takes smooth trees"),
        }
    }
    go(e, x)
}

/// Simultaneous substitution of trees for variables.
fn substitute(e: &E, map: &BTreeMap<usize, E>) -> E {
    let s = |e: &E| b(substitute(e, map));
    match e {
        E::Num(c) => E::Num(*c),
        E::Var(i) => map.get(i).cloned().unwrap_or(E::Var(*i)),
        E::Add(a, c) => E::Add(s(a), s(c)),
        E::Sub(a, c) => E::Sub(s(a), s(c)),
        E::Mul(a, c) => E::Mul(s(a), s(c)),
        E::DivPos(a, c) => E::DivPos(s(a), s(c)),
        E::Neg(a) => E::Neg(s(a)),
        E::PowInt(a, n) => E::PowInt(s(a), *n),
        E::PowPos(a, p) => E::PowPos(s(a), *p),
        E::Sin(a) => E::Sin(s(a)),
        E::Cos(a) => E::Cos(s(a)),
        E::Exp(a) => E::Exp(s(a)),
        E::LnPos(a) => E::LnPos(s(a)),
        E::Atan(a) => E::Atan(s(a)),
        E::SqrtSq1(a) => E::SqrtSq1(s(a)),
        E::Min(a, c) => E::Min(s(a), s(c)),
        E::Max(a, c) => E::Max(s(a), s(c)),
        E::Atan2(a, c) => E::Atan2(s(a), s(c)),
        E::Pyth(a, c, r) => E::Pyth(s(a), s(c), s(r)),
    }
}

// ---------------------------------------------------------------- the CAS

struct Arena {
    cas: Cas,
    syms: [Sym; 3],
}

fn arena() -> Arena {
    let mut cas = Cas::new();
    let syms = NAMES.map(|n| cas.symbol(n, SymKind::Param));
    Arena { cas, syms }
}

/// Builds `e` through the simplifying constructors.
fn build(a: &mut Arena, e: &E) -> Id {
    let syms = a.syms;
    build_in(&mut a.cas, &syms, e)
}

fn build_in(c: &mut Cas, syms: &[Sym; 3], e: &E) -> Id {
    let go = |c: &mut Cas, e: &E| build_in(c, syms, e);
    let one_plus_sq = |c: &mut Cas, x: Id| {
        let one = c.one();
        let sq = c.powi(x, 2);
        c.add(one, sq)
    };
    match e {
        E::Num(v) => c.num(*v),
        E::Var(i) => c.sym(syms[*i]),
        E::Add(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.add(x, y)
        }
        E::Sub(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.sub(x, y)
        }
        E::Mul(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.mul(x, y)
        }
        E::DivPos(x, y) => {
            let x = go(c, x);
            let y = go(c, y);
            let d = one_plus_sq(c, y);
            c.div(x, d)
        }
        E::Neg(x) => {
            let x = go(c, x);
            c.neg(x)
        }
        E::PowInt(x, n) => {
            let x = go(c, x);
            c.powi(x, *n)
        }
        E::PowPos(x, p) => {
            let x = go(c, x);
            let base = one_plus_sq(c, x);
            let p = c.num(*p);
            c.pow(base, p)
        }
        E::Sin(x) => {
            let x = go(c, x);
            c.sin(x)
        }
        E::Cos(x) => {
            let x = go(c, x);
            c.cos(x)
        }
        E::Exp(x) => {
            let x = go(c, x);
            c.func(Func::Exp, x)
        }
        E::LnPos(x) => {
            let x = go(c, x);
            let arg = one_plus_sq(c, x);
            c.func(Func::Ln, arg)
        }
        E::Atan(x) => {
            let x = go(c, x);
            c.func(Func::Atan, x)
        }
        E::SqrtSq1(x) => {
            let x = go(c, x);
            let sq = c.powi(x, 2);
            let one = c.one();
            let s = c.add(sq, one);
            c.sqrt(s)
        }
        E::Min(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.min(x, y)
        }
        E::Max(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.max(x, y)
        }
        E::Atan2(x, y) => {
            let (x, y) = (go(c, x), go(c, y));
            c.atan2(x, y)
        }
        E::Pyth(a, f, r) => {
            let (a, f, r) = (go(c, a), go(c, f), go(c, r));
            let (sn, cs) = (c.sin(a), c.cos(a));
            let (s2, c2) = (c.powi(sn, 2), c.powi(cs, 2));
            let t1 = c.mul(f, s2);
            let t2 = c.mul(f, c2);
            c.sum(&[r, t1, t2])
        }
    }
}

fn cas_eval(a: &Arena, id: Id, x: &[f64; 3]) -> f64 {
    let syms = a.syms;
    a.cas.eval(id, &|s: Sym| {
        let k = syms.iter().position(|&t| t == s).expect("one of x, y, z");
        x[k]
    })
}

/// Whether `|got - want| <= tol * magnitude` (exact equality when the
/// magnitude is zero).
fn agree(got: f64, want: f64, tol: f64, magnitude: f64) -> bool {
    got == want || (got - want).abs() <= tol * magnitude
}

/// Values the tolerances are meaningful for: finite and not huge.
fn tame(r: &R) -> bool {
    r.v.is_finite()
        && r.m.is_finite()
        && r.m < 1e8
        && r.d.is_finite()
        && r.dm.is_finite()
        && r.dm < 1e10
}

/// The value of `e` at `x`, if it is tame and no `min`/`max` is at a tie
/// and no `atan2` on its branch cut (where rounding or the sign of a zero
/// decides the branch).
fn regular_value(e: &E, x: &[f64; 3]) -> Option<R> {
    let mut gap = f64::INFINITY;
    let r = eval(e, x, usize::MAX, &mut Vec::new(), &mut gap);
    (tame(&r) && gap > 1e-9).then_some(r)
}

/// [`regular_value`], rejecting the case otherwise.
fn regular(e: &E, x: &[f64; 3]) -> Result<R, TestCaseError> {
    regular_value(e, x).ok_or_else(|| TestCaseError::reject("irregular point"))
}

// ---------------------------------------------------- spec-language round trip

/// Evaluates a parsed expression (the spec language's AST) in `f64`.
fn eval_ast(e: &Expr, x: &[f64; 3]) -> f64 {
    match &e.kind {
        ExprKind::Num(v) => *v,
        ExprKind::Ident(n) => {
            let k = NAMES
                .iter()
                .position(|m| m == n)
                .unwrap_or_else(|| panic!("unknown name `{n}`"));
            x[k]
        }
        ExprKind::Neg(a) => -eval_ast(a, x),
        ExprKind::Binary(op, a, c) => {
            let (a, c) = (eval_ast(a, x), eval_ast(c, x));
            match op {
                BinOp::Add => a + c,
                BinOp::Sub => a - c,
                BinOp::Mul => a * c,
                BinOp::Div => a / c,
                BinOp::Pow => {
                    if c.fract() == 0.0 && c.abs() <= 64.0 {
                        a.powi(c as i32)
                    } else {
                        a.powf(c)
                    }
                }
                other => panic!("comparison {other:?} outside if()"),
            }
        }
        ExprKind::Call(name, args) => {
            let v: Vec<f64> = args.iter().map(|a| eval_ast(a, x)).collect();
            match (name.as_str(), v.as_slice()) {
                ("sin", [a]) => a.sin(),
                ("cos", [a]) => a.cos(),
                ("tan", [a]) => a.tan(),
                ("exp", [a]) => a.exp(),
                ("ln", [a]) => a.ln(),
                ("atan", [a]) => a.atan(),
                ("asin", [a]) => a.asin(),
                ("acos", [a]) => a.acos(),
                ("sqrt", [a]) => a.sqrt(),
                ("abs", [a]) => a.abs(),
                ("min", [a, c]) => a.min(*c),
                ("max", [a, c]) => a.max(*c),
                ("atan2", [a, c]) => a.atan2(*c),
                _ => panic!("unexpected call {name}({v:?})"),
            }
        }
        ExprKind::Field(..) => panic!("unexpected field access"),
    }
}

fn config() -> Config {
    Config {
        cases: 512,
        rng_seed: RngSeed::Fixed(0x05ee_dca5),
        failure_persistence: None,
        max_global_rejects: 100_000,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// (a) The simplifying constructors preserve the value.
    #[test]
    fn constructors_preserve_value(e in tree(false), x in point()) {
        let r = regular(&e, &x)?;
        let mut a = arena();
        let id = build(&mut a, &e);
        let got = cas_eval(&a, id, &x);
        prop_assert!(
            agree(got, r.v, 1e-9, r.m),
            "{} at {x:?}: CAS {got:e}, reference {:e} (magnitude {:e})",
            a.cas.to_infix(id), r.v, r.m
        );
    }

    /// (b) `diff` against forward-mode derivatives of the tree (exact to
    /// rounding, 1e-9 of the derivative's magnitude) and against central
    /// differences with one Richardson step (step 1e-3: truncation ~1e-12,
    /// rounding ~1e-13 of the magnitude; checked to 1e-6). Points where a
    /// `min`/`max` is within the stencil of its switch are skipped.
    #[test]
    fn diff_matches_derivatives(e in tree(false), x in point()) {
        let mut a = arena();
        let id = build(&mut a, &e);
        for k in 0..3 {
            let (mut br, mut gap) = (Vec::new(), f64::INFINITY);
            let r = eval(&e, &x, k, &mut br, &mut gap);
            prop_assume!(tame(&r) && gap > 1e-6);
            let d = a.cas.diff(id, a.syms[k]);
            let got = cas_eval(&a, d, &x);
            prop_assert!(
                agree(got, r.d, 1e-9, r.dm.max(r.m)),
                "d/d{} of {} at {x:?}: CAS {got:e}, dual {:e} (magnitude {:e}); derivative {}",
                NAMES[k], a.cas.to_infix(id), r.d, r.dm, a.cas.to_infix(d)
            );
            let h = 1e-3 * x[k].abs().max(1.0);
            let mut same_branches = true;
            let mut f = |t: f64| {
                let mut y = x;
                y[k] += t;
                let (mut b2, mut g2) = (Vec::new(), f64::INFINITY);
                let v = eval(&e, &y, usize::MAX, &mut b2, &mut g2).v;
                same_branches &= b2 == br;
                v
            };
            let richardson = |f: &mut dyn FnMut(f64) -> f64, h: f64| {
                let d1 = (f(h) - f(-h)) / (2.0 * h);
                let d2 = (f(h / 2.0) - f(-h / 2.0)) / h;
                (4.0 * d2 - d1) / 3.0
            };
            let fd = richardson(&mut f, h / 2.0);
            // The difference of two Richardson estimates bounds the error of
            // the better one (fast-growing compositions such as
            // `cos((1 + 9 y^2)^1.5)` have large fifth derivatives).
            let fd_error = (richardson(&mut f, h) - fd).abs();
            if same_branches {
                let scale = 1f64.max(fd.abs()).max(got.abs()).max(r.m);
                prop_assert!(
                    (got - fd).abs() <= 1e-6 * scale + 10.0 * fd_error,
                    "d/d{} of {} at {x:?}: CAS {got:e}, central differences {fd:e} (error ~{fd_error:e})",
                    NAMES[k], a.cas.to_infix(id)
                );
            }
        }
    }

    /// (c) Hash-consing: building the same tree again gives the same id and
    /// adds no node; so does differentiating it again.
    #[test]
    fn hash_consing(e in tree(false)) {
        let mut a = arena();
        let id = build(&mut a, &e);
        let len = a.cas.len();
        let again = build(&mut a, &e);
        prop_assert_eq!(id, again);
        prop_assert_eq!(a.cas.len(), len);
        let d = a.cas.diff(id, a.syms[0]);
        let len = a.cas.len();
        prop_assert_eq!(a.cas.diff(id, a.syms[0]), d);
        prop_assert_eq!(a.cas.len(), len);
        // A fresh arena builds the same expression.
        let mut b = arena();
        let id2 = build(&mut b, &e);
        prop_assert_eq!(a.cas.to_infix(id), b.cas.to_infix(id2));
    }

    /// (c) Constant folding: a tree without symbols builds to a constant,
    /// the tree's value.
    #[test]
    fn symbol_free_trees_fold(e in tree(false), c in point()) {
        let map: BTreeMap<usize, E> = (0..3).map(|i| (i, E::Num(c[i]))).collect();
        let e = substitute(&e, &map);
        let r = regular(&e, &c)?;
        let mut a = arena();
        let id = build(&mut a, &e);
        let got = a.cas.as_const(id);
        prop_assert!(got.is_some(), "not folded: {}", a.cas.to_infix(id));
        let got = got.unwrap_or(f64::NAN);
        prop_assert!(agree(got, r.v, 1e-9, r.m), "{got:e} vs {:e}", r.v);
    }

    /// Bug reproducer (see `cas_unit::pythagoras_folds_into_the_constant_term`):
    /// when the simplifiers eliminate every symbol (`x - x`, `sin(a)^2 +
    /// cos(a)^2`), the result must be a constant node, not a sum of
    /// constants such as `2 + 1`.
    #[test]
    fn symbol_free_results_are_constants(e in tree(false)) {
        let mut a = arena();
        let id = build(&mut a, &e);
        if a.cas.free_symbols(id).is_empty() {
            prop_assert!(a.cas.as_const(id).is_some(), "not a constant: {}", a.cas.to_infix(id));
        }
    }

    /// (d) `to_infix` parses back with the spec language's parser and
    /// evaluates to the same value, for the trees and for the derivatives of
    /// the smooth ones (whose printed forms have quotients, negative powers,
    /// logarithms).
    #[test]
    fn infix_round_trips(e in tree(false), x in point()) {
        let r = regular(&e, &x)?;
        let mut a = arena();
        let id = build(&mut a, &e);
        let mut ids = vec![id];
        let d = a.cas.diff(id, a.syms[1]);
        if !a.cas.to_infix(d).contains("Piecewise") {
            ids.push(d);
        }
        for id in ids {
            let text = a.cas.to_infix(id);
            let ast = parse_expression(&text)
                .map_err(|err| TestCaseError::fail(format!("`{text}` does not parse: {err}")))?;
            let got = eval_ast(&ast, &x);
            let want = cas_eval(&a, id, &x);
            prop_assume!(want.is_finite() && want.abs() < 1e8);
            let mag = cas_magnitude(&a, id, &x).max(r.m);
            prop_assert!(
                agree(got, want, 1e-9, mag),
                "`{text}` at {x:?}: parsed {got:e}, CAS {want:e} (magnitude {mag:e})"
            );
        }
    }

    /// (e) `small_angle` to order 1 and 2 in `x` and `y` (`z` is not small)
    /// is the Taylor polynomial. Along a ray `(eps x, eps y, z)` the
    /// expansion must be a polynomial of degree `order` in `eps` whose
    /// coefficients are those of the Taylor series of the tree (computed by
    /// truncated power series arithmetic on the tree), and
    /// `f(eps x, eps y, z) - expansion` must shrink like `eps^(order + 1)`:
    /// halving a small `eps` divides it (once its next order is eliminated,
    /// see below) by at least `1.3 * 2^order`, where an expansion wrong at its
    /// own order would divide it by `2^order`.
    #[test]
    fn small_angle_is_taylor(e in tree(true), x in point(), order in 1usize..=2) {
        let mut a = arena();
        let id = build(&mut a, &e);
        let small: BTreeSet<Sym> = [a.syms[0], a.syms[1]].into_iter().collect();
        let t = a.cas.small_angle(id, &small, order);
        let t = t.map_err(|err| TestCaseError::fail(format!("{}: {err}", a.cas.to_infix(id))))?;
        let ray = |eps: f64| [eps * x[0], eps * x[1], x[2]];
        let (g, gm) = taylor(&e, &x);
        prop_assume!(g.iter().chain(&gm).all(|c| c.is_finite() && c.abs() < 1e8));
        prop_assume!(tame(&value(&e, &ray(2.0))) && tame(&value(&e, &ray(-1.0))));
        let p = |eps: f64| cas_eval(&a, t, &ray(eps));
        let (pm1, p0, p1, p2) = (p(-1.0), p(0.0), p(1.0), p(2.0));
        let mag = [-1.0, 0.0, 1.0, 2.0]
            .iter()
            .map(|&eps| cas_magnitude(&a, t, &ray(eps)))
            .fold(0f64, f64::max);
        let text = || format!("expansion of order {order} of {}: {}", a.cas.to_infix(id), a.cas.to_infix(t));
        // Degree: the (order + 1)-th finite difference vanishes.
        let high = if order == 1 { p1 - 2.0 * p0 + pm1 } else { p2 - 3.0 * p1 + 3.0 * p0 - pm1 };
        prop_assert!(high.abs() <= 1e-9 * mag, "{} is not of degree {order} in eps ({high:e})", text());
        let coeffs = [p0, (p1 - pm1) / 2.0, (p1 + pm1 - 2.0 * p0) / 2.0];
        for k in 0..=order {
            prop_assert!(
                agree(coeffs[k], g[k], 1e-9, gm[k] + mag),
                "{}: coefficient of eps^{k} {:e}, Taylor {:e} at {x:?}", text(), coeffs[k], g[k]
            );
        }
        // With the error E(eps) = C eps^(n+1) + D eps^(n+2) + ..., the
        // combination F(eps) = 2^(n+2) E(eps/2) - E(eps) = C eps^(n+1) +
        // O(eps^(n+3)) has no eps^(n+2) term, so F(eps)/F(eps/2) is 2^(n+1)
        // up to O(eps^2) even when D is much larger than C (while a wrong
        // expansion, E ~ eps^n, gives 2^n). Taken at the smallest eps whose
        // F(eps/2) still stands well above rounding.
        let err = |eps: f64| value(&e, &ray(eps)).v - p(eps);
        let k = (1u32 << (order + 2)) as f64;
        let comb = |eps: f64| k * err(eps / 2.0) - err(eps);
        let noise = 1e-13 * k * value(&e, &x).m.max(r_mag(&e, &ray(0.0))).max(1.0);
        let mut last = None;
        let mut eps = 0.02;
        while eps > 1e-5 {
            let (f1, f2) = (comb(eps), comb(eps / 2.0));
            if f2.abs() <= noise {
                break;
            }
            last = Some((eps, f1, f2));
            eps /= 2.0;
        }
        if let Some((eps, f1, f2)) = last {
            let ratio = (f1 / f2).abs();
            prop_assert!(
                ratio >= 1.3 * (1u32 << order) as f64,
                "{}: at eps = {eps}, the error without its eps^(n+2) term is {f1:e}, {f2:e} at eps/2 (ratio {ratio})",
                text()
            );
        }
    }

    /// (f) `subs` of trees for two symbols at once equals evaluating the
    /// tree with the substituted values (the substitution is simultaneous:
    /// a replacement that contains a replaced symbol keeps it).
    #[test]
    fn subs_evaluates_like_substituted_values(
        e in tree(false),
        r0 in tree(false),
        r1 in tree(false),
        x in point(),
    ) {
        let map: BTreeMap<usize, E> = [(0, r0.clone()), (2, r1.clone())].into_iter().collect();
        let composed = substitute(&e, &map);
        let r = regular(&composed, &x)?;
        let mut a = arena();
        let id = build(&mut a, &e);
        let i0 = build(&mut a, &r0);
        let i1 = build(&mut a, &r1);
        let m: BTreeMap<Sym, Id> = [(a.syms[0], i0), (a.syms[2], i1)].into_iter().collect();
        let s = a.cas.subs(id, &m);
        let got = cas_eval(&a, s, &x);
        prop_assert!(
            agree(got, r.v, 1e-9, r.m),
            "{} with x -> {}, z -> {} at {x:?}: CAS {got:e}, reference {:e}",
            a.cas.to_infix(id), a.cas.to_infix(i0), a.cas.to_infix(i1), r.v
        );
    }
}

/// Magnitude of a CAS expression: its value with every sum replaced by the
/// sum of the magnitudes of its terms and every product by the product of
/// the magnitudes of its factors.
fn cas_magnitude(a: &Arena, id: Id, x: &[f64; 3]) -> f64 {
    use codegen::cas::Node;
    let order = a.cas.reachable(&[id]);
    let syms = a.syms;
    let env = |s: Sym| x[syms.iter().position(|&t| t == s).unwrap()];
    let vals = a.cas.eval_many(&order, &env);
    let mut mag = vec![0.0f64; id.index() + 1];
    for (k, &n) in order.iter().enumerate() {
        mag[n.index()] = match a.cas.node(n) {
            Node::Add(ts) => ts.iter().map(|t| mag[t.index()]).sum(),
            Node::Mul(fs) => fs.iter().map(|f| mag[f.index()]).product(),
            _ => vals[k].abs(),
        };
    }
    mag[id.index()]
}
