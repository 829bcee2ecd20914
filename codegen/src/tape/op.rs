//! The operations of a tape: what each computes, how it is written in
//! Rust, what it costs, and how rounding errors propagate through it. This
//! is the one place that knows; the CAS, the renderer, the interpreter and
//! the operation counts ask it.

/// One IEEE operation (or one call of an elementary function) of the
/// generated code. Arguments are read from an instruction's operands:
/// `a` for unary operations, `a, b` for binary ones, `a, b, c` for
/// [`Op::Select`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a * b`.
    Mul,
    /// `a / b`.
    Div,
    /// `-a`.
    Neg,
    /// `a.powi(n)` for a positive `n` at most 64 (the text never writes a
    /// negative one: `1.0 / a.powi(n)` is a [`Op::Div`] of it). Evaluated as
    /// the square-and-multiply sequence of [`powi`].
    Powi(u32),
    /// `a.sqrt()`.
    Sqrt,
    /// `a.powf(b)`.
    Powf,
    /// `a.sin()`.
    Sin,
    /// `a.cos()`.
    Cos,
    /// `a.tan()`.
    Tan,
    /// `a.asin()`.
    Asin,
    /// `a.acos()`.
    Acos,
    /// `a.atan()`.
    Atan,
    /// `a.exp()`.
    Exp,
    /// `a.ln()`.
    Ln,
    /// `a.abs()`.
    Abs,
    /// `if a > 0.0 { 1.0 } else if a < 0.0 { -1.0 } else { 0.0 }` (NaN
    /// gives 0).
    Sign,
    /// `a.atan2(b)`.
    Atan2,
    /// `a.min(b)`.
    Min,
    /// `a.max(b)`.
    Max,
    /// `if a > 0.0 { b } else { c }`.
    Select,
}

/// The elementary functions whose calls are counted one by one
/// ([`crate::emit::OpCounts::calls_by_function`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Call {
    /// `sin`.
    Sin,
    /// `cos`.
    Cos,
    /// `tan`.
    Tan,
    /// `asin`.
    Asin,
    /// `acos`.
    Acos,
    /// `atan`.
    Atan,
    /// `exp`.
    Exp,
    /// `ln`.
    Ln,
    /// `sqrt`.
    Sqrt,
    /// `powf`.
    Powf,
    /// `atan2`.
    Atan2,
}

impl Call {
    /// Every call, in the order of [`Call::NAMES`].
    pub const ALL: [Call; 11] = [
        Call::Sin,
        Call::Cos,
        Call::Tan,
        Call::Asin,
        Call::Acos,
        Call::Atan,
        Call::Exp,
        Call::Ln,
        Call::Sqrt,
        Call::Powf,
        Call::Atan2,
    ];

    /// The names of the calls, as the generated code writes the methods.
    pub const NAMES: [&'static str; 11] = [
        "sin", "cos", "tan", "asin", "acos", "atan", "exp", "ln", "sqrt", "powf", "atan2",
    ];

    /// The position of the call in [`Call::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The method name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self.index()]
    }
}

/// What one operation costs in the operation counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cost {
    /// Nothing (a negation: a sign flip).
    Free,
    /// An addition or subtraction.
    Add,
    /// This many multiplications.
    Mul(u32),
    /// A division.
    Div,
    /// A call of an elementary function.
    Call(Call),
    /// A selection (a comparison and a choice: `abs`, `sign`, `min`,
    /// `max`, `if`).
    Select,
}

/// Binding strength of a written expression, weakest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Prec {
    /// `a + b`, `a - b`.
    Sum = 1,
    /// `a * b`, `a / b`.
    Prod = 2,
    /// `-a`.
    Unary = 3,
    /// Names, literals, method calls, `if` expressions.
    Atom = 4,
}

/// How an operation is written in Rust. Operands are written with at
/// least the binding strength given, in parentheses otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Syntax {
    /// `a <op> b`: the operator with its spaces, the strength of the
    /// left and of the right operand.
    Infix(&'static str, Prec, Prec),
    /// `-a`, the operand at least [`Prec::Unary`].
    Neg,
    /// `a.<name>()`.
    Method(&'static str),
    /// `a.<name>(b)`.
    Method2(&'static str),
    /// `a.powi(n)`.
    Powi(u32),
    /// The `if` chain of [`Op::Sign`].
    Sign,
    /// The `if` of [`Op::Select`].
    Select,
}

impl Op {
    /// Number of operands.
    pub fn arity(self) -> usize {
        match self {
            Op::Neg
            | Op::Powi(_)
            | Op::Sqrt
            | Op::Sin
            | Op::Cos
            | Op::Tan
            | Op::Asin
            | Op::Acos
            | Op::Atan
            | Op::Exp
            | Op::Ln
            | Op::Abs
            | Op::Sign => 1,
            Op::Select => 3,
            _ => 2,
        }
    }

    /// The value of the operation, computed as the generated code computes
    /// it: the same IEEE operation on the same operands, or the same call
    /// of the platform's `libm` (through `std`, as the generated code
    /// calls it).
    #[inline]
    pub fn eval(self, a: f64, b: f64, c: f64) -> f64 {
        match self {
            Op::Add => a + b,
            Op::Sub => a - b,
            Op::Mul => a * b,
            Op::Div => a / b,
            Op::Neg => -a,
            Op::Powi(n) => powi(a, n),
            Op::Sqrt => a.sqrt(),
            Op::Powf => a.powf(b),
            Op::Sin => a.sin(),
            Op::Cos => a.cos(),
            Op::Tan => a.tan(),
            Op::Asin => a.asin(),
            Op::Acos => a.acos(),
            Op::Atan => a.atan(),
            Op::Exp => a.exp(),
            Op::Ln => a.ln(),
            Op::Abs => a.abs(),
            Op::Sign => sign(a),
            Op::Atan2 => a.atan2(b),
            Op::Min => a.min(b),
            Op::Max => a.max(b),
            Op::Select => {
                if a > 0.0 {
                    b
                } else {
                    c
                }
            }
        }
    }

    /// What the operation costs in the operation counts.
    pub fn cost(self) -> Cost {
        match self {
            Op::Neg => Cost::Free,
            Op::Add | Op::Sub => Cost::Add,
            Op::Mul => Cost::Mul(1),
            Op::Powi(n) => Cost::Mul(powi_muls(n)),
            Op::Div => Cost::Div,
            Op::Sqrt => Cost::Call(Call::Sqrt),
            Op::Powf => Cost::Call(Call::Powf),
            Op::Sin => Cost::Call(Call::Sin),
            Op::Cos => Cost::Call(Call::Cos),
            Op::Tan => Cost::Call(Call::Tan),
            Op::Asin => Cost::Call(Call::Asin),
            Op::Acos => Cost::Call(Call::Acos),
            Op::Atan => Cost::Call(Call::Atan),
            Op::Exp => Cost::Call(Call::Exp),
            Op::Ln => Cost::Call(Call::Ln),
            Op::Atan2 => Cost::Call(Call::Atan2),
            Op::Abs | Op::Sign | Op::Min | Op::Max | Op::Select => Cost::Select,
        }
    }

    /// How the operation is written in Rust.
    pub fn syntax(self) -> Syntax {
        match self {
            Op::Add => Syntax::Infix(" + ", Prec::Sum, Prec::Prod),
            Op::Sub => Syntax::Infix(" - ", Prec::Sum, Prec::Prod),
            Op::Mul => Syntax::Infix(" * ", Prec::Prod, Prec::Unary),
            Op::Div => Syntax::Infix(" / ", Prec::Prod, Prec::Unary),
            Op::Neg => Syntax::Neg,
            Op::Powi(n) => Syntax::Powi(n),
            Op::Sqrt => Syntax::Method("sqrt"),
            Op::Powf => Syntax::Method2("powf"),
            Op::Sin => Syntax::Method("sin"),
            Op::Cos => Syntax::Method("cos"),
            Op::Tan => Syntax::Method("tan"),
            Op::Asin => Syntax::Method("asin"),
            Op::Acos => Syntax::Method("acos"),
            Op::Atan => Syntax::Method("atan"),
            Op::Exp => Syntax::Method("exp"),
            Op::Ln => Syntax::Method("ln"),
            Op::Abs => Syntax::Method("abs"),
            Op::Sign => Syntax::Sign,
            Op::Atan2 => Syntax::Method2("atan2"),
            Op::Min => Syntax::Method2("min"),
            Op::Max => Syntax::Method2("max"),
            Op::Select => Syntax::Select,
        }
    }

    /// Binding strength of the written operation.
    pub fn prec(self) -> Prec {
        match self.syntax() {
            Syntax::Infix(_, left, _) => left,
            Syntax::Neg => Prec::Unary,
            _ => Prec::Atom,
        }
    }

    /// The rounding-error magnitude of the result (see
    /// [`crate::tape::Tape::eval_with_magnitude`]): `|v|` plus the
    /// magnitudes `ma, mb, mc` of the operands weighted by the absolute
    /// partial derivatives of the operation at `a, b, c`. A first-order
    /// bound of the error of a whole evaluation, relative to the unit
    /// roundoff, is about this magnitude: it is large where terms cancel
    /// or a nearly cancelled value is divided by.
    pub fn magnitude(self, [a, b, c]: [f64; 3], [ma, mb, mc]: [f64; 3], v: f64) -> f64 {
        let propagated = match self {
            Op::Add | Op::Sub => ma + mb,
            Op::Neg => ma,
            Op::Mul => ma * b.abs() + mb * a.abs(),
            Op::Div => (ma + mb * v.abs()) / b.abs(),
            Op::Powi(n) => {
                if a == 0.0 {
                    f64::from(n == 1) * ma
                } else {
                    (f64::from(n) * v / a).abs() * ma
                }
            }
            Op::Sqrt => {
                if a == 0.0 {
                    if ma == 0.0 {
                        0.0
                    } else {
                        f64::INFINITY
                    }
                } else {
                    ma / (2.0 * v.abs())
                }
            }
            Op::Powf => {
                let db = if a == 0.0 {
                    if b < 1.0 {
                        f64::INFINITY
                    } else {
                        f64::from(b == 1.0)
                    }
                } else {
                    (b * v / a).abs()
                };
                let de = if mb == 0.0 {
                    0.0
                } else {
                    (v * a.abs().ln()).abs() * mb
                };
                zero_times(db, ma) + de
            }
            Op::Sin => a.cos().abs() * ma,
            Op::Cos => a.sin().abs() * ma,
            Op::Tan => (1.0 + v * v) * ma,
            Op::Asin | Op::Acos => ma / (1.0 - a * a).sqrt(),
            Op::Atan => ma / (1.0 + a * a),
            Op::Exp => v.abs() * ma,
            Op::Ln => ma / a.abs(),
            Op::Abs => ma,
            Op::Sign => 0.0,
            Op::Atan2 => (b.abs() * ma + a.abs() * mb) / (a * a + b * b),
            Op::Min | Op::Max => ma.max(mb),
            // A condition within rounding of zero may take either branch.
            Op::Select if a.abs() <= 1e-12 * ma => mb + mc + (b - c).abs(),
            Op::Select => {
                if a > 0.0 {
                    mb
                } else {
                    mc
                }
            }
        };
        let total = v.abs() + propagated;
        if total.is_nan() {
            f64::INFINITY
        } else {
            total
        }
    }
}

/// `d * m` with `0 * inf = 0`: an operand that does not vary contributes
/// nothing, however steep the operation.
fn zero_times(d: f64, m: f64) -> f64 {
    if m == 0.0 {
        0.0
    } else {
        d * m
    }
}

/// The sign of `x` as [`Op::Sign`] computes it.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `a^n` by square-and-multiply, the sequence of multiplications that
/// `f64::powi` performs in the generated code: with a constant exponent
/// LLVM expands `powi` into exactly these multiplications (the result
/// starts as the first odd power of `a`, then `r = r * a^(2^k)` for each
/// further set bit, the squares formed by `a = a * a`), and without one
/// the call goes to `__powidf2`, which runs the same loop. Multiplication
/// is commutative in IEEE arithmetic, so the order of the two factors of
/// each product does not matter. Tested against `f64::powi` for every
/// exponent from 1 to 64 (`codegen/tests/it/tape_ops.rs`).
#[inline]
pub fn powi(mut a: f64, mut n: u32) -> f64 {
    let mut r: Option<f64> = None;
    loop {
        if n & 1 != 0 {
            r = Some(match r {
                None => a,
                Some(r) => r * a,
            });
        }
        n >>= 1;
        if n == 0 {
            return r.unwrap_or(1.0);
        }
        a *= a;
    }
}

/// Multiplications of `a.powi(n)`: `floor(log2 n)` squarings and one
/// product per further set bit.
pub fn powi_muls(n: u32) -> u32 {
    if n == 0 {
        0
    } else {
        31 - n.leading_zeros() + n.count_ones() - 1
    }
}

/// How a constant exponent is computed, as the generated code writes it
/// (the sign of a negative exponent aside: `b^-e` is `1 / b^e`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Power {
    /// `b^1 = b`.
    Identity,
    /// `b.sqrt()` for `e = 1/2`.
    Sqrt,
    /// `b.powi(n)` for a whole `e` up to 64.
    Powi(u32),
    /// `b.powf(e)` otherwise.
    Powf(f64),
}

impl Power {
    /// The way `b^e` is computed for a constant `e >= 0`.
    pub fn of(e: f64) -> Power {
        if e == 1.0 {
            Power::Identity
        } else if e == 0.5 {
            Power::Sqrt
        } else if e.fract() == 0.0 && (0.0..=64.0).contains(&e) {
            Power::Powi(e as u32)
        } else {
            Power::Powf(e)
        }
    }

    /// `b^|e|` computed this way; `1 / b^|e|` for a negative `e` (what the
    /// generated code computes for `b^e`).
    pub fn eval(b: f64, e: f64) -> f64 {
        let v = match Power::of(e.abs()) {
            Power::Identity => b,
            Power::Sqrt => b.sqrt(),
            Power::Powi(n) => powi(b, n),
            Power::Powf(e) => b.powf(e),
        };
        if e < 0.0 {
            1.0 / v
        } else {
            v
        }
    }
}
