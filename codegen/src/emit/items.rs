//! The items around the function bodies: `Params`, `INFO`, the model
//! struct, the phase modules with their signatures, the trait impl.

use std::fmt::Write as _;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::function::Function;
use super::model::{EventDirection, GenModel};
use super::pieces::signature;

/// One generated function of a phase: its index among the bodies, its
/// phase, what it is and how many values it stores.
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

fn lit(s: &str) -> Literal {
    Literal::string(s)
}

/// A number as tokens (metadata: defaults, ranges).
fn f(v: f64) -> TokenStream {
    if v.is_nan() {
        quote!(f64::NAN)
    } else if v == f64::INFINITY {
        quote!(f64::INFINITY)
    } else if v == f64::NEG_INFINITY {
        quote!(f64::NEG_INFINITY)
    } else if v < 0.0 {
        let l = Literal::f64_unsuffixed(-v);
        quote!(-#l)
    } else {
        let l = Literal::f64_unsuffixed(v);
        quote!(#l)
    }
}

/// The items around the bodies, formatted by prettyplease, with the
/// placeholder `__body!(k);` for body `k`.
pub(crate) fn scaffold(m: &GenModel, n_pre: usize, specs: &[FnSpec]) -> Result<String, String> {
    let n = m.coords.len();
    let nl = Literal::usize_unsuffixed(n);
    let n_out = Literal::usize_unsuffixed(m.outputs.len());
    let n_ev = Literal::usize_unsuffixed(m.events.len());

    // Params.
    let fields: Vec<_> = m
        .params
        .iter()
        .map(|p| format_ident!("{}", p.name))
        .collect();
    let docs: Vec<String> = m
        .params
        .iter()
        .map(|p| {
            if p.unit.is_empty() {
                p.description.clone()
            } else {
                format!("{} [{}]", p.description, p.unit)
            }
        })
        .collect();
    let defaults: Vec<TokenStream> = m.params.iter().map(|p| f(p.default)).collect();
    let names: Vec<Literal> = m.params.iter().map(|p| lit(&p.name)).collect();
    let param_infos: Vec<TokenStream> = m
        .params
        .iter()
        .map(|p| {
            let (nm, u, d, v) = (
                lit(&p.name),
                lit(&p.unit),
                lit(&p.description),
                f(p.default),
            );
            quote!(::launcher_core::ParamInfo { name: #nm, default: #v, unit: #u, description: #d })
        })
        .collect();
    let coord_infos: Vec<TokenStream> = m
        .coords
        .iter()
        .map(|c| {
            let (nm, u, d) = (lit(&c.name), lit(&c.unit), lit(&c.description));
            let (a, b) = (f(c.range.0), f(c.range.1));
            let (ra, rb) = (f(c.rate_range.0), f(c.rate_range.1));
            quote!(::launcher_core::CoordInfo { name: #nm, unit: #u, description: #d, range: (#a, #b), rate_range: (#ra, #rb) })
        })
        .collect();
    let output_infos: Vec<TokenStream> = m
        .outputs
        .iter()
        .map(|o| {
            let (nm, u, d) = (lit(&o.name), lit(&o.unit), lit(&o.description));
            quote!(::launcher_core::OutputInfo { name: #nm, unit: #u, description: #d })
        })
        .collect();
    let opt = |v: Option<usize>| match v {
        Some(k) => {
            let k = Literal::usize_unsuffixed(k);
            quote!(Some(#k))
        }
        None => quote!(None),
    };
    let event_infos: Vec<TokenStream> = m
        .events
        .iter()
        .map(|e| {
            let (nm, d) = (lit(&e.name), lit(&e.description));
            let dir = match e.direction {
                EventDirection::Rising => quote!(::launcher_core::Direction::Rising),
                EventDirection::Falling => quote!(::launcher_core::Direction::Falling),
                EventDirection::Either => quote!(::launcher_core::Direction::Either),
            };
            let (from, to, term) = (opt(e.from), opt(e.to), e.terminal);
            quote!(::launcher_core::EventInfo { name: #nm, description: #d, direction: #dir, from_phase: #from, to_phase: #to, terminal: #term })
        })
        .collect();
    let phase_infos: Vec<TokenStream> = m
        .phases
        .iter()
        .map(|p| {
            let (nm, d) = (lit(&p.name), lit(&p.description));
            let fr = p.frozen.iter().map(|&k| Literal::usize_unsuffixed(k));
            quote!(::launcher_core::PhaseInfo { name: #nm, description: #d, frozen: &[#(#fr),*] })
        })
        .collect();
    let initial: Vec<TokenStream> = m.coords.iter().map(|c| f(c.initial)).collect();
    let rate_initial: Vec<TokenStream> = m.coords.iter().map(|c| f(c.rate_initial)).collect();

    let n_pre_v = n_pre;
    let n_pre = Literal::usize_unsuffixed(n_pre);
    let placeholder = |k: usize| {
        let k = Literal::usize_unsuffixed(k);
        quote!(__body!(#k);)
    };
    let pre_ph = placeholder(0);
    let pre_fn = quote! {
        /// Subexpressions of the parameters alone, computed once per
        /// parameter set instead of at every evaluation.
        #[allow(unused_mut)]
        pub fn precompute(p: &Params) -> [f64; #n_pre] {
            #pre_ph
        }
    };

    // Phase modules.
    let mut phase_mods = Vec::new();
    for (k, _) in m.phases.iter().enumerate() {
        let modname = format_ident!("phase{}", k);
        let mut fns = Vec::new();
        for (idx, spec) in specs.iter().enumerate().filter(|(_, s)| s.phase == k) {
            let len = Literal::usize_unsuffixed(spec.len);
            // The parameters after `p, c, t, q`, from the one list of them.
            let (params, _) = fn_params(spec.function, n, n_pre_v, spec.len, false);
            let args: TokenStream = params[4..]
                .join(", ")
                .parse()
                .map_err(|e| format!("internal error: parameters do not lex: {e}"))?;
            let inline = spec.function.inline();
            let outputs = matches!(spec.function, Function::Outputs | Function::Events);
            let prelude = outputs
                .then(|| quote!(let Some(out) = out.first_chunk_mut::<#len>() else { return };));
            let ret = spec.function.is_scalar().then(|| quote!(-> f64));
            let inline = inline.then(|| quote!(#[inline]));
            let fi = format_ident!("{}", spec.function.name());
            // Body idx + 1; its pieces, if it is split, go before it.
            let ph = placeholder(idx + 1);
            let pieces = Literal::usize_unsuffixed(idx + 1);
            fns.push(quote! {
                __pieces!(#pieces);
                #inline
                pub fn #fi(p: &Params, c: &[f64; #n_pre], t: f64, q: &[f64; #nl], #args) #ret {
                    #prelude
                    #ph
                }
            });
        }
        phase_mods.push(quote! {
            /// Equations of one phase.
            pub mod #modname {
                use super::Params;
                #(#fns)*
            }
        });
    }

    let nph = m.phases.len();
    let dispatch = |call: TokenStream| -> TokenStream {
        let arms = (0..nph).map(|k| {
            let md = format_ident!("phase{}", k);
            let kk = Literal::usize_unsuffixed(k);
            if k + 1 == nph {
                quote!(_ => #md::#call)
            } else {
                quote!(#kk => #md::#call)
            }
        });
        quote!(match self.phase { #(#arms,)* })
    };
    let d_mass = dispatch(quote!(mass_matrix(&self.params, &self.pre, t, q, a)));
    let d_rhs = dispatch(quote!(rhs(&self.params, &self.pre, t, q, qd, s)));
    let d_as = dispatch(quote!(mass_matrix_rhs(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        a,
        s
    )));
    let d_grad = dispatch(quote!(potential_gradient(&self.params, &self.pre, t, q, g)));
    let d_hess = dispatch(quote!(potential_hessian(&self.params, &self.pre, t, q, h)));
    let d_jq = dispatch(quote!(rhs_jacobian_q(&self.params, &self.pre, t, q, qd, j)));
    let d_jqd = dispatch(quote!(rhs_jacobian_qd(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        j
    )));
    let d_t = dispatch(quote!(kinetic_energy(&self.params, &self.pre, t, q, qd)));
    let d_v = dispatch(quote!(potential_energy(&self.params, &self.pre, t, q)));
    let d_r = dispatch(quote!(dissipation(&self.params, &self.pre, t, q, qd)));
    let d_f = dispatch(quote!(generalized_forces(
        &self.params,
        &self.pre,
        t,
        q,
        qd,
        f
    )));
    let d_o = dispatch(quote!(outputs(&self.params, &self.pre, t, q, qd, out)));
    let d_e = dispatch(quote!(events(&self.params, &self.pre, t, q, qd, out)));
    let (mname, mdesc) = (lit(&m.name), lit(&m.description));

    let nparams = Literal::usize_unsuffixed(m.params.len());

    let code = quote! {
        /// Number of generalized coordinates.
        pub const N: usize = #nl;
        /// Number of outputs.
        pub const N_OUTPUTS: usize = #n_out;
        /// Number of events.
        pub const N_EVENTS: usize = #n_ev;

        /// The model's parameters: runtime values, so a sweep needs no rebuild.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Params {
            #(#[doc = #docs] pub #fields: f64,)*
        }

        impl Default for Params {
            fn default() -> Self {
                Self { #(#fields: #defaults,)* }
            }
        }

        impl Params {
            /// Parameter names, in spec order.
            pub const NAMES: [&'static str; #nparams] = [#(#names),*];

            /// Value of the parameter `name`.
            pub fn get(&self, name: &str) -> Option<f64> {
                match name {
                    #(#names => Some(self.#fields),)*
                    _ => None,
                }
            }

            /// Sets the parameter `name`; unknown names are rejected.
            pub fn set(&mut self, name: &str, value: f64) -> Result<(), ::launcher_core::UnknownParameter> {
                match name {
                    #(#names => self.#fields = value,)*
                    _ => {
                        return Err(::launcher_core::UnknownParameter {
                            name: name.to_string(),
                            known: Self::NAMES.join(", "),
                        })
                    }
                }
                Ok(())
            }
        }

        /// Static description of the model.
        pub static INFO: ::launcher_core::ModelInfo = ::launcher_core::ModelInfo {
            name: #mname,
            description: #mdesc,
            params: &[#(#param_infos),*],
            coordinates: &[#(#coord_infos),*],
            outputs: &[#(#output_infos),*],
            events: &[#(#event_infos),*],
            phases: &[#(#phase_infos),*],
        };

        /// Initial guess of the coordinates, from the spec.
        pub const INITIAL_Q: [f64; #nl] = [#(#initial),*];
        /// Initial rates, from the spec.
        pub const INITIAL_QD: [f64; #nl] = [#(#rate_initial),*];

        #pre_fn

        /// The model: parameters, the values precomputed from them, and the
        /// current phase. The parameters are private so that the
        /// precomputed values can never be stale: change them with
        /// `set_param` or `set_params`.
        #[derive(Debug, Clone, PartialEq)]
        pub struct Model {
            params: Params,
            pre: [f64; #n_pre],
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
                Self { pre: precompute(&params), params, phase: 0 }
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

        #(#phase_mods)*

        impl ::launcher_core::Model<#nl> for Model {
            fn info(&self) -> &'static ::launcher_core::ModelInfo { &INFO }
            fn param(&self, name: &str) -> Option<f64> { self.params.get(name) }
            fn set_param(&mut self, name: &str, value: f64) -> Result<(), ::launcher_core::UnknownParameter> {
                self.params.set(name, value)?;
                self.pre = precompute(&self.params);
                Ok(())
            }
            fn initial_state(&self) -> ([f64; #nl], [f64; #nl]) { (INITIAL_Q, INITIAL_QD) }
            fn phase(&self) -> usize { self.phase }
            fn set_phase(&mut self, phase: usize) { self.phase = phase; }
            #[inline]
            fn mass_matrix(&self, t: f64, q: &[f64; #nl], a: &mut [[f64; #nl]; #nl]) { #d_mass }
            #[inline]
            fn rhs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], s: &mut [f64; #nl]) { #d_rhs }
            #[inline]
            fn mass_matrix_rhs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], a: &mut [[f64; #nl]; #nl], s: &mut [f64; #nl]) { #d_as }
            fn potential_gradient(&self, t: f64, q: &[f64; #nl], g: &mut [f64; #nl]) { #d_grad }
            fn potential_hessian(&self, t: f64, q: &[f64; #nl], h: &mut [[f64; #nl]; #nl]) { #d_hess }
            fn rhs_jacobian_q(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], j: &mut [[f64; #nl]; #nl]) { #d_jq }
            fn rhs_jacobian_qd(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], j: &mut [[f64; #nl]; #nl]) { #d_jqd }
            fn kinetic_energy(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl]) -> f64 { #d_t }
            fn potential_energy(&self, t: f64, q: &[f64; #nl]) -> f64 { #d_v }
            fn dissipation(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl]) -> f64 { #d_r }
            fn generalized_forces(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], f: &mut [f64; #nl]) { #d_f }
            fn outputs(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], out: &mut [f64]) { #d_o }
            fn events(&self, t: f64, q: &[f64; #nl], qd: &[f64; #nl], out: &mut [f64]) { #d_e }
        }
    };
    // The emitter builds the tokens itself, so a parse failure is a bug in
    // this module; it is reported as a compile error in the output.
    let file: syn::File = syn::parse2(code)
        .map_err(|e| format!("internal error: generated code does not parse: {e}"))?;
    Ok(prettyplease::unparse(&file))
}

/// The items of [`scaffold`], written directly as the text prettyplease
/// makes of them, without building and formatting a syntax tree. The
/// layout of these items depends on the model only through the lengths
/// of lists and lines, decided here by prettyplease's rules: a signature,
/// array or match arm stays on one line if it fits the 89-column margin,
/// a struct literal if it is also at most 35 columns wide (every
/// description struct is wider, so always broken). Where a line could need
/// a rule not written here (a line over the margin, a doc string that is
/// not one plain line), `None`: the caller formats with prettyplease
/// instead. Tests compare both on every shipped spec and on edge cases.
pub(crate) fn fast_scaffold(m: &GenModel, n_pre: usize, specs: &[FnSpec]) -> Option<String> {
    let n = m.coords.len();
    let mut o = String::with_capacity(64 * 1024);
    let s = |v: &str| Literal::string(v).to_string();
    let num = |v: f64| {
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
    };
    let fits = |line: &str| line.len() <= 89;
    // A line that must fit, or the fast path gives up.
    macro_rules! line {
        ($($arg:tt)*) => {{
            let l = format!($($arg)*);
            if !fits(&l) {
                return None;
            }
            o.push_str(&l);
            o.push('\n');
        }};
    }
    // An array `head[...]tail` on one line or one element per line.
    let array = |o: &mut String, indent: usize, head: &str, elems: &[String], tail: &str| -> bool {
        let pad = " ".repeat(indent);
        let flat = format!("{pad}{head}[{}]{tail}", elems.join(", "));
        if fits(&flat) {
            o.push_str(&flat);
            o.push('\n');
            return true;
        }
        let _ = writeln!(o, "{pad}{head}[");
        for e in elems {
            let l = format!("{pad}    {e},");
            if !fits(&l) {
                return false;
            }
            o.push_str(&l);
            o.push('\n');
        }
        let _ = writeln!(o, "{pad}]{tail}");
        true
    };
    let doc_ok = |d: &str| {
        !d.is_empty()
            && !d.starts_with('/')
            && !d.starts_with('!')
            && !d.chars().any(char::is_control)
    };

    line!("/// Number of generalized coordinates.");
    line!("pub const N: usize = {n};");
    line!("/// Number of outputs.");
    line!("pub const N_OUTPUTS: usize = {};", m.outputs.len());
    line!("/// Number of events.");
    line!("pub const N_EVENTS: usize = {};", m.events.len());
    line!("/// The model's parameters: runtime values, so a sweep needs no rebuild.");
    line!("#[derive(Debug, Clone, Copy, PartialEq)]");
    if m.params.is_empty() {
        line!("pub struct Params {{}}");
    } else {
        line!("pub struct Params {{");
        for p in &m.params {
            let doc = if p.unit.is_empty() {
                p.description.clone()
            } else {
                format!("{} [{}]", p.description, p.unit)
            };
            if !doc_ok(&doc) {
                return None;
            }
            // A doc line is a comment: it may exceed the margin.
            let _ = writeln!(o, "    ///{doc}");
            line!("    pub {}: f64,", p.name);
        }
        line!("}}");
    }
    line!("impl Default for Params {{");
    line!("    fn default() -> Self {{");
    let fields: Vec<String> = m
        .params
        .iter()
        .map(|p| format!("{}: {}", p.name, num(p.default)))
        .collect();
    let flat = if fields.is_empty() {
        "Self {}".to_string()
    } else {
        format!("Self {{ {} }}", fields.join(", "))
    };
    if flat.len() <= 35 {
        line!("        {flat}");
    } else {
        line!("        Self {{");
        for fl in &fields {
            line!("            {fl},");
        }
        line!("        }}");
    }
    line!("    }}");
    line!("}}");
    line!("impl Params {{");
    line!("    /// Parameter names, in spec order.");
    let names: Vec<String> = m.params.iter().map(|p| s(&p.name)).collect();
    if !array(
        &mut o,
        4,
        &format!("pub const NAMES: [&'static str; {}] = ", names.len()),
        &names,
        ";",
    ) {
        return None;
    }
    line!("    /// Value of the parameter `name`.");
    line!("    pub fn get(&self, name: &str) -> Option<f64> {{");
    line!("        match name {{");
    for (p, nm) in m.params.iter().zip(&names) {
        line!("            {nm} => Some(self.{}),", p.name);
    }
    line!("            _ => None,");
    line!("        }}");
    line!("    }}");
    line!("    /// Sets the parameter `name`; unknown names are rejected.");
    line!("    pub fn set(");
    line!("        &mut self,");
    line!("        name: &str,");
    line!("        value: f64,");
    line!("    ) -> Result<(), ::launcher_core::UnknownParameter> {{");
    line!("        match name {{");
    for (p, nm) in m.params.iter().zip(&names) {
        line!("            {nm} => self.{} = value,", p.name);
    }
    line!("            _ => {{");
    line!("                return Err(::launcher_core::UnknownParameter {{");
    line!("                    name: name.to_string(),");
    line!("                    known: Self::NAMES.join(\", \"),");
    line!("                }});");
    line!("            }}");
    line!("        }}");
    line!("        Ok(())");
    line!("    }}");
    line!("}}");

    // The static description: every struct literal in it is broken.
    line!("/// Static description of the model.");
    line!("pub static INFO: ::launcher_core::ModelInfo = ::launcher_core::ModelInfo {{");
    let _ = writeln!(o, "    name: {},", s(&m.name));
    let _ = writeln!(o, "    description: {},", s(&m.description));
    let list = |o: &mut String, field: &str, items: Vec<(&str, Vec<String>)>| {
        if items.is_empty() {
            let _ = writeln!(o, "    {field}: &[],");
            return;
        }
        let _ = writeln!(o, "    {field}: &[");
        for (ty, fields) in items {
            let _ = writeln!(o, "        ::launcher_core::{ty} {{");
            for fl in fields {
                let _ = writeln!(o, "            {fl},");
            }
            o.push_str("        },\n");
        }
        o.push_str("    ],\n");
    };
    let mut long = false;
    let mut check = |fl: String| {
        // Fields holding a string cannot break; others must fit.
        if !fl.contains('"') && fl.len() + 13 > 89 {
            long = true;
        }
        fl
    };
    let params = m
        .params
        .iter()
        .map(|p| {
            let fields = vec![
                format!("name: {}", s(&p.name)),
                check(format!("default: {}", num(p.default))),
                format!("unit: {}", s(&p.unit)),
                format!("description: {}", s(&p.description)),
            ];
            ("ParamInfo", fields)
        })
        .collect();
    let coords = m
        .coords
        .iter()
        .map(|c| {
            let fields = vec![
                format!("name: {}", s(&c.name)),
                format!("unit: {}", s(&c.unit)),
                format!("description: {}", s(&c.description)),
                check(format!("range: ({}, {})", num(c.range.0), num(c.range.1))),
                check(format!(
                    "rate_range: ({}, {})",
                    num(c.rate_range.0),
                    num(c.rate_range.1)
                )),
            ];
            ("CoordInfo", fields)
        })
        .collect();
    let outputs = m
        .outputs
        .iter()
        .map(|x| {
            let fields = vec![
                format!("name: {}", s(&x.name)),
                format!("unit: {}", s(&x.unit)),
                format!("description: {}", s(&x.description)),
            ];
            ("OutputInfo", fields)
        })
        .collect();
    let opt = |v: Option<usize>| v.map_or("None".to_string(), |k| format!("Some({k})"));
    let events = m
        .events
        .iter()
        .map(|e| {
            let dir = match e.direction {
                EventDirection::Rising => "Rising",
                EventDirection::Falling => "Falling",
                EventDirection::Either => "Either",
            };
            let fields = vec![
                format!("name: {}", s(&e.name)),
                format!("description: {}", s(&e.description)),
                format!("direction: ::launcher_core::Direction::{dir}"),
                format!("from_phase: {}", opt(e.from)),
                format!("to_phase: {}", opt(e.to)),
                format!("terminal: {}", e.terminal),
            ];
            ("EventInfo", fields)
        })
        .collect();
    let phases = m
        .phases
        .iter()
        .map(|p| {
            let fr: Vec<String> = p.frozen.iter().map(|k| k.to_string()).collect();
            let fields = vec![
                format!("name: {}", s(&p.name)),
                format!("description: {}", s(&p.description)),
                check(format!("frozen: &[{}]", fr.join(", "))),
            ];
            ("PhaseInfo", fields)
        })
        .collect();
    list(&mut o, "params", params);
    list(&mut o, "coordinates", coords);
    list(&mut o, "outputs", outputs);
    list(&mut o, "events", events);
    list(&mut o, "phases", phases);
    if long {
        return None;
    }
    line!("}};");
    line!("/// Initial guess of the coordinates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| num(c.initial)).collect();
    if !array(
        &mut o,
        0,
        &format!("pub const INITIAL_Q: [f64; {n}] = "),
        &init,
        ";",
    ) {
        return None;
    }
    line!("/// Initial rates, from the spec.");
    let init: Vec<String> = m.coords.iter().map(|c| num(c.rate_initial)).collect();
    if !array(
        &mut o,
        0,
        &format!("pub const INITIAL_QD: [f64; {n}] = "),
        &init,
        ";",
    ) {
        return None;
    }
    line!("/// Subexpressions of the parameters alone, computed once per");
    line!("/// parameter set instead of at every evaluation.");
    line!("#[allow(unused_mut)]");
    line!("pub fn precompute(p: &Params) -> [f64; {n_pre}] {{");
    line!("    __body!(0);");
    line!("}}");
    o.push_str(&MODEL_ITEMS.replace("{n_pre}", &n_pre.to_string()));

    // Phase modules.
    let st = format!("&[f64; {n}]");
    for (k, _) in m.phases.iter().enumerate() {
        line!("/// Equations of one phase.");
        line!("pub mod phase{k} {{");
        line!("    use super::Params;");
        for (idx, spec) in specs.iter().enumerate().filter(|(_, s)| s.phase == k) {
            line!("    __pieces!({});", idx + 1);
            if spec.function.inline() {
                line!("    #[inline]");
            }
            let (params, _) = fn_params(spec.function, n, n_pre, spec.len, false);
            let outputs = matches!(spec.function, Function::Outputs | Function::Events);
            let ret = if spec.function.is_scalar() {
                " -> f64 {"
            } else {
                " {"
            };
            signature(
                &mut o,
                4,
                &format!("pub fn {}", spec.function.name()),
                &params,
                ret,
            );
            if outputs {
                line!(
                    "        let Some(out) = out.first_chunk_mut::<{}>() else {{ return }};",
                    spec.len
                );
            }
            line!("        __body!({});", idx + 1);
            line!("    }}");
        }
        line!("}}");
    }

    // The trait impl: dispatch on the phase.
    line!("impl ::launcher_core::Model<{n}> for Model {{");
    o.push_str(&TRAIT_HEAD.replace("{n}", &n.to_string()));
    let mat = format!("&mut [[f64; {n}]; {n}]");
    let vec = format!("&mut [f64; {n}]");
    let methods: [(&str, bool, Vec<String>, &str, &str); 13] = [
        (
            "mass_matrix",
            true,
            vec![format!("a: {mat}")],
            "t, q, a",
            " {",
        ),
        (
            "rhs",
            true,
            vec![format!("qd: {st}"), format!("s: {vec}")],
            "t, q, qd, s",
            " {",
        ),
        (
            "mass_matrix_rhs",
            true,
            vec![
                format!("qd: {st}"),
                format!("a: {mat}"),
                format!("s: {vec}"),
            ],
            "t, q, qd, a, s",
            " {",
        ),
        (
            "potential_gradient",
            false,
            vec![format!("g: {vec}")],
            "t, q, g",
            " {",
        ),
        (
            "potential_hessian",
            false,
            vec![format!("h: {mat}")],
            "t, q, h",
            " {",
        ),
        (
            "rhs_jacobian_q",
            false,
            vec![format!("qd: {st}"), format!("j: {mat}")],
            "t, q, qd, j",
            " {",
        ),
        (
            "rhs_jacobian_qd",
            false,
            vec![format!("qd: {st}"), format!("j: {mat}")],
            "t, q, qd, j",
            " {",
        ),
        (
            "kinetic_energy",
            false,
            vec![format!("qd: {st}")],
            "t, q, qd",
            " -> f64 {",
        ),
        ("potential_energy", false, vec![], "t, q", " -> f64 {"),
        (
            "dissipation",
            false,
            vec![format!("qd: {st}")],
            "t, q, qd",
            " -> f64 {",
        ),
        (
            "generalized_forces",
            false,
            vec![format!("qd: {st}"), format!("f: {vec}")],
            "t, q, qd, f",
            " {",
        ),
        (
            "outputs",
            false,
            vec![format!("qd: {st}"), "out: &mut [f64]".to_string()],
            "t, q, qd, out",
            " {",
        ),
        (
            "events",
            false,
            vec![format!("qd: {st}"), "out: &mut [f64]".to_string()],
            "t, q, qd, out",
            " {",
        ),
    ];
    let nph = m.phases.len();
    for (name, inline, rest, call, ret) in methods {
        if inline {
            line!("    #[inline]");
        }
        let mut params = vec![
            "&self".to_string(),
            "t: f64".to_string(),
            format!("q: {st}"),
        ];
        params.extend(rest);
        signature(&mut o, 4, &format!("fn {name}"), &params, ret);
        line!("        match self.phase {{");
        for k in 0..nph {
            let arm = if k + 1 == nph {
                "_".to_string()
            } else {
                k.to_string()
            };
            line!("            {arm} => phase{k}::{name}(&self.params, &self.pre, {call}),");
        }
        line!("        }}");
        line!("    }}");
    }
    line!("}}");
    Some(o)
}

/// The model struct and its constructors (`{n_pre}`: the number of
/// precomputed values).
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

    fn lowered(name: &str) -> crate::lower::Lowered {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../model-spec")
            .join(format!("{name}.toml"));
        let text = std::fs::read_to_string(path).expect("spec");
        let spec = crate::spec::parse(&text, name).expect("parses");
        crate::lower::lower(&spec, name).expect("lowers")
    }

    /// The text scaffold equals prettyplease's, or declines; whether it
    /// was taken.
    fn check(m: &GenModel, n_pre: usize, must: bool, what: &str) -> bool {
        let specs = super::super::Plan::specs_of(m);
        let slow = scaffold(m, n_pre, &specs).expect("formats");
        match fast_scaffold(m, n_pre, &specs) {
            Some(fast) => {
                if fast != slow {
                    let k = fast
                        .lines()
                        .zip(slow.lines())
                        .position(|(a, b)| a != b)
                        .unwrap_or(0);
                    panic!(
                        "{what}: line {}:\n  text:         {:?}\n  prettyplease: {:?}",
                        k + 1,
                        fast.lines().nth(k),
                        slow.lines().nth(k)
                    );
                }
                true
            }
            None => {
                assert!(!must, "{what}: the text scaffold declined");
                false
            }
        }
    }

    #[test]
    fn text_items_are_what_prettyplease_makes_of_them() {
        for name in [
            "launcher",
            "pendulum",
            "spring_mass_damper",
            "double_pendulum",
            "cart_pole",
        ] {
            let lw = lowered(name);
            for n_pre in [0, 7, 65, 1234] {
                assert!(check(&lw.model, n_pre, true, name));
            }
        }
    }

    #[test]
    fn text_items_on_edge_cases() {
        let base = lowered("double_pendulum").model;
        let mut cases: Vec<(String, GenModel)> = Vec::new();
        let mut one = base.clone();
        one.params.truncate(1);
        one.params[0].name = "a".into();
        cases.push(("one short parameter".into(), one.clone()));
        for len in [2, 5, 9, 12, 20, 28, 40] {
            let mut m = base.clone();
            m.params.truncate(2);
            m.params[0].name = "p".repeat(len);
            m.params[1].default = -1.5e-7;
            cases.push((format!("names of {len}"), m));
        }
        let mut none = base.clone();
        none.params.clear();
        cases.push(("no parameters".into(), none));
        let mut odd = base.clone();
        odd.params[0].description = "a \"quoted\" back\\slash, 45°, {braces}".into();
        odd.params[1].default = f64::NAN;
        odd.coords[0].range = (-2.5e-9, f64::INFINITY);
        odd.name = "x".into();
        odd.description = String::new();
        cases.push(("odd strings and numbers".into(), odd));
        let mut out1 = base.clone();
        out1.outputs.truncate(1);
        out1.outputs[0].name = "x".into();
        out1.outputs[0].unit = String::new();
        out1.outputs[0].description = String::new();
        out1.phases[0].name = "a".into();
        out1.phases[0].description = String::new();
        cases.push(("one short output and phase".into(), out1));
        let mut many = base.clone();
        while many.coords.len() < 21 {
            let mut c = many.coords[0].clone();
            c.initial = 0.123456789;
            many.coords.push(c);
        }
        cases.push(("many coordinates".into(), many.clone()));
        many.phases[0].frozen = (0..21).collect();
        cases.push(("a long list of frozen coordinates".into(), many));
        let mut tab = base.clone();
        tab.params[0].description = "tab\there".into();
        cases.push(("a tab in a doc string".into(), tab));
        let mut huge = base.clone();
        huge.coords[0].range = (-1e300, 1.0);
        cases.push(("a number of 300 digits".into(), huge));
        let mut phases = base.clone();
        while phases.phases.len() < 3 {
            phases.phases.push(phases.phases[0].clone());
        }
        cases.push(("three phases".into(), phases));
        let mut declined = Vec::new();
        for (what, m) in &cases {
            for n_pre in [0, 3, 123] {
                if !check(m, n_pre, false, what) {
                    declined.push(what.as_str());
                }
            }
        }
        // What the text rules do not cover: match arms over the margin, a
        // simple array that would be filled over several lines, a doc
        // comment prettyplease writes as an attribute, a line over the
        // margin.
        declined.dedup();
        assert_eq!(
            declined,
            [
                "names of 40",
                "a long list of frozen coordinates",
                "a tab in a doc string",
                "a number of 300 digits"
            ]
        );
    }
}
