//! Any spec, run without a rebuild: a model derived in-process from a spec
//! file and evaluated on its tapes, a [`launcher_core::Model`] like every
//! built-in model.
//!
//! [`load`] reads, validates and lowers a spec (errors name the file, line
//! and column) and compiles the tape of every generated function into a
//! [`Program`]; the result is a [`Model`] whose equations are
//! [`SpecEquations`]: the same trait, the same runtime, the same phase
//! machine as the generated code, with the number of coordinates known at
//! run time.
//!
//! ```no_run
//! use launcher::core::{simulate, Integrator, SimOptions};
//!
//! let mut model = launcher::spec_model::load("model-spec/pendulum.toml".as_ref())?;
//! let opts = SimOptions::new(Integrator::Rk4 { h: 1e-3 }, 1.0);
//! let (q, qd) = model.initial_state();
//! let record = simulate(&mut model, 0.0, &q, &qd, &opts).expect("runs");
//! assert!(record.len() > 1000);
//! # Ok::<(), codegen::spec::SpecError>(())
//! ```
//!
//! # Bit for bit the generated model
//!
//! The tapes are those the code generator writes as Rust, and the
//! interpreter performs the same IEEE operations in the same order
//! ([`codegen::tape`]), so the model of a shipped spec computes what the
//! compiled model computes, to the last bit, and a launch on it gives the
//! same record (`tests/it/spec_model.rs`).
//!
//! # Evaluation: the interpreter, then native code
//!
//! Every tape of every phase can run on the interpreter ([`Program`]) or
//! as native code ([`launcher_jit`], Cranelift, no `rustc`): the same
//! IEEE operations in the same order, so the same bits
//! (`tests/it/tape_bit_exact.rs`), whichever runs when. The [`Engine`]
//! decides which runs when (the environment variable `LAUNCHER_TAPE`
//! chooses it at every door, [`Engine::from_env`]):
//!
//! - [`Engine::Tiered`] (the default, `tiered`): every function starts on
//!   the interpreter, and one background thread compiles the native code
//!   ([`Compiled::compile_in_background`]; the step functions of a launch
//!   first, [`Compiled::background_order`]) in two passes: every function
//!   as quick code first ([`Tier::Quick`]: compiled about five times
//!   faster, A + S about twice the optimized code's time, still ahead of
//!   the interpreter), then every function again as optimized
//!   code ([`Tier::Optimized`]). An evaluation takes the optimized code if
//!   it is ready, else the quick code if that is ready, else the
//!   interpreter (one or two atomic loads, no lock, no allocation) and
//!   runs it from then on ([`Compiled::tier`] says which). A short run is
//!   over before the compilation, a longer one switches on the way, and
//!   neither waits for the compiler.
//! - [`Engine::Native`] (`jit`): the functions of a launch ([`LAUNCH`])
//!   compiled before the model is returned (in parallel), the others when
//!   first evaluated; optimized code only.
//! - [`Engine::Interpreter`] (`interp`): the interpreter only.
//!
//! Native code reads the time and the state from one input array (the
//! parameters and precomputed values are written there when a parameter
//! changes) and stores its outputs straight into the caller's slices. On
//! the interpreter each function of each phase has its own register file,
//! made when the model is made (with the tiered engine, for every function
//! whose native code is not ready then) and refilled when a parameter
//! changes; an evaluation writes the state into it and runs the program.
//! A function once native stays native (quick code is replaced by
//! optimized code only), and a file once made stays, so a switch
//! allocates nothing. A tape that cannot be compiled (an
//! architecture without native code, say) runs on the interpreter, and
//! [`Compiled::note`] says why. Neither allocates during an evaluation.
//! The description ([`ModelInfo`]) is made once per load from the spec's
//! AST and shared by every copy; nothing is leaked.
//!
//! The background thread holds the compiled spec weakly: it stops once the
//! last model of the spec is dropped, and it writes nothing but native
//! code, so the process may exit while it compiles. Every copy of a model
//! (the copies of a study on many threads) shares the one compilation. A
//! library that may be unloaded once its models are freed (the C
//! interface, the FMU) waits for the thread first
//! ([`Compiled::join_background`]).

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock, Weak};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use codegen::emit::{Function, TapePlan};
use codegen::lower::Lowered;
use codegen::spec::{Loc, SpecError};
use codegen::tape::{Dims, Operand, Program, Tape};
use launcher_core::{Equations, Model, ModelInfo};
use launcher_jit::Native;
/// The tiers of native code ([`Compiled::tier`], [`Compiled::quick`]).
pub use launcher_jit::Tier;
use rayon::prelude::*;

/// How the tapes of a spec are evaluated. Every engine computes the same
/// bits (the interpreter and the native code perform the same IEEE
/// operations in the same order), so the choice changes how soon and how
/// fast a model runs, never what it computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Engine {
    /// Every function starts on the interpreter while one background
    /// thread compiles the native code (the step functions of every phase
    /// first, then the rest of a launch's: [`Compiled::background_order`]),
    /// every function as quick code ([`Tier::Quick`]) first, then every
    /// function again as optimized code ([`Tier::Optimized`]); each
    /// function switches to the best code that is ready as soon as it is
    /// (the default).
    #[default]
    Tiered,
    /// Native code for the functions of a launch ([`LAUNCH`]) compiled
    /// before the model is made (in parallel), the others on first use;
    /// optimized code only ([`Tier::Optimized`]); the interpreter for a
    /// tape that cannot be compiled.
    Native,
    /// The interpreter ([`Program`]) for every tape.
    Interpreter,
}

/// The environment variable that chooses the [`Engine`] of [`load`] and
/// [`from_source`] (every door: the program, C, Python, the FMU):
/// `tiered` (the default), `jit` or `interp`.
pub const ENGINE_VAR: &str = "LAUNCHER_TAPE";

impl Engine {
    /// The engine named by [`ENGINE_VAR`]: [`Engine::Tiered`] when it is
    /// unset, empty or `tiered`, [`Engine::Native`] for `jit`,
    /// [`Engine::Interpreter`] for `interp`; an error naming the variable
    /// and the accepted values for any other value.
    pub fn from_env() -> Result<Engine, SpecError> {
        let value = std::env::var_os(ENGINE_VAR).unwrap_or_default();
        match value.to_str() {
            Some("" | "tiered") => Ok(Engine::Tiered),
            Some("jit") => Ok(Engine::Native),
            Some("interp") => Ok(Engine::Interpreter),
            _ => Err(SpecError::new(
                &format!("environment variable {ENGINE_VAR}"),
                Loc::START,
                format!(
                    "{:?} is no tape engine: expected `tiered` (the interpreter until native \
                     code compiled in the background is ready, the default), `jit` (native \
                     code compiled before the run) or `interp` (the interpreter)",
                    value
                ),
            )),
        }
    }
}

/// The functions a launch evaluates (the static equilibrium, the physics
/// check of its start and rest states, then the steps, [`STEP`]): with
/// [`Engine::Native`] compiled to native code when a spec is loaded, so
/// that a launch allocates nothing for them and no step waits for a
/// compilation; with [`Engine::Tiered`] compiled first by the background
/// thread ([`Compiled::background_order`]). The others are compiled on
/// first use ([`Engine::Native`]) or after these ([`Engine::Tiered`]).
pub const LAUNCH: [Function; 8] = [
    Function::PotentialEnergy,
    Function::PotentialGradient,
    Function::PotentialHessian,
    Function::MassMatrix,
    Function::Dissipation,
    Function::MassMatrixRhs,
    Function::Events,
    Function::Outputs,
];

/// The functions a step of a launch evaluates, in the order it first
/// needs them: the derivative (`A` and `S`), the event functions, the
/// outputs of a row.
pub const STEP: [Function; 3] = [Function::MassMatrixRhs, Function::Events, Function::Outputs];

/// What a loaded spec is, shared by every model made from it: its
/// derivation, its description and the compiled tapes.
///
/// The tapes and the interpreter's programs of the functions of a launch
/// ([`LAUNCH`]) are made with it; those of the others (the Jacobians, the
/// right-hand side alone, the kinetic energy, the generalized forces:
/// about three quarters of the launcher's operations) when first asked
/// for, once, by whichever thread asks first. A launch never asks for
/// them, so its steps never wait for one.
#[derive(Debug)]
pub struct Compiled {
    lowered: Lowered,
    info: Arc<ModelInfo>,
    dims: Dims,
    plan: TapePlan,
    /// Per set of equations, the tape of every [`Function`] (by its
    /// index), made once.
    tapes: Vec<Vec<OnceLock<Tape>>>,
    precompute: Program,
    /// Per set of equations, the program of every [`Function`] (by its
    /// index), made once.
    programs: Vec<Vec<OnceLock<Program>>>,
    /// Per set of equations, the optimized native code of every
    /// [`Function`] ([`Tier::Optimized`]): made once, by whichever thread
    /// asks first; `None` where it is not made.
    natives: Vec<Vec<OnceLock<Option<Native>>>>,
    /// Per set of equations, the quick native code of every [`Function`]
    /// ([`Tier::Quick`], [`Engine::Tiered`] only, what runs until the
    /// optimized code is ready): made once; `None` where it is not made
    /// (and from the start with another engine).
    quick: Vec<Vec<OnceLock<Option<Native>>>>,
    /// The engine asked for.
    engine: Engine,
    /// The thread compiling native code in the background
    /// ([`Engine::Tiered`]).
    background: Mutex<Background>,
    /// Why some tape runs on the interpreter although native code was
    /// asked for (the first failure).
    note: OnceLock<String>,
    /// Time spent compiling native code, in nanoseconds, per tier
    /// ([`Tier::ALL`]'s order; all functions, summed over threads).
    jit_nanos: [AtomicU64; 2],
    /// Set by [`Compiled::compile_launch`]: from then on a function not
    /// compiled yet is compiled on its first use, as with
    /// [`Engine::Native`], and the background thread stops.
    eager: AtomicBool,
}

/// The state of the background compilation of a [`Compiled`].
#[derive(Debug)]
enum Background {
    /// Not started yet ([`Engine::Tiered`] on a machine with native code).
    Idle,
    /// Compiling, or done but not joined.
    Running(JoinHandle<()>),
    /// Joined, or it could not start, or it is never to run (another
    /// engine, or no native code on this machine).
    Over,
}

impl Compiled {
    /// Compiles the tapes of a lowered spec for the default engine
    /// ([`Engine::Tiered`]; see [`Compiled::with_engine`]).
    pub fn new(lowered: Lowered) -> Compiled {
        Compiled::with_engine(lowered, Engine::default())
    }

    /// Compiles the tapes of a lowered spec for `engine`: the tapes and the
    /// interpreter's programs (the reference, and the fallback) of a
    /// launch's functions of every phase now, in parallel, the others on
    /// first use ([`Compiled::program`]); with
    /// [`Engine::Native`], the functions of a launch ([`LAUNCH`]) of every
    /// phase are compiled to native code now, in parallel, and every other
    /// when it is first evaluated ([`Compiled::native`]), so a run pays
    /// only for the functions it uses and no step allocates. With
    /// [`Engine::Tiered`] nothing is compiled yet: the background thread is
    /// started by [`Compiled::compile_in_background`], which
    /// [`Compiled::model`] calls.
    pub fn with_engine(lowered: Lowered, engine: Engine) -> Compiled {
        let gm = &lowered.model;
        let plan = TapePlan::new(&lowered.cas, gm);
        let pre_tape = plan.precompute(&lowered.cas);
        let dims = Dims {
            params: gm.info.params.len(),
            pre: pre_tape.outputs,
            coords: gm.dim(),
        };
        let precompute = Program::new(
            &pre_tape,
            Dims {
                pre: 0,
                coords: 0,
                ..dims
            },
        );
        let sets = plan.phases();
        fn unmade<T>(sets: usize) -> Vec<Vec<OnceLock<T>>> {
            let row = || (Function::ALL.iter()).map(|_| OnceLock::new()).collect();
            (0..sets).map(|_| row()).collect()
        }
        let (tapes, programs) = (unmade(sets), unmade(sets));
        let note = OnceLock::new();
        let native = match engine {
            Engine::Native | Engine::Tiered => match launcher_jit::available() {
                Ok(()) => true,
                Err(e) => {
                    let _ = note.set(format!(
                        "native code not made ({e}); running on the interpreter"
                    ));
                    false
                }
            },
            Engine::Interpreter => false,
        };
        let locks = |made: bool| -> Vec<Vec<OnceLock<Option<Native>>>> {
            (0..sets)
                .map(|_| {
                    (Function::ALL.iter())
                        .map(|_| match made {
                            true => OnceLock::new(),
                            false => OnceLock::from(None),
                        })
                        .collect()
                })
                .collect()
        };
        let natives = locks(native);
        // Quick code is the tiered engine's alone.
        let quick = locks(native && engine == Engine::Tiered);
        let background = match (engine, native) {
            (Engine::Tiered, true) => Background::Idle,
            _ => Background::Over,
        };
        let compiled = Compiled {
            info: Arc::new(gm.info.clone()),
            dims,
            plan,
            tapes,
            precompute,
            programs,
            natives,
            quick,
            engine,
            background: Mutex::new(background),
            note,
            jit_nanos: [AtomicU64::new(0), AtomicU64::new(0)],
            eager: AtomicBool::new(false),
            lowered,
        };
        // The tapes and programs of a launch's functions, in parallel: with
        // the derivation, most of what loading a spec costs.
        let launch: Vec<(usize, Function)> =
            ((0..sets).flat_map(|s| LAUNCH.map(|f| (s, f)))).collect();
        launch.par_iter().for_each(|&(s, f)| {
            compiled.program(s, f);
        });
        if native && engine == Engine::Native {
            // The functions of a launch, compiled now (in parallel): the
            // others on first use.
            compiled.compile_launch();
        }
        compiled
    }

    /// Compiles now, in parallel (rayon's pool), the native code of the
    /// functions of a launch ([`LAUNCH`]) of every set that is not made
    /// yet; returns when all are made (or known not to be). With
    /// [`Engine::Tiered`] the background thread's work and this call's are
    /// shared (each function compiled once, a function the thread is
    /// compiling waited for): what a study of many launches on every core
    /// calls before its first launch, since on a busy machine its
    /// threads would otherwise run their first launches on the
    /// interpreter while one thread compiles. Optimized code only (no
    /// quick code: a study's launches are many, the compile time is paid
    /// once). Afterwards the model is one of [`Engine::Native`]: a
    /// function without optimized code is compiled on its first use (even
    /// where its quick code is ready), and the background thread stops
    /// after the function it is compiling (a study would not use the
    /// others). On the
    /// interpreter (or where no native code is made) it compiles nothing.
    pub fn compile_launch(&self) {
        self.eager.store(true, Ordering::Relaxed);
        let sets = 0..self.natives.len();
        let launch: Vec<(usize, Function)> = (sets.flat_map(|s| LAUNCH.map(|f| (s, f)))).collect();
        launch.par_iter().for_each(|&(s, f)| {
            self.native(s, f);
        });
    }

    /// The engine the tapes were compiled for.
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// The order in which the background thread compiles the functions
    /// ([`Engine::Tiered`]; in each of its two passes, the quick code's and
    /// the optimized code's): the functions a step evaluates ([`STEP`]) of
    /// every set, the phases in their order (a launch starts in the first
    /// and runs through the others in turn); then the rest of a launch's
    /// ([`LAUNCH`]: the equilibrium and the physics check) of every set;
    /// then every other function of every set. The step functions come
    /// first although the equilibrium is evaluated before them, because
    /// the equilibrium is over on the interpreter long before its code
    /// would be ready, and the steps are where a launch spends its time.
    pub fn background_order(&self) -> Vec<(usize, Function)> {
        let sets = 0..self.natives.len();
        let step = sets.clone().flat_map(|s| STEP.map(|f| (s, f)));
        let launch = sets.clone().flat_map(|s| {
            (LAUNCH.into_iter())
                .filter(|f| !STEP.contains(f))
                .map(move |f| (s, f))
        });
        let rest = sets.flat_map(|s| {
            (Function::ALL.into_iter())
                .filter(|f| !LAUNCH.contains(f))
                .map(move |f| (s, f))
        });
        step.chain(launch).chain(rest).collect()
    }

    /// Starts the one thread that compiles every function to native code
    /// in the background (with [`Engine::Tiered`], once; nothing
    /// otherwise): every function as quick code ([`Compiled::quick`]) in
    /// [`Compiled::background_order`] (one whose optimized code is made
    /// already is skipped), then every function as optimized code
    /// ([`Compiled::native`]) in the same order. The thread holds the
    /// compiled spec weakly: once every model of it is dropped (or
    /// [`Compiled::compile_launch`] was called), it stops after the
    /// function it is compiling. It writes nothing but the
    /// native code of the functions, so the process may exit while it
    /// runs. Should no thread start, the functions stay on the interpreter
    /// and [`Compiled::note`] says why.
    pub fn compile_in_background(self: &Arc<Self>) {
        let mut state = self.background.lock().unwrap_or_else(|e| e.into_inner());
        if !matches!(*state, Background::Idle) {
            return;
        }
        let order = self.background_order();
        let weak: Weak<Compiled> = Arc::downgrade(self);
        let spawned = std::thread::Builder::new()
            .name("launcher-jit".into())
            .spawn(move || {
                for tier in Tier::ALL {
                    for &(set, f) in &order {
                        let Some(c) = weak.upgrade() else { return };
                        if c.eager.load(Ordering::Relaxed) {
                            return;
                        }
                        match tier {
                            Tier::Quick if c.ready(set, f).is_none() => {
                                c.quick(set, f);
                            }
                            Tier::Quick => {}
                            Tier::Optimized => {
                                c.native(set, f);
                            }
                        }
                    }
                }
            });
        *state = match spawned {
            Ok(handle) => Background::Running(handle),
            Err(e) => {
                let _ = self.note.set(format!(
                    "no thread to compile native code in ({e}); running on the interpreter"
                ));
                Background::Over
            }
        };
    }

    /// Waits until the background compilation (if one was started) has
    /// ended and its thread has exited: every function is then compiled
    /// as optimized code (or known not to be; after
    /// [`Compiled::compile_launch`], those of a launch, the others on first
    /// use), and no thread runs on this spec's behalf.
    /// A library that may be unloaded once its last model is freed (the C
    /// interface, the FMU) calls this before freeing a model.
    pub fn join_background(&self) {
        let handle = {
            let mut state = self.background.lock().unwrap_or_else(|e| e.into_inner());
            match std::mem::replace(&mut *state, Background::Over) {
                Background::Running(h) => Some(h),
                other => {
                    *state = other;
                    None
                }
            }
        };
        if let Some(h) = handle {
            // A panic of the compiler leaves the functions it did not
            // finish on the interpreter; it is no error of the model's.
            let _ = h.join();
        }
    }

    /// Why some function runs on the interpreter although native code was
    /// asked for (the first failure), if one does: known when the spec is
    /// loaded if this machine makes no native code, else once the function
    /// is compiled.
    pub fn note(&self) -> Option<&str> {
        self.note.get().map(String::as_str)
    }

    /// Whether every function of every phase runs as optimized native
    /// code (compiling those not compiled yet, or waiting for the
    /// background thread to finish the one it compiles).
    pub fn is_native(&self) -> bool {
        (0..self.natives.len())
            .all(|set| Function::ALL.iter().all(|&f| self.native(set, f).is_some()))
    }

    /// The optimized native code ([`Tier::Optimized`]) of `f` in the set
    /// of equations `set`: compiled on the first call (once, whichever
    /// thread asks first; a call while another thread compiles it waits
    /// for that), `None` on the interpreter or where it could not be made
    /// ([`Compiled::note`]).
    pub fn native(&self, set: usize, f: Function) -> Option<&Native> {
        self.natives[set][f.index()]
            .get_or_init(|| self.compile(set, f, Tier::Optimized))
            .as_ref()
    }

    /// The quick native code ([`Tier::Quick`]) of `f` in `set`, what a
    /// tiered model runs until the optimized code is ready: compiled on
    /// the first call as [`Compiled::native`] is; `None` where it is not
    /// made: with another engine than [`Engine::Tiered`] (which compile
    /// optimized code only), on a machine without native code, or where
    /// it could not be made ([`Compiled::note`]).
    pub fn quick(&self, set: usize, f: Function) -> Option<&Native> {
        self.quick[set][f.index()]
            .get_or_init(|| self.compile(set, f, Tier::Quick))
            .as_ref()
    }

    /// Compiles `f` of `set` for `tier`, adds the time to
    /// [`Compiled::jit_time`], and notes a failure.
    fn compile(&self, set: usize, f: Function, tier: Tier) -> Option<Native> {
        let split = match f {
            Function::MassMatrixRhs => self.dims.coords * self.dims.coords,
            _ => usize::MAX,
        };
        let start = Instant::now();
        let r = Native::compile_tier(self.tape(set, f), self.dims, split, tier);
        let nanos = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.jit_nanos[tier_index(tier)].fetch_add(nanos, Ordering::Relaxed);
        r.map_err(|e| {
            let _ = self.note.set(format!(
                "{tier} native code of {f} not made ({e}); running on the interpreter"
            ));
        })
        .ok()
    }

    /// The optimized native code of `f` in `set` if it is ready now,
    /// without waiting or compiling: `Some(None)` where it will not be
    /// made, `None` where it is not made yet.
    pub fn ready(&self, set: usize, f: Function) -> Option<Option<&Native>> {
        self.natives[set][f.index()].get().map(Option::as_ref)
    }

    /// The quick code of the function of index `k` in `set` if it is
    /// ready now (one atomic load, no lock, no allocation).
    #[inline]
    fn quick_ready(&self, set: usize, k: usize) -> Option<&Native> {
        self.quick[set][k].get().and_then(Option::as_ref)
    }

    /// The best native code of the function of index `k` in `set` that is
    /// ready now, without waiting or compiling: the optimized code, else
    /// the quick code, else none.
    fn best_ready(&self, set: usize, k: usize) -> Option<&Native> {
        match self.natives[set][k].get() {
            Some(Some(n)) => Some(n),
            _ => self.quick_ready(set, k),
        }
    }

    /// Which tier of native code is ready for `f` in `set` (looking only:
    /// compiling nothing, waiting for nothing): the optimized code if it
    /// is ready, else the quick code if that is; `None` where neither is.
    /// What an evaluation runs now, but with [`Engine::Native`] (or after
    /// [`Compiled::compile_launch`]), where an evaluation of a function
    /// without optimized code compiles it first.
    pub fn tier(&self, set: usize, f: Function) -> Option<Tier> {
        self.best_ready(set, f.index()).map(Native::tier)
    }

    /// Time spent compiling native code so far (summed over the functions
    /// compiled and both tiers; zero on the interpreter).
    pub fn jit_time(&self) -> Duration {
        Tier::ALL.iter().map(|&t| self.jit_time_of(t)).sum()
    }

    /// Time spent compiling native code of `tier` so far (summed over the
    /// functions compiled; zero for [`Tier::Quick`] with another engine
    /// than [`Engine::Tiered`]).
    pub fn jit_time_of(&self, tier: Tier) -> Duration {
        Duration::from_nanos(self.jit_nanos[tier_index(tier)].load(Ordering::Relaxed))
    }

    /// The derivation the model was compiled from.
    pub fn lowered(&self) -> &Lowered {
        &self.lowered
    }

    /// The description.
    pub fn info(&self) -> &Arc<ModelInfo> {
        &self.info
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.dims.coords
    }

    /// The tape of `f` in the set of equations `set`, the one the program
    /// and the native code are compiled from (made on the first call).
    pub fn tape(&self, set: usize, f: Function) -> &Tape {
        self.tapes[set][f.index()].get_or_init(|| self.plan.tape(&self.lowered.cas, set, f))
    }

    /// The program of `f` in the set of equations `set` (made on the
    /// first call).
    pub fn program(&self, set: usize, f: Function) -> &Program {
        self.programs[set][f.index()].get_or_init(|| Program::new(self.tape(set, f), self.dims))
    }

    /// Number of sets of equations (phases).
    pub fn sets(&self) -> usize {
        self.programs.len()
    }

    /// A model of these equations, with the default parameters, in its
    /// first phase; starts the background compilation if it is not
    /// running yet ([`Compiled::compile_in_background`]).
    pub fn model(self: &Arc<Self>) -> Model {
        self.compile_in_background();
        Model::new(SpecEquations::new(self.clone()))
    }
}

/// The index of `tier` in [`Tier::ALL`].
fn tier_index(tier: Tier) -> usize {
    match tier {
        Tier::Quick => 0,
        Tier::Optimized => 1,
    }
}

/// Reads a spec file, validates and lowers it, and compiles its tapes for
/// the engine of [`Engine::from_env`]: a model ready to run, in its first
/// phase with the default parameters. Errors are those of
/// [`codegen::spec::load`] and [`codegen::lower::lower`]: `file:line:col:
/// message`, and a bad value of [`ENGINE_VAR`].
pub fn load(path: &Path) -> Result<Model, SpecError> {
    load_with_notes(path).map(|(m, _)| m)
}

/// Like [`load`], with the spec's notes (`file:line:col: note: ...`, the
/// parameters and coordinates without a unit whose dimension no use fixes).
pub fn load_with_notes(path: &Path) -> Result<(Model, Vec<String>), SpecError> {
    load_engine(path, Engine::from_env()?)
}

/// Like [`load`], with the engine given.
pub fn load_with(path: &Path, engine: Engine) -> Result<Model, SpecError> {
    load_engine(path, engine).map(|(m, _)| m)
}

/// The model of the spec at `path` on `engine`, with the spec's notes.
fn load_engine(path: &Path, engine: Engine) -> Result<(Model, Vec<String>), SpecError> {
    let spec = codegen::spec::load(path)?;
    let notes = spec.notes_summary();
    let lowered = codegen::lower::lower(&spec, &path.display().to_string())?;
    Ok((
        Arc::new(Compiled::with_engine(lowered, engine)).model(),
        notes,
    ))
}

/// Like [`load`], for spec text already read; `label` names it in errors.
pub fn from_source(text: &str, label: &str) -> Result<Model, SpecError> {
    let engine = Engine::from_env()?;
    let spec = codegen::spec::parse(text, label)?;
    let lowered = codegen::lower::lower(&spec, label)?;
    Ok(Arc::new(Compiled::with_engine(lowered, engine)).model())
}

/// The compiled spec behind `model`, if its equations are those of a
/// loaded spec.
pub fn compiled(model: &Model) -> Option<&Arc<Compiled>> {
    let eq = model.equations().as_any().downcast_ref::<SpecEquations>()?;
    Some(&eq.compiled)
}

/// The equations of a loaded spec, evaluated on its tapes: the parameter
/// values, the values precomputed from them, the set of equations in use,
/// the input array of the native code and the register files of the
/// programs that run on the interpreter.
#[derive(Debug)]
pub struct SpecEquations {
    compiled: Arc<Compiled>,
    params: Vec<f64>,
    pre: Vec<f64>,
    set: usize,
    files: Files,
}

/// The working memory of a [`SpecEquations`].
#[derive(Debug)]
struct Files {
    /// Per set of equations, the register file of every program (by
    /// [`Function`] index) that runs on the interpreter, or may: with
    /// [`Engine::Tiered`], every program made with the model (a launch's)
    /// whose native code (quick or optimized) was not ready when the files
    /// were made, so that a step never makes one (a file once made stays,
    /// and a function once native stays native: quick code gives way only
    /// to optimized code). Empty for one that runs as native code, one
    /// that [`Engine::Native`]
    /// compiles on its first use (should that fail, the file is made
    /// then), and one outside a launch (made on its first use).
    programs: Vec<Vec<Vec<f64>>>,
    /// The file of the precomputation.
    precompute: Vec<f64>,
    /// The inputs of the native code: the parameters, the precomputed
    /// values, the time, the coordinates, the rates.
    inputs: Vec<f64>,
    /// Room for the outputs of a native function when the caller's slice
    /// is shorter (the events and outputs a caller asks fewer of).
    scratch: Vec<f64>,
}

impl Files {
    /// A register file for every program of `compiled` that runs on the
    /// interpreter or may still (see [`Files::programs`]), its constants
    /// in place; the native code's arrays.
    fn new(compiled: &Compiled) -> Files {
        let tiered = compiled.engine == Engine::Tiered;
        let programs = (compiled.programs.iter().enumerate())
            .map(|(set, ph)| {
                (ph.iter().enumerate())
                    .map(|(k, p)| match (p.get(), compiled.natives[set][k].get()) {
                        (None, _) => Vec::new(),
                        _ if compiled.best_ready(set, k).is_some() => Vec::new(),
                        (Some(p), Some(_)) => p.registers(),
                        (Some(p), None) if tiered => p.registers(),
                        (Some(_), None) => Vec::new(),
                    })
                    .collect()
            })
            .collect();
        let plan = &compiled.plan;
        let widest = ((0..plan.phases()).flat_map(|s| Function::ALL.map(|f| plan.outputs(s, f))))
            .max()
            .unwrap_or(0);
        Files {
            programs,
            precompute: compiled.precompute.registers(),
            inputs: vec![0.0; launcher_jit::inputs(compiled.dims)],
            scratch: vec![0.0; widest],
        }
    }
}

/// A copy has register files of its own, made afresh rather than copied:
/// a register file holds 65,536 entries when its registers fit 16-bit
/// indices (512 KiB, of which a program uses a few pages), so copying the
/// 39 files of the launcher would write 20 MB, while a zeroed allocation
/// fresh from the system is mapped only where it is used. What a file
/// holds between evaluations (constants, parameters, precomputed values)
/// is loaded again. Native code needs no such files: its one input array
/// is small.
impl Clone for SpecEquations {
    fn clone(&self) -> Self {
        let mut m = SpecEquations {
            compiled: self.compiled.clone(),
            params: self.params.clone(),
            pre: self.pre.clone(),
            set: self.set,
            files: Files::new(&self.compiled),
        };
        m.load_files();
        m
    }
}

impl SpecEquations {
    /// The equations of `compiled` with the default parameters, of the
    /// first phase. This starts no background compilation
    /// ([`Compiled::model`] does): with [`Engine::Tiered`], a function
    /// switches to native code once some caller has compiled it
    /// ([`Compiled::native`]).
    pub fn new(compiled: Arc<Compiled>) -> SpecEquations {
        let params = compiled.info.params.iter().map(|p| p.default).collect();
        let files = Files::new(&compiled);
        let mut m = SpecEquations {
            pre: vec![0.0; compiled.dims.pre],
            compiled,
            params,
            set: 0,
            files,
        };
        m.refresh();
        m
    }

    /// What the equations were compiled from, shared.
    pub fn compiled(&self) -> &Arc<Compiled> {
        &self.compiled
    }

    /// The precomputed values of the current parameters.
    pub fn pre(&self) -> &[f64] {
        &self.pre
    }

    /// Index of the set of equations in use.
    pub fn equation_set(&self) -> usize {
        self.set
    }

    /// Recomputes the precomputed values and reloads every register file.
    fn refresh(&mut self) {
        let c = &self.compiled;
        c.precompute
            .load_params(&mut self.files.precompute, &self.params, &[]);
        c.precompute.run(&mut self.files.precompute, &mut self.pre);
        self.load_files();
    }

    /// Loads the parameters and precomputed values into every program's
    /// register file and into the native code's inputs.
    fn load_files(&mut self) {
        let programs = self.compiled.programs.iter();
        for (ph, files) in programs.zip(self.files.programs.iter_mut()) {
            for (p, r) in ph.iter().zip(files.iter_mut()) {
                if let Some(p) = p.get().filter(|_| !r.is_empty()) {
                    p.load_params(r, &self.params, &self.pre);
                }
            }
        }
        let (np, nc) = (self.params.len(), self.pre.len());
        self.files.inputs[..np].copy_from_slice(&self.params);
        self.files.inputs[np..np + nc].copy_from_slice(&self.pre);
    }

    /// Evaluates `f` in the current set at `(t, q, qd)`; `out` receives
    /// its outputs in order (matrices row by row; `A` then `S` for
    /// [`Function::MassMatrixRhs`]; the first `out.len()` of them if `out`
    /// is shorter). Allocates nothing.
    pub fn eval(&mut self, f: Function, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        self.eval_split(f, t, q, qd, out, &mut []);
    }

    /// Evaluates `f` at `(t, q, qd)`: its outputs go to `first`, then (for
    /// [`Function::MassMatrixRhs`], whose `A` and `S` go to their own
    /// slices) to `second`; as many as the slices hold.
    fn eval_split(
        &mut self,
        f: Function,
        t: f64,
        q: &[f64],
        qd: &[f64],
        first: &mut [f64],
        second: &mut [f64],
    ) {
        let (set, k) = (self.set, f.index());
        // The optimized code if it is ready (one atomic load); else, with
        // `Engine::Tiered`, the quick code if it is ready (one more), the
        // interpreter until the background thread has compiled one; with
        // `Engine::Native` (or once `compile_launch` was called) the
        // optimized code's compilation now.
        let c = &self.compiled;
        let native = match c.natives[set][k].get() {
            Some(Some(native)) => Some(native),
            Some(None) => c.quick_ready(set, k),
            None if c.engine == Engine::Tiered && !c.eager.load(Ordering::Relaxed) => {
                c.quick_ready(set, k)
            }
            None => c.native(set, f),
        };
        if let Some(native) = native {
            let n = self.compiled.dims.coords;
            let inputs = &mut self.files.inputs;
            let at = self.params.len() + self.pre.len();
            inputs[at] = t;
            inputs[at + 1..at + 1 + n].copy_from_slice(&q[..n]);
            if f.reads_rates() {
                inputs[at + 1 + n..at + 1 + 2 * n].copy_from_slice(&qd[..n]);
            }
            let split = native.split();
            let rest = native.outputs() - split;
            if first.len() == split && second.len() == rest {
                native.call(inputs, first, second);
            } else {
                let (a, b) = self.files.scratch[..split + rest].split_at_mut(split);
                native.call(inputs, a, b);
                let all = self.files.scratch[..split + rest].iter();
                let dst = first.iter_mut().chain(second.iter_mut());
                dst.zip(all).for_each(|(d, s)| *d = *s);
            }
            return;
        }
        let p = self.compiled.program(set, f);
        let r = &mut self.files.programs[set][k];
        if r.is_empty() {
            *r = p.registers();
            p.load_params(r, &self.params, &self.pre);
        }
        p.load_time(r, t);
        p.load_q(r, q);
        if f.reads_rates() {
            p.load_qd(r, qd);
        }
        p.compute(r);
        p.read(r, 0, first);
        p.read(r, first.len(), second);
    }

    /// Evaluates the scalar function `f` (an energy or the dissipation).
    fn scalar(&mut self, f: Function, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        let mut v = [0.0];
        self.eval(f, t, q, qd, &mut v);
        v[0]
    }
}

impl SpecEquations {
    /// [`Equations::derivative`] for a model of `N` coordinates.
    #[inline]
    fn derivative_fixed<const N: usize>(
        &mut self,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
    ) -> Result<launcher_core::SolveMethod, launcher_core::EvalError> {
        let (q, qd) = launcher_core::model::fixed_halves::<N>(y, "y");
        let (dq, qdd) = launcher_core::model::fixed_halves_mut::<N>(dy, "dy");
        *dq = *qd;
        launcher_core::model::check_state(q, qd)?;
        let mut a = [[0.0; N]; N];
        let mut s = [0.0; N];
        self.eval_split(
            Function::MassMatrixRhs,
            t,
            q,
            qd,
            a.as_flattened_mut(),
            &mut s,
        );
        launcher_core::accelerations_fixed(&a, &s, qdd)
    }
}

impl Equations for SpecEquations {
    fn info(&self) -> &Arc<ModelInfo> {
        &self.compiled.info
    }
    fn params(&self) -> &[f64] {
        &self.params
    }
    fn set_param(&mut self, index: usize, value: f64) {
        self.params[index] = value;
        self.refresh();
    }
    fn set_params(&mut self, values: &[f64]) {
        self.params.copy_from_slice(values);
        self.refresh();
    }
    fn select(&mut self, set: usize) {
        self.set = set.min(self.compiled.programs.len() - 1);
    }
    fn gravity_direction(&self) -> Option<[f64; 3]> {
        let d = self.compiled.plan.gravity().get(self.set)?.as_ref()?;
        Some(d.map(|o| match o {
            Operand::Const(v) => v,
            Operand::Param(k) => self.params[k as usize],
            Operand::Pre(k) => self.pre[k as usize],
            // The direction is made of parameters and numbers alone.
            _ => f64::NAN,
        }))
    }
    /// Becomes a copy of `source` in the register files it has (equations
    /// of the same compiled spec): the parameters, precomputed values and
    /// set copied, the files loaded again, nothing allocated. A study that
    /// launches many copies of one model makes each job's copy this way.
    fn assign_from(&mut self, source: &dyn Equations) -> bool {
        let Some(s) = source.as_any().downcast_ref::<SpecEquations>() else {
            return false;
        };
        if !Arc::ptr_eq(&self.compiled, &s.compiled) {
            return false;
        }
        self.params.clone_from(&s.params);
        self.pre.clone_from(&s.pre);
        self.set = s.set;
        self.load_files();
        true
    }
    fn mass_matrix(&mut self, t: f64, q: &[f64], a: &mut [f64]) {
        self.eval(Function::MassMatrix, t, q, &[], a);
    }
    fn rhs(&mut self, t: f64, q: &[f64], qd: &[f64], s: &mut [f64]) {
        self.eval(Function::Rhs, t, q, qd, s);
    }
    fn mass_matrix_rhs(&mut self, t: f64, q: &[f64], qd: &[f64], a: &mut [f64], s: &mut [f64]) {
        self.eval_split(Function::MassMatrixRhs, t, q, qd, a, s);
    }
    /// For up to 12 coordinates, A and S on arrays of the model's size and
    /// the solve that generated code runs ([`launcher_core::accelerations_fixed`]:
    /// the same operations as the solve on slices, so the same bits, with
    /// the loops unrolled); for more, the solve on slices.
    fn derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dy: &mut [f64],
        work: &mut launcher_core::Workspace,
    ) -> Result<launcher_core::SolveMethod, launcher_core::EvalError> {
        macro_rules! sizes {
            ($($n:literal)*) => {
                match y.len() / 2 {
                    $($n => return self.derivative_fixed::<$n>(t, y, dy),)*
                    _ => {}
                }
            };
        }
        sizes!(1 2 3 4 5 6 7 8 9 10 11 12);
        let n = y.len() / 2;
        let (q, qd) = y.split_at(n);
        let (dq, dqd) = dy.split_at_mut(n);
        dq.copy_from_slice(qd);
        launcher_core::model::check_state(q, qd)?;
        self.accelerations(t, q, qd, dqd, work)
    }
    fn potential_gradient(&mut self, t: f64, q: &[f64], g: &mut [f64]) {
        self.eval(Function::PotentialGradient, t, q, &[], g);
    }
    fn potential_hessian(&mut self, t: f64, q: &[f64], h: &mut [f64]) {
        self.eval(Function::PotentialHessian, t, q, &[], h);
    }
    fn rhs_jacobian_q(&mut self, t: f64, q: &[f64], qd: &[f64], j: &mut [f64]) {
        self.eval(Function::RhsJacobianQ, t, q, qd, j);
    }
    fn rhs_jacobian_qd(&mut self, t: f64, q: &[f64], qd: &[f64], j: &mut [f64]) {
        self.eval(Function::RhsJacobianQd, t, q, qd, j);
    }
    fn kinetic_energy(&mut self, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        self.scalar(Function::KineticEnergy, t, q, qd)
    }
    fn potential_energy(&mut self, t: f64, q: &[f64]) -> f64 {
        self.scalar(Function::PotentialEnergy, t, q, &[])
    }
    fn dissipation(&mut self, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        self.scalar(Function::Dissipation, t, q, qd)
    }
    fn generalized_forces(&mut self, t: f64, q: &[f64], qd: &[f64], f: &mut [f64]) {
        self.eval(Function::GeneralizedForces, t, q, qd, f);
    }
    fn outputs(&mut self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        let k = out.len().min(self.compiled.info.outputs.len());
        self.eval(Function::Outputs, t, q, qd, &mut out[..k]);
    }
    fn events(&mut self, t: f64, q: &[f64], qd: &[f64], out: &mut [f64]) {
        let k = out.len().min(self.compiled.info.events.len());
        self.eval(Function::Events, t, q, qd, &mut out[..k]);
    }
}
