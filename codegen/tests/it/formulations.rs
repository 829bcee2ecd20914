//! The two formulations of the kinetic terms give the same equations: the
//! double differentiation of T (the reference) and the velocity-Jacobian
//! form used for rigid bodies with exact rotations.

use codegen::cas::{Cas, Id, Sym, SymKind};
use codegen::lower::{lower_with, Lowered};
use codegen::mechanics::Formulation;

/// A small xorshift generator, so the samples are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn load(name: &str, f: Formulation) -> Lowered {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../model-spec")
        .join(format!("{name}.toml"));
    let spec = codegen::spec::load(&path).expect("spec loads");
    lower_with(&spec, name, Some(f)).expect("spec lowers")
}

/// Values of every symbol: parameters at their defaults, the state random.
/// Frozen coordinates have zero rates at run time, and the formulations
/// differ where they do not.
fn env_values(low: &Lowered, phase: usize, rng: &mut Rng) -> Vec<(Sym, f64)> {
    let frozen = &low.model.phases[phase].frozen;
    let mut v = Vec::new();
    for (k, &s) in low.params.iter().enumerate() {
        v.push((s, low.model.info.params[k].default));
    }
    for (i, c) in low.model.info.coordinates.iter().enumerate() {
        v.push((low.state.coords[i], rng.uniform(c.range.0, c.range.1)));
        let rate = rng.uniform(c.rate_range.0, c.rate_range.1);
        let rate = if frozen.contains(&i) { 0.0 } else { rate };
        v.push((low.state.rates[i], rate));
    }
    v.push((low.state.time, rng.uniform(0.0, 0.2)));
    v
}

fn eval(cas: &Cas, roots: &[Id], values: &[(Sym, f64)]) -> Vec<f64> {
    let env = |s: Sym| {
        values
            .iter()
            .find(|(x, _)| *x == s)
            .map(|(_, v)| *v)
            .unwrap_or_else(|| panic!("no value for {} ({:?})", cas.sym_name(s), cas.sym_kind(s)))
    };
    cas.eval_many(roots, &env)
}

fn roots(low: &Lowered, phase: usize) -> Vec<Id> {
    let eq = &low.model.phases[phase].eq;
    let mut r: Vec<Id> = eq.mass.iter().flatten().copied().collect();
    r.extend(eq.rhs.iter().copied());
    r
}

fn check(name: &str) {
    let a = load(name, Formulation::Lagrange);
    let b = load(name, Formulation::Jacobian);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for phase in 0..a.model.phases.len() {
        let (ra, rb) = (roots(&a, phase), roots(&b, phase));
        for _ in 0..200 {
            let va = env_values(&a, phase, &mut rng);
            // Same symbols by name in the second arena.
            let vb: Vec<(Sym, f64)> = va
                .iter()
                .map(|&(s, x)| {
                    let kind = a.cas.sym_kind(s);
                    (
                        b.cas
                            .lookup_symbol(a.cas.sym_name(s))
                            .expect("same symbols"),
                        x,
                        kind,
                    )
                })
                .map(|(s, x, kind)| {
                    assert_eq!(b.cas.sym_kind(s), kind);
                    (s, x)
                })
                .collect();
            let xa = eval(&a.cas, &ra, &va);
            let xb = eval(&b.cas, &rb, &vb);
            let scale = xa.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (k, (p, q)) in xa.iter().zip(&xb).enumerate() {
                assert!(
                    (p - q).abs() <= 1e-10 * scale,
                    "{name}, phase {phase}, entry {k}: Lagrange {p} vs Jacobian {q} (scale {scale})"
                );
            }
        }
    }
    let _ = SymKind::Time;
}

#[test]
fn launcher_formulations_agree() {
    check("launcher");
}

#[test]
fn textbook_formulations_agree() {
    for name in [
        "pendulum",
        "double_pendulum",
        "cart_pole",
        "spring_mass_damper",
    ] {
        check(name);
    }
}

#[test]
fn the_launcher_uses_the_jacobian_form() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../model-spec/launcher.toml");
    let spec = codegen::spec::load(&path).expect("spec loads");
    let low = codegen::lower::lower(&spec, "launcher").expect("lowers");
    assert!(low
        .model
        .phases
        .iter()
        .all(|p| p.eq.formulation == Formulation::Jacobian));
}
