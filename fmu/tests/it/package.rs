//! The description and the packing program.

use std::process::Command;

use launcher_embed::builtin;
use launcher_fmu::vars::{Kind, Layout};

#[test]
fn every_variable_is_described_once_with_its_value_reference() {
    for &name in launcher_embed::builtin_names() {
        let m = builtin(name).unwrap();
        let l = Layout::new(m.shared_info());
        assert_eq!(l.duplicate_name(), None, "{name}");
        let (_, xml) = launcher_fmu::package(name, b"not a library").unwrap();
        for (vr, kind) in l.kinds().enumerate() {
            assert_eq!(l.vr(kind), vr as u32);
            let needle = format!(
                "name=\"{}\" valueReference=\"{vr}\"",
                launcher_fmu::xml::escape(&l.name(kind))
            );
            assert_eq!(xml.matches(&needle).count(), 1, "{name}: {needle}");
        }
        assert_eq!(
            xml.matches("<ContinuousStateDerivative ").count(),
            2 * m.dim(),
            "{name}"
        );
        assert_eq!(xml.matches("<EventIndicator ").count(), m.n_events());
        // The phase switches of a model whose phases form groups are the
        // phase machine's, not variables.
        let switches = m.info().params.iter().filter(|p| p.switch_of.is_some());
        for p in switches {
            assert!(!xml.contains(&format!("name=\"{}\"", p.name)), "{}", p.name);
        }
        assert_eq!(
            l.params().len(),
            m.info().params.len()
                - m.info()
                    .phases
                    .iter()
                    .filter(|p| p.switch.is_some())
                    .count()
        );
    }
}

#[test]
fn the_description_states_the_bounds_of_the_parameters() {
    let m = builtin("launcher").unwrap();
    let l = Layout::new(m.shared_info());
    let (_, xml) = launcher_fmu::package("launcher", b"not a library").unwrap();
    let line_of = |name: &str| {
        let needle = format!("name=\"{name}\" ");
        xml.lines()
            .find(|l| l.contains(&needle))
            .unwrap()
            .to_string()
    };
    // 0 <= thrust_external <= 1; b_cil >= 0; m_r > 0 (no FMI form for a
    // strict bound: no min, and the description says it).
    let t = line_of("thrust_external");
    assert!(t.contains(r#" min="0.0" max="1.0""#), "{t}");
    let b = line_of("b_cil");
    assert!(b.contains(r#" min="0.0""#) && !b.contains(" max="), "{b}");
    let m_r = line_of("m_r");
    let k = l.info.param_index("m_r").unwrap();
    assert!(!m_r.contains(" min="), "{m_r}");
    let where_ = format!(
        "positive: model-spec/launcher.toml:{}",
        l.info.params[k].line
    );
    assert!(m_r.contains(&where_), "{m_r}");
    // The event times are outputs.
    let fired = line_of("fired.exit");
    assert!(
        fired.contains(r#"causality="output" variability="discrete""#),
        "{fired}"
    );
    assert_eq!(l.name(Kind::Fired(1)), "fired.exit");
}

#[test]
fn the_program_packs_a_model_and_refuses_bad_input() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-package-test");
    let _ = std::fs::remove_dir_all(&dir);
    let lib = dir.join("lib.so");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(&lib, b"\x7fELF stand-in bytes").unwrap();
    let exe = env!("CARGO_BIN_EXE_launcher-fmu");
    let out = Command::new(exe)
        .args(["--model", "pendulum", "--out"])
        .arg(&dir)
        .arg("--library")
        .arg(&lib)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fmu = std::fs::read(dir.join("pendulum.fmu")).unwrap();
    assert_eq!(&fmu[..4], b"PK\x03\x04");
    let entries = |bytes: &[u8]| {
        // Names in the central directory.
        let mut names = Vec::new();
        let mut i = 0;
        while i + 46 <= bytes.len() {
            if bytes[i..i + 4] == [0x50, 0x4b, 0x01, 0x02] {
                let len = u16::from_le_bytes([bytes[i + 28], bytes[i + 29]]) as usize;
                names.push(String::from_utf8(bytes[i + 46..i + 46 + len].to_vec()).unwrap());
                i += 46 + len;
            } else {
                i += 1;
            }
        }
        names
    };
    let platform = launcher_fmu::platform().unwrap();
    assert_eq!(
        entries(&fmu),
        [
            "modelDescription.xml".to_string(),
            format!(
                "binaries/{platform}/pendulum{}",
                std::env::consts::DLL_SUFFIX
            )
        ]
    );
    assert!(!dir.join("pendulum.fmu.tmp").exists());

    let out = Command::new(exe)
        .args(["--model", "pendulm", "--out"])
        .arg(&dir)
        .arg("--library")
        .arg(&lib)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown model `pendulm`"), "{err}");
    assert!(!dir.join("pendulm.fmu").exists());

    let out = Command::new(exe)
        .args(["--model", "pendulum", "--out"])
        .arg(&dir)
        .arg("--library")
        .arg(dir.join("missing.so"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--library"));
}
