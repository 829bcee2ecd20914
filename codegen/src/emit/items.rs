//! The items around the function bodies: `Params`, `INFO`, the model
//! struct, the phase modules with their signatures, the trait impl, as
//! text, laid out as prettyplease lays them out (formatting the output
//! again changes nothing: `codegen/tests/it/determinism.rs` and the tests
//! below check it with prettyplease on every shipped spec and on edge
//! cases). The bodies stand in as placeholder lines, `__body!(k);` and
//! `__pieces!(k);`, replaced afterwards.
//!
//! The layout of these items depends on the model only through the
//! lengths of names, numbers and lists, and prettyplease's rules for them
//! are few: a signature, array, tuple or match arm stays on one line if it
//! fits the 89-column margin, else it is broken (one parameter or element
//! per line; an arm into a block); a list of integers is filled line by
//! line; a struct literal stays on one line only if it is also at most 35
//! columns wide (every description struct is wider); a string or a number
//! never breaks, so a line holding a very long one is over the margin
//! whatever the layout.

use std::fmt::Write as _;

use proc_macro2::Literal;

use super::function::Function;
use super::model::{EventDirection, GenModel, GroupsMeta};
use super::pieces::signature;

/// prettyplease's margin.
const MARGIN: usize = 89;

/// One generated function of a phase: its phase, what it is and how many
/// values it stores.
pub(crate) struct FnSpec {
    pub phase: usize,
    pub function: Function,
    pub len: usize,
}

/// Parameters of the phase function `f` (as text), with `len` outputs,
/// and the arguments after `p, c, t, q` that a caller of its pieces passes.
/// A piece of `outputs` or `events` takes the fixed-size array the function
/// makes of its slice.
pub(crate) fn fn_params(
    f: Function,
    n: usize,
    n_pre: usize,
    len: usize,
    piece: bool,
) -> (Vec<String>, &'static str) {
    let mat = format!("&mut [[f64; {n}]; {n}]");
    let vec = format!("&mut [f64; {n}]");
    let qd = format!("qd: &[f64; {n}]");
    let out = if piece {
        format!("out: &mut [f64; {len}]")
    } else {
        "out: &mut [f64]".to_string()
    };
    let (rest, call): (Vec<String>, &str) = match f {
        Function::MassMatrix => (vec![format!("a: {mat}")], "a, "),
        Function::Rhs => (vec![qd, format!("s: {vec}")], "qd, s, "),
        Function::MassMatrixRhs => (
            vec![qd, format!("a: {mat}"), format!("s: {vec}")],
            "qd, a, s, ",
        ),
        Function::PotentialGradient => (vec![format!("g: {vec}")], "g, "),
        Function::PotentialHessian => (vec![format!("j: {mat}")], "j, "),
        Function::RhsJacobianQ | Function::RhsJacobianQd => {
            (vec![qd, format!("j: {mat}")], "qd, j, ")
        }
        Function::KineticEnergy | Function::Dissipation => (vec![qd], "qd, "),
        Function::PotentialEnergy => (vec![], ""),
        Function::GeneralizedForces => (vec![qd, format!("f: {vec}")], "qd, f, "),
        Function::Outputs | Function::Events => (vec![qd, out], "qd, out, "),
    };
    let mut params = vec![
        "p: &Params".to_string(),
        format!("c: &[f64; {n_pre}]"),
        "t: f64".to_string(),
        format!("q: &[f64; {n}]"),
    ];
    params.extend(rest);
    (params, call)
}

/// The parameters of the trait method `f` after `&self, t: f64, q`.
fn trait_params(f: Function, n: usize) -> Vec<String> {
    let mat = format!("&mut [[f64; {n}]; {n}]");
    let vec = format!("&mut [f64; {n}]");
    let qd = format!("qd: &[f64; {n}]");
    match f {
        Function::MassMatrix => vec![format!("a: {mat}")],
        Function::Rhs => vec![qd, format!("s: {vec}")],
        Function::MassMatrixRhs => vec![qd, format!("a: {mat}"), format!("s: {vec}")],
        Function::PotentialGradient => vec![format!("g: {vec}")],
        Function::PotentialHessian => vec![format!("h: {mat}")],
        Function::RhsJacobianQ | Function::RhsJacobianQd => vec![qd, format!("j: {mat}")],
        Function::KineticEnergy | Function::Dissipation => vec![qd],
        Function::PotentialEnergy => vec![],
        Function::GeneralizedForces => vec![qd, format!("f: {vec}")],
        Function::Outputs | Function::Events => vec![qd, "out: &mut [f64]".to_string()],
    }
}

/// The arguments the trait method `f` passes on after `&self.params,
/// &self.pre`.
fn trait_args(f: Function) -> &'static str {
    match f {
        Function::MassMatrix => "t, q, a",
        Function::Rhs => "t, q, qd, s",
        Function::MassMatrixRhs => "t, q, qd, a, s",
        Function::PotentialGradient => "t, q, g",
        Function::PotentialHessian => "t, q, h",
        Function::RhsJacobianQ | Function::RhsJacobianQd => "t, q, qd, j",
        Function::KineticEnergy | Function::Dissipation => "t, q, qd",
        Function::PotentialEnergy => "t, q",
        Function::GeneralizedForces => "t, q, qd, f",
        Function::Outputs | Function::Events => "t, q, qd, out",
    }
}

/// A string literal, escaped as Rust (and prettyplease) writes it.
fn string(v: &str) -> String {
    Literal::string(v).to_string()
}

/// A number as an unsuffixed literal, or a named constant.
fn number(v: f64) -> String {
    if v.is_nan() {
        "f64::NAN".to_string()
    } else if v == f64::INFINITY {
        "f64::INFINITY".to_string()
    } else if v == f64::NEG_INFINITY {
        "f64::NEG_INFINITY".to_string()
    } else if v < 0.0 {
        format!("-{}", Literal::f64_unsuffixed(-v))
    } else {
        Literal::f64_unsuffixed(v).to_string()
    }
}

/// A doc comment `///text` as prettyplease writes the attribute
/// `#[doc = text]`: one line. Control characters (a line break would make
/// it a block comment, a carriage return is not allowed in a doc comment)
/// become spaces, trailing spaces go, and a leading `/` gets a space
/// before it (`////` would be a plain comment).
fn doc(o: &mut String, indent: usize, text: &str) {
    let mut d: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    d.truncate(d.trim_end_matches(' ').len());
    if d.starts_with('/') {
        d.insert(0, ' ');
    }
    let _ = writeln!(o, "{:indent$}///{d}", "");
}

/// The text writer of the items, with the layout rules.
struct Items {
    o: String,
}

impl Items {
    /// One line at `indent`.
    fn line(&mut self, indent: usize, text: &str) {
        let _ = writeln!(self.o, "{:indent$}{text}", "");
    }

    /// `head[elems]tail`: on one line if it fits, else one element per line.
    fn array(&mut self, indent: usize, head: &str, elems: &[String], tail: &str) {
        let flat = format!("{:indent$}{head}[{}]{tail}", "", elems.join(", "));
        if elems.is_empty() || flat.len() <= MARGIN {
            let _ = writeln!(self.o, "{flat}");
            return;
        }
        self.line(indent, &format!("{head}["));
        for e in elems {
            self.line(indent + 4, &format!("{e},"));
        }
        self.line(indent, &format!("]{tail}"));
    }

    /// `head[elems]tail` for a list of integers, which prettyplease fills
    /// line by line when it does not fit on one. `counted` is the length of
    /// what follows on the line and counts for the fit (`,` between fields;
    /// the trailing `,` of a last field does not count).
    fn int_array(
        &mut self,
        indent: usize,
        head: &str,
        elems: &[String],
        tail: &str,
        counted: usize,
    ) {
        let flat = format!("{:indent$}{head}[{}]", "", elems.join(", "));
        if elems.is_empty() || flat.len() + counted <= MARGIN {
            let _ = writeln!(self.o, "{flat}{tail}");
            return;
        }
        self.line(indent, &format!("{head}["));
        let pad = indent + 4;
        let mut cur = String::new();
        for (k, e) in elems.iter().enumerate() {
            let last = k + 1 == elems.len();
            // The element and the comma after it (not after the last one,
            // where the comma is the break's).
            let chunk = if last { e.len() } else { e.len() + 1 };
            if !cur.is_empty() && pad + cur.len() + 1 + chunk > MARGIN {
                self.line(pad, &cur);
                cur.clear();
            }
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(e);
            cur.push(',');
        }
        self.line(pad, &cur);
        self.line(indent, &format!("]{tail}"));
    }

    /// A field `name: (a, b),` of a broken struct literal: the tuple on
    /// one line if it fits, else one element per line. `last`: the field's
    /// comma does not count for the fit.
    fn tuple_field(&mut self, indent: usize, name: &str, (a, b): (String, String), last: bool) {
        let flat = format!("{:indent$}{name}: ({a}, {b})", "");
        if flat.len() + usize::from(!last) <= MARGIN {
            let _ = writeln!(self.o, "{flat},");
            return;
        }
        self.line(indent, &format!("{name}: ("));
        self.line(indent + 4, &format!("{a},"));
        self.line(indent + 4, &format!("{b},"));
        self.line(indent, "),");
    }

    /// The match arm `pat => body,` at `indent`: on one line if it fits,
    /// else a block around the body (`;` after it with `semi`). `broken`
    /// writes the body when even the block's line does not fit it. The
    /// comma after a one-line arm and the `;` in the block do not count for
    /// the fit (prettyplease writes them only when it has decided).
    fn arm(
        &mut self,
        indent: usize,
        pat: &str,
        body: &str,
        semi: bool,
        broken: &dyn Fn(&mut Items, usize),
    ) {
        let flat = format!("{:indent$}{pat} => {body}", "");
        if flat.len() <= MARGIN {
            let _ = writeln!(self.o, "{flat},");
            return;
        }
        self.line(indent, &format!("{pat} => {{"));
        if indent + 4 + body.len() <= MARGIN {
            self.line(
                indent + 4,
                &format!("{body}{}", if semi { ";" } else { "" }),
            );
        } else {
            broken(self, indent + 4);
        }
        self.line(indent, "}");
    }
}

/// The items around the bodies (see the [module documentation](self)),
/// with the placeholder `__body!(k);` for body `k` and `__pieces!(k);` for
/// the pieces it is cut into.
pub(crate) fn items(m: &GenModel, n_pre: usize, specs: &[FnSpec]) -> String {
    let n = m.coords.len();
    let mut it = Items {
        o: String::with_capacity(64 * 1024),
    };
    let names: Vec<String> = m.params.iter().map(|p| string(&p.name)).collect();
    it.o.push_str(&format!(
        "/// Number of generalized coordinates.\npub const N: usize = {n};\n/// Number of outputs.\npub const N_OUTPUTS: usize = {};\n/// Number of events.\npub const N_EVENTS: usize = {};\n",
        m.outputs.len(),
        m.events.len()
    ));
    it.line(
        0,
        "/// The model's parameters: runtime values, so a sweep needs no rebuild.",
    );
    it.line(0, "#[derive(Debug, Clone, Copy, PartialEq)]");
    if m.params.is_empty() {
        it.line(0, "pub struct Params {}");
    } else {
        it.line(0, "pub struct Params {");
        for p in &m.params {
            let text = if p.unit.is_empty() {
                p.description.clone()
            } else {
                format!("{} \\[{}\\]", p.description, p.unit)
            };
            doc(&mut it.o, 4, &text);
            it.line(4, &format!("pub {}: f64,", p.name));
        }
        it.line(0, "}");
    }
    it.line(0, "impl Default for Params {");
    it.line(4, "fn default() -> Self {");
    let fields: Vec<String> = m
        .params
        .iter()
        .map(|p| format!("{}: {}", p.name, number(p.default)))
        .collect();
    let flat = if fields.is_empty() {
        "Self {}".to_string()
    } else {
        format!("Self {{ {} }}", fields.join(", "))
    };
    if flat.len() <= 35 {
        it.line(8, &flat);
    } else {
        it.line(8, "Self {");
        for f in &fields {
            it.line(12, &format!("{f},"));
        }
        it.line(8, "}");
    }
    it.line(4, "}");
    it.line(0, "}");
    it.line(0, "impl Params {");
    it.line(4, "/// Parameter names, in spec order.");
    it.array(
        4,
        &format!("pub const NAMES: [&'static str; {}] = ", names.len()),
        &names,
        ";",
    );
    it.line(4, "/// Value of the parameter `name`.");
    it.line(4, "pub fn get(&self, name: &str) -> Option<f64> {");
    it.line(8, "match name {");
    for (p, nm) in m.params.iter().zip(&names) {
        let field = p.name.clone();
        it.arm(12, nm, &format!("Some(self.{field})"), false, &|it, ind| {
            // `Some(` and its argument on lines of their own; the field
            // access broken before the dot if it does not fit either.
            it.line(ind, "Some(");
            if ind + 4 + "self.".len() + field.len() <= MARGIN {
                it.line(ind + 4, &format!("self.{field},"));
            } else {
                it.line(ind + 4, "self");
                it.line(ind + 8, &format!(".{field},"));
            }
            it.line(ind, ")");
        });
    }
    it.line(12, "_ => None,");
    it.line(8, "}");
    it.line(4, "}");
    it.line(
        4,
        "/// Sets the parameter `name`; unknown names are rejected.",
    );
    it.o.push_str(SET_HEAD);
    for (p, nm) in m.params.iter().zip(&names) {
        let field = p.name.clone();
        let body = format!("self.{field} = value");
        let flat = format!("{:12}{nm} => {body}", "");
        if flat.len() <= MARGIN {
            it.line(0, &format!("{flat},"));
            continue;
        }
        it.line(12, &format!("{nm} => {{"));
        // The assignment in the block stays on one line (over the margin)
        // until `self.<field> =` reaches the margin (as measured with
        // prettyplease for every length, `names_of_every_length`).
        if 16 + "self.".len() + field.len() + " =".len() < MARGIN {
            it.line(16, &format!("{body};"));
        } else {
            it.line(16, "self");
            it.line(20, &format!(".{field} = value;"));
        }
        it.line(12, "}");
    }
    it.o.push_str(SET_TAIL);

    // The static description: every struct literal in it is broken.
    it.line(0, "/// Static description of the model.");
    it.line(
        0,
        "pub static INFO: ::launcher_core::ModelInfo = ::launcher_core::ModelInfo {",
    );
    it.line(4, &format!("name: {},", string(&m.name)));
    it.line(4, &format!("description: {},", string(&m.description)));
    let list =
        |it: &mut Items, field: &str, len: usize, ty: &str, each: &dyn Fn(&mut Items, usize)| {
            if len == 0 {
                it.line(4, &format!("{field}: &[],"));
                return;
            }
            it.line(4, &format!("{field}: &["));
            for k in 0..len {
                it.line(8, &format!("::launcher_core::{ty} {{"));
                each(it, k);
                it.line(8, "},");
            }
            it.line(4, "],");
        };
    list(&mut it, "params", m.params.len(), "ParamInfo", &|it, k| {
        let p = &m.params[k];
        it.line(12, &format!("name: {},", string(&p.name)));
        it.line(12, &format!("default: {},", number(p.default)));
        it.line(12, &format!("unit: {},", string(&p.unit)));
        it.line(12, &format!("description: {},", string(&p.description)));
    });
    list(
        &mut it,
        "coordinates",
        m.coords.len(),
        "CoordInfo",
        &|it, k| {
            let c = &m.coords[k];
            it.line(12, &format!("name: {},", string(&c.name)));
            it.line(12, &format!("unit: {},", string(&c.unit)));
            it.line(12, &format!("description: {},", string(&c.description)));
            it.tuple_field(12, "range", (number(c.range.0), number(c.range.1)), false);
            let r = c.rate_range;
            it.tuple_field(12, "rate_range", (number(r.0), number(r.1)), false);
            match c.start {
                Some(v) => it.line(12, &format!("start: Some({}),", number(v))),
                None => it.line(12, "start: None,"),
            }
        },
    );
    list(
        &mut it,
        "outputs",
        m.outputs.len(),
        "OutputInfo",
        &|it, k| {
            let x = &m.outputs[k];
            it.line(12, &format!("name: {},", string(&x.name)));
            it.line(12, &format!("unit: {},", string(&x.unit)));
            it.line(12, &format!("description: {},", string(&x.description)));
        },
    );
    let opt = |v: Option<usize>| v.map_or("None".to_string(), |k| format!("Some({k})"));
    list(&mut it, "events", m.events.len(), "EventInfo", &|it, k| {
        let e = &m.events[k];
        let dir = match e.direction {
            EventDirection::Rising => "Rising",
            EventDirection::Falling => "Falling",
            EventDirection::Either => "Either",
        };
        it.line(12, &format!("name: {},", string(&e.name)));
        it.line(12, &format!("description: {},", string(&e.description)));
        it.line(
            12,
            &format!("direction: ::launcher_core::Direction::{dir},"),
        );
        it.line(12, &format!("from_phase: {},", opt(e.from)));
        it.line(12, &format!("to_phase: {},", opt(e.to)));
        it.line(12, &format!("terminal: {},", e.terminal));
    });
    let phases: Vec<(&str, &str, &[usize])> = match &m.groups {
        Some(g) => (g.phases.iter())
            .map(|p| (p.name.as_str(), p.description.as_str(), &p.frozen[..]))
            .collect(),
        None => (m.phases.iter())
            .map(|p| (p.name.as_str(), p.description.as_str(), &p.frozen[..]))
            .collect(),
    };
    list(&mut it, "phases", phases.len(), "PhaseInfo", &|it, k| {
        let (name, description, frozen) = phases[k];
        it.line(12, &format!("name: {},", string(name)));
        it.line(12, &format!("description: {},", string(description)));
        let fr: Vec<String> = frozen.iter().map(|k| k.to_string()).collect();
        it.int_array(12, "frozen: &", &fr, ",", 0);
    });
    it.line(0, "};");
    if let Some(g) = &m.groups {
        groups_items(&mut it, g);
    }
    it.line(0, "/// Initial guess of the coordinates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| number(c.initial)).collect();
    it.array(
        0,
        &format!("pub const INITIAL_Q: [f64; {n}] = "),
        &init,
        ";",
    );
    it.line(0, "/// Initial rates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| number(c.rate_initial)).collect();
    it.array(
        0,
        &format!("pub const INITIAL_QD: [f64; {n}] = "),
        &init,
        ";",
    );
    it.line(
        0,
        "/// Subexpressions of the parameters alone, computed once per",
    );
    it.line(0, "/// parameter set instead of at every evaluation.");
    it.line(0, "#[allow(unused_mut)]");
    it.line(
        0,
        &format!("pub fn precompute(p: &Params) -> [f64; {n_pre}] {{"),
    );
    it.line(4, "__body!(0);");
    it.line(0, "}");
    let model_items = MODEL_ITEMS.replace("{n_pre}", &n_pre.to_string());
    if m.groups.is_some() {
        it.o.push_str(&grouped_model_items(&model_items, m.groups.as_ref()));
    } else {
        it.o.push_str(&model_items);
    }

    // Phase modules.
    for (k, _) in m.phases.iter().enumerate() {
        it.line(0, "/// Equations of one phase.");
        it.line(0, &format!("pub mod phase{k} {{"));
        it.line(4, "use super::Params;");
        for (idx, spec) in specs.iter().enumerate().filter(|(_, s)| s.phase == k) {
            it.line(4, &format!("__pieces!({});", idx + 1));
            it.line(4, &format!("/// {}", spec.function.doc()));
            if spec.function.inline() {
                it.line(4, "#[inline]");
            }
            let (params, _) = fn_params(spec.function, n, n_pre, spec.len, false);
            let ret = if spec.function.is_scalar() {
                " -> f64 {"
            } else {
                " {"
            };
            let head = format!("pub fn {}", spec.function.name());
            signature(&mut it.o, 4, &head, &params, ret);
            if matches!(spec.function, Function::Outputs | Function::Events) {
                it.line(
                    8,
                    &format!(
                        "let Some(out) = out.first_chunk_mut::<{}>() else {{ return }};",
                        spec.len
                    ),
                );
            }
            it.line(8, &format!("__body!({});", idx + 1));
            it.line(4, "}");
        }
        it.line(0, "}");
    }

    // The trait impl: dispatch on the phase.
    it.line(0, &format!("impl ::launcher_core::Model<{n}> for Model {{"));
    let head = TRAIT_HEAD.replace("{n}", &n.to_string());
    if m.groups.is_some() {
        it.o.push_str(&grouped_trait_head(&head));
    } else {
        it.o.push_str(&head);
    }
    let nph = m.phases.len();
    for f in Function::ALL {
        if f.inline() {
            it.line(4, "#[inline]");
        }
        let mut params = vec![
            "&self".to_string(),
            "t: f64".to_string(),
            format!("q: &[f64; {n}]"),
        ];
        params.extend(trait_params(f, n));
        let ret = if f.is_scalar() { " -> f64 {" } else { " {" };
        signature(&mut it.o, 4, &format!("fn {}", f.name()), &params, ret);
        it.line(8, "match self.phase {");
        for k in 0..nph {
            let arm = if k + 1 == nph {
                "_".to_string()
            } else {
                k.to_string()
            };
            let call = format!(
                "phase{k}::{}(&self.params, &self.pre, {})",
                f.name(),
                trait_args(f)
            );
            it.arm(12, &arm, &call, false, &|it, ind| it.line(ind, &call));
        }
        it.line(8, "}");
        it.line(4, "}");
    }
    it.line(0, "}");
    it.o
}

/// `GROUPS`, the groups of a model's phases.
fn groups_items(it: &mut Items, g: &GroupsMeta) {
    it.line(
        0,
        "/// The groups of the phases: one phase machine per group.",
    );
    it.line(
        0,
        "pub static GROUPS: ::launcher_core::PhaseGroups = ::launcher_core::PhaseGroups {",
    );
    let group: Vec<String> = g.group.iter().map(|k| k.to_string()).collect();
    it.int_array(4, "group: &", &group, ",", 0);
    let switch: Vec<String> = g.switch.iter().map(|s| string(s)).collect();
    it.int_array(4, "switch: &", &switch, ",", 0);
    it.line(0, "};");
}

/// The model of a spec with groups: [`MODEL_ITEMS`] with the state of the
/// groups, whose switches it writes into the parameters.
fn grouped_model_items(items: &str, g: Option<&GroupsMeta>) -> String {
    // Where `phase` starts: the phase of the group furthest behind with
    // every group in its first phase (`launcher_core::GroupState::phase`).
    let start = g.map_or(0, |g| {
        let ahead = |p: usize| {
            (p + 1..g.group.len())
                .filter(|&q| g.group[q] == g.group[p])
                .count()
        };
        let mut best = (0, 0);
        for p in 0..g.group.len() {
            let first = !g.group[..p].contains(&g.group[p]);
            if first && ahead(p) >= best.0 {
                best = (ahead(p), p);
            }
        }
        best.1
    });
    let out = items
        .replace(
            "    pub phase: usize,\n}",
            "    pub phase: usize,\n    /// The current phase of every group.\n    \
             groups: ::launcher_core::GroupState,\n}",
        )
        .replace(
            "            phase: 0,\n",
            &format!(
                "            phase: {start},\n            groups: ::launcher_core::GroupState::new(\
                 &INFO, &GROUPS),\n"
            ),
        )
        .replace(
            "        self.pre = precompute(&params);\n        self.params = params;\n",
            "        self.params = params;\n        self.write_switches();\n",
        );
    out + GROUPED_MODEL_SYNC
}

/// The trait methods of a model with groups: [`TRAIT_HEAD`] with the
/// switches kept as the groups' state says, and the phase methods of
/// `launcher_core::groups`.
fn grouped_trait_head(head: &str) -> String {
    head.replace(
        "        self.params.set(name, value)?;\n        self.pre = precompute(&self.params);\n",
        "        self.params.set(name, value)?;\n        self.write_switches();\n",
    )
    .replace(
        "    fn set_phase(&mut self, phase: usize) {\n        self.phase = phase;\n    }\n",
        GROUPED_PHASE_METHODS,
    )
}

/// The methods of a model with groups that write its switches.
const GROUPED_MODEL_SYNC: &str = "impl Model {
    /// Writes every phase's switch from the state of the groups (1 for the
    /// current phases, 0 for the others), then the precomputed values.
    fn write_switches(&mut self) {
        for (name, value) in self.groups.switches(&GROUPS) {
            let _ = self.params.set(name, value);
        }
        self.pre = precompute(&self.params);
    }
}
";

/// The phase methods of a model with groups.
const GROUPED_PHASE_METHODS: &str = "    fn set_phase(&mut self, phase: usize) {
        self.groups.reset(&INFO, &GROUPS, phase);
        self.phase = self.groups.phase(&GROUPS);
        self.write_switches();
    }
    fn watches(&self, event: usize) -> bool {
        self.groups.watches(&INFO, event)
    }
    fn fire(&mut self, event: usize) {
        if self.groups.fire(&INFO, &GROUPS, event).is_some() {
            self.phase = self.groups.phase(&GROUPS);
            self.write_switches();
        }
    }
    fn frozen(&self) -> &[usize] {
        self.groups.frozen()
    }
";

/// The head of `Params::set`, up to its match arms.
const SET_HEAD: &str = "    pub fn set(
        &mut self,
        name: &str,
        value: f64,
    ) -> Result<(), ::launcher_core::UnknownParameter> {
        match name {
";

/// The rest of `Params::set` after its match arms.
const SET_TAIL: &str = "            _ => {
                return Err(::launcher_core::UnknownParameter {
                    name: name.to_string(),
                    known: Self::NAMES.join(\", \"),
                });
            }
        }
        Ok(())
    }
}
";

const MODEL_ITEMS: &str = "/// The model: parameters, the values precomputed from them, and the
/// current phase. The parameters are private so that the
/// precomputed values can never be stale: change them with
/// `set_param` or `set_params`.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: Params,
    pre: [f64; {n_pre}],
    /// Index of the current phase in `INFO.phases`.
    pub phase: usize,
}
impl Default for Model {
    fn default() -> Self {
        Self::with_params(Params::default())
    }
}
impl Model {
    /// The model with default parameters, in its first phase.
    pub fn new() -> Self {
        Self::default()
    }
    /// The model with the given parameters, in its first phase.
    pub fn with_params(params: Params) -> Self {
        Self {
            pre: precompute(&params),
            params,
            phase: 0,
        }
    }
    /// The current parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Replaces all parameters.
    pub fn set_params(&mut self, params: Params) {
        self.pre = precompute(&params);
        self.params = params;
    }
}
";

/// The methods of the trait impl that do not dispatch (`{n}`: the number
/// of coordinates).
const TRAIT_HEAD: &str = "    fn info(&self) -> &'static ::launcher_core::ModelInfo {
        &INFO
    }
    fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name)
    }
    fn set_param(
        &mut self,
        name: &str,
        value: f64,
    ) -> Result<(), ::launcher_core::UnknownParameter> {
        self.params.set(name, value)?;
        self.pre = precompute(&self.params);
        Ok(())
    }
    fn initial_state(&self) -> ([f64; {n}], [f64; {n}]) {
        (INITIAL_Q, INITIAL_QD)
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
";

#[cfg(test)]
mod tests {
    use super::*;

    fn base(name: &str) -> GenModel {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../model-spec")
            .join(format!("{name}.toml"));
        let text = std::fs::read_to_string(path).expect("spec");
        let spec = crate::spec::parse(&text, name).expect("parses");
        crate::lower::lower(&spec, name).expect("lowers").model
    }

    /// The items of `m` are what prettyplease makes of them.
    #[track_caller]
    fn check(m: &GenModel, n_pre: usize, what: &str) {
        let specs = super::super::Plan::specs_of(m);
        let text = items(m, n_pre, &specs);
        let file = syn::parse_file(&text).unwrap_or_else(|e| panic!("{what}: {e}\n{text}"));
        let again = prettyplease::unparse(&file);
        if again != text {
            let k = text
                .lines()
                .zip(again.lines())
                .position(|(a, b)| a != b)
                .unwrap_or(0);
            panic!(
                "{what}: line {}:\n  written:      {:?}\n  prettyplease: {:?}",
                k + 1,
                text.lines().nth(k),
                again.lines().nth(k)
            );
        }
    }

    #[test]
    fn every_shipped_spec() {
        for name in [
            "launcher",
            "pendulum",
            "spring_mass_damper",
            "double_pendulum",
            "cart_pole",
        ] {
            let m = base(name);
            for n_pre in [0, 7, 65, 1234] {
                check(&m, n_pre, name);
            }
        }
    }

    /// Parameter names of every length up to past the margin: the match
    /// arms of `get` and `set` go from one line to a block to broken
    /// expressions.
    #[test]
    fn names_of_every_length() {
        let mut b = base("spring_mass_damper");
        b.params.truncate(2);
        for len in 1..=100 {
            let mut m = b.clone();
            m.params.truncate(2);
            m.params[0].name = "p".repeat(len);
            m.params[1].name = format!("a{}", "b".repeat(len / 2));
            m.params[1].default = -1.5e-7;
            check(&m, 3, &format!("names of {len}"));
        }
        let mut none = b.clone();
        none.params.clear();
        check(&none, 0, "no parameters");
        let mut one = b.clone();
        one.params.truncate(1);
        one.params[0].name = "a".into();
        one.params[0].default = 0.0;
        check(&one, 0, "one short parameter");
    }

    /// Lists of frozen coordinates of every length, filled line by line.
    #[test]
    fn frozen_lists_of_every_length() {
        // The list is written as it is; the model need not have these
        // coordinates for the layout.
        let mut m = base("spring_mass_damper");
        m.params.truncate(1);
        for len in 0..=70 {
            for offset in [0, 7, 95, 990] {
                m.phases[0].frozen = (0..len).map(|k| k + offset).collect();
                check(&m, 1, &format!("{len} frozen from {offset}"));
            }
        }
    }

    /// Numbers of many lengths in the ranges: the tuples stay on one line or
    /// break, around the margin.
    #[test]
    fn ranges_around_the_margin() {
        let b = base("spring_mass_damper");
        let mut values = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            1e300,
            -1e300,
        ];
        let mut v = 1.0f64;
        for _ in 0..40 {
            values.push(v);
            values.push(-v / 3.0);
            v *= 10.0;
        }
        let mut m = b.clone();
        m.params.truncate(1);
        for (k, &lo) in values.iter().enumerate() {
            for &hi in values.iter().skip(k % 11).step_by(11) {
                m.coords[0].range = (lo, hi);
                m.coords[0].rate_range = (hi, lo);
                m.params[0].default = lo;
                m.coords[0].initial = hi;
                check(&m, 2, &format!("range ({lo}, {hi})"));
            }
        }
    }

    /// Strings that need escapes, docs with control characters, leading
    /// slashes and trailing spaces, empty texts, many phases.
    #[test]
    fn odd_strings_and_many_phases() {
        let b = base("double_pendulum");
        let docs = [
            "a \"quoted\" back\\slash, 45°, {braces}",
            "tab\there",
            "two\nlines",
            "carriage\rreturn",
            "/leading slash",
            "!bang",
            "trailing spaces   ",
            "",
            " ",
        ];
        for d in docs {
            let mut m = b.clone();
            m.params[0].description = d.into();
            m.params[1].description = d.into();
            m.params[1].unit = String::new();
            m.description = d.into();
            m.outputs[0].description = d.into();
            m.outputs[0].unit = String::new();
            m.phases[0].description = d.into();
            check(&m, 1, &format!("doc {d:?}"));
        }
        let mut m = b.clone();
        m.outputs.clear();
        m.name = "x".into();
        while m.phases.len() < 12 {
            m.phases.push(m.phases[0].clone());
        }
        check(&m, 4, "twelve phases, no outputs");
    }
}
