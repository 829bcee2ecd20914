#!/usr/bin/env python3
"""Operation counts of A + S after common subexpression elimination: ours
against SymPy's `cse`, both counted by SymPy's `count_ops`.

For each n, `examples/scaling.rs --sympy-dir DIR` writes A + S of the
first phase of the n-link pendulum chain on a cart:

- `chain<n>_dag.py`: the equations as a SymPy expression DAG, built with
  SymPy's own constructors (so SymPy sees its canonical form of the same
  equations); the subexpressions of the parameters alone are the symbols
  `c_<k>`, as the generated code reads them (computed once per parameter
  set, not per evaluation);
- `chain<n>_tape.txt`: our tape of `mass_matrix_rhs`, one assignment per
  statement (`x<id> = ...`, partial results `x<id>_<k>`, stores `out_<k>`),
  every operand in parentheses.

This script runs `cse` on the first and counts the operations of its
replacements and reduced expressions; it parses the second without
evaluation (the tape's operations as written) and counts each
assignment's right-hand side. Both counts are `count_ops`: an addition,
subtraction, multiplication, division, negation, power or function call
is one operation each. Our own counts (in the generated code's header)
count a power `x^n` as its multiplications and a negation as free.

Usage (SymPy in a venv outside the repository or under target/):

    python3 -m venv target/sympy-venv && target/sympy-venv/bin/pip install sympy
    cargo run --release --example scaling -- --frames ground --min-n 1 --max-n 20 \\
        --sympy-dir target/cse-sympy
    target/sympy-venv/bin/python scripts/cse_vs_sympy.py target/cse-sympy 1 20

Prints one line per n: ours, SymPy's, their ratio, and the seconds SymPy's
cse took.
"""

import sys
import time

import sympy
from sympy import count_ops, cse
from sympy.parsing.sympy_parser import parse_expr


def sympy_count(dag_file):
    """count_ops of SymPy's cse of the equations in `dag_file`."""
    namespace = {name: getattr(sympy, name) for name in dir(sympy)}
    with open(dag_file) as f:
        exec(f.read(), namespace)
    roots = namespace["roots"]
    start = time.time()
    replacements, reduced = cse(roots)
    took = time.time() - start
    ops = sum(count_ops(e) for _, e in replacements) + sum(count_ops(e) for e in reduced)
    return ops, took


def our_count(tape_file):
    """count_ops of our tape listing, each statement as written."""
    local = {}
    ops = 0
    with open(tape_file) as f:
        for line in f:
            lhs, rhs = line.split(" = ", 1)
            expr = parse_expr(rhs, local_dict=local, evaluate=False)
            ops += count_ops(expr)
            local[lhs] = sympy.Symbol(lhs)
    return ops


def main():
    folder = sys.argv[1]
    lo, hi = int(sys.argv[2]), int(sys.argv[3])
    print(f"{'n':>3} {'ours':>8} {'sympy':>8} {'ours/sympy':>10} {'cse s':>8}")
    for n in range(lo, hi + 1):
        ours = our_count(f"{folder}/chain{n}_tape.txt")
        theirs, took = sympy_count(f"{folder}/chain{n}_dag.py")
        print(f"{n:>3} {ours:>8} {theirs:>8} {ours / theirs:>10.3f} {took:>8.1f}", flush=True)


if __name__ == "__main__":
    main()
