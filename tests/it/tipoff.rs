//! Tip-off: a rocket on two shoes pivots about the rear one once the front
//! one has left the rail. `tests/specs/tipoff_rail.toml` (a fixed rail, a
//! constant thrust) against its hand derivation: its equations in each
//! phase at random states, the front shoe's exit in closed form, and the
//! pivot integrated here, independently, from the hand-derived equations;
//! then `model-spec/launcher_flex.toml` made stiff against the same
//! equations, and its summary's tip-off.

use launcher::core::{simulate, Integrator, Model, SimOptions};

use crate::common::Rng;

fn rail() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/specs/tipoff_rail.toml");
    launcher::spec_model::load(path.as_ref()).expect("the spec loads")
}

fn phase(model: &Model, name: &str) -> usize {
    (model.info().phases.iter())
        .position(|p| p.name == name)
        .expect("the phase")
}

/// The rocket of the hand derivation: mass, inertia about its centre, rear
/// shoe's distance behind it, gravity and the rail's elevation.
#[derive(Debug, Clone, Copy)]
struct Rocket {
    m: f64,
    j: f64,
    d: f64,
    g: f64,
    alpha: f64,
}

impl Rocket {
    /// The pivot's mass matrix and right-hand side in `(xi, eta)` with the
    /// force `f` along the rail (the spec's header):
    /// `m xi'' - m d (sin(eta) eta'' + cos(eta) eta'^2) = f - m g sin(alpha)`,
    /// `(J + m d^2) eta'' - m d sin(eta) xi'' = m g d cos(alpha - eta)`.
    fn pivot(&self, eta: f64, etad: f64, f: f64) -> ([[f64; 2]; 2], [f64; 2]) {
        let Rocket { m, j, d, g, alpha } = *self;
        let a = [[m, -m * d * eta.sin()], [-m * d * eta.sin(), j + m * d * d]];
        let s = [
            f - m * g * alpha.sin() + m * d * eta.cos() * etad * etad,
            m * g * d * (alpha - eta).cos(),
        ];
        (a, s)
    }

    /// `d/dt (xi, eta, xi', eta')` in the pivot, with the force `f(t, xi')`.
    fn rates(&self, t: f64, y: [f64; 4], f: &dyn Fn(f64, f64) -> f64) -> [f64; 4] {
        let (a, s) = self.pivot(y[1], y[3], f(t, y[2]));
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let xdd = (s[0] * a[1][1] - a[0][1] * s[1]) / det;
        let edd = (a[0][0] * s[1] - a[1][0] * s[0]) / det;
        [y[2], y[3], xdd, edd]
    }

    fn rk4(&self, t: f64, y: [f64; 4], h: f64, f: &dyn Fn(f64, f64) -> f64) -> [f64; 4] {
        let add = |y: [f64; 4], k: [f64; 4], c: f64| std::array::from_fn(|i| y[i] + c * k[i]);
        let k1 = self.rates(t, y, f);
        let k2 = self.rates(t + h / 2.0, add(y, k1, h / 2.0), f);
        let k3 = self.rates(t + h / 2.0, add(y, k2, h / 2.0), f);
        let k4 = self.rates(t + h, add(y, k3, h), f);
        std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// From `(t, y)` at the front shoe's exit until the travel `xi_exit`
    /// (the rear shoe's exit): RK4 at a step of 1e-6 s (its error, of order
    /// h^4 times the fifth derivatives, far below the comparisons' 1e-8),
    /// the last step cut by bisection to end on `xi_exit`.
    fn until_exit(
        &self,
        mut t: f64,
        mut y: [f64; 4],
        xi_exit: f64,
        f: &dyn Fn(f64, f64) -> f64,
    ) -> (f64, [f64; 4]) {
        let h = 1e-6;
        loop {
            let next = self.rk4(t, y, h, f);
            if next[0] >= xi_exit {
                let (mut lo, mut hi) = (0.0, h);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if self.rk4(t, y, mid, f)[0] < xi_exit {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return (t + hi, self.rk4(t, y, hi, f));
            }
            t += h;
            y = next;
        }
    }
}

fn dopri(t_end: f64) -> SimOptions {
    SimOptions::new(
        Integrator::Dopri5 {
            rtol: 1e-12,
            atol: 1e-14,
            h_init: None,
            h_max: f64::INFINITY,
        },
        t_end,
    )
}

#[test]
fn the_rail_and_pivot_equations_are_the_hand_derivation() {
    let mut rng = Rng::new(19);
    let mut model = rail();
    let (rail_phase, pivot_phase) = (phase(&model, "rail"), phase(&model, "pivot"));
    let mut a = [0.0; 4];
    let mut s = [0.0; 2];
    for _ in 0..300 {
        let mut p = |name: &str, lo: f64, hi: f64| {
            let v = rng.uniform(lo, hi);
            model.set_param(name, v).unwrap();
            v
        };
        let r = Rocket {
            m: p("m_r", 20.0, 100.0),
            j: p("J_ry", 5.0, 60.0),
            d: p("d_r", 0.1, 1.0),
            g: p("g", 1.0, 20.0),
            alpha: p("alpha", 0.0, 1.2),
        };
        let f = p("F", 0.0, 3e4);
        p("e_R", -0.5, 0.5);
        p("x_R0", 0.5, 1.5);
        let q = [rng.uniform(0.0, 2.0), rng.uniform(-0.3, 0.3)];
        let qd = [rng.uniform(0.0, 40.0), rng.uniform(-3.0, 3.0)];
        let t = rng.uniform(0.0, 1.0);
        let scale = r.m * (r.g + qd[1] * qd[1] * r.d) + f + r.j;
        let close = |what: &str, got: &[f64], want: &[f64]| {
            for (k, (x, y)) in got.iter().zip(want).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-13 * scale,
                    "{what}[{k}]: {x} vs {y} at q = {q:?}, qd = {qd:?}, {r:?}"
                );
            }
        };

        model.set_phase(pivot_phase);
        model.mass_matrix(t, &q, &mut a);
        model.rhs(t, &q, &qd, &mut s);
        let (ha, hs) = r.pivot(q[1], qd[1], f);
        close("pivot A", &a, ha.as_flattened());
        close("pivot S", &s, &hs);

        // Both shoes on the rail: `eta` frozen (an identity row), and the
        // rocket slides as a point mass, whatever `eta` holds.
        model.set_phase(rail_phase);
        model.mass_matrix(t, &q, &mut a);
        model.rhs(t, &q, &[qd[0], 0.0], &mut s);
        close("rail A", &a, &[r.m, 0.0, 0.0, 1.0]);
        close("rail S", &s, &[f - r.m * r.g * r.alpha.sin(), 0.0]);
    }
}

#[test]
fn the_tipoff_of_a_fixed_rail_is_its_hand_integration() {
    let mut model = rail();
    let p = |name: &str| model.param(name).unwrap();
    let r = Rocket {
        m: p("m_r"),
        j: p("J_ry"),
        d: p("d_r"),
        g: p("g"),
        alpha: p("alpha"),
    };
    let (f, l, x0, d_f) = (p("F"), p("l"), p("x_R0"), p("d_f"));
    let record = simulate(&mut model, 0.0, &[0.0, 0.0], &[0.0, 0.0], &dopri(0.3)).expect("runs");
    let names: Vec<&str> = record.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["front_exit", "exit"]);
    let (front, exit) = (&record.events[0], &record.events[1]);

    // On the rail: uniform acceleration, the front shoe out after the
    // travel l - d_f - x_R0.
    let acc = f / r.m - r.g * r.alpha.sin();
    let travel = l - d_f - x0;
    let t1 = (2.0 * travel / acc).sqrt();
    assert!(
        (front.t - t1).abs() < 1e-10,
        "front exit {} vs {t1}",
        front.t
    );
    assert!((front.qd[0] - acc * t1).abs() < 1e-9 * acc * t1);
    assert_eq!((front.q[1], front.qd[1]), (0.0, 0.0));

    // The pivot, from the closed-form state at the front shoe's exit to
    // the rear shoe's, integrated here from the hand derivation.
    let force = |_t: f64, _v: f64| f;
    let xi_exit = l + r.d - x0;
    let (t2, y) = r.until_exit(t1, [travel, 0.0, acc * t1, 0.0], xi_exit, &force);
    assert!((exit.t - t2).abs() < 1e-10, "exit {} vs {t2}", exit.t);
    for (k, (got, want)) in [exit.q[1], exit.qd[0], exit.qd[1]]
        .iter()
        .zip([y[1], y[2], y[3]])
        .enumerate()
    {
        assert!(
            (got - want).abs() < 1e-8 * want.abs(),
            "{k}: {got} vs {want}"
        );
    }
    // The first-order tip-off, the usual estimate: the weight's moment
    // about the shoe, m g d cos(alpha), over J + m d^2, for the pivot's
    // duration. The rest is the pivot's acceleration along the rail acting
    // on the tilted rocket, `m d sin(eta) xi''`: the angle (up to 1e-3)
    // times the acceleration over g cos(alpha) (about 50), a few per cent.
    let estimate = r.m * r.g * r.d * r.alpha.cos() / (r.j + r.m * r.d * r.d) * (t2 - t1);
    assert!(
        (exit.qd[1] - estimate).abs() < 3e-2 * estimate,
        "{} vs the estimate {estimate}",
        exit.qd[1]
    );
    // The work of the thrust is the energy gained.
    let energy = |q: &[f64], qd: &[f64]| {
        let (xi, eta, v, w) = (q[0], q[1], qd[0], qd[1]);
        let (gx, gz) = (x0 + xi - r.d + r.d * eta.cos(), r.d * eta.sin());
        let kinetic = 0.5 * r.m * (v * v - 2.0 * r.d * eta.sin() * v * w + r.d * r.d * w * w)
            + 0.5 * r.j * w * w;
        let potential = r.m * r.g * (r.alpha.sin() * gx - r.alpha.cos() * gz);
        kinetic + potential - f * xi
    };
    let (e0, e1) = (energy(&[0.0, 0.0], &[0.0, 0.0]), energy(&exit.q, &exit.qd));
    assert!((e1 - e0).abs() < 1e-9 * f * xi_exit, "{e0} vs {e1}");
}

#[test]
fn the_stiff_launcher_flex_tips_off_as_the_fixed_rail() {
    use launcher::scenario::{self, results, Scenario};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/model-spec/launcher_flex.toml");
    let mut m = launcher::spec_model::load(path.as_ref()).expect("the spec loads");
    // Everything that gives made 1e4 to 1e7 times stiffer: the rocket
    // leaves a rail that hardly moves.
    let stiff = ["c_11", "c_12", "c_21", "c_22", "c_cil", "k_psi"]
        .map(|n| (n.to_string(), 1e11))
        .into_iter()
        .chain(["EI", "EI_w", "GJ"].map(|n| (n.to_string(), 1e13)));
    let sc = Scenario {
        settings: stiff.collect(),
        ..Scenario::default()
    };
    let run = scenario::run(&mut m, &sc, &mut ()).unwrap();
    let exit = results::exit(&run).expect("an exit");
    let tip = exit.tipoff.as_ref().expect("a tip-off");
    assert_eq!(
        (tip.event.as_str(), tip.phase.as_str()),
        ("front_exit", "pivot")
    );
    let front = run.summary.find_event("front_exit").unwrap();
    let last = run.summary.find_event("exit").unwrap();
    let p = |name: &str| m.param(name).unwrap();
    let info = run.info.clone();
    let out = |e: &launcher::core::EventSnapshot, name: &str| {
        e.outputs_before[info.output_index(name).unwrap()]
    };
    let coordinate = |name: &str| info.coordinate_index(name).unwrap();
    let (xi, eta) = (coordinate("xi"), coordinate("eta"));
    // The rail's elevation is the rocket's pitch as the front shoe leaves.
    let r = Rocket {
        m: p("m_r"),
        j: p("J_ry"),
        d: p("d_r"),
        g: p("g"),
        alpha: out(front, "rocket_pitch"),
    };
    assert!((r.alpha - p("alpha")).abs() < 1e-5, "{}", r.alpha);
    // The force along the ramp: the thrust (at its full value by now),
    // friction and the air's resistance, as the spec's `thrust_paper`.
    let (f_max, f_mu) = (p("F_max"), p("mu") * p("m_r") * p("g") * p("alpha").cos());
    let drag = p("rho_air") * p("CdA") / 2.0;
    assert!(front.event.t > f_max / p("k_thrust"));
    let force = |_t: f64, v: f64| f_max - f_mu - drag * v * v;
    let start = [front.event.q[xi], 0.0, front.event.qd[xi], 0.0];
    let xi_exit = p("l") + p("d_r") - p("x_R0");
    let (t2, y) = r.until_exit(front.event.t, start, xi_exit, &force);
    assert!((last.event.t - t2).abs() < 1e-7, "{} vs {t2}", last.event.t);
    assert!(
        (last.event.q[eta] - y[1]).abs() < 1e-4 * y[1].abs(),
        "pivot angle {} vs {}",
        last.event.q[eta],
        y[1]
    );
    assert!(
        (last.event.qd[eta] - y[3]).abs() < 1e-4 * y[3].abs(),
        "pivot rate {} vs {}",
        last.event.qd[eta],
        y[3]
    );
    // The summary: the rate added is the pivot's (the ramp's tangent does
    // not turn), and it is nearly all the rocket's pitch rate at the exit.
    assert!((tip.pitch_rate_added + y[3]).abs() < 1e-4 * y[3].abs());
    assert!((tip.duration - (t2 - front.event.t)).abs() < 1e-7);
    assert!(tip.share.unwrap() > 0.999, "{tip:?}");
    assert_eq!(tip.pivot_angle_at_exit, -last.event.q[eta]);
}

#[test]
fn launcher_flex_reports_its_tipoff() {
    use launcher::scenario::{self, results, Scenario};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/model-spec/launcher_flex.toml");
    let mut m = launcher::spec_model::load(path.as_ref()).expect("the spec loads");
    let run = scenario::run(&mut m, &Scenario::default(), &mut ()).unwrap();
    let exit = results::exit(&run).expect("an exit");
    assert_eq!(
        (exit.event.as_str(), exit.phase_before.as_str()),
        ("exit", "pivot")
    );
    let tip = exit.tipoff.as_ref().expect("a tip-off");
    let front = run.summary.find_event("front_exit").unwrap();
    let rate = run.info.output_index("rocket_pitch_rate").unwrap();
    assert_eq!(tip.t, front.event.t);
    assert_eq!(tip.pitch_rate_at_start, front.outputs_before[rate]);
    let at_exit = (exit.disturbances.iter())
        .find(|q| q.name == "rocket_pitch_rate")
        .unwrap()
        .value;
    assert_eq!(tip.pitch_rate_at_exit, at_exit);
    assert_eq!(tip.pitch_rate_added, at_exit - tip.pitch_rate_at_start);
    let share =
        tip.pitch_rate_added.abs() / (tip.pitch_rate_added.abs() + tip.pitch_rate_at_start.abs());
    assert_eq!(tip.share, Some(share));
    // The pivot spans the shoes' distance, d_f + d_r, at about the exit's
    // speed along the ramp.
    let speed = (exit.speeds.iter())
        .find(|q| q.name == "rocket_speed_on_ramp")
        .unwrap()
        .value;
    let span = m.param("d_f").unwrap() + m.param("d_r").unwrap();
    assert!(
        tip.duration > span / speed && tip.duration < 1.1 * span / speed,
        "{} s for {span} m at {speed} m/s",
        tip.duration
    );
    // The summary document carries it.
    let doc: serde_json::Value =
        serde_json::from_str(&launcher::scenario::report::to_json(&run)).unwrap();
    assert_eq!(doc["exit"]["tipoff"]["event"], "front_exit");
}
