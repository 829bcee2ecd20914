//! `modelDescription.xml` of a model, for FMI 3.0.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use launcher::core::Model;
use launcher::scenario::EndRule;

use crate::units::{self, EXPONENT_NAMES};
use crate::vars::{default_free_time, nominal, Kind, Layout};

/// The default experiment written into the description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    /// End of the default run \[s\].
    pub stop_time: f64,
    /// Relative tolerance.
    pub tolerance: f64,
    /// Output interval \[s\].
    pub step_size: f64,
}

/// `s` with the five XML special characters escaped (attribute values).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Characters XML 1.0 cannot carry, even escaped.
            c if (c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A number as `xs:double` text that reads back to the same `f64`.
pub fn number(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v.is_infinite() {
        if v > 0.0 { "INF" } else { "-INF" }.into()
    } else {
        format!("{v:?}")
    }
}

/// The unit of variable `kind` (empty for none).
pub fn unit(layout: &Layout, kind: Kind) -> String {
    let info = &layout.info;
    match kind {
        Kind::Time | Kind::FreeTime | Kind::Fired(_) => "s".into(),
        Kind::Param(i) => info.params[i].unit.clone(),
        Kind::Q(i) => info.coordinates[i].unit.clone(),
        Kind::Qd(i) => units::derivative_unit(&info.coordinates[i].unit, 1),
        Kind::Qdd(i) => units::derivative_unit(&info.coordinates[i].unit, 2),
        Kind::Output(j) => info.outputs[j].unit.clone(),
        Kind::Event(_) | Kind::FromRest | Kind::StopAfterFreeTime | Kind::Phase => String::new(),
    }
}

/// The description of variable `kind`.
fn description(layout: &Layout, kind: Kind) -> String {
    let info = &layout.info;
    let last = info.phase_name(info.phases.len().saturating_sub(1));
    match kind {
        Kind::Time => "simulation time".into(),
        Kind::Param(i) => {
            let p = &info.params[i];
            match p.bounds.describe() {
                Some(b) => format!("{} ({b}: {}:{})", p.description, info.source, p.line),
                None => p.description.clone(),
            }
        }
        Kind::FromRest => format!(
            "start from the static equilibrium in phase `{}`, with the coordinates whose start \
             value is set to another value held there (as `launcher simulate --initial`); \
             false: start at the start values",
            info.phase_name(0)
        ),
        Kind::FreeTime => format!(
            "time run after the model enters its last phase `{last}` (for a model without \
             phase changes, after the start) before the FMU ends the run"
        ),
        Kind::StopAfterFreeTime => {
            let wait = match EndRule::default() {
                EndRule::FreeTime { max_time, .. } => format!(
                    "; at the latest {max_time} s after the start if the last phase is never \
                     entered"
                ),
                EndRule::At(_) => String::new(),
            };
            format!(
                "whether the FMU ends the run (terminateSimulation) where the launch scenario of \
                 `launcher simulate` ends it: launch.free_time after entering the last phase \
                 `{last}`{wait}"
            )
        }
        Kind::Q(i) => info.coordinates[i].description.clone(),
        Kind::Qd(i) => format!("rate of {}", info.coordinates[i].name),
        Kind::Qdd(i) => format!("acceleration of {}", info.coordinates[i].name),
        Kind::Output(j) => info.outputs[j].description.clone(),
        Kind::Event(k) => {
            let e = &info.events[k];
            let from = e
                .from_phase
                .and_then(|p| info.phases.get(p))
                .map_or(String::new(), |p| {
                    format!(", watched in phase `{}`", p.name)
                });
            format!("event function of `{}`: {}{from}", e.name, e.description)
        }
        Kind::Fired(k) => format!(
            "time at which the event `{}` last fired (NaN before it fires)",
            info.events[k].name
        ),
        Kind::Phase => "the current phase".into(),
    }
}

/// The `modelDescription.xml` of `model` (with its current parameter
/// values as start values; the shared library starts from the defaults, so
/// pass a fresh model), under `token`.
pub fn model_description(model: &Model, token: &str, experiment: Option<Experiment>) -> String {
    let layout = Layout::new(model.shared_info());
    let info = &layout.info;
    let n = layout.n();
    let (q0, qd0) = model.initial_state();
    let id = escape(&info.name);
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{id}" description="{}" generationTool="launcher-fmu {}" instantiationToken="{}" variableNamingConvention="structured">"#,
        escape(&info.description),
        env!("CARGO_PKG_VERSION"),
        escape(token)
    );
    let _ = writeln!(
        w,
        r#"  <ModelExchange modelIdentifier="{id}" needsCompletedIntegratorStep="false" canGetAndSetFMUState="false" canSerializeFMUState="false"/>"#
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true" canReturnEarlyAfterIntermediateUpdate="false" canGetAndSetFMUState="false" canSerializeFMUState="false" hasEventMode="false"/>"#
    );

    // Units: every unit a variable uses, sorted.
    let used: BTreeSet<String> = layout
        .kinds()
        .map(|k| unit(&layout, k))
        .filter(|u| !u.is_empty())
        .collect();
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in &used {
        match units::parse(u) {
            Some(b) => {
                let mut attrs = String::new();
                for (name, e) in EXPONENT_NAMES.iter().zip(b.exponents) {
                    if e != 0 {
                        let _ = write!(attrs, r#" {name}="{e}""#);
                    }
                }
                if b.factor != 1.0 {
                    let _ = write!(attrs, r#" factor="{}""#, number(b.factor));
                }
                let _ = writeln!(
                    w,
                    r#"    <Unit name="{}"><BaseUnit{attrs}/></Unit>"#,
                    escape(u)
                );
            }
            None => {
                let _ = writeln!(w, r#"    <Unit name="{}"/>"#, escape(u));
            }
        }
    }
    let _ = writeln!(w, "  </UnitDefinitions>");

    let _ = writeln!(w, "  <TypeDefinitions>");
    let _ = writeln!(w, r#"    <EnumerationType name="Phase">"#);
    for (i, p) in info.phases.iter().enumerate() {
        let _ = writeln!(
            w,
            r#"      <Item name="{}" value="{i}" description="{}"/>"#,
            escape(&p.name),
            escape(&p.description)
        );
    }
    if info.phases.is_empty() {
        let _ = writeln!(w, r#"      <Item name="main" value="0"/>"#);
    }
    let _ = writeln!(w, "    </EnumerationType>");
    let _ = writeln!(w, "  </TypeDefinitions>");

    let _ = writeln!(w, "  <LogCategories>");
    let _ = writeln!(
        w,
        r#"    <Category name="logEvents" description="phase transitions and the end of the run"/>"#
    );
    let _ = writeln!(
        w,
        r#"    <Category name="logStatusError" description="calls that fail, and why"/>"#
    );
    let _ = writeln!(w, "  </LogCategories>");

    if let Some(e) = experiment {
        let _ = writeln!(
            w,
            r#"  <DefaultExperiment startTime="0" stopTime="{}" tolerance="{}" stepSize="{}"/>"#,
            number(e.stop_time),
            number(e.tolerance),
            number(e.step_size)
        );
    }

    let _ = writeln!(w, "  <ModelVariables>");
    for kind in layout.kinds() {
        let vr = layout.vr(kind);
        let name = escape(&layout.name(kind));
        let desc = escape(&description(&layout, kind));
        let u = unit(&layout, kind);
        let unit_attr = if u.is_empty() {
            String::new()
        } else {
            format!(r#" unit="{}""#, escape(&u))
        };
        let head = format!(r#"name="{name}" valueReference="{vr}" description="{desc}""#);
        let line = match kind {
            Kind::Time => format!(
                r#"<Float64 {head} causality="independent" variability="continuous"{unit_attr}/>"#
            ),
            Kind::Param(i) => {
                let b = info.params[i].bounds;
                let mut range = String::new();
                // FMI's min and max are inclusive; `positive` has no FMI
                // form (the instance refuses 0 and below all the same).
                if let Some(lo) = b.min.filter(|lo| !b.positive || *lo > 0.0) {
                    range.push_str(&format!(r#" min="{}""#, number(lo)));
                }
                if let Some(hi) = b.max {
                    range.push_str(&format!(r#" max="{}""#, number(hi)));
                }
                format!(
                    r#"<Float64 {head} causality="parameter" variability="fixed" start="{}"{range}{unit_attr}/>"#,
                    number(model.params()[i])
                )
            }
            Kind::FromRest | Kind::StopAfterFreeTime => format!(
                r#"<Boolean {head} causality="parameter" variability="fixed" start="true"/>"#
            ),
            Kind::FreeTime => format!(
                r#"<Float64 {head} causality="parameter" variability="fixed" start="{}" min="0"{unit_attr}/>"#,
                number(default_free_time())
            ),
            Kind::Q(i) => format!(
                r#"<Float64 {head} causality="local" variability="continuous" initial="approx" start="{}" nominal="{}"{unit_attr}/>"#,
                number(q0[i]),
                number(nominal(info.coordinates[i].range))
            ),
            Kind::Qd(i) => format!(
                r#"<Float64 {head} causality="local" variability="continuous" initial="exact" start="{}" derivative="{}" nominal="{}"{unit_attr}/>"#,
                number(qd0[i]),
                layout.vr(Kind::Q(i)),
                number(nominal(info.coordinates[i].rate_range))
            ),
            Kind::Qdd(i) => format!(
                r#"<Float64 {head} causality="local" variability="continuous" initial="calculated" derivative="{}"{unit_attr}/>"#,
                layout.vr(Kind::Qd(i))
            ),
            Kind::Output(_) => format!(
                r#"<Float64 {head} causality="output" variability="continuous" initial="calculated"{unit_attr}/>"#
            ),
            Kind::Event(_) => format!(
                r#"<Float64 {head} causality="local" variability="continuous" initial="calculated"/>"#
            ),
            Kind::Fired(_) => format!(
                r#"<Float64 {head} causality="output" variability="discrete" initial="calculated"{unit_attr}/>"#
            ),
            Kind::Phase => format!(
                r#"<Enumeration {head} declaredType="Phase" causality="output" variability="discrete" initial="calculated"/>"#
            ),
        };
        let _ = writeln!(w, "    {line}");
    }
    let _ = writeln!(w, "  </ModelVariables>");

    let _ = writeln!(w, "  <ModelStructure>");
    let element = |w: &mut String, tag: &str, kind: Kind| {
        let _ = writeln!(w, r#"    <{tag} valueReference="{}"/>"#, layout.vr(kind));
    };
    for j in 0..info.outputs.len() {
        element(w, "Output", Kind::Output(j));
    }
    for k in 0..info.events.len() {
        element(w, "Output", Kind::Fired(k));
    }
    element(w, "Output", Kind::Phase);
    for i in 0..n {
        element(w, "ContinuousStateDerivative", Kind::Qd(i));
    }
    for i in 0..n {
        element(w, "ContinuousStateDerivative", Kind::Qdd(i));
    }
    // Outputs, the states computed at initialization (q, from the
    // equilibrium) and the derivatives computed there (q''), in
    // value-reference order.
    for kind in layout.kinds() {
        if matches!(
            kind,
            Kind::Q(_) | Kind::Qdd(_) | Kind::Output(_) | Kind::Fired(_) | Kind::Phase
        ) {
            element(w, "InitialUnknown", kind);
        }
    }
    for k in 0..info.events.len() {
        element(w, "EventIndicator", Kind::Event(k));
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    x
}
