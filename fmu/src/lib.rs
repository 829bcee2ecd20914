//! The generated models as FMI 3.0 Functional Mock-up Units.
//!
//! The shared library built from this crate (`liblauncher_fmu.so` on Linux)
//! is the binary of every model's FMU: it holds all the built-in models and
//! picks one by the instantiation token of the `modelDescription.xml` it is
//! packed with, which names the model and hashes its description, so a
//! description written for another version of a model is refused at
//! instantiation. The program `launcher-fmu` (`src/main.rs`) packs a model's
//! FMU: the description ([`xml`]), the library under
//! `binaries/<platform>/<model>.so`, zipped ([`zip`]).
//!
//! * [`vars`]: the variables and their value references.
//! * [`instance`]: one instance, the FMI state machine in safe Rust: Model
//!   Exchange (states `q, q'`, the event functions as event indicators,
//!   the phase transitions in `fmi3UpdateDiscreteStates`) and
//!   Co-Simulation (the runtime's Dormand-Prince 5(4) with its events).
//! * `ffi`: the exported C functions of `fmi3Functions.h`.

#![warn(missing_docs)]

mod ffi;
pub mod instance;
pub mod units;
pub mod vars;
pub mod xml;
pub mod zip;

use launcher_embed::{DynModel, LaunchOptions};

pub use instance::instantiation_token;

/// The FMI platform tuple of this build (`x86_64-linux`, ...), if FMI names
/// one for it.
pub fn platform() -> Option<&'static str> {
    use std::env::consts::{ARCH, OS};
    Some(match (ARCH, OS) {
        ("x86_64", "linux") => "x86_64-linux",
        ("aarch64", "linux") => "aarch64-linux",
        ("x86", "linux") => "x86-linux",
        ("x86_64", "macos") => "x86_64-darwin",
        ("aarch64", "macos") => "aarch64-darwin",
        ("x86_64", "windows") => "x86_64-windows",
        ("x86", "windows") => "x86-windows",
        _ => return None,
    })
}

/// The default experiment of `model`: the launch scenario with the default
/// parameters (its end, 1 s after the model enters its last phase), the
/// tolerance and output interval of `launcher simulate`. `None` if the
/// default launch fails.
pub fn default_experiment(model: &mut dyn DynModel) -> Option<xml::Experiment> {
    let opts = LaunchOptions::default();
    let run = model.launch(&opts).ok()?;
    Some(xml::Experiment {
        stop_time: run.t_end,
        tolerance: opts.rtol,
        step_size: opts.output_dt,
    })
}

/// The FMU of the built-in model `name` as zip bytes, with `library` (the
/// bytes of this crate's shared library) as its binary for this platform.
/// Returns the archive and the `modelDescription.xml` in it.
pub fn package(name: &str, library: &[u8]) -> Result<(Vec<u8>, String), String> {
    let mut model = launcher_embed::builtin(name).map_err(|e| e.to_string())?;
    let layout = vars::Layout::new(model.info());
    if let Some(dup) = layout.duplicate_name() {
        return Err(format!(
            "model `{name}`: the FMI variable name `{dup}` is used twice (a spec name equal \
             to one of the FMU's own variables: time, phase, launch.*)"
        ));
    }
    let platform = platform().ok_or("no FMI platform tuple for this operating system")?;
    let token = instantiation_token(&*model);
    let experiment = default_experiment(&mut *model);
    // The description's start values are the defaults the library starts
    // from: take them from a fresh model.
    let fresh = launcher_embed::builtin(name).map_err(|e| e.to_string())?;
    let description = xml::model_description(&*fresh, &token, experiment);
    let binary = format!("binaries/{platform}/{name}{}", std::env::consts::DLL_SUFFIX);
    let archive = zip::archive(&[
        ("modelDescription.xml", description.as_bytes()),
        (binary.as_str(), library),
    ])?;
    Ok((archive, description))
}
