//! The exported C functions of `include/launcher.h`.
//!
//! Each one checks its pointers for null, turns them into references and
//! slices, and runs the safe implementation inside `catch_unwind`.
//!
//! Every `unsafe` block rests on the contract the header states: a
//! `launcher_model *` or `launcher_run *` is a pointer this library
//! returned and that was not freed yet, used by one thread at a time; an
//! array argument points to as many `double`s as its length argument says;
//! strings are NUL-terminated.

#![allow(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

use std::ffi::{c_char, c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::null;

use launcher_embed::{eval, Error};

use crate::{
    copy_exact, last_error_ptr, model_names, set_last_error, CError, CResult, LauncherEvent,
    LauncherLaunchOptions, LauncherModel, LauncherPeak, LauncherRun, LauncherSizes,
    LauncherSummary, LAUNCHER_ERR_INTERNAL, LAUNCHER_ERR_INVALID, LAUNCHER_ERR_NULL, LAUNCHER_OK,
};

/// Runs `f`, turning its error or panic into a status and a message.
fn guard(f: impl FnOnce() -> CResult<()>) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => LAUNCHER_OK,
        Ok(Err(e)) => {
            set_last_error(&e.message);
            e.code
        }
        Err(_) => {
            set_last_error("internal error: a panic was caught at the C boundary");
            LAUNCHER_ERR_INTERNAL
        }
    }
}

fn null_arg(what: &str) -> CError {
    CError {
        code: LAUNCHER_ERR_NULL,
        message: format!("`{what}` is a null pointer"),
    }
}

/// # Safety
/// A non-null `p` is a live pointer of the kind the header says.
unsafe fn get<'a, T>(p: *const T, what: &str) -> CResult<&'a T> {
    // SAFETY: the caller's contract.
    unsafe { p.as_ref() }.ok_or_else(|| null_arg(what))
}

/// # Safety
/// A non-null `p` is a live pointer, not used elsewhere during the call.
unsafe fn get_mut<'a, T>(p: *mut T, what: &str) -> CResult<&'a mut T> {
    // SAFETY: the caller's contract.
    unsafe { p.as_mut() }.ok_or_else(|| null_arg(what))
}

/// # Safety
/// A non-null `p` points to `len` readable values.
unsafe fn slice<'a>(p: *const f64, len: usize, what: &str) -> CResult<&'a [f64]> {
    if p.is_null() {
        return Err(null_arg(what));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// # Safety
/// A non-null `p` points to `len` writable values, not aliased.
unsafe fn slice_mut<'a>(p: *mut f64, len: usize, what: &str) -> CResult<&'a mut [f64]> {
    if p.is_null() {
        return Err(null_arg(what));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, len) })
}

/// # Safety
/// A non-null `p` is a NUL-terminated string.
unsafe fn text<'a>(p: *const c_char, what: &str) -> CResult<&'a str> {
    if p.is_null() {
        return Err(null_arg(what));
    }
    // SAFETY: the caller's contract.
    unsafe { CStr::from_ptr(p) }.to_str().map_err(|_| CError {
        code: LAUNCHER_ERR_INVALID,
        message: format!("`{what}` is not UTF-8"),
    })
}

/// # Safety
/// A non-null `p` is valid for a write of a `T`.
unsafe fn put<T>(p: *mut T, v: T, what: &str) -> CResult<()> {
    if p.is_null() {
        return Err(null_arg(what));
    }
    // SAFETY: the caller's contract.
    unsafe { p.write(v) };
    Ok(())
}

#[unsafe(no_mangle)]
extern "C" fn launcher_last_error() -> *const c_char {
    last_error_ptr()
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_count() -> usize {
    model_names().len()
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_name(index: usize) -> *const c_char {
    model_names().get(index).map_or(null(), |c| c.as_ptr())
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_new(name: *const c_char, out: *mut *mut LauncherModel) -> c_int {
    guard(|| {
        if out.is_null() {
            return Err(null_arg("out"));
        }
        // SAFETY: header contract (module docs).
        let name = unsafe { text(name, "name") }?;
        let m = Box::new(LauncherModel::open(name)?);
        // SAFETY: `out` is non-null and writable (header contract).
        unsafe { put(out, Box::into_raw(m), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_from_spec(
    text: *const c_char,
    label: *const c_char,
    out: *mut *mut LauncherModel,
) -> c_int {
    guard(|| {
        if out.is_null() {
            return Err(null_arg("out"));
        }
        // SAFETY: header contract (module docs).
        let text = unsafe { self::text(text, "text") }?;
        // SAFETY: header contract (module docs).
        let label = unsafe { self::text(label, "label") }?;
        let m = Box::new(LauncherModel::from_spec(text, label)?);
        // SAFETY: `out` is non-null and writable (header contract).
        unsafe { put(out, Box::into_raw(m), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_free(model: *mut LauncherModel) {
    if model.is_null() {
        return;
    }
    // SAFETY: `model` came from `Box::into_raw` in `launcher_model_new` and
    // is freed once (header contract).
    let m = unsafe { Box::from_raw(model) };
    // The library may be unloaded after this free: no thread compiling a
    // spec's native code may run on past it.
    launcher_embed::finish_background(&m.model);
    drop(m);
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_sizes(model: *const LauncherModel, out: *mut LauncherSizes) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get(model, "model") }?;
        // SAFETY: as above.
        unsafe { put(out, m.sizes(), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_name_of(
    model: *const LauncherModel,
    kind: c_int,
    index: usize,
    out: *mut *const c_char,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get(model, "model") }?;
        let p = m.name_of(kind, index)?;
        // SAFETY: as above.
        unsafe { put(out, p, "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_set_param(
    model: *mut LauncherModel,
    name: *const c_char,
    value: f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        // SAFETY: as above.
        let name = unsafe { text(name, "name") }?;
        Ok(m.model.set_param(name, value)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_get_param(
    model: *const LauncherModel,
    name: *const c_char,
    out: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get(model, "model") }?;
        // SAFETY: as above.
        let name = unsafe { text(name, "name") }?;
        let v = eval::param(&m.model, name)?;
        // SAFETY: as above.
        unsafe { put(out, v, "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_set_phase(model: *mut LauncherModel, phase: usize) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        Ok(eval::set_phase(&mut m.model, phase)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_get_phase(model: *const LauncherModel, out: *mut usize) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get(model, "model") }?;
        // SAFETY: as above.
        unsafe { put(out, m.model.phase(), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_initial_state(
    model: *const LauncherModel,
    n: usize,
    q: *mut f64,
    qd: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get(model, "model") }?;
        m.check_n(n)?;
        // SAFETY: as above; `q` and `qd` hold `n` values each.
        let (q, qd) = unsafe { (slice_mut(q, n, "q")?, slice_mut(qd, n, "qd")?) };
        Ok(eval::initial_state(&m.model, q, qd)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_mass_matrix_rhs(
    model: *mut LauncherModel,
    t: f64,
    n: usize,
    q: *const f64,
    qd: *const f64,
    a: *mut f64,
    s: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        m.check_n(n)?;
        // SAFETY: as above: `q`, `qd`, `s` hold `n` values, `a` holds `n * n`.
        let (q, qd, a, s) = unsafe {
            (
                slice(q, n, "q")?,
                slice(qd, n, "qd")?,
                slice_mut(a, n * n, "a")?,
                slice_mut(s, n, "s")?,
            )
        };
        Ok(eval::mass_matrix_rhs(&mut m.model, t, q, qd, a, s)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_accelerations(
    model: *mut LauncherModel,
    t: f64,
    n: usize,
    q: *const f64,
    qd: *const f64,
    qdd: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        m.check_n(n)?;
        // SAFETY: as above: each array holds `n` values.
        let (q, qd, qdd) = unsafe {
            (
                slice(q, n, "q")?,
                slice(qd, n, "qd")?,
                slice_mut(qdd, n, "qdd")?,
            )
        };
        Ok(eval::accelerations(&mut m.model, t, q, qd, qdd)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_outputs(
    model: *mut LauncherModel,
    t: f64,
    n: usize,
    q: *const f64,
    qd: *const f64,
    n_outputs: usize,
    out: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        m.check_n(n)?;
        // SAFETY: as above: `q`, `qd` hold `n` values, `out` `n_outputs`.
        let (q, qd, out) = unsafe {
            (
                slice(q, n, "q")?,
                slice(qd, n, "qd")?,
                slice_mut(out, n_outputs, "out")?,
            )
        };
        Ok(eval::outputs(&mut m.model, t, q, qd, out)?)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_model_equilibrium(
    model: *mut LauncherModel,
    t: f64,
    n: usize,
    q_guess: *const f64,
    q: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        m.check_n(n)?;
        // SAFETY: as above: both arrays hold `n` values.
        let (guess, q) = unsafe { (slice(q_guess, n, "q_guess")?, slice_mut(q, n, "q")?) };
        eval::equilibrium(&mut m.model, t, guess, q)?;
        Ok(())
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_launch_options_default(out: *mut LauncherLaunchOptions) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        unsafe { put(out, LauncherLaunchOptions::default(), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_launch(
    model: *mut LauncherModel,
    options: *const LauncherLaunchOptions,
    out: *mut *mut LauncherRun,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let m = unsafe { get_mut(model, "model") }?;
        if out.is_null() {
            return Err(null_arg("out"));
        }
        // SAFETY: as above; a null `options` means the defaults.
        let opts = unsafe { options.as_ref() }.copied().unwrap_or_default();
        let run = Box::new(m.launch(&opts)?);
        // SAFETY: as above.
        unsafe { put(out, Box::into_raw(run), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_free(run: *mut LauncherRun) {
    if run.is_null() {
        return;
    }
    // SAFETY: `run` came from `Box::into_raw` in `launcher_launch` and is
    // freed once (header contract).
    drop(unsafe { Box::from_raw(run) });
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_summary(run: *const LauncherRun, out: *mut LauncherSummary) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above.
        unsafe { put(out, r.summary, "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_summary_json(run: *const LauncherRun, out: *mut *const c_char) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above; the text lives as long as the run.
        unsafe { put(out, r.json.as_ptr(), "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_event(
    run: *const LauncherRun,
    index: usize,
    out: *mut LauncherEvent,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        let e = r.event(index)?;
        // SAFETY: as above.
        unsafe { put(out, e, "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_peak(
    run: *const LauncherRun,
    group: *const c_char,
    name: *const c_char,
    out: *mut LauncherPeak,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above.
        let group = unsafe { text(group, "group") }?;
        // SAFETY: as above.
        let name = unsafe { text(name, "name") }?;
        let p = r.peak(group, name)?;
        // SAFETY: as above.
        unsafe { put(out, p, "out") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_times(run: *const LauncherRun, n_rows: usize, out: *mut f64) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above: `out` holds `n_rows` values.
        let out = unsafe { slice_mut(out, n_rows, "out") }?;
        copy_exact("out", out, &r.launch.rows.times)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_series(
    run: *const LauncherRun,
    name: *const c_char,
    n_rows: usize,
    out: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above.
        let name = unsafe { text(name, "name") }?;
        // SAFETY: as above: `out` holds `n_rows` values.
        let out = unsafe { slice_mut(out, n_rows, "out") }?;
        let v = r.series(name)?;
        copy_exact("out", out, &v)
    })
}

#[unsafe(no_mangle)]
extern "C" fn launcher_run_rest(run: *const LauncherRun, n: usize, q: *mut f64) -> c_int {
    guard(|| {
        // SAFETY: header contract (module docs).
        let r = unsafe { get(run, "run") }?;
        // SAFETY: as above: `q` holds `n` values.
        let q = unsafe { slice_mut(q, n, "q") }?;
        let rest = &r.launch.run.rest.q;
        copy_exact("q", q, rest).map_err(|_| {
            Error::Length {
                what: "n",
                expected: rest.len(),
                got: n,
            }
            .into()
        })
    })
}
