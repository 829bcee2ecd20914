//! Every operation of the tape, compiled to native code, gives the bits of
//! the interpreter's [`Op::eval`] (the generated code's operation) at the
//! special values of IEEE arithmetic (signed zeros, subnormals, infinities,
//! NaN) and at ordinary ones, for every operand pair; `powi` for every
//! exponent from 1 to 64; and a long tape with more live values than
//! there are registers, against the tape's own walk. Each on every tier
//! ([`Tier::Quick`] and [`Tier::Optimized`]: other register allocation
//! and instruction selection, the same operations). Two NaNs count as
//! equal (NaN payloads are not part of the contract).

use codegen::tape::{Bind, Dims, Inputs, Instr, Op, Operand, Stmt, Tape};
use launcher_jit::{Native, Tier};

const VALUES: [f64; 19] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    -0.5,
    2.5,
    -3.75,
    std::f64::consts::PI,
    1e-20,
    -7.0,
    1e308,
    -1e308,
    5e-324,
    -2.2e-308,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    std::f64::consts::FRAC_PI_4,
];

const OPS: [Op; 21] = [
    Op::Add,
    Op::Sub,
    Op::Mul,
    Op::Div,
    Op::Neg,
    Op::Sqrt,
    Op::Powf,
    Op::Sin,
    Op::Cos,
    Op::Tan,
    Op::Asin,
    Op::Acos,
    Op::Atan,
    Op::Exp,
    Op::Ln,
    Op::Abs,
    Op::Sign,
    Op::Atan2,
    Op::Min,
    Op::Max,
    Op::Select,
];

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// A tape of the one instruction `op(q0, q1, q2)`, stored into output 0.
fn one(op: Op) -> Tape {
    let args = [Operand::Coord(0), Operand::Coord(1), Operand::Coord(2)];
    Tape {
        instrs: vec![Instr { op, args }],
        stmts: vec![Stmt {
            end: 1,
            value: Operand::Slot(0),
            bind: Bind::Store(0),
        }],
        outputs: 1,
    }
}

const DIMS: Dims = Dims {
    params: 0,
    pre: 0,
    coords: 3,
};

/// The inputs of [`DIMS`]: the time, then `q`, then the rates.
fn inputs(q: [f64; 3]) -> [f64; 7] {
    [0.0, q[0], q[1], q[2], 0.0, 0.0, 0.0]
}

#[test]
fn every_operation_gives_the_interpreters_bits_at_special_values() {
    let mut compared = 0;
    for (op, tier) in (OPS.into_iter().chain((1..=64).map(Op::Powi)))
        .flat_map(|op| Tier::ALL.map(|tier| (op, tier)))
    {
        let native = Native::compile_tier(&one(op), DIMS, 1, tier).unwrap();
        assert_eq!(native.tier(), tier);
        assert_eq!((native.inputs(), native.outputs()), (7, 1));
        for &a in &VALUES {
            for &b in &VALUES {
                for c in [-2.0, f64::NAN] {
                    let mut out = [f64::NAN];
                    native.call(&inputs([a, b, c]), &mut out, &mut []);
                    let want = op.eval(a, b, c);
                    assert!(
                        same(out[0], want),
                        "{op:?}({a:e}, {b:e}, {c:e}): native ({tier}) {:e} ({:#x}), interpreter \
                         {want:e} ({:#x})",
                        out[0],
                        out[0].to_bits(),
                        want.to_bits()
                    );
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 2 * (21 + 64) * 19 * 19 * 2);
}

/// A tape of `n` instructions, each an operation of [`OPS`] or a `powi`
/// on earlier results and inputs chosen by a fixed pseudo-random sequence,
/// most of them read again much later (so that far more values are live
/// at once than the 16 registers hold, and both allocators spill), with
/// `outputs` of them stored.
fn long_tape(n: usize, outputs: usize, dims: Dims) -> Tape {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move |m: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % m as u64) as usize
    };
    let mut instrs = Vec::with_capacity(n);
    for k in 0..n {
        let operand = |next: &mut dyn FnMut(usize) -> usize| match next(8) {
            0 => Operand::Param(next(dims.params) as u32),
            1 => Operand::Pre(next(dims.pre) as u32),
            2 => Operand::Time,
            3 => Operand::Coord(next(dims.coords) as u32),
            4 => Operand::Rate(next(dims.coords) as u32),
            5 => Operand::Const([0.5, -1.25, 3.0, 0.0][next(4)]),
            _ if k > 0 => Operand::Slot(next(k) as u32),
            _ => Operand::Time,
        };
        let op = match next(OPS.len() + 1) {
            i if i < OPS.len() => OPS[i],
            _ => Op::Powi(1 + next(5) as u32),
        };
        let args = [operand(&mut next), operand(&mut next), operand(&mut next)];
        instrs.push(Instr { op, args });
    }
    let stmts = (0..outputs)
        .map(|k| Stmt {
            end: n as u32,
            value: Operand::Slot((n - 1 - k * (n / outputs)) as u32),
            bind: Bind::Store(k as u32),
        })
        .collect();
    Tape {
        instrs,
        stmts,
        outputs,
    }
}

#[test]
fn a_long_tape_with_many_live_values_gives_the_tapes_bits_on_every_tier() {
    let dims = Dims {
        params: 4,
        pre: 3,
        coords: 5,
    };
    let tape = long_tape(1500, 60, dims);
    let (params, pre) = ([0.75, -2.0, 1e-3, 4.5], [0.2, -0.9, 12.0]);
    let (t, q, qd) = (
        0.3,
        [0.1, -0.4, 1.2, 0.0, -3.0],
        [2.0, 0.5, -0.05, 7.0, -1.0],
    );
    let inputs = Inputs {
        params: &params,
        pre: &pre,
        t,
        q: &q,
        qd: &qd,
    };
    let mut want = vec![f64::NAN; tape.outputs];
    tape.eval(&inputs, &mut Vec::new(), &mut want);
    assert!(
        want.iter().filter(|v| v.is_finite()).count() > 10,
        "a tape of mostly finite values: {want:?}"
    );
    let mut flat: Vec<f64> = params.iter().chain(&pre).copied().collect();
    flat.push(t);
    flat.extend(q.iter().chain(&qd));
    let mut sizes = Vec::new();
    for tier in Tier::ALL {
        let native = Native::compile_tier(&tape, dims, 20, tier).unwrap();
        sizes.push(native.code_size());
        let (mut first, mut second) = (vec![f64::NAN; 20], vec![f64::NAN; 40]);
        native.call(&flat, &mut first, &mut second);
        for (k, (got, want)) in first.iter().chain(&second).zip(&want).enumerate() {
            assert!(
                same(*got, *want),
                "{tier}, output {k}: native {got:e} ({:#x}), tape {want:e} ({:#x})",
                got.to_bits(),
                want.to_bits()
            );
        }
    }
    // The tiers are two compilations (other registers, other code), of the
    // same operations.
    assert_ne!(sizes[0], sizes[1], "bytes of code per tier");
}

/// `q0 * q1 + p0 - pre0 * t` with a constant, its outputs split over the
/// two arrays: every kind of operand lands where it should.
#[test]
fn operands_come_from_their_inputs_and_outputs_go_to_their_arrays() {
    use Operand::*;
    let ins = |op, a, b| Instr {
        op,
        args: [a, b, Const(0.0)],
    };
    let tape = Tape {
        instrs: vec![
            ins(Op::Mul, Coord(0), Coord(1)),
            ins(Op::Add, Slot(0), Param(1)),
            ins(Op::Mul, Pre(0), Time),
            ins(Op::Sub, Slot(1), Slot(2)),
            ins(Op::Mul, Rate(1), Const(3.0)),
        ],
        stmts: vec![
            Stmt {
                end: 4,
                value: Slot(3),
                bind: Bind::Store(2),
            },
            Stmt {
                end: 5,
                value: Slot(4),
                bind: Bind::Store(0),
            },
            Stmt {
                end: 5,
                value: Param(0),
                bind: Bind::Store(1),
            },
        ],
        outputs: 3,
    };
    let dims = Dims {
        params: 2,
        pre: 1,
        coords: 2,
    };
    for tier in Tier::ALL {
        let native = Native::compile_tier(&tape, dims, 2, tier).unwrap();
        assert_eq!(native.inputs(), 2 + 1 + 1 + 4);
        let (p, pre, t, q, qd) = ([10.0, 20.0], [0.5], 3.0, [2.0, 7.0], [-1.0, 4.0]);
        let inputs = [p[0], p[1], pre[0], t, q[0], q[1], qd[0], qd[1]];
        let (mut first, mut second) = ([0.0; 2], [0.0; 1]);
        native.call(&inputs, &mut first, &mut second);
        assert_eq!(first, [4.0 * 3.0, 10.0], "{tier}");
        assert_eq!(second, [2.0 * 7.0 + 20.0 - 0.5 * 3.0], "{tier}");
    }
}

#[test]
fn an_operand_outside_the_inputs_is_refused() {
    let tape = one(Op::Add);
    let small = Dims {
        params: 0,
        pre: 0,
        coords: 1,
    };
    for tier in Tier::ALL {
        let err = Native::compile_tier(&tape, small, 1, tier).unwrap_err();
        assert!(err.to_string().contains("outside the inputs"), "{err}");
    }
}

#[test]
#[should_panic(expected = "native code called with")]
fn a_call_with_slices_of_other_lengths_panics_before_the_code_runs() {
    let native = Native::compile(&one(Op::Add), DIMS, 1).unwrap();
    native.call(&[0.0; 6], &mut [0.0], &mut []);
}
