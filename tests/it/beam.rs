//! `[[beam]]`, the clamped-free Euler-Bernoulli beam of assumed modes, against
//! hand derivations: the textbook frequencies of a cantilever, its modal
//! masses and stiffnesses against integrals of the mode shapes written here
//! by hand (cosh, sinh and a root of the frequency equation found by
//! bisection, none of the code generator's numbers), the static tip
//! deflection under a tip load against `P L^3 / (3 EI)` as the modes are
//! added, and the kinetic and potential energies of a beam on a moving,
//! turning frame against quadratures of `1/2 m' v.v` and of gravity and
//! strain along it, `v` by differences of the position of each point.

use launcher::core::{equilibrium, linearize, natural_frequencies, EquilibriumOptions, Model};

const L: f64 = 2.0;
const MP: f64 = 3.5;
const EI: f64 = 1.2e4;
const EI_W: f64 = 2.5e4;
const GJ: f64 = 8.0e3;
const POLAR: f64 = 0.04;
const P: f64 = 100.0;

/// The n-th root of `cos x cosh x = -1` by bisection on
/// `[(n - 1/2) pi - 1, (n - 1/2) pi + 1]` (one root there).
fn root(n: usize) -> f64 {
    let f = |x: f64| x.cos() * x.cosh() + 1.0;
    let c = (n as f64 - 0.5) * std::f64::consts::PI;
    let (mut lo, mut hi) = (c - 1.0, c + 1.0_f64.min(c));
    if n == 1 {
        lo = 1.0;
        hi = 2.5;
    }
    assert!(f(lo) * f(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(lo) * f(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The textbook cantilever mode and its second derivative, in `xi = s/L`.
fn phi(n: usize, xi: f64) -> (f64, f64) {
    let b = root(n);
    let sigma = (b.sinh() - b.sin()) / (b.cosh() + b.cos());
    let x = b * xi;
    let p = x.cosh() - x.cos() - sigma * (x.sinh() - x.sin());
    let pp = b * b * (x.cosh() + x.cos() - sigma * (x.sinh() + x.sin()));
    (p, pp)
}

fn phi_slope(n: usize, xi: f64) -> f64 {
    let b = root(n);
    let sigma = (b.sinh() - b.sin()) / (b.cosh() + b.cos());
    let x = b * xi;
    b * (x.sinh() + x.sin() - sigma * (x.cosh() - x.cos()))
}

/// Gauss-Legendre nodes and weights of order `n` on [0, 1].
fn gauss(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 1..=n {
        let mut x = (std::f64::consts::PI * (i as f64 - 0.25) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push((0.5 * (1.0 + x), 0.5 * w));
    }
    out
}

/// `int_0^1 f` by 24-point Gauss-Legendre on 16 panels.
fn integrate(f: impl Fn(f64) -> f64) -> f64 {
    let g = gauss(24);
    let panels = 16;
    let h = 1.0 / panels as f64;
    let mut s = 0.0;
    for k in 0..panels {
        for &(x, w) in &g {
            s += w * h * f((k as f64 + x) * h);
        }
    }
    s
}

/// A cantilever on `frame`, with the given modes, a tip station, and the
/// spec's other text.
fn spec(nv: usize, nw: usize, nt: usize, frame: &str, extra: &str) -> String {
    format!(
        r#"
[parameters]
L = {{ value = {L}, positive = true, unit = "m" }}
mp = {{ value = {MP}, positive = true, unit = "kg/m" }}
EI = {{ value = {EI}, positive = true, unit = "N m^2" }}
EI_w = {{ value = {EI_W}, positive = true, unit = "N m^2" }}
GJ = {{ value = {GJ}, positive = true, unit = "N m^2" }}
Jp = {{ value = {POLAR}, positive = true, unit = "kg m" }}
P = {{ value = {P}, unit = "N" }}
g = {{ value = 9.81, unit = "m/s^2" }}
{extra}

[[beam]]
name = "b"
frame = "{frame}"
length = "L"
mass_per_length = "mp"
vertical = {{ modes = {nv}, EI = "EI" }}
lateral = {{ modes = {nw}, EI = "EI_w" }}
torsion = {{ modes = {nt}, GJ = "GJ", polar = "Jp" }}
stations = {{ tip = "L", mid = "L/2" }}

[outputs]
tip = {{ expr = "b_v_tip", unit = "m" }}
"#
    )
}

fn load(text: &str) -> Model {
    launcher::spec_model::from_source(text, "beam.toml").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn roots_of_the_frequency_equation_are_the_textbook_ones() {
    // The textbook values to ten digits, and the five of the usual tables.
    for (n, ten, five) in [(1, 1.875104069, 1.8751), (2, 4.694091133, 4.6941)] {
        let b = root(n);
        assert!((b - ten).abs() < 1e-9, "beta_{n} L = {b}");
        assert!((b - five).abs() < 6e-5);
        let m = codegen::spec::cantilever_mode(n);
        assert!((m.beta_l - b).abs() < 1e-12, "{} vs {b}", m.beta_l);
    }
    for n in 3..=codegen::spec::MAX_MODES {
        let m = codegen::spec::cantilever_mode(n);
        assert!((m.beta_l - root(n)).abs() < 1e-11, "mode {n}");
        assert!((m.beta_l.cos() * m.beta_l.cosh() + 1.0).abs() < 1e-9 * m.beta_l.cosh());
    }
}

#[test]
fn two_mode_cantilever_has_the_textbook_frequencies() {
    let mut model = load(&spec(2, 0, 0, "ground", ""));
    assert_eq!(model.info().coordinates.len(), 2);
    assert_eq!(model.info().coordinates[0].name, "b_v1");
    let f = natural_frequencies(&mut model, 0.0, &[0.0, 0.0]).expect("modes");
    for (n, &fh) in f.iter().enumerate() {
        let b = root(n + 1);
        let want = b * b * (EI / (MP * L.powi(4))).sqrt() / (2.0 * std::f64::consts::PI);
        let rel = (fh - want).abs() / want;
        assert!(rel < 1e-6, "mode {}: {fh} Hz vs {want} Hz ({rel:e})", n + 1);
        // With the five-digit table values the difference is below 5e-5.
        let five = [1.8751, 4.6941][n];
        let table = five * five * (EI / (MP * L.powi(4))).sqrt() / (2.0 * std::f64::consts::PI);
        assert!((fh - table).abs() / table < 5e-5);
    }
}

#[test]
fn modal_masses_and_stiffnesses_are_the_integrals_of_the_shapes() {
    for (nv, nw, nt) in [(3, 0, 0), (2, 2, 2)] {
        let mut model = load(&spec(nv, nw, nt, "ground", ""));
        let n = nv + nw + nt;
        let lin = linearize(&mut model, 0.0, &vec![0.0; n]);
        // Bending: M_mn = m' L int phi_m phi_n, K_mn = EI / L^3 int phi_m'' phi_n''.
        let bend = |ei: f64, offset: usize, count: usize| {
            for i in 0..count {
                for j in 0..count {
                    let m = MP * L * integrate(|x| phi(i + 1, x).0 * phi(j + 1, x).0);
                    let k = ei / L.powi(3) * integrate(|x| phi(i + 1, x).1 * phi(j + 1, x).1);
                    let (mi, ki) = (
                        lin.mass[(offset + i, offset + j)],
                        lin.stiffness[(offset + i, offset + j)],
                    );
                    assert!((mi - m).abs() < 1e-9 * MP * L, "M[{i}][{j}] = {mi} vs {m}");
                    let ks = ei / L.powi(3) * root(count).powi(4);
                    assert!((ki - k).abs() < 1e-9 * ks, "K[{i}][{j}] = {ki} vs {k}");
                }
            }
        };
        bend(EI, 0, nv);
        bend(EI_W, nv, nw);
        // Torsion: J' L int psi_j psi_k, GJ / L int psi_j' psi_k'.
        let o = nv + nw;
        for i in 0..nt {
            for j in 0..nt {
                let gi = (2 * i + 1) as f64 * std::f64::consts::FRAC_PI_2;
                let gj = (2 * j + 1) as f64 * std::f64::consts::FRAC_PI_2;
                let m = POLAR * L * integrate(|x| (gi * x).sin() * (gj * x).sin());
                let k = GJ / L * integrate(|x| gi * gj * (gi * x).cos() * (gj * x).cos());
                assert!((lin.mass[(o + i, o + j)] - m).abs() < 1e-12, "torsion M");
                assert!((lin.stiffness[(o + i, o + j)] - k).abs() < 1e-9 * GJ / L * 50.0);
            }
        }
        // No coupling between the planes of a beam clamped to the ground.
        for i in 0..n {
            for j in 0..n {
                let same = (i < nv) == (j < nv) && (i < o) == (j < o);
                if !same {
                    assert_eq!(lin.mass[(i, j)], 0.0);
                    assert_eq!(lin.stiffness[(i, j)], 0.0);
                }
            }
        }
    }
}

/// The static tip deflection under a tip load `P` (the potential `-P
/// v(L)`) with `n` vertical modes, over `P L^3 / (3 EI)`.
fn tip_ratio(n: usize) -> f64 {
    let extra = "\n[[potential]]\nname = \"tip_load\"\nexpr = \"-P*b_v_tip\"\n";
    let mut model = load(&spec(n, 0, 0, "ground", extra));
    let (guess, qd) = model.initial_state();
    let q = equilibrium(&mut model, 0.0, &guess, &EquilibriumOptions::default())
        .expect("the static deflection")
        .q;
    let mut out = vec![0.0; model.n_outputs()];
    model.outputs(0.0, &q, &qd, &mut out);
    out[0] / (P * L.powi(3) / (3.0 * EI))
}

#[test]
fn tip_deflection_under_a_tip_load_converges_to_p_l3_over_3_ei() {
    let mut last = 0.0;
    for n in 1..=4 {
        let r = tip_ratio(n);
        // The modal sum by hand: b_n = P phi_n(1) / K_n, tip = sum phi_n(1) b_n.
        let hand: f64 = (1..=n)
            .map(|k| phi(k, 1.0).0.powi(2) / root(k).powi(4))
            .sum::<f64>()
            * 3.0;
        assert!(
            (r - hand).abs() < 1e-9,
            "N = {n}: {r} vs the modal sum {hand}"
        );
        assert!(r > last && r < 1.0, "N = {n}: {r}");
        last = r;
    }
    // 0.9707, 0.9954, 0.9986, 0.9994 of P L^3 / (3 EI) at N = 1..4.
    assert!((tip_ratio(1) - 0.9707).abs() < 1e-4);
    assert!((1.0 - last) < 7e-4, "N = 4: {last}");
    for n in 1..=4 {
        println!(
            "N = {n}: tip deflection {:.6} of P L^3 / (3 EI)",
            tip_ratio(n)
        );
    }
}

/// The position in ground axes of the beam's point at `xi` on the frame of
/// `moving_spec`: origin `(x_o, 0, z_o)`, rotation `R_y(theta) R_x(phi)`;
/// coordinates `[x_o, z_o, theta, phi, v1, v2, w1, w2, tw1]`.
fn point(q: &[f64], xi: f64) -> [f64; 3] {
    let (x_o, z_o, th, ph) = (q[0], q[1], q[2], q[3]);
    let v = phi(1, xi).0 * q[4] + phi(2, xi).0 * q[5];
    let w = phi(1, xi).0 * q[6] + phi(2, xi).0 * q[7];
    let r = [xi * L, w, v];
    // R_x(phi) r, then R_y(theta).
    let r1 = [
        r[0],
        ph.cos() * r[1] - ph.sin() * r[2],
        ph.sin() * r[1] + ph.cos() * r[2],
    ];
    let r2 = [
        th.cos() * r1[0] + th.sin() * r1[2],
        r1[1],
        -th.sin() * r1[0] + th.cos() * r1[2],
    ];
    [x_o + r2[0], r2[1], z_o + r2[2]]
}

fn moving_spec() -> String {
    let extra = r#"
[coordinates]
x_o = { unit = "m" }
z_o = { unit = "m" }
theta = { unit = "rad" }
phi = { unit = "rad" }

[[frame]]
name = "carrier"
origin = ["x_o", "0", "z_o"]
rotation = [["y", "theta"], ["x", "phi"]]

[gravity]
acceleration = "g"
direction = ["0.6", "0", "0.8"]
"#;
    spec(2, 2, 1, "carrier", extra)
}

#[test]
fn energies_on_a_moving_frame_are_the_integrals_along_the_beam() {
    let mut model = load(&moving_spec());
    let names: Vec<&str> = model
        .info()
        .coordinates
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["x_o", "z_o", "theta", "phi", "b_v1", "b_v2", "b_w1", "b_w2", "b_tw1"]
    );
    let mut seed = 0x2545f4914f6cdd1d_u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..5 {
        let q: Vec<f64> = (0..9)
            .map(|k| rnd() * if k < 4 { 0.7 } else { 0.05 })
            .collect();
        let qd: Vec<f64> = (0..9).map(|_| rnd()).collect();
        // Velocity of each point by a fourth-order central difference along
        // q + h q'.
        let vel = |xi: f64| {
            let at = |h: f64| {
                let qh: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
                point(&qh, xi)
            };
            let h = 1e-3;
            let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
            [0, 1, 2].map(|k| (8.0 * (p1[k] - m1[k]) - (p2[k] - m2[k])) / (12.0 * h))
        };
        let t_bend = MP
            * L
            * integrate(|xi| {
                let v = vel(xi);
                0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            });
        // Twist rate of the section plus the frame's rate about the beam's
        // axis (phi' for R_y(theta) R_x(phi)).
        let g1 = std::f64::consts::FRAC_PI_2;
        let t_tors = POLAR * L * integrate(|xi| 0.5 * (qd[3] + (g1 * xi).sin() * qd[8]).powi(2));
        let t_model = model.kinetic_energy(0.0, &q, &qd);
        let t_hand = t_bend + t_tors;
        assert!(
            (t_model - t_hand).abs() < 1e-9 * t_hand,
            "T = {t_model} vs {t_hand}"
        );
        // Gravity along the direction (0.6, 0, 0.8) and the strain energy.
        let d = [0.6, 0.0, 0.8];
        let v_g = -9.81
            * MP
            * L
            * integrate(|xi| {
                let p = point(&q, xi);
                d[0] * p[0] + d[2] * p[2]
            });
        let strain = |ei: f64, a: f64, b: f64| {
            0.5 * ei / L.powi(3) * integrate(|xi| (phi(1, xi).1 * a + phi(2, xi).1 * b).powi(2))
        };
        let v_e = strain(EI, q[4], q[5])
            + strain(EI_W, q[6], q[7])
            + 0.5 * GJ / L * integrate(|xi| (g1 * (g1 * xi).cos() * q[8]).powi(2));
        let v_model = model.potential_energy(0.0, &q);
        let v_hand = v_g + v_e;
        assert!(
            (v_model - v_hand).abs() < 1e-9 * (v_g.abs() + v_e),
            "V = {v_model} vs {v_hand}"
        );
    }
}

#[test]
fn stations_give_the_deflection_and_slope_of_the_shapes() {
    let text = spec(2, 2, 1, "ground", "").replace(
        "tip = { expr = \"b_v_tip\", unit = \"m\" }",
        "tip = { expr = \"b_v_tip\", unit = \"m\" }\n\
             mid_v = { expr = \"b_v_mid\", unit = \"m\" }\n\
             mid_vs = { expr = \"b_v_slope_mid\", unit = \"\" }\n\
             mid_w = { expr = \"b_w_mid\", unit = \"m\" }\n\
             mid_ws = { expr = \"b_w_slope_mid\", unit = \"\" }\n\
             mid_tw = { expr = \"b_twist_mid\", unit = \"rad\" }",
    );
    let mut model = load(&text);
    let q = [0.013, -0.004, 0.021, 0.007, 0.03];
    let qd = [0.0; 5];
    let mut out = vec![0.0; model.n_outputs()];
    model.outputs(0.0, &q, &qd, &mut out);
    let tip = phi(1, 1.0).0 * q[0] + phi(2, 1.0).0 * q[1];
    let v = phi(1, 0.5).0 * q[0] + phi(2, 0.5).0 * q[1];
    let vs = (phi_slope(1, 0.5) * q[0] + phi_slope(2, 0.5) * q[1]) / L;
    let w = phi(1, 0.5).0 * q[2] + phi(2, 0.5).0 * q[3];
    let ws = (phi_slope(1, 0.5) * q[2] + phi_slope(2, 0.5) * q[3]) / L;
    let tw = (std::f64::consts::FRAC_PI_4).sin() * q[4];
    for (k, want) in [tip, v, vs, w, ws, tw].into_iter().enumerate() {
        assert!(
            (out[k] - want).abs() < 1e-13,
            "output {k}: {} vs {want}",
            out[k]
        );
    }
    // The tip of a normalised mode moves twice its coordinate.
    assert!((phi(1, 1.0).0 - 2.0).abs() < 1e-9 && (phi(2, 1.0).0 + 2.0).abs() < 1e-9);
}

#[test]
fn bad_beams_are_located() {
    let bad = |from: &str, to: &str, want: &str| {
        let text = spec(2, 0, 0, "ground", "").replacen(from, to, 1);
        let e = codegen::spec::parse(&text, "beam.toml")
            .and_then(|s| codegen::lower::lower(&s, "beam.toml").map(|_| ()))
            .expect_err(want)
            .to_string();
        assert!(e.contains(want), "{e}");
    };
    bad(
        "modes = 2",
        "modes = 2.5",
        "expected a whole number of modes from 0 to 12",
    );
    bad(
        "modes = 2",
        "modes = 13",
        "expected a whole number of modes from 0 to 12",
    );
    bad(
        "frame = \"ground\"",
        "frame = \"nowhere\"",
        "unknown frame `nowhere` for beam `b`",
    );
    // The properties at the default parameters: stiffnesses and the length
    // positive, the masses not negative, located at the property.
    bad(
        "EI = \"EI\" }",
        "EI = \"EI - 2*EI\" }",
        "the bending stiffness in the vertical plane (`EI`) of beam `b` is -",
    );
    bad("EI = \"EI\" }", "EI = \"EI - 2*EI\" }", "beam.toml:18:");
    bad(
        "mass_per_length = \"mp\"",
        "mass_per_length = \"-mp\"",
        "the mass per length of beam `b` is -",
    );
    bad(
        "length = \"L\"",
        "length = \"L - 2*L\"",
        "the length of beam `b` is -",
    );
    // A plane without modes needs no stiffness.
    let text = spec(2, 0, 0, "ground", "").replacen("GJ = \"GJ\"", "GJ = \"GJ*0\"", 1);
    load(&text);
    bad(
        "mass_per_length = \"mp\"",
        "mass_per_length = \"EI\"",
        "definition `b_mass_per_length` must be",
    );
    bad(
        "length = \"L\"",
        "length = \"L*(1 + b_v1/L)\"",
        "depends on the state or on the time",
    );
    bad("mid = \"L/2\"", "mid = \"mp\"", "dimension");
    bad(
        "vertical = { modes = 2, EI = \"EI\" }",
        "vertical = { modes = 2 }",
        "is missing `EI`",
    );
}

fn shipped(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec")
        .join(name);
    std::fs::read_to_string(path).expect("a shipped spec")
}

/// The equilibrium of `model` from its start guesses, and its outputs there.
fn rest(model: &mut Model) -> (Vec<f64>, Vec<f64>) {
    let (guess, qd) = model.initial_state();
    let q = equilibrium(model, 0.0, &guess, &EquilibriumOptions::default())
        .expect("equilibrium")
        .q;
    let mut out = vec![0.0; model.n_outputs()];
    model.outputs(0.0, &q, &qd, &mut out);
    (q, out)
}

fn output(model: &Model, values: &[f64], name: &str) -> f64 {
    let k = (model.info().outputs.iter())
        .position(|o| o.name == name)
        .expect("the output");
    values[k]
}

#[test]
fn launcher_flex_reduced_to_one_vertical_mode_has_the_sag_of_u() {
    // The calibration of launcher_flex.toml's EI (scripts/flex_convergence.py
    // --calibrate): its single-mode, vertical-only reduction sags at rest as
    // launcher.toml's u, to the five digits EI is written with.
    let text = shipped("launcher_flex.toml")
        .replace("vertical = { modes = 2", "vertical = { modes = 1")
        .replace("lateral = { modes = 2", "lateral = { modes = 0")
        .replace("torsion = { modes = 1", "torsion = { modes = 0");
    let mut flex = load(&text);
    assert_eq!(flex.dim(), 7, "z_C, phi, theta, xi, psi_t, eta, ramp_v1");
    let mut paper = launcher::models::launcher::model();
    let (_, of) = rest(&mut flex);
    let (_, op) = rest(&mut paper);
    let (sf, sp) = (
        output(&flex, &of, "tip_deflection"),
        output(&paper, &op, "tip_deflection"),
    );
    assert!((sf - sp).abs() < 2e-5 * sp, "sag {sf} vs u's {sp}");
}

#[test]
fn launcher_flex_with_a_rigid_ramp_moves_as_the_launcher_with_a_rigid_ramp() {
    // The beam's mass is the rigid ramp's spread along it (the same mass,
    // centre and inertia tensor): made stiff, the chassis's modes on its
    // supports are those of launcher.toml made stiff, which checks the
    // beam's kinetic energy on a frame that moves with the chassis.
    let mut flex = load(&shipped("launcher_flex.toml"));
    for p in ["EI", "EI_w", "GJ", "k_psi"] {
        flex.set_param(p, 1e13).unwrap();
    }
    let mut paper = launcher::models::launcher::model();
    paper.set_param("EI", 1e13).unwrap();
    let (qf, _) = rest(&mut flex);
    let (qp, _) = rest(&mut paper);
    let ff = natural_frequencies(&mut flex, 0.0, &qf).expect("modes");
    let fp = natural_frequencies(&mut paper, 0.0, &qp).expect("modes");
    for k in 0..3 {
        let rel = (ff[k] - fp[k]).abs() / fp[k];
        assert!(
            rel < 1e-6,
            "mode {k}: {} Hz vs {} Hz ({rel:e})",
            ff[k],
            fp[k]
        );
    }
    assert!(ff[3] > 100.0 && fp[3] > 100.0);
}

#[test]
fn the_burst_on_the_flexible_ramp_passes_verify() {
    // examples/launcher_burst_flex.toml (the README's table of what lateral
    // bending, torsion and the turret's yaw add to the burst): its equations,
    // in every combination of the four tubes' phases, against the CAS
    // interpreter, finite differences and the energy balance.
    let dir = crate::common::scratch("burst-flex");
    let spec =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/launcher_burst_flex.toml");
    let o = crate::common::launcher_in(
        dir.path(),
        &[
            "verify",
            "--spec",
            &spec.display().to_string(),
            "--samples",
            "20",
        ],
    );
    let out = crate::common::stdout_ok(&o);
    assert!(out.contains("all checks passed"), "{out}");
    assert!(out.contains("PASS energy_balance"), "{out}");
}
