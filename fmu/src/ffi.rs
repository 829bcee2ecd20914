//! The FMI 3.0 C functions (`fmi3Functions.h`, no function prefix): each
//! checks its pointers, turns them into slices and calls the safe
//! [`Instance`] inside `catch_unwind`, so no panic crosses into the
//! importer. Errors go to the importer's log callback and come back as
//! `fmi3Error`; an internal panic as `fmi3Fatal`.
//!
//! Every `unsafe` block here rests on the FMI calling contract: an
//! `fmi3Instance` is a pointer this library returned from an
//! `fmi3Instantiate*` function and that has not been passed to
//! `fmi3FreeInstance`; the importer calls one instance from one thread at a
//! time; a non-null array argument points to as many elements as its size
//! argument says; strings are NUL-terminated.

#![allow(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::null_mut;

use crate::instance::{Fail, Instance, Interface, Res, Status};

/// `fmi3LogMessageCallback`.
type LogFn = unsafe extern "C" fn(*mut c_void, i32, *const c_char, *const c_char);

/// What `fmi3Instance` points to.
struct Handle {
    inst: Instance,
    env: *mut c_void,
    log: Option<LogFn>,
    logging_on: bool,
}

/// Calls the importer's log callback, if there is one. Errors are always
/// logged, other messages only with debug logging on.
fn log_to(log: Option<LogFn>, env: *mut c_void, on: bool, status: Status, cat: &str, msg: &str) {
    let Some(cb) = log else { return };
    if status == Status::Ok && !on {
        return;
    }
    let cat = CString::new(cat).unwrap_or_default();
    let msg = CString::new(msg.replace('\0', " ")).unwrap_or_default();
    // SAFETY: `cb` and `env` are the callback and environment the importer
    // gave at instantiation for exactly this use; both strings outlive the
    // call.
    unsafe { cb(env, status as i32, cat.as_ptr(), msg.as_ptr()) }
}

impl Handle {
    fn log(&self, status: Status, cat: &str, msg: &str) {
        let msg = format!("{}: {msg}", self.inst.name);
        log_to(self.log, self.env, self.logging_on, status, cat, &msg);
    }
}

fn err<T>(message: impl Into<String>) -> Res<T> {
    Err(Fail {
        status: Status::Error,
        message: message.into(),
    })
}

/// Runs `f` on the instance behind `instance`; returns the status.
fn call(instance: *mut c_void, f: impl FnOnce(&mut Handle) -> Res<()>) -> i32 {
    if instance.is_null() {
        return Status::Error as i32;
    }
    let hp = instance.cast::<Handle>();
    // SAFETY: see the module docs: `instance` came from `Box::into_raw` in
    // `instantiate` and is not shared with another thread during the call.
    let result = catch_unwind(AssertUnwindSafe(|| f(unsafe { &mut *hp })));
    // SAFETY: as above; the borrow inside `f` has ended.
    let h = unsafe { &mut *hp };
    match result {
        Ok(Ok(())) => Status::Ok as i32,
        Ok(Err(fail)) => {
            h.log(fail.status, "logStatusError", &fail.message);
            fail.status as i32
        }
        Err(_) => {
            h.log(
                Status::Fatal,
                "logStatusError",
                "internal error (a panic was caught)",
            );
            Status::Fatal as i32
        }
    }
}

/// The `len` elements at `ptr` (an empty slice for `len == 0`).
///
/// # Safety
/// A non-null `ptr` points to `len` initialised values that stay valid and
/// unaliased for `'a`.
unsafe fn slice<'a, T>(ptr: *const T, len: usize, what: &str) -> Res<&'a [T]> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return err(format!("{what} is a null pointer"));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// The `len` writable elements at `ptr`.
///
/// # Safety
/// A non-null `ptr` points to `len` writable values, unaliased for `'a`.
unsafe fn slice_mut<'a, T>(ptr: *mut T, len: usize, what: &str) -> Res<&'a mut [T]> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return err(format!("{what} is a null pointer"));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// Writes `v` to the output argument `ptr`.
///
/// # Safety
/// A non-null `ptr` is valid for writes of a `T`.
unsafe fn put<T>(ptr: *mut T, v: T, what: &str) -> Res<()> {
    if ptr.is_null() {
        return err(format!("{what} is a null pointer"));
    }
    // SAFETY: the caller's contract.
    unsafe { ptr.write(v) };
    Ok(())
}

/// The NUL-terminated UTF-8 string at `p`.
///
/// # Safety
/// A non-null `p` points to a NUL-terminated string valid for `'a`.
unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    // SAFETY: the caller's contract.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| format!("{what} is not UTF-8"))
}

static VERSION: &CStr = c"3.0";

#[unsafe(no_mangle)]
extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetDebugLogging(
    instance: *mut c_void,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> i32 {
    call(instance, |h| {
        h.logging_on = logging_on;
        Ok(())
    })
}

/// Creates an instance; null (after a log message) on failure.
fn instantiate(
    name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    logging_on: bool,
    env: *mut c_void,
    log: Option<LogFn>,
    interface: Interface,
    early_return_allowed: bool,
) -> *mut c_void {
    let made = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: FMI passes NUL-terminated strings (module docs).
        let name = unsafe { text(name, "instanceName") }?;
        // SAFETY: as above.
        let token = unsafe { text(token, "instantiationToken") }?;
        // The resources folder, if the importer gives one (null otherwise).
        let resources = if resource_path.is_null() {
            None
        } else {
            // SAFETY: as above.
            Some(std::path::Path::new(unsafe {
                text(resource_path, "resourcePath")
            }?))
        };
        let mut inst = Instance::with_resources(name, token, interface, resources)
            .map_err(|f| format!("{name}: {}", f.message))?;
        inst.early_return_allowed = early_return_allowed;
        Ok::<_, String>(Box::new(Handle {
            inst,
            env,
            log,
            logging_on,
        }))
    }));
    match made {
        Ok(Ok(h)) => Box::into_raw(h).cast(),
        Ok(Err(msg)) => {
            log_to(log, env, logging_on, Status::Error, "logStatusError", &msg);
            null_mut()
        }
        Err(_) => {
            let msg = "internal error (a panic was caught) while instantiating";
            log_to(log, env, logging_on, Status::Fatal, "logStatusError", msg);
            null_mut()
        }
    }
}

#[unsafe(no_mangle)]
extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogFn>,
) -> *mut c_void {
    instantiate(
        instance_name,
        instantiation_token,
        resource_path,
        logging_on,
        instance_environment,
        log_message,
        Interface::ModelExchange,
        false,
    )
}

#[unsafe(no_mangle)]
extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required_intermediate_variables: *const u32,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: Option<LogFn>,
    _intermediate_update: *mut c_void,
) -> *mut c_void {
    if event_mode_used {
        let msg = "Co-Simulation with Event Mode is not offered (hasEventMode=\"false\")";
        log_to(
            log_message,
            instance_environment,
            logging_on,
            Status::Error,
            "logStatusError",
            msg,
        );
        return null_mut();
    }
    instantiate(
        instance_name,
        instantiation_token,
        resource_path,
        logging_on,
        instance_environment,
        log_message,
        Interface::CoSimulation,
        early_return_allowed,
    )
}

#[unsafe(no_mangle)]
extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogFn>,
    _clock_update: *mut c_void,
    _lock_preemption: *mut c_void,
    _unlock_preemption: *mut c_void,
) -> *mut c_void {
    log_to(
        log_message,
        instance_environment,
        logging_on,
        Status::Error,
        "logStatusError",
        "Scheduled Execution is not offered by this FMU",
    );
    null_mut()
}

#[unsafe(no_mangle)]
extern "C" fn fmi3FreeInstance(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    // SAFETY: `instance` came from `Box::into_raw` in `instantiate` and the
    // importer frees it once (module docs).
    let h = unsafe { Box::from_raw(instance.cast::<Handle>()) };
    // Importers unload the library after the last free (FMPy does): no
    // thread compiling a spec's native code may run on past it.
    launcher_embed::finish_background(h.inst.model());
    drop(h);
}

#[unsafe(no_mangle)]
extern "C" fn fmi3EnterInitializationMode(
    instance: *mut c_void,
    tolerance_defined: bool,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> i32 {
    call(instance, |h| {
        h.inst.enter_initialization_mode(
            tolerance_defined.then_some(tolerance),
            start_time,
            stop_time_defined.then_some(stop_time),
        )
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3ExitInitializationMode(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.exit_initialization_mode())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3EnterEventMode(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.enter_event_mode())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3Terminate(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.terminate())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3Reset(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.reset())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetFloat64(
    instance: *mut c_void,
    vrs: *const u32,
    n_vrs: usize,
    values: *mut f64,
    n_values: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array arguments (module docs).
        let vrs = unsafe { slice(vrs, n_vrs, "valueReferences") }?;
        // SAFETY: as above.
        let values = unsafe { slice_mut(values, n_values, "values") }?;
        h.inst.get_float64(vrs, values)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetFloat64(
    instance: *mut c_void,
    vrs: *const u32,
    n_vrs: usize,
    values: *const f64,
    n_values: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array arguments (module docs).
        let vrs = unsafe { slice(vrs, n_vrs, "valueReferences") }?;
        // SAFETY: as above.
        let values = unsafe { slice(values, n_values, "values") }?;
        h.inst.set_float64(vrs, values)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetBoolean(
    instance: *mut c_void,
    vrs: *const u32,
    n_vrs: usize,
    values: *mut bool,
    n_values: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array arguments (module docs).
        let vrs = unsafe { slice(vrs, n_vrs, "valueReferences") }?;
        // SAFETY: as above.
        let values = unsafe { slice_mut(values, n_values, "values") }?;
        h.inst.get_boolean(vrs, values)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetBoolean(
    instance: *mut c_void,
    vrs: *const u32,
    n_vrs: usize,
    values: *const bool,
    n_values: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array arguments (module docs).
        let vrs = unsafe { slice(vrs, n_vrs, "valueReferences") }?;
        // SAFETY: as above.
        let values = unsafe { slice(values, n_values, "values") }?;
        h.inst.set_boolean(vrs, values)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetInt64(
    instance: *mut c_void,
    vrs: *const u32,
    n_vrs: usize,
    values: *mut i64,
    n_values: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array arguments (module docs).
        let vrs = unsafe { slice(vrs, n_vrs, "valueReferences") }?;
        // SAFETY: as above.
        let values = unsafe { slice_mut(values, n_values, "values") }?;
        h.inst.get_int64(vrs, values)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetInt64(
    instance: *mut c_void,
    _vrs: *const u32,
    n_vrs: usize,
    _values: *const i64,
    _n_values: usize,
) -> i32 {
    call(instance, |_| {
        if n_vrs == 0 {
            Ok(())
        } else {
            err("the only Int64/Enumeration variable, phase, is computed and cannot be set")
        }
    })
}

/// Get and set functions of a type this FMU has no variables of: fine for
/// zero value references, an error otherwise.
macro_rules! no_variables_of_type {
    ($get:ident, $set:ident, $t:ty, $name:literal) => {
        #[unsafe(no_mangle)]
        extern "C" fn $get(
            instance: *mut c_void,
            _vrs: *const u32,
            n_vrs: usize,
            _values: *mut $t,
            _n_values: usize,
        ) -> i32 {
            call(instance, |_| {
                if n_vrs == 0 {
                    Ok(())
                } else {
                    err(concat!("this FMU has no ", $name, " variables"))
                }
            })
        }
        #[unsafe(no_mangle)]
        extern "C" fn $set(
            instance: *mut c_void,
            _vrs: *const u32,
            n_vrs: usize,
            _values: *const $t,
            _n_values: usize,
        ) -> i32 {
            call(instance, |_| {
                if n_vrs == 0 {
                    Ok(())
                } else {
                    err(concat!("this FMU has no ", $name, " variables"))
                }
            })
        }
    };
}

no_variables_of_type!(fmi3GetFloat32, fmi3SetFloat32, f32, "Float32");
no_variables_of_type!(fmi3GetInt8, fmi3SetInt8, i8, "Int8");
no_variables_of_type!(fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8");
no_variables_of_type!(fmi3GetInt16, fmi3SetInt16, i16, "Int16");
no_variables_of_type!(fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16");
no_variables_of_type!(fmi3GetInt32, fmi3SetInt32, i32, "Int32");
no_variables_of_type!(fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32");
no_variables_of_type!(fmi3GetUInt64, fmi3SetUInt64, u64, "UInt64");
no_variables_of_type!(fmi3GetString, fmi3SetString, *const c_char, "String");

#[unsafe(no_mangle)]
extern "C" fn fmi3GetBinary(
    instance: *mut c_void,
    _vrs: *const u32,
    n_vrs: usize,
    _value_sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> i32 {
    call(instance, |_| {
        if n_vrs == 0 {
            Ok(())
        } else {
            err("this FMU has no Binary variables")
        }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetBinary(
    instance: *mut c_void,
    _vrs: *const u32,
    n_vrs: usize,
    _value_sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> i32 {
    call(instance, |_| {
        if n_vrs == 0 {
            Ok(())
        } else {
            err("this FMU has no Binary variables")
        }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetClock(
    instance: *mut c_void,
    _vrs: *const u32,
    n_vrs: usize,
    _values: *mut bool,
) -> i32 {
    call(instance, |_| {
        if n_vrs == 0 {
            Ok(())
        } else {
            err("this FMU has no Clock variables")
        }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetClock(
    instance: *mut c_void,
    _vrs: *const u32,
    n_vrs: usize,
    _values: *const bool,
) -> i32 {
    call(instance, |_| {
        if n_vrs == 0 {
            Ok(())
        } else {
            err("this FMU has no Clock variables")
        }
    })
}

/// A function this FMU does not provide (its capability flag in the
/// description is false, or it belongs to an interface it does not offer).
macro_rules! not_provided {
    ($name:ident ( $($arg:ident : $t:ty),* )) => {
        #[unsafe(no_mangle)]
        extern "C" fn $name(instance: *mut c_void, $($arg: $t),*) -> i32 {
            $(let _ = $arg;)*
            call(instance, |_| err(concat!(stringify!($name), " is not provided by this FMU")))
        }
    };
}

not_provided!(fmi3GetNumberOfVariableDependencies(vr: u32, n: *mut usize));
not_provided!(fmi3GetVariableDependencies(
    dependent: u32,
    element_indices_of_dependent: *mut usize,
    independents: *mut u32,
    element_indices_of_independents: *mut usize,
    dependency_kinds: *mut i32,
    n_dependencies: usize
));
not_provided!(fmi3GetFMUState(state: *mut *mut c_void));
not_provided!(fmi3SetFMUState(state: *mut c_void));
not_provided!(fmi3FreeFMUState(state: *mut *mut c_void));
not_provided!(fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize));
not_provided!(fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize));
not_provided!(fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void));
not_provided!(fmi3GetDirectionalDerivative(
    unknowns: *const u32,
    n_unknowns: usize,
    knowns: *const u32,
    n_knowns: usize,
    seed: *const f64,
    n_seed: usize,
    sensitivity: *mut f64,
    n_sensitivity: usize
));
not_provided!(fmi3GetAdjointDerivative(
    unknowns: *const u32,
    n_unknowns: usize,
    knowns: *const u32,
    n_knowns: usize,
    seed: *const f64,
    n_seed: usize,
    sensitivity: *mut f64,
    n_sensitivity: usize
));
not_provided!(fmi3EnterConfigurationMode());
not_provided!(fmi3ExitConfigurationMode());
not_provided!(fmi3GetIntervalDecimal(
    vrs: *const u32,
    n_vrs: usize,
    intervals: *mut f64,
    qualifiers: *mut i32
));
not_provided!(fmi3GetIntervalFraction(
    vrs: *const u32,
    n_vrs: usize,
    counters: *mut u64,
    resolutions: *mut u64,
    qualifiers: *mut i32
));
not_provided!(fmi3GetShiftDecimal(vrs: *const u32, n_vrs: usize, shifts: *mut f64));
not_provided!(fmi3GetShiftFraction(
    vrs: *const u32,
    n_vrs: usize,
    counters: *mut u64,
    resolutions: *mut u64
));
not_provided!(fmi3SetIntervalDecimal(vrs: *const u32, n_vrs: usize, intervals: *const f64));
not_provided!(fmi3SetIntervalFraction(
    vrs: *const u32,
    n_vrs: usize,
    counters: *const u64,
    resolutions: *const u64
));
not_provided!(fmi3SetShiftDecimal(vrs: *const u32, n_vrs: usize, shifts: *const f64));
not_provided!(fmi3SetShiftFraction(
    vrs: *const u32,
    n_vrs: usize,
    counters: *const u64,
    resolutions: *const u64
));
not_provided!(fmi3GetOutputDerivatives(
    vrs: *const u32,
    n_vrs: usize,
    orders: *const i32,
    values: *mut f64,
    n_values: usize
));
not_provided!(fmi3ActivateModelPartition(clock: u32, activation_time: f64));

#[unsafe(no_mangle)]
extern "C" fn fmi3EvaluateDiscreteStates(instance: *mut c_void) -> i32 {
    // No clocked or discrete states: nothing to evaluate.
    call(instance, |_| Ok(()))
}

#[unsafe(no_mangle)]
extern "C" fn fmi3UpdateDiscreteStates(
    instance: *mut c_void,
    discrete_states_need_update: *mut bool,
    terminate_simulation: *mut bool,
    nominals_changed: *mut bool,
    values_changed: *mut bool,
    next_event_time_defined: *mut bool,
    next_event_time: *mut f64,
) -> i32 {
    call(instance, |h| {
        let up = h.inst.update_discrete_states()?;
        if !up.fired.is_empty() {
            h.log(
                Status::Ok,
                "logEvents",
                &format!(
                    "events {:?} at t = {} (phase now `{}`)",
                    up.fired,
                    h.inst.time(),
                    h.inst.model().info().phase_name(h.inst.model().phase()),
                ),
            );
        }
        if up.terminate_simulation {
            h.log(
                Status::Ok,
                "logEvents",
                "the run ends here (terminateSimulation)",
            );
        }
        // SAFETY: FMI output arguments (module docs).
        unsafe {
            put(
                discrete_states_need_update,
                up.discrete_states_need_update,
                "discreteStatesNeedUpdate",
            )?;
            put(
                terminate_simulation,
                up.terminate_simulation,
                "terminateSimulation",
            )?;
            put(
                nominals_changed,
                up.nominals_changed,
                "nominalsOfContinuousStatesChanged",
            )?;
            put(
                values_changed,
                up.values_changed,
                "valuesOfContinuousStatesChanged",
            )?;
            put(
                next_event_time_defined,
                up.next_event_time.is_some(),
                "nextEventTimeDefined",
            )?;
            put(
                next_event_time,
                up.next_event_time.unwrap_or(0.0),
                "nextEventTime",
            )
        }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3EnterContinuousTimeMode(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.enter_continuous_time_mode())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3CompletedIntegratorStep(
    instance: *mut c_void,
    _no_set_fmu_state_prior: bool,
    enter_event_mode: *mut bool,
    terminate_simulation: *mut bool,
) -> i32 {
    call(instance, |h| {
        let (event, terminate) = h.inst.completed_integrator_step()?;
        // SAFETY: FMI output arguments (module docs).
        unsafe {
            put(enter_event_mode, event, "enterEventMode")?;
            put(terminate_simulation, terminate, "terminateSimulation")
        }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetTime(instance: *mut c_void, time: f64) -> i32 {
    call(instance, |h| h.inst.set_time(time))
}

#[unsafe(no_mangle)]
extern "C" fn fmi3SetContinuousStates(instance: *mut c_void, x: *const f64, nx: usize) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array argument (module docs).
        let x = unsafe { slice(x, nx, "continuousStates") }?;
        h.inst.set_continuous_states(x)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: *mut c_void,
    dx: *mut f64,
    nx: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array argument (module docs).
        let dx = unsafe { slice_mut(dx, nx, "derivatives") }?;
        h.inst.get_derivatives(dx)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetEventIndicators(instance: *mut c_void, z: *mut f64, nz: usize) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array argument (module docs).
        let z = unsafe { slice_mut(z, nz, "eventIndicators") }?;
        h.inst.get_event_indicators(z)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetContinuousStates(instance: *mut c_void, x: *mut f64, nx: usize) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array argument (module docs).
        let x = unsafe { slice_mut(x, nx, "continuousStates") }?;
        h.inst.get_continuous_states(x)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: *mut c_void,
    x: *mut f64,
    nx: usize,
) -> i32 {
    call(instance, |h| {
        // SAFETY: FMI array argument (module docs).
        let x = unsafe { slice_mut(x, nx, "nominals") }?;
        h.inst.get_nominals(x)
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetNumberOfEventIndicators(instance: *mut c_void, n: *mut usize) -> i32 {
    call(instance, |h| {
        let v = h.inst.n_event_indicators();
        // SAFETY: FMI output argument (module docs).
        unsafe { put(n, v, "nEventIndicators") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3GetNumberOfContinuousStates(instance: *mut c_void, n: *mut usize) -> i32 {
    call(instance, |h| {
        let v = h.inst.n_states();
        // SAFETY: FMI output argument (module docs).
        unsafe { put(n, v, "nContinuousStates") }
    })
}

#[unsafe(no_mangle)]
extern "C" fn fmi3EnterStepMode(instance: *mut c_void) -> i32 {
    call(instance, |h| h.inst.enter_step_mode())
}

#[unsafe(no_mangle)]
extern "C" fn fmi3DoStep(
    instance: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> i32 {
    call(instance, |h| {
        let r = h
            .inst
            .do_step(current_communication_point, communication_step_size)?;
        if r.terminate_simulation {
            h.log(
                Status::Ok,
                "logEvents",
                &format!(
                    "the run ends at t = {} (terminateSimulation)",
                    r.last_successful_time
                ),
            );
        }
        // SAFETY: FMI output arguments (module docs).
        unsafe {
            put(event_handling_needed, false, "eventHandlingNeeded")?;
            put(
                terminate_simulation,
                r.terminate_simulation,
                "terminateSimulation",
            )?;
            put(early_return, r.early_return, "earlyReturn")?;
            put(
                last_successful_time,
                r.last_successful_time,
                "lastSuccessfulTime",
            )
        }
    })
}
