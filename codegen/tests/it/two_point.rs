//! Springs, dampers and drag between points of bodies, derived by the CAS,
//! against hand-written energies and forces at random states: points off the
//! centre of a turning body, a point of the ground, a frame's point.

use codegen::cas::{Cas, Sym};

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

/// A rod turning about y at the origin (`theta`), a spring from the ground
/// point `(a, 0, 0)` to the rod's point `(0, 0, b)` in rod axes (rest length
/// `L0`, preload `F0`), a dashpot between the same points, and linear drag
/// at the rod's point `(0, 0, b)`.
const ROD: &str = r#"
[parameters]
m = 1.0
J = 0.2
a = 0.7
b = 0.4
k = 30.0
L0 = 0.5
F0 = 1.5
c = 0.8
cd = 0.3
[coordinates]
theta = {}
[[frame]]
name = "arm"
rotation = [["y", "theta"]]
[[body]]
name = "rod"
frame = "arm"
mass = "m"
position = ["0", "0", "0.5"]
inertia = { xx = "J", yy = "J" }
[[spring]]
name = "s"
between = [{ at = "ground", point = ["a", 0, 0] }, { at = "rod", point = [0, 0, "b - 0.5"] }]
stiffness = "k"
rest_length = "L0"
preload = "F0"
[[damper]]
name = "d"
between = [{ at = "ground", point = ["a", 0, 0] }, { at = "arm", point = [0, 0, "b"] }]
coefficient = "c"
[[drag]]
name = "air"
body = "rod"
point = [0, 0, "b - 0.5"]
coefficient = "cd"
law = "linear"
"#;

fn sym(cas: &Cas, name: &str) -> Sym {
    cas.lookup_symbol(name).expect("symbol")
}

#[test]
fn two_point_elements_on_a_turning_body_match_the_hand_derivation() {
    let spec = codegen::spec::parse(ROD, "rod.toml").expect("valid");
    let low = codegen::lower::lower(&spec, "rod.toml").expect("lowers");
    let eq = &low.model.phases[0].eq;
    let cas = &low.cas;
    let (theta, rate) = (sym(cas, "theta"), sym(cas, "theta_dot"));
    let (a, b, k, l0, f0, c, cd) = (0.7, 0.4, 30.0, 0.5, 1.5, 0.8, 0.3);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..200 {
        let (th, w) = (rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
        let env = |s: Sym| {
            if s == theta {
                th
            } else if s == rate {
                w
            } else {
                let p = spec
                    .parameters
                    .iter()
                    .find(|p| cas.sym_name(s) == p.name.text);
                p.map_or(0.0, |p| p.value)
            }
        };
        // The rod's point: R_y(theta) (0, 0, b) = (b sin, 0, b cos).
        let (px, pz) = (b * th.sin(), b * th.cos());
        let (dx, dz) = (px - a, pz);
        let len = (dx * dx + dz * dz).sqrt();
        // dL/dtheta = (d . dp/dtheta) / L with dp/dtheta = (b cos, 0, -b sin).
        let dl = (dx * b * th.cos() - dz * b * th.sin()) / len;
        let v = 0.5 * k * (len - l0).powi(2) + f0 * (len - l0);
        let r = 0.5 * c * (dl * w).powi(2);
        // Linear drag: F = -cd v_p, Q = F . dp/dtheta = -cd b^2 w.
        let q = -cd * b * b * w;
        let got = cas.eval_many(&[eq.potential, eq.dissipation, eq.forces[0]], &env);
        for (what, g, e) in [("V", got[0], v), ("R", got[1], r), ("Q", got[2], q)] {
            assert!(
                (g - e).abs() <= 1e-12 * (1.0 + e.abs()),
                "{what} at theta = {th}, w = {w}: {g} vs {e}"
            );
        }
    }
}

#[test]
fn quadratic_drag_has_finite_derivatives_in_still_air() {
    let src = ROD.replace("law = \"linear\"", "law = \"quadratic\"");
    let spec = codegen::spec::parse(&src, "rod.toml").expect("valid");
    let low = codegen::lower::lower(&spec, "rod.toml").expect("lowers");
    let eq = &low.model.phases[0].eq;
    let cas = &low.cas;
    let (theta, rate) = (sym(cas, "theta"), sym(cas, "theta_dot"));
    let params = |s: Sym| {
        spec.parameters
            .iter()
            .find(|p| cas.sym_name(s) == p.name.text)
            .map_or(0.0, |p| p.value)
    };
    let at = |th: f64, w: f64| {
        move |s: Sym| {
            if s == theta {
                th
            } else if s == rate {
                w
            } else {
                params(s)
            }
        }
    };
    // dS/dq' at rest: the drag's part is 0 (F = -cd |v| v is flat there),
    // what is left is the dashpot's -c (dL/dtheta)^2.
    let (a, b, c) = (0.7, 0.4, 0.8);
    let th = 0.3;
    let (dx, dz) = (b * f64::sin(th) - a, b * f64::cos(th));
    let dl = (dx * b * th.cos() - dz * b * th.sin()) / (dx * dx + dz * dz).sqrt();
    let j = cas.eval(eq.rhs_jacobian_qd[0][0], &at(th, 0.0));
    assert!(j.is_finite());
    assert!((j + c * dl * dl).abs() < 1e-12, "{j}");
    // Moving: Q = -cd |v_p| v_p . dp/dtheta = -cd b^3 |w| w.
    let q = cas.eval(eq.forces[0], &at(th, -2.0));
    assert!((q - (-0.3 * b.powi(3) * 2.0 * -2.0)).abs() < 1e-12, "{q}");
}

#[test]
fn two_point_mistakes_are_located() {
    let e = |from: &str, to: &str| {
        codegen::spec::parse(&ROD.replace(from, to), "rod.toml")
            .expect_err("refused")
            .summary()
    };
    assert_eq!(
        e("between = [{ at = \"ground\", point = [\"a\", 0, 0] }, { at = \"arm\"", "between = [{ at = \"ground\", point = [\"a\", 0, 0] }, { at = \"arn\""),
        "rod.toml:31:60: unknown body or frame `arn` for the second point of damper `d` (did you mean `arm`?)"
    );
    assert_eq!(
        e("{ at = \"ground\", point = [\"a\", 0, 0] }, { at = \"arm\"", "{ at = \"rod\", point = [\"a\", 0, 0] }, { at = \"rod\""),
        "rod.toml:31:57: both points of damper `d` are on `rod`: their distance never changes, so damper `d` would do nothing"
    );
    assert_eq!(
        e("body = \"rod\"\npoint", "body = \"arm\"\npoint"),
        "rod.toml:35:9: `body` of drag `air` is `arm`, a frame: drag acts on a point of a body"
    );
    assert_eq!(
        e("law = \"linear\"", "law = \"cubic\""),
        "rod.toml:38:8: expected `quadratic` or `linear` for `law` of drag `air`, found `cubic`"
    );
}
