//! Native code for a tape: one generated function compiled to machine
//! code in-process, at load time, with the Cranelift code generator.
//!
//! [`Native::compile`] turns a [`Tape`] into one function of the host's
//! machine code, straight-line like the generated Rust: each instruction
//! of the tape is one IEEE operation (or one call) on SSA values, in the
//! tape's order; the inputs are loaded from one array laid out as the
//! interpreter's register file starts (parameters, precomputed values, the
//! time, the coordinates, the rates: [`Native::inputs`]); each output is
//! stored into one of two arrays (an output index below
//! [`Native::split`] into the first, the others into the second, so that
//! `A` and `S` land in their own slices).
//!
//! # Bit for bit the interpreter and the generated code
//!
//! The operations are those of [`codegen::tape::Op::eval`], on the same
//! operands, so the results are the same bits (tested on every function of
//! every shipped model, `tests/it/tape_bit_exact.rs`, and on every
//! operation at the special values, `jit/tests/ops.rs`):
//!
//! - `+ - * /`, `sqrt`, `abs` and `-` are the instructions of the same
//!   name (the IEEE operations, correctly rounded; `abs` and `-` clear and
//!   flip the sign bit as Rust does). Cranelift fuses no multiply-add (it
//!   emits `fma` only for its own `fma` instruction, which is never built
//!   here) and does not reassociate; its optimizer folds constants with the
//!   same IEEE operations and applies exact identities only
//!   (`-(-x) = x`, `(-x)(-y) = xy`).
//! - `powi(n)` is the square-and-multiply sequence of
//!   [`codegen::tape::op::powi`], multiplication by multiplication.
//! - `sign` and `if` are comparisons with `0.0` and selections, as
//!   [`codegen::tape::op::sign`] and `Op::Select` compare (NaN is not
//!   greater or less than zero).
//! - The elementary functions (`sin`, `cos`, `tan`, `asin`, `acos`,
//!   `atan`, `exp`, `ln`, `powf`, `atan2`) and `min`, `max` are calls of
//!   the Rust functions the interpreter calls (`f64::sin` and so on, so the
//!   same `libm` entry points), through `extern "C"` wrappers whose
//!   addresses are constants of the code ([`libm`]).
//!
//! # Two tiers of code
//!
//! [`Tier::Optimized`] (what [`Native::compile`] makes) is Cranelift's
//! optimizing setting, code within about 1.15x the generated Rust's time;
//! [`Tier::Quick`] ([`Native::compile_tier`]) allocates registers in a
//! single pass and skips the optimizer, and compiles several times faster
//! for code about twice as slow (BENCHMARKS.md, "A quick tier"). Both
//! compile the same IR, whose operations no setting changes, so both give
//! the same bits (the tests above run on both).
//!
//! # Safety
//!
//! The one unsafe operation, the call into the finalized code, lives in
//! `enter.rs` with its argument: the code was compiled here for the
//! signature it is called with, reads exactly [`Native::inputs`] values
//! and writes [`Native::split`] and `outputs - split` values, and
//! [`Native::call`] checks the slices' lengths before every call.
//!
//! Native code is made on x86-64 (where a written page needs no
//! instruction-cache maintenance before it runs); elsewhere
//! [`Native::compile`] returns an [`Error`] and the caller keeps the
//! interpreter.

#![warn(missing_docs)]

mod enter;
pub mod libm;

use std::fmt;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use codegen::tape::{Dims, Op, Operand, Tape};
use cranelift_codegen::control::ControlPlane;
use cranelift_codegen::cursor::{Cursor, FuncCursor};
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::types::{F64, I64};
use cranelift_codegen::ir::{
    AbiParam, Function, InstBuilder, MemFlagsData, SigRef, Signature, UserFuncName, Value,
};
use cranelift_codegen::isa::{OwnedTargetIsa, TargetIsa};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_codegen::Context;

/// Why a tape was not compiled to native code.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error(String);

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

/// How much the code generator works on a tape: the trade of compile time
/// against the code's speed. Every tier gives the same bits (the same
/// operations in the same order; only the registers and the instruction
/// selection differ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Tier {
    /// Compiled fast, for code that runs a while before the optimized
    /// code is ready: Cranelift's `single_pass` register allocator with
    /// `opt_level = none` (the launcher's 39 functions in about a fifth of
    /// the optimized tier's compile time, A + S in 1.4 to 2x the optimized
    /// code's time, still ahead of the interpreter).
    Quick,
    /// Optimized for speed: `opt_level = speed` with the backtracking
    /// register allocator (Cranelift's defaults; A + S about 1.15x the
    /// generated code's time).
    Optimized,
}

impl Tier {
    /// Both tiers, the quick one first.
    pub const ALL: [Tier; 2] = [Tier::Quick, Tier::Optimized];

    /// The Cranelift settings of this tier: `opt_level` and
    /// `regalloc_algorithm`.
    pub fn settings(self) -> [(&'static str, &'static str); 2] {
        match self {
            Tier::Quick => [("opt_level", "none"), ("regalloc_algorithm", "single_pass")],
            Tier::Optimized => [
                ("opt_level", "speed"),
                ("regalloc_algorithm", "backtracking"),
            ],
        }
    }
}

impl fmt::Display for Tier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Tier::Quick => "quick",
            Tier::Optimized => "optimized",
        })
    }
}

/// One tape as native code (see the [crate documentation](crate)).
#[derive(Debug)]
pub struct Native {
    code: enter::Code,
    /// The settings it was compiled with.
    tier: Tier,
    /// Time the compilation took.
    compile_time: Duration,
}

impl Native {
    /// Compiles `tape`, whose operands index inputs of the sizes `dims`;
    /// outputs `0..split` are stored into the first output array of
    /// [`Native::call`], the others into the second (`split` is clamped to
    /// the number of outputs). Optimized code ([`Tier::Optimized`]).
    pub fn compile(tape: &Tape, dims: Dims, split: usize) -> Result<Native, Error> {
        Native::compile_tier(tape, dims, split, Tier::Optimized)
    }

    /// [`Native::compile`] with the settings of `tier`: the same
    /// operations, so the same bits, whichever tier.
    pub fn compile_tier(
        tape: &Tape,
        dims: Dims,
        split: usize,
        tier: Tier,
    ) -> Result<Native, Error> {
        let start = Instant::now();
        let isa = host(tier)?;
        let split = split.min(tape.outputs);
        let func = build(tape, dims, split, &**isa)?;
        let mut ctx = Context::for_function(func);
        let compiled = ctx
            .compile(&**isa, &mut ControlPlane::default())
            .map_err(|e| Error(format!("Cranelift failed: {:?}", e.inner)))?;
        if !compiled.buffer.relocs().is_empty() {
            return Err(Error(format!(
                "the code needs {} relocations; none were expected",
                compiled.buffer.relocs().len()
            )));
        }
        let code = enter::Code::new(
            compiled.code_buffer(),
            inputs(dims),
            split,
            tape.outputs - split,
        )
        .map_err(|e| Error(format!("no executable memory for the code: {e}")))?;
        Ok(Native {
            code,
            tier,
            compile_time: start.elapsed(),
        })
    }

    /// The settings the code was compiled with.
    pub fn tier(&self) -> Tier {
        self.tier
    }

    /// Number of input values the code reads: the parameters, the
    /// precomputed values, the time, the coordinates and the rates, in that
    /// order.
    pub fn inputs(&self) -> usize {
        self.code.inputs()
    }

    /// Number of outputs stored into the first output array.
    pub fn split(&self) -> usize {
        self.code.outputs().0
    }

    /// Number of outputs in all.
    pub fn outputs(&self) -> usize {
        let (a, b) = self.code.outputs();
        a + b
    }

    /// Bytes of machine code.
    pub fn code_size(&self) -> usize {
        self.code.size()
    }

    /// How long the compilation took.
    pub fn compile_time(&self) -> Duration {
        self.compile_time
    }

    /// Runs the code on `inputs` ([`Native::inputs`] values): outputs
    /// `0..split` go to `first`, the others to `second`.
    ///
    /// # Panics
    ///
    /// If the slices do not have exactly the lengths the code reads and
    /// writes (a caller's error, never the data's).
    #[inline]
    pub fn call(&self, inputs: &[f64], first: &mut [f64], second: &mut [f64]) {
        let (a, b) = self.code.outputs();
        assert!(
            inputs.len() == self.code.inputs() && first.len() == a && second.len() == b,
            "native code called with {} inputs and {} + {} outputs, compiled for {} and {a} + {b}",
            inputs.len(),
            first.len(),
            second.len(),
            self.code.inputs(),
        );
        self.code.call(inputs, first, second);
    }
}

/// Whether native code can be made on this machine: an error saying why
/// not (an architecture without it) otherwise.
pub fn available() -> Result<(), Error> {
    host(Tier::Optimized).map(|_| ())
}

/// Number of input values of a tape of the sizes `dims`.
pub fn inputs(dims: Dims) -> usize {
    dims.params + dims.pre + 1 + 2 * dims.coords
}

/// The host's code generator for `tier`, made once per process and tier:
/// the tier's settings ([`Tier::settings`]), without the verifier (the IR
/// is made by [`build`] alone), with the instruction-set extensions the
/// CPU has (none of which changes an arithmetic result: fused
/// multiply-add is not enabled, and would be used only for an `fma`
/// instruction anyway).
///
/// The settings were measured on the launcher's 39 functions
/// (BENCHMARKS.md, "Specs as native code" and "A quick tier"):
/// `opt_level = none` with the backtracking allocator compiles about as
/// fast as `speed` and runs A + S 4 % slower, so the optimized tier keeps
/// `speed`. The `single_pass` register allocator compiles several times
/// faster for slower code, so it makes the quick tier, with `none`: it
/// compiles in about two thirds of `speed`'s time (all 39 functions under
/// 20 ms on one thread, where `speed` passed 20 ms on a slow machine) and
/// its code runs faster too (A + S 1.42x the optimized code's time,
/// against 1.57x). Every setting gives the same bits (the operations are
/// the tape's whatever the allocator does).
fn host(tier: Tier) -> Result<&'static OwnedTargetIsa, Error> {
    static QUICK: OnceLock<Result<OwnedTargetIsa, Error>> = OnceLock::new();
    static OPTIMIZED: OnceLock<Result<OwnedTargetIsa, Error>> = OnceLock::new();
    let cell = match tier {
        Tier::Quick => &QUICK,
        Tier::Optimized => &OPTIMIZED,
    };
    cell.get_or_init(|| make_host(tier))
        .as_ref()
        .map_err(Clone::clone)
}

/// The code generator of [`host`], made.
fn make_host(tier: Tier) -> Result<OwnedTargetIsa, Error> {
    if !cfg!(target_arch = "x86_64") {
        return Err(Error(format!(
            "native code is made on x86-64 only, not on {}",
            std::env::consts::ARCH
        )));
    }
    let mut flags = settings::builder();
    let set = |b: &mut settings::Builder, k: &str, v: &str| {
        b.set(k, v)
            .map_err(|e| Error(format!("Cranelift setting {k} = {v}: {e}")))
    };
    for (k, v) in tier.settings() {
        set(&mut flags, k, v)?;
    }
    set(&mut flags, "enable_verifier", "false")?;
    let mut isa = cranelift_codegen::isa::lookup(target_lexicon::Triple::host())
        .map_err(|e| Error(format!("no Cranelift backend for this machine: {e}")))?;
    #[cfg(target_arch = "x86_64")]
    {
        for (name, has) in [
            ("has_sse3", std::is_x86_feature_detected!("sse3")),
            ("has_ssse3", std::is_x86_feature_detected!("ssse3")),
            ("has_sse41", std::is_x86_feature_detected!("sse4.1")),
            ("has_sse42", std::is_x86_feature_detected!("sse4.2")),
            ("has_popcnt", std::is_x86_feature_detected!("popcnt")),
            ("has_avx", std::is_x86_feature_detected!("avx")),
        ] {
            if has {
                isa.enable(name)
                    .map_err(|e| Error(format!("Cranelift setting {name}: {e}")))?;
            }
        }
    }
    isa.finish(settings::Flags::new(flags))
        .map_err(|e| Error(format!("Cranelift backend: {e}")))
}

/// The IR of `tape`: `fn(inputs: *const f64, first: *mut f64, second:
/// *mut f64)`, one block, the tape's instructions in order.
fn build(tape: &Tape, dims: Dims, split: usize, isa: &dyn TargetIsa) -> Result<Function, Error> {
    let ptr = isa.pointer_type();
    if ptr != I64 {
        return Err(Error(format!("pointers of type {ptr} are not supported")));
    }
    let call_conv = isa.default_call_conv();
    let mut sig = Signature::new(call_conv);
    sig.params.extend([AbiParam::new(ptr); 3]);
    let mut func = Function::with_name_signature(UserFuncName::default(), sig);
    let unary = {
        let mut s = Signature::new(call_conv);
        s.params.push(AbiParam::new(F64));
        s.returns.push(AbiParam::new(F64));
        func.import_signature(s)
    };
    let binary = {
        let mut s = Signature::new(call_conv);
        s.params.extend([AbiParam::new(F64); 2]);
        s.returns.push(AbiParam::new(F64));
        func.import_signature(s)
    };
    let block = func.dfg.make_block();
    let [input, first, second] = [(); 3].map(|_| func.dfg.append_block_param(block, ptr));
    let mut pos = FuncCursor::new(&mut func);
    pos.insert_block(block);
    let n_in = inputs(dims);
    let time = dims.params + dims.pre;
    let mut loaded: Vec<Option<Value>> = vec![None; n_in];
    let mut slots: Vec<Value> = Vec::with_capacity(tape.instrs.len());
    let flags = MemFlagsData::trusted().with_readonly();
    let mut value = |pos: &mut FuncCursor, slots: &[Value], o: Operand| -> Result<Value, Error> {
        let index = match o {
            Operand::Slot(k) => {
                return slots
                    .get(k as usize)
                    .copied()
                    .ok_or_else(|| Error(format!("slot {k} read before it is computed")));
            }
            Operand::Const(v) => return Ok(pos.ins().f64const(v)),
            Operand::Param(k) if (k as usize) < dims.params => k as usize,
            Operand::Pre(k) if (k as usize) < dims.pre => dims.params + k as usize,
            Operand::Time => time,
            Operand::Coord(i) if (i as usize) < dims.coords => time + 1 + i as usize,
            Operand::Rate(i) if (i as usize) < dims.coords => time + 1 + dims.coords + i as usize,
            o => return Err(Error(format!("operand {o:?} outside the inputs {dims:?}"))),
        };
        Ok(*loaded[index].get_or_insert_with(|| {
            pos.ins().load(
                F64,
                flags,
                input,
                8 * i32::try_from(index).unwrap_or(i32::MAX),
            )
        }))
    };
    for ins in &tape.instrs {
        let mut x = [None; 3];
        for (j, &o) in ins.operands().iter().enumerate() {
            x[j] = Some(value(&mut pos, &slots, o)?);
        }
        let arg = |j: usize| x[j].ok_or_else(|| Error(format!("{:?} lacks operand {j}", ins.op)));
        let v = op(&mut pos, ins.op, arg, unary, binary)?;
        slots.push(v);
    }
    let out_flags = MemFlagsData::trusted();
    for (k, o) in tape.stores() {
        if k >= tape.outputs {
            return Err(Error(format!("store to output {k} of {}", tape.outputs)));
        }
        let v = value(&mut pos, &slots, o)?;
        let (base, at) = if k < split {
            (first, k)
        } else {
            (second, k - split)
        };
        let offset = i32::try_from(8 * at).map_err(|_| Error(format!("output {k} too far")))?;
        pos.ins().store(out_flags, v, base, offset);
    }
    pos.ins().return_(&[]);
    Ok(func)
}

/// The IR of one operation on its operands `arg(0)`, `arg(1)`, `arg(2)`.
fn op(
    pos: &mut FuncCursor,
    op: Op,
    arg: impl Fn(usize) -> Result<Value, Error>,
    unary: SigRef,
    binary: SigRef,
) -> Result<Value, Error> {
    let call = |pos: &mut FuncCursor, f: usize, sig: SigRef, args: &[Value]| {
        let callee = pos.ins().iconst(I64, f as i64);
        let inst = pos.ins().call_indirect(sig, callee, args);
        pos.func.dfg.first_result(inst)
    };
    let a = arg(0)?;
    Ok(match op {
        Op::Add => pos.ins().fadd(a, arg(1)?),
        Op::Sub => pos.ins().fsub(a, arg(1)?),
        Op::Mul => pos.ins().fmul(a, arg(1)?),
        Op::Div => pos.ins().fdiv(a, arg(1)?),
        Op::Neg => pos.ins().fneg(a),
        Op::Sqrt => pos.ins().sqrt(a),
        Op::Abs => pos.ins().fabs(a),
        Op::Powi(n) => {
            // The multiplications of codegen::tape::op::powi, in its order.
            let (mut a, mut n, mut r) = (a, n, None::<Value>);
            loop {
                if n & 1 != 0 {
                    r = Some(match r {
                        None => a,
                        Some(r) => pos.ins().fmul(r, a),
                    });
                }
                n >>= 1;
                if n == 0 {
                    break match r {
                        Some(r) => r,
                        None => pos.ins().f64const(1.0),
                    };
                }
                a = pos.ins().fmul(a, a);
            }
        }
        Op::Sign => {
            let zero = pos.ins().f64const(0.0);
            let one = pos.ins().f64const(1.0);
            let minus = pos.ins().f64const(-1.0);
            let gt = pos.ins().fcmp(FloatCC::GreaterThan, a, zero);
            let lt = pos.ins().fcmp(FloatCC::LessThan, a, zero);
            let low = pos.ins().select(lt, minus, zero);
            pos.ins().select(gt, one, low)
        }
        Op::Select => {
            let zero = pos.ins().f64const(0.0);
            let gt = pos.ins().fcmp(FloatCC::GreaterThan, a, zero);
            pos.ins().select(gt, arg(1)?, arg(2)?)
        }
        Op::Sin => call(pos, libm::SIN as usize, unary, &[a]),
        Op::Cos => call(pos, libm::COS as usize, unary, &[a]),
        Op::Tan => call(pos, libm::TAN as usize, unary, &[a]),
        Op::Asin => call(pos, libm::ASIN as usize, unary, &[a]),
        Op::Acos => call(pos, libm::ACOS as usize, unary, &[a]),
        Op::Atan => call(pos, libm::ATAN as usize, unary, &[a]),
        Op::Exp => call(pos, libm::EXP as usize, unary, &[a]),
        Op::Ln => call(pos, libm::LN as usize, unary, &[a]),
        Op::Powf => call(pos, libm::POWF as usize, binary, &[a, arg(1)?]),
        Op::Atan2 => call(pos, libm::ATAN2 as usize, binary, &[a, arg(1)?]),
        Op::Min => call(pos, libm::MIN as usize, binary, &[a, arg(1)?]),
        Op::Max => call(pos, libm::MAX as usize, binary, &[a, arg(1)?]),
    })
}
