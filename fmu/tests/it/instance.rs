//! Model Exchange and Co-Simulation on the launcher, driven by hand.

use launcher_embed::{builtin, LaunchOptions};
use launcher_fmu::instance::{Instance, Interface, Mode};
use launcher_fmu::instantiation_token;
use launcher_fmu::vars::{Kind, Layout};

fn token() -> String {
    instantiation_token(&*builtin("launcher").unwrap())
}

fn layout() -> Layout {
    Layout::new(builtin("launcher").unwrap().info())
}

#[test]
fn a_token_for_another_model_version_is_refused() {
    let good = token();
    assert!(Instance::new("i", &good, Interface::ModelExchange).is_ok());
    let bad = good.replace('/', "/x").replacen("/x", "/", 1);
    let e = Instance::new("i", &bad, Interface::ModelExchange)
        .err()
        .unwrap();
    assert!(e.message.contains("another version"), "{}", e.message);
    let e = Instance::new("i", "{a-guid}", Interface::ModelExchange)
        .err()
        .unwrap();
    assert!(
        e.message.contains("not written by launcher-fmu"),
        "{}",
        e.message
    );
}

#[test]
fn initialization_starts_from_the_static_equilibrium() {
    let l = layout();
    let mut inst = Instance::new("i", &token(), Interface::ModelExchange).unwrap();
    inst.enter_initialization_mode(None, 0.0, None).unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(inst.mode(), Mode::Event);
    let mut x = vec![0.0; 10];
    inst.get_continuous_states(&mut x).unwrap();
    let run = builtin("launcher")
        .unwrap()
        .launch(&LaunchOptions::default())
        .unwrap();
    for i in 0..5 {
        assert!((x[i] - run.rest[i]).abs() < 1e-12, "q[{i}]");
        assert_eq!(x[5 + i], 0.0);
    }
    // At rest nothing accelerates: the derivatives are zero.
    let mut dx = vec![1.0; 10];
    inst.get_derivatives(&mut dx).unwrap();
    assert!(dx.iter().all(|v| v.abs() < 1e-9), "{dx:?}");
    // Outputs through fmi3GetFloat64: the tip deflection output is u.
    let vr_u = l.vr(Kind::Q(4));
    let vr_tip = l.vr(Kind::Output(3));
    let mut v = [0.0; 2];
    inst.get_float64(&[vr_u, vr_tip], &mut v).unwrap();
    assert_eq!(v[0], v[1]);
    // Parameters are fixed after initialization.
    let e = inst
        .set_float64(&[l.vr(Kind::Param(0))], &[9.0])
        .unwrap_err();
    assert!(
        e.message.contains("before fmi3ExitInitializationMode"),
        "{}",
        e.message
    );
}

#[test]
fn parameters_and_start_values_set_in_initialization_take_effect() {
    let l = layout();
    let mut inst = Instance::new("i", &token(), Interface::ModelExchange).unwrap();
    let i = l
        .info
        .params
        .iter()
        .position(|p| p.name == "b_cil")
        .unwrap();
    let b_cil = l.vr(Kind::Param(i));
    assert_eq!(l.name(Kind::Param(i)), "b_cil");
    inst.set_float64(&[b_cil], &[2e5]).unwrap();
    inst.set_boolean(&[l.vr(Kind::FromRest)], &[false]).unwrap();
    inst.enter_initialization_mode(None, 0.0, None).unwrap();
    inst.set_float64(&[l.vr(Kind::Q(0))], &[0.01]).unwrap();
    inst.exit_initialization_mode().unwrap();
    let mut v = [0.0; 2];
    inst.get_float64(&[b_cil, l.vr(Kind::Q(0))], &mut v)
        .unwrap();
    assert_eq!(v, [2e5, 0.01], "no equilibrium: the start value stays");
    // Unknown references and wrong types are errors.
    assert!(inst.get_float64(&[l.count()], &mut [0.0]).is_err());
    assert!(inst.get_float64(&[l.vr(Kind::Phase)], &mut [0.0]).is_err());
    assert!(inst.get_float64(&[b_cil], &mut [0.0; 2]).is_err());
    assert!(inst.set_float64(&[l.vr(Kind::Output(0))], &[1.0]).is_err());
}

/// The phase logic of `fmi3UpdateDiscreteStates`: a crossing in the event's
/// direction since the last update switches the phase and zeroes the rates
/// frozen in the new phase; entering the last phase schedules the end.
#[test]
fn event_updates_apply_the_transitions() {
    let mut inst = Instance::new("i", &token(), Interface::ModelExchange).unwrap();
    inst.enter_initialization_mode(None, 0.0, None).unwrap();
    inst.exit_initialization_mode().unwrap();
    let up = inst.update_discrete_states().unwrap();
    assert!(up.fired.is_empty() && !up.values_changed && up.next_event_time.is_none());
    inst.enter_continuous_time_mode().unwrap();

    // Past the release: the thrust k t exceeds weight, friction and detent.
    let mut x = vec![0.0; 10];
    inst.get_continuous_states(&mut x).unwrap();
    inst.set_time(0.01).unwrap();
    let mut z = vec![0.0; 2];
    inst.get_event_indicators(&mut z).unwrap();
    assert!(z[0] > 0.0 && z[1] < 0.0, "{z:?}");
    inst.enter_event_mode().unwrap();
    let up = inst.update_discrete_states().unwrap();
    assert_eq!(up.fired, ["release"]);
    assert!(up.values_changed);
    assert_eq!(inst.model().phase(), 1);
    // The same zero does not fire again.
    let up = inst.update_discrete_states().unwrap();
    assert!(up.fired.is_empty());
    inst.enter_continuous_time_mode().unwrap();

    // At the end of the ramp, moving: exit, xi frozen, its rate zeroed.
    x[3] = 1.6 + 1e-9;
    x[8] = 33.0;
    inst.set_time(0.12).unwrap();
    inst.set_continuous_states(&x).unwrap();
    inst.enter_event_mode().unwrap();
    let up = inst.update_discrete_states().unwrap();
    assert_eq!(up.fired, ["exit"]);
    assert_eq!(inst.model().phase(), 2);
    inst.get_continuous_states(&mut x).unwrap();
    assert_eq!(x[8], 0.0, "rate of xi after the exit");
    assert_eq!(up.next_event_time, Some(1.12), "1 s of free time");
    assert!(!up.terminate_simulation);
    inst.enter_continuous_time_mode().unwrap();
    inst.set_time(1.12).unwrap();
    inst.enter_event_mode().unwrap();
    assert!(inst.update_discrete_states().unwrap().terminate_simulation);
}

/// Co-simulation in 10 ms steps ends 1 s after the exit, at the launch's
/// end, in the launch's state.
#[test]
fn co_simulation_follows_the_launch_and_ends_it() {
    let run = builtin("launcher")
        .unwrap()
        .launch(&LaunchOptions::default())
        .unwrap();
    let mut inst = Instance::new("i", &token(), Interface::CoSimulation).unwrap();
    inst.enter_initialization_mode(None, 0.0, None).unwrap();
    inst.exit_initialization_mode().unwrap();
    assert_eq!(inst.mode(), Mode::Step);
    let mut t = 0.0;
    let last = loop {
        let r = inst.do_step(t, 0.01).unwrap();
        t = r.last_successful_time;
        if r.terminate_simulation {
            break r;
        }
        assert!(t < 2.0, "never ended");
    };
    // The end is the exit plus 1 s; restarting the integrator at every
    // communication point changes its steps, so the exit agrees within
    // what rtol = 1e-9 allows on the rocket's travel (1.6 m at 33 m/s).
    assert!(
        (last.last_successful_time - run.t_end).abs() < 1e-8,
        "{} vs {}",
        last.last_successful_time,
        run.t_end
    );
    let l = layout();
    let vrs: Vec<u32> = (0..5).map(|i| l.vr(Kind::Q(i))).collect();
    let mut q = vec![0.0; 5];
    inst.get_float64(&vrs, &mut q).unwrap();
    let row = run.rows() - 1;
    for i in 0..5 {
        let want = run.q[row * 5 + i];
        assert!((q[i] - want).abs() < 1e-7 * (1.0 + want.abs()), "q[{i}]");
    }
    // A communication point that is not the FMU's time is refused.
    let mut inst = Instance::new("i", &token(), Interface::CoSimulation).unwrap();
    inst.enter_initialization_mode(None, 0.0, None).unwrap();
    inst.exit_initialization_mode().unwrap();
    assert!(inst.do_step(0.5, 0.01).is_err());
}
