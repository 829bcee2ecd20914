mod support;
use launcher_core::*;
use support::*;
#[test]
fn scratch() {
    for n in [40.0, 80.0, 160.0] {
        let osc = Oscillator::new(1.0, 4.0, 0.0);
        let mut st = Rk4::new(osc.clone(), 0.0, State::new([1.0], [0.5]), 2.0, 2.0/n).unwrap();
        run_to_end(&mut st);
        let (x, v) = osc.exact(1.0, 0.5, 2.0);
        eprintln!("rk4 n={n} err {:e}", (st.state().q[0]-x).abs().max((st.state().qd[0]-v).abs()));
    }
    let osc = Oscillator::new(1.0, 4.0, 0.0);
    for rtol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let opts = Dopri5Options::with_tolerances(rtol, rtol);
        let mut st = Dopri5::new(osc.clone(), 0.0, State::new([1.0], [-0.3]), 10.0, opts).unwrap();
        st.set_events_enabled(false);
        run_to_end(&mut st);
        let (x, v) = osc.exact(1.0, -0.3, 10.0);
        eprintln!("dopri rtol={rtol:e} err {:e} steps {} rej {} evals {}", (st.state().q[0]-x).abs().max((st.state().qd[0]-v).abs()), st.stats().steps, st.stats().rejected_steps, st.stats().rhs_evaluations);
    }
    let mut sp = SpringPendulum::new(2.0, 50.0, 1.0, 9.81, 0.0);
    let q0 = [1.3, 1.0]; let qd0 = [0.0, 0.5];
    let e0 = sp.energy(&q0, &qd0);
    let opts = SimOptions::new(Integrator::Dopri5 { rtol: 1e-11, atol: 1e-13, h_init: None, h_max: f64::INFINITY }, 10.0);
    let rec = simulate(&mut sp, 0.0, q0, qd0, &opts).unwrap();
    let drift = rec.q.iter().zip(&rec.qd).map(|(q, qd)| (sp.energy(q, qd) - e0).abs() / e0.abs()).fold(0.0, f64::max);
    eprintln!("sp drift {drift:e} steps {}", rec.stats.steps);
    let mut cp = CartPendulum::new();
    let q0 = [0.1, 1.2]; let qd0 = [0.0, 0.0];
    let e0 = cp.energy(&q0, &qd0);
    let rec = simulate(&mut cp, 0.0, q0, qd0, &SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 5.0)).unwrap();
    let drift = (0..rec.len()).map(|r| (rec.output_row(r)[0] - e0).abs() / e0.abs()).fold(0.0, f64::max);
    eprintln!("cp drift {drift:e}");
}
