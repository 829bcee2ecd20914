//! Cutting a long function into pieces: private `#[inline(never)]`
//! functions over consecutive statements of its tape, called in turn.
//! Compile time grows faster than linearly with the size of one function,
//! so bounded pieces keep large models buildable; the statements are the
//! same, so is CSE across the pieces, and the values a later piece reads
//! are passed on through a stack array `w`.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use crate::tape::{Bind, Operand, Tape};

use super::count::OpCounts;
use super::render::{self, Render, Stores};

/// Statements one function body may hold, whatever their operations: each
/// `let` opens a lexical scope nested in the previous one, and LLVM's DWARF
/// writer walks them recursively in a build with debug information, so a
/// function of 3,000 chained `let`s overflows rustc's stack (2,500 pass;
/// the potential's Hessian of `launcher_flex` has 6,100). Cheap statements
/// (a product of two values) reach that long before the operation budget
/// does. A piece may hold more where a store's partial results cannot be
/// cut.
pub(crate) const MAX_STATEMENTS: usize = 1_500;

/// `let`s one piece may hold, its statements and the values it reads from
/// earlier pieces together; a piece over it is cut finer.
pub(crate) const MAX_LETS: usize = 2_000;

/// A body cut into pieces: the body that calls them, the piece functions,
/// and the size of the array that carries values between them.
pub(crate) struct Split {
    pub calls: String,
    pub items: String,
    pub pieces: usize,
    pub slots: usize,
}

/// A signature as prettyplease writes it: on one line if that fits the
/// margin, else one parameter per line.
pub(crate) fn signature(
    out: &mut String,
    indent: usize,
    head: &str,
    params: &[String],
    tail: &str,
) {
    let pad = " ".repeat(indent);
    let flat = format!("{pad}{head}({}){tail}", params.join(", "));
    if flat.len() <= 89 {
        out.push_str(&flat);
    } else {
        let _ = writeln!(out, "{pad}{head}(");
        for p in params {
            let _ = writeln!(out, "{pad}    {p},");
        }
        let _ = write!(out, "{pad}){tail}");
    }
    out.push('\n');
}

/// Cuts a body of more than `budget` operations (`total`: those of the
/// whole tape) into pieces of about `budget` each, at statement boundaries
/// (never inside the partial results of one sum or product), keeping CSE
/// across them: a value a later piece reads is stored in the array `w`
/// where it is computed and read back where it is needed (slots are reused
/// once no later piece reads them). `None` if the body fits in one piece.
pub(crate) fn split(
    tape: &Tape,
    total: f64,
    r: &Render<'_>,
    stores: &dyn Stores,
    budget: f64,
    name: &str,
    params: &[String],
    call_args: &str,
) -> Option<Split> {
    let nst = tape.stmts.len();
    if total <= budget && nst <= MAX_STATEMENTS {
        return None;
    }
    let costs: Vec<f64> = (0..nst)
        .map(|k| OpCounts::of(tape.stmt_instrs(k)).total())
        .collect();
    let cont = |k: usize| matches!(tape.stmts[k].bind, Bind::Part(..));
    // The statement that defines each slot bound by a `let`, and the node
    // it names.
    let mut def: Vec<Option<(usize, u32)>> = vec![None; tape.instrs.len()];
    for (k, s) in tape.stmts.iter().enumerate() {
        if let (Bind::Let(id), Operand::Slot(v)) = (s.bind, s.value) {
            def[v as usize] = Some((k, id));
        }
    }
    // A piece's `let`s are its statements and the values it reads from
    // earlier pieces: cut finer until every piece's are within the bound.
    let mut most = MAX_STATEMENTS;
    let (segs, imports, last_use) = loop {
        let segs = segments(&costs, &cont, budget, most);
        if segs.len() < 2 {
            return None;
        }
        let (imports, last_use) = imports_of(tape, &segs, &def);
        let longest = (segs.iter().zip(&imports))
            .map(|(&(lo, hi), imp)| hi - lo + imp.len())
            .max()
            .unwrap_or(0);
        if longest <= MAX_LETS || most <= 64 {
            break (segs, imports, last_use);
        }
        most = most * 3 / 4;
    };
    // Slots: a value occupies one from the end of its piece to the start
    // of the piece after its last reader.
    let mut slot_of: Vec<usize> = vec![usize::MAX; tape.instrs.len()];
    let mut free: BTreeSet<usize> = BTreeSet::new();
    let mut expire: Vec<Vec<usize>> = vec![Vec::new(); segs.len() + 1];
    let mut slots = 0;
    let mut exports: Vec<Vec<(u32, usize)>> = vec![Vec::new(); segs.len()];
    for (j, &(lo, hi)) in segs.iter().enumerate() {
        for sl in std::mem::take(&mut expire[j]) {
            free.insert(sl);
        }
        for k in lo..hi {
            let (Bind::Let(id), Operand::Slot(v)) = (tape.stmts[k].bind, tape.stmts[k].value)
            else {
                continue;
            };
            let l = last_use[v as usize];
            if l == usize::MAX {
                continue;
            }
            let sl = match free.pop_first() {
                Some(sl) => sl,
                None => {
                    slots += 1;
                    slots - 1
                }
            };
            slot_of[v as usize] = sl;
            expire[l + 1].push(sl);
            exports[j].push((id, sl));
        }
    }
    let mut items = String::new();
    let mut calls = String::new();
    let _ = writeln!(calls, "        let mut w = [0.0; {slots}];");
    let mut all_params = params.to_vec();
    all_params.push(format!("w: &mut [f64; {slots}]"));
    for (j, &(lo, hi)) in segs.iter().enumerate() {
        items.push_str("    #[inline(never)]\n");
        signature(
            &mut items,
            4,
            &format!("fn {name}_part{j}"),
            &all_params,
            " {",
        );
        let mut imp = imports[j].clone();
        imp.sort_unstable();
        for (id, v) in imp {
            let _ = writeln!(items, "        let x{id} = w[{}];", slot_of[v as usize]);
        }
        render::statements(r, tape, (lo, hi), stores, 8, &mut items);
        for &(id, sl) in &exports[j] {
            let _ = writeln!(items, "        w[{sl}] = x{id};");
        }
        items.push_str("    }\n");
        let _ = writeln!(
            calls,
            "        {name}_part{j}(p, c, t, q, {call_args}&mut w);"
        );
    }
    Some(Split {
        calls,
        items,
        pieces: segs.len(),
        slots,
    })
}

/// Consecutive statements cut where the operations since the last cut
/// reach `budget` or the statements `most`, never inside a store's partial
/// results.
fn segments(
    costs: &[f64],
    cont: &dyn Fn(usize) -> bool,
    budget: f64,
    most: usize,
) -> Vec<(usize, usize)> {
    let nst = costs.len();
    let mut segs: Vec<(usize, usize)> = Vec::new();
    let (mut start, mut run) = (0, 0.0);
    for k in 0..nst {
        run += costs[k];
        let full = run >= budget || k + 1 - start >= most;
        if !cont(k) && full && k + 1 < nst {
            segs.push((start, k + 1));
            start = k + 1;
            run = 0.0;
        }
    }
    segs.push((start, nst));
    segs
}

/// Which earlier names each piece reads (node and slot), and the last
/// piece that reads each slot.
#[allow(clippy::type_complexity)]
fn imports_of(
    tape: &Tape,
    segs: &[(usize, usize)],
    def: &[Option<(usize, u32)>],
) -> (Vec<Vec<(u32, u32)>>, Vec<usize>) {
    let nst = tape.stmts.len();
    let seg_of = {
        let mut v = vec![0usize; nst];
        for (j, &(lo, hi)) in segs.iter().enumerate() {
            v[lo..hi].fill(j);
        }
        v
    };
    let mut imports: Vec<Vec<(u32, u32)>> = vec![Vec::new(); segs.len()];
    let mut last_use: Vec<usize> = vec![usize::MAX; tape.instrs.len()];
    for (j, &(lo, hi)) in segs.iter().enumerate() {
        for k in lo..hi {
            let range = tape.stmt_range(k);
            let reads = tape.instrs[range.clone()]
                .iter()
                .flat_map(|i| i.operands().iter().copied())
                .chain([tape.stmts[k].value]);
            for o in reads {
                let Operand::Slot(v) = o else { continue };
                if v as usize >= range.start {
                    continue;
                }
                if let Some((d, id)) = def[v as usize] {
                    if seg_of[d] < j && last_use[v as usize] != j {
                        imports[j].push((id, v));
                        last_use[v as usize] = j;
                    }
                }
            }
        }
    }
    (imports, last_use)
}
