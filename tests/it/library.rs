//! The crate as a library, as another crate uses it (the crate page's
//! example, `examples/launch.rs`): a launch set up with the runtime's
//! options gives the numbers of `launcher simulate`, to the last bit.

use std::process::Command;

use launcher::core::{
    final_phase, launch, End, Integrator, LaunchOptions, OutputGrid, SimOptions, Summary,
};
use launcher::models::launcher as lm;
use serde_json::Value;

#[test]
fn library_launch_equals_the_programs_summary() {
    let settings = [("b_cil", 2e5), ("m_r", 60.0)];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_launcher"));
    cmd.args(["simulate", "--no-plots", "--quiet", "--out"])
        .arg(&out);
    for (name, value) in settings {
        cmd.args(["--set", &format!("{name}={value}")]);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();

    let mut m = lm::model();
    for (name, value) in settings {
        m.set_param(name, value).unwrap();
    }
    let free = final_phase(m.info()).unwrap();
    let sim = SimOptions::new(Integrator::dopri5(1e-9, 1e-12), 0.0)
        .with_end(End::AfterPhase {
            phase: free,
            after: 1.0,
            max_wait: 60.0,
        })
        .with_output(OutputGrid::Uniform { dt: 1e-3 });
    let mut summary = Summary::new();
    let run = launch(&mut m, &LaunchOptions::new(sim), &mut summary).unwrap();

    let f = |v: &Value| v.as_f64().unwrap();
    let exit = summary.find_event("exit").unwrap();
    assert_eq!(exit.event.t, f(&json["exit"]["t"]));
    assert_eq!(run.outcome.t, f(&json["run"]["t_end"]));
    assert_eq!(summary.rows as u64, json["run"]["rows"].as_u64().unwrap());
    for s in json["exit"]["speeds"].as_array().unwrap() {
        let k = lm::INFO.output_index(s["name"].as_str().unwrap()).unwrap();
        assert_eq!(exit.outputs_before[k], f(&s["value"]));
    }
    let peaks = json["peaks"]["coordinates_from_rest"].as_array().unwrap();
    assert_eq!(peaks.len(), lm::N);
    for (k, (c, p)) in m.info().coordinates.iter().zip(peaks).enumerate() {
        assert_eq!(p["name"], c.name);
        assert_eq!(run.rest.q[k], f(&p["rest"]), "{}", c.name);
        let (peak, t) = summary.coordinates[k].unwrap().peak_abs();
        assert_eq!(
            (peak, t),
            (f(&p["peak_abs"]), f(&p["t_peak"])),
            "{}",
            c.name
        );
    }
    // The settings changed the run: the default exit is later.
    assert!(exit.event.t < 0.1154);
}
