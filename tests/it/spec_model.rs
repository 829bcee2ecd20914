//! `launcher::spec_model`: a spec run in-process on its tapes, through
//! `launcher_core::Model`, is the compiled model of the same spec, bit for
//! bit; a whole launch on it gives the same record.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::common::*;
use launcher::core::{
    equilibrium, simulate, EquilibriumOptions, Integrator, Model, OutputGrid, Record, SimOptions,
};
use std::sync::Arc;

use codegen::emit::Function;
use launcher::spec_model::{self, Compiled, Engine, SpecEquations};
use launcher_jit::Tier;

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("model-spec")
        .join(format!("{name}.toml"))
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[track_caller]
fn assert_same(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            same(*x, *y),
            "{what}[{k}]: compiled {x:e}, spec model {y:e}"
        );
    }
}

/// Every function of a model at one state (the accelerations included).
fn all(m: &mut Model, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let n = m.dim();
    let mut v = Vec::new();
    let mut a = vec![f64::NAN; n * n];
    let mut s = vec![f64::NAN; n];
    m.mass_matrix(t, q, &mut a);
    v.extend(&a);
    m.rhs(t, q, qd, &mut s);
    v.extend(&s);
    m.mass_matrix_rhs(t, q, qd, &mut a, &mut s);
    v.extend(&a);
    v.extend(&s);
    m.potential_gradient(t, q, &mut s);
    v.extend(&s);
    m.potential_hessian(t, q, &mut a);
    v.extend(&a);
    m.rhs_jacobian_q(t, q, qd, &mut a);
    v.extend(&a);
    m.rhs_jacobian_qd(t, q, qd, &mut a);
    v.extend(&a);
    v.extend([
        m.kinetic_energy(t, q, qd),
        m.potential_energy(t, q),
        m.dissipation(t, q, qd),
    ]);
    m.generalized_forces(t, q, qd, &mut s);
    v.extend(&s);
    let mut out = vec![f64::NAN; m.n_outputs()];
    m.outputs(t, q, qd, &mut out);
    v.extend(out);
    let mut ev = vec![f64::NAN; m.n_events()];
    m.events(t, q, qd, &mut ev);
    v.extend(ev);
    let solved = m.accelerations(t, q, qd, &mut s);
    v.push(if solved.is_ok() { 1.0 } else { 0.0 });
    v.extend(&s);
    v
}

/// The spec model `sm` of a shipped spec, loaded from `path`, against its
/// compiled model.
fn compare(mut sm: Model, path: &Path, mut compiled: Model, seed: u64) {
    assert!(spec_model::compiled(&sm).is_some(), "a model on tapes");
    assert!(spec_model::compiled(&compiled).is_none(), "generated code");
    // The descriptions are the same but for where the spec was read from.
    assert_eq!(sm.info().source, path.display().to_string());
    let mut info = sm.info().clone();
    info.source.clone_from(&compiled.info().source);
    assert_eq!(&info, compiled.info(), "the descriptions");
    assert_eq!(sm.dim(), compiled.dim());
    assert_eq!(sm.initial_state(), compiled.initial_state());
    assert_eq!(sm.params(), compiled.params());
    let mut rng = Rng::new(seed);
    let info = compiled.shared_info().clone();
    for set in 0..3 {
        // The switches of phases in groups follow the groups' state, not
        // set_param: they are left alone (set_param refuses them).
        for p in info.params.iter().filter(|p| !p.is_switch()) {
            let v = match (set, p.default) {
                (0, d) => d,
                (_, 0.0) => rng.unit(),
                (_, d) => d * rng.uniform(0.8, 1.2),
            };
            compiled.set_param(&p.name, v).unwrap();
            sm.set_param(&p.name, v).unwrap();
            assert_eq!(sm.param(&p.name), Some(v));
        }
        assert_eq!(sm.params(), compiled.params());
        for phase in 0..info.phases.len() {
            compiled.set_phase(phase);
            sm.set_phase(phase);
            // For phases in groups, the phase reported is the group furthest
            // behind: the same rule in both.
            assert_eq!(sm.phase(), compiled.phase());
            assert_eq!(sm.frozen(), compiled.frozen());
            assert_eq!(sm.params(), compiled.params(), "the switches");
            // A direction of parameters is read from the same values.
            assert_eq!(
                sm.gravity_direction().map(|d| d.map(f64::to_bits)),
                compiled.gravity_direction().map(|d| d.map(f64::to_bits)),
                "{} phase {phase}: the gravity direction",
                info.name
            );
            for _ in 0..20 {
                let (q, qd) = random_state(&compiled, &mut rng);
                let t = rng.uniform(0.0, 0.2);
                let what = format!("{} phase {phase}", info.name);
                assert_same(
                    &what,
                    &all(&mut compiled, t, &q, &qd),
                    &all(&mut sm, t, &q, &qd),
                );
            }
        }
    }
    // The same refusals, with the same words but for the spec's place.
    let (here, built_in) = (&sm.info().source.clone(), &info.source);
    for (name, value) in [("no_such_parameter", 1.0), ("m", -1.0), ("m_r", -66.0)] {
        let (a, b) = (sm.set_param(name, value), compiled.set_param(name, value));
        if info.param_index(name).is_some() {
            assert!(a.is_err(), "{}: {name} = {value} refused", info.name);
        }
        assert_eq!(
            a.map_err(|e| e.to_string().replace(here, built_in)),
            b.map_err(|e| e.to_string())
        );
    }
    assert_eq!(
        sm.params(),
        compiled.params(),
        "a refused value sets nothing"
    );
}

/// On every engine: tiered (compared while its background thread
/// compiles), native code compiled before, the interpreter; the first two
/// end up native where native code is made.
#[test]
fn every_shipped_spec_loaded_equals_its_compiled_model() {
    for engine in [Engine::Tiered, Engine::Native, Engine::Interpreter] {
        for (k, name) in launcher::models::NAMES.iter().enumerate() {
            let path = spec_path(name);
            let sm = spec_model::load_with(&path, engine).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(sm.info().name, *name);
            let c = spec_model::compiled(&sm).expect("a spec model").clone();
            assert_eq!(c.engine(), engine);
            let compiled = launcher::models::open(name).expect("a built-in model");
            compare(sm, &path, compiled, 0x51ec + k as u64);
            let native = engine != Engine::Interpreter && cfg!(target_arch = "x86_64");
            assert_eq!(c.is_native(), native, "{name}: {:?}", c.note());
            assert_eq!(c.note().is_some(), engine != Engine::Interpreter && !native);
            if engine != Engine::Tiered {
                // Quick code is the tiered engine's alone.
                assert!(c.quick(0, Function::KineticEnergy).is_none(), "{engine:?}");
                assert_eq!(c.jit_time_of(Tier::Quick), std::time::Duration::ZERO);
            }
        }
    }
    assert!(launcher::models::open("no_such_model").is_none());
}

/// Every shipped spec on the tiered engine with the quick code of every
/// function of every phase made and no optimized code (no background
/// thread): the compiled model, bit for bit, as [`compare`] checks it.
#[test]
fn every_shipped_spec_on_its_quick_code_equals_its_compiled_model() {
    for (k, name) in launcher::models::NAMES.iter().enumerate() {
        let path = spec_path(name);
        let spec = codegen::spec::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let label = path.display().to_string();
        let lowered = codegen::lower::lower(&spec, &label).unwrap_or_else(|e| panic!("{e}"));
        let c = Arc::new(Compiled::with_engine(lowered, Engine::Tiered));
        let native = cfg!(target_arch = "x86_64");
        for (s, f) in c.background_order() {
            assert_eq!(
                c.quick(s, f).is_some(),
                native,
                "{name} {f}: {:?}",
                c.note()
            );
            let want = native.then_some(Tier::Quick);
            assert_eq!(c.tier(s, f), want, "{name}, set {s}, {f}");
        }
        let sm = Model::new(SpecEquations::new(c.clone()));
        let compiled = launcher::models::open(name).expect("a built-in model");
        compare(sm, &path, compiled, 0x9b1c + k as u64);
        // Nothing compiled the optimized code meanwhile.
        for (s, f) in c.background_order() {
            assert!(c.ready(s, f).is_none(), "{name}, set {s}, {f}");
        }
    }
}

/// The launcher spec on the tiered engine, its background thread not
/// started: every function of every phase starts on the interpreter and is
/// switched to quick native code one at a time (in the background
/// thread's order), then to optimized native code one at a time (in the
/// same order), as the thread does; after each of the 78 switches every
/// function of every phase (the accelerations included) gives the bits it
/// gave before the first.
#[test]
fn a_tiered_model_gives_the_same_bits_before_during_and_after_each_switch() {
    let spec = codegen::spec::load(&spec_path("launcher")).unwrap_or_else(|e| panic!("{e}"));
    let lowered = codegen::lower::lower(&spec, "launcher.toml").unwrap_or_else(|e| panic!("{e}"));
    let c = Arc::new(Compiled::with_engine(lowered, Engine::Tiered));
    let mut m = Model::new(SpecEquations::new(c.clone()));
    let order = c.background_order();
    let sets = m.info().equation_sets();
    assert_eq!(order.len(), sets * Function::ALL.len());
    assert!(order.iter().all(|&(s, f)| c.ready(s, f).is_none()));
    m.set_param("m_r", 61.5).unwrap();
    let (q, qd) = (
        [0.004, -0.01, 0.02, 0.7, 0.03],
        [0.1, -0.2, 0.05, 12.0, -0.3],
    );
    let every = |m: &mut Model| -> Vec<Vec<f64>> {
        (0..sets)
            .map(|p| {
                m.set_phase(p);
                all(m, 0.05, &q, &qd)
            })
            .collect()
    };
    let on_interpreter = every(&mut m);
    let native = cfg!(target_arch = "x86_64");
    let switches = Tier::ALL
        .into_iter()
        .flat_map(|t| order.iter().map(move |&sf| (t, sf)));
    for (k, (tier, (s, f))) in switches.enumerate() {
        // Before: the interpreter in the first pass, quick code in the
        // second.
        let before = (k >= order.len()).then_some(Tier::Quick);
        assert_eq!(c.tier(s, f), before.filter(|_| native), "set {s}, {f}");
        let made = match tier {
            Tier::Quick => c.quick(s, f),
            Tier::Optimized => c.native(s, f),
        };
        assert_eq!(made.is_some(), native, "{tier} {f}: {:?}", c.note());
        assert_eq!(c.tier(s, f), native.then_some(tier), "set {s}, {f}");
        let now = every(&mut m);
        for p in 0..sets {
            assert_same(
                &format!(
                    "phase {p}, after {} switches, the last to {tier} code",
                    k + 1
                ),
                &on_interpreter[p],
                &now[p],
            );
        }
        // A copy made now, once every function runs on quick code, has no
        // register file for a native function, and gives the same bits.
        if k + 1 == order.len() {
            let mut copy = m.clone();
            for (p, v) in every(&mut copy).iter().enumerate() {
                assert_same(
                    &format!("phase {p}, a copy on quick code"),
                    &on_interpreter[p],
                    v,
                );
            }
        }
    }
    let mut copy = m.clone();
    for (p, v) in every(&mut copy).iter().enumerate() {
        assert_same(&format!("phase {p}, a copy"), &on_interpreter[p], v);
    }
}

/// What a study calls before its first launch: the functions of a launch
/// of every set native, the others not compiled (a tiered model without
/// its background thread) until first used, which then compiles them as
/// with the code compiled before the run; on the interpreter, nothing.
#[test]
fn compile_launch_makes_the_native_code_of_a_launch_and_no_more() {
    let spec = codegen::spec::load(&spec_path("launcher")).unwrap_or_else(|e| panic!("{e}"));
    let lowered = codegen::lower::lower(&spec, "launcher.toml").unwrap_or_else(|e| panic!("{e}"));
    for engine in [Engine::Tiered, Engine::Interpreter] {
        let c = Arc::new(Compiled::with_engine(lowered.clone(), engine));
        c.compile_launch();
        for (s, f) in c.background_order() {
            let made = matches!(c.ready(s, f), Some(Some(_)));
            let want = engine == Engine::Tiered
                && spec_model::LAUNCH.contains(&f)
                && cfg!(target_arch = "x86_64");
            assert_eq!(made, want, "{engine:?}, set {s}, {f}");
        }
        // A function whose quick code is ready is compiled as optimized
        // code on its first use all the same (the thread that would have
        // compiled it stops).
        let quick = c.quick(0, Function::KineticEnergy).is_some();
        let want = engine == Engine::Tiered && cfg!(target_arch = "x86_64");
        assert_eq!(quick, want, "{engine:?}: quick code");
        let mut m = Model::new(SpecEquations::new(c.clone()));
        let (q, qd) = m.initial_state();
        let _ = m.kinetic_energy(0.0, &q, &qd);
        let made = matches!(c.ready(0, Function::KineticEnergy), Some(Some(_)));
        assert_eq!(made, want, "{engine:?}: compiled on first use");
        let tier = c.tier(0, Function::KineticEnergy);
        assert_eq!(tier, want.then_some(Tier::Optimized), "{engine:?}");
    }
}

/// A default launch on the tiered engine with its background thread
/// running gives the compiled model's record, bit for bit, whichever
/// functions switched to quick or optimized native code during it; the
/// thread then compiles every function by itself, quick code and then
/// optimized code (nothing else asked for native code), and a launch
/// after the switch gives the same record again.
#[test]
fn a_launch_on_the_tiered_engine_is_the_compiled_launch_and_ends_native() {
    let mut compiled = launcher::models::launcher::model();
    let reference = default_launch(&mut compiled);
    let want = format!("{reference:?}");
    // The record, its description that of the compiled model (the file's
    // path is the one difference).
    let record = |m: &mut Model| {
        let mut r = default_launch(m);
        r.info = reference.info.clone();
        format!("{r:?}")
    };
    let mut sm = spec_model::load_with(&spec_path("launcher"), Engine::Tiered).unwrap();
    let c = spec_model::compiled(&sm).expect("a spec model").clone();
    assert_eq!(record(&mut sm), want);
    c.join_background();
    if cfg!(target_arch = "x86_64") {
        let order = c.background_order();
        let ready = |&(s, f): &(usize, Function)| matches!(c.ready(s, f), Some(Some(_)));
        assert!(order.iter().all(ready), "{:?}", c.note());
        assert!(c.note().is_none(), "{:?}", c.note());
        let optimized = |&(s, f): &(usize, Function)| c.tier(s, f) == Some(Tier::Optimized);
        assert!(order.iter().all(optimized));
        // The thread compiled quick code first: every function's.
        assert!(c.jit_time_of(Tier::Quick) > std::time::Duration::ZERO);
    }
    assert_eq!(record(&mut sm), want);
    // A copy shares the one compilation.
    let mut copy = sm.clone();
    assert!(Arc::ptr_eq(spec_model::compiled(&copy).unwrap(), &c));
    assert_eq!(record(&mut copy), want);
}

/// A model dropped while its background thread compiles is freed all the
/// same: the thread holds the compiled spec only while it compiles one
/// function, and lets go of it (no join, nothing else holds it).
#[test]
fn a_tiered_model_dropped_while_compiling_is_freed() {
    let sm = spec_model::load_with(&spec_path("launcher"), Engine::Tiered).unwrap();
    let weak = Arc::downgrade(spec_model::compiled(&sm).unwrap());
    drop(sm);
    let start = std::time::Instant::now();
    while weak.strong_count() > 0 {
        // A guard against a hang, not a measure of speed.
        assert!(
            start.elapsed() < std::time::Duration::from_secs(600),
            "the spec is never freed"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// A default launch: equilibrium at rest in `held`, then events through
/// `release` and `exit` and 1 s of free motion, rows every 1 ms.
fn default_launch(m: &mut Model) -> Record {
    let (q0, qd0) = m.initial_state();
    m.set_phase(0);
    let rest = equilibrium(m, 0.0, &q0, &EquilibriumOptions::default()).expect("rest");
    let integrator = Integrator::Dopri5 {
        rtol: 1e-9,
        atol: 1e-12,
        h_init: None,
        h_max: f64::INFINITY,
    };
    let opts = SimOptions::new(integrator, 1.2).with_output(OutputGrid::Uniform { dt: 1e-3 });
    assert!(qd0.iter().all(|&v| v == 0.0));
    simulate(m, 0.0, &rest.q, &qd0, &opts).expect("launch")
}

/// A default launch ([`default_launch`]) on the spec model gives the
/// compiled model's record, number for number.
#[test]
fn a_launch_on_the_spec_model_is_the_compiled_launch() {
    let launch = default_launch;
    let mut compiled = launcher::models::launcher::model();
    let want = launch(&mut compiled);
    // Read as the program embeds it, so that even the description's
    // `source` is the compiled model's.
    let text = std::fs::read_to_string(spec_path("launcher")).unwrap();
    let mut sm = spec_model::from_source(&text, "model-spec/launcher.toml")
        .unwrap_or_else(|e| panic!("{e}"));
    let got = launch(&mut sm);
    // And on the interpreter (loaded from the file: its description names
    // the file's path).
    let mut interp = spec_model::load_with(&spec_path("launcher"), Engine::Interpreter).unwrap();
    let mut on_interp = launch(&mut interp);
    on_interp.info = want.info.clone();
    assert_eq!(format!("{on_interp:?}"), format!("{want:?}"));
    assert!(
        want.events.len() >= 2 && want.len() > 1000,
        "{:?}",
        want.events
    );
    // `==` on every number, and the same bits (Debug prints each f64 so
    // that it reads back to the same value).
    assert_eq!(got, want);
    assert_eq!(format!("{got:?}"), format!("{want:?}"));
}

/// A spec of `n` masses on springs in a row.
fn masses(n: usize) -> String {
    let mut s = String::from(
        "[model]\nname = \"masses\"\n\n[parameters]\nm = { value = 1.0 }\nk = { value = 4.0 }\n\n[coordinates]\n",
    );
    for i in 1..=n {
        let _ = writeln!(s, "x_{i} = {{ range = [-1.0, 1.0], start = 0.0{i} }}");
    }
    for i in 1..=n {
        let _ = write!(
            s,
            "\n[[frame]]\nname = \"f_{i}\"\norigin = [\"x_{i}\", \"0\", \"0\"]\n\n[[body]]\nname = \"b_{i}\"\nframe = \"f_{i}\"\nmass = \"m\"\n\n[[spring]]\nname = \"s_{i}\"\nstiffness = \"k\"\ndeflection = \"x_{i}\"\n"
        );
    }
    s
}

/// A spec runs whatever its number of coordinates: there is no largest
/// size (a few, the 24 that once bounded a spec run, and beyond).
#[test]
fn a_spec_of_any_size_runs() {
    for n in [1, 7, 24, 25, 40] {
        let mut m =
            spec_model::from_source(&masses(n), "masses.toml").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.dim(), n);
        assert_eq!(m.info().coordinates.len(), n);
        // x_i'' = -k/m x_i from x_i = 0.0i: the energy of a lossless run.
        let (q, qd) = m.initial_state();
        assert_eq!(q[n - 1], format!("0.0{n}").parse::<f64>().unwrap());
        let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 0.5);
        let r = simulate(&mut m, 0.0, &q, &qd, &opts).expect("runs");
        assert_eq!(r.n, n);
        let mut e = |k: usize| {
            m.kinetic_energy(0.0, r.q_row(k), r.qd_row(k)) + m.potential_energy(0.0, r.q_row(k))
        };
        let drift = (e(0) - e(r.len() - 1)).abs() / e(0);
        assert!(drift < 1e-9, "{n} masses: energy drift {drift:e}");
        // Each mass alone: x_i = x_i0 cos(2 t) at the end, to RK4's error.
        let last = r.q_row(r.len() - 1);
        for (i, &x) in last.iter().enumerate() {
            let want = q[i] * (2.0 * r.times[r.len() - 1]).cos();
            assert!(
                (x - want).abs() < 1e-9 * q[i].abs(),
                "{n} masses: x_{i} = {x}, want {want}"
            );
        }
    }
}

#[test]
fn loading_a_bad_spec_names_the_place() {
    let e = spec_model::from_source(
        &masses(2).replace("mass = \"m\"", "mass = \"mm\""),
        "bad.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("bad.toml:"), "{e}");
    assert!(e.contains("unknown symbol `mm`"), "{e}");
    let missing = Path::new(env!("CARGO_MANIFEST_DIR")).join("model-spec/no_such_spec.toml");
    let e = spec_model::load(&missing).unwrap_err().to_string();
    assert!(e.contains("no_such_spec.toml"), "{e}");
}

/// A copy made in place (`clone_from`, as the studies make each job's
/// model) evaluates every function as a fresh copy does, bit for bit, in
/// every phase, whatever the copy held before.
#[test]
fn a_copy_made_in_place_equals_a_fresh_copy() {
    let mut template = spec_model::load(&spec_path("launcher")).unwrap();
    template.set_param("m_r", 61.5).unwrap();
    template.set_param("b_cil", 2.2e5).unwrap();
    template.set_phase(1);
    let mut copy = template.clone();
    // The copy drifts: other parameters, another phase.
    copy.set_param("m_r", 80.0).unwrap();
    copy.set_param("EI", 1.0e6).unwrap();
    copy.set_phase(2);
    copy.clone_from(&template);
    let fresh = template.clone();
    assert_eq!(copy.phase(), 1);
    assert_eq!(copy.param("m_r"), Some(61.5));
    assert_eq!(copy.param("EI"), fresh.param("EI"));
    assert_eq!(copy.params(), fresh.params());
    let (q, qd) = (
        [0.004, -0.01, 0.02, 0.7, 0.03],
        [0.1, -0.2, 0.05, 12.0, -0.3],
    );
    for phase in 0..3 {
        copy.set_phase(phase);
        let mut f = fresh.clone();
        f.set_phase(phase);
        assert_same(
            "all functions",
            &all(&mut copy, 0.05, &q, &qd),
            &all(&mut f, 0.05, &q, &qd),
        );
    }
}
