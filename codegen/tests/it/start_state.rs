//! Where a run starts: `start` and `start_rate` in `[coordinates]`, distinct
//! from the `guess` of the equilibrium search; the former key `initial`
//! refused with what to write instead; the rule for frozen coordinates.

use codegen::spec;

const CART_PENDULUM: &str = r#"
[parameters]
M = 2.0
m = 0.5
l = 1.0
g = 9.81
[coordinates]
x = { guess = 0.2 }
theta = { start = 0.3, start_rate = 1.2 }
[[frame]]
name = "cart"
origin = ["x", "0", "0"]
[[frame]]
name = "arm"
parent = "cart"
rotation = [["y", "theta"]]
[[body]]
name = "cart_body"
frame = "cart"
mass = "M"
[[body]]
name = "bob"
frame = "arm"
mass = "m"
position = ["0", "0", "l"]
[gravity]
acceleration = "g"
"#;

#[test]
fn start_values_guesses_and_rates_are_distinct() {
    let s = spec::parse(CART_PENDULUM, "c.toml").expect("valid");
    let st = s.start_state();
    assert_eq!(st.q, [None, Some(0.3)]);
    assert_eq!(st.guess, [0.2, 0.0]);
    assert_eq!(st.qd, [0.0, 1.2]);
    assert_eq!(st.frozen, [false, false]);
    // The search holds `theta` at its start and moves `x` from its guess.
    assert_eq!(st.held(), [false, true]);
    assert_eq!(st.search_from(), [0.2, 0.3]);
    assert!(st.is_displaced());
    // The former fields say where the search starts and the rates.
    assert_eq!(
        s.coordinates
            .iter()
            .map(|c| (c.initial, c.rate_initial))
            .collect::<Vec<_>>(),
        [(0.2, 0.0), (0.3, 1.2)]
    );
    let low = codegen::lower::lower(&s, "c.toml").expect("lowers");
    assert_eq!(low.start, st);
    // The generated model's initial guess is where the search starts.
    let guesses: Vec<f64> = low.model.info.coordinates.iter().map(|c| c.guess).collect();
    assert_eq!(guesses, [0.2, 0.3]);
    let rates: Vec<f64> = low
        .model
        .info
        .coordinates
        .iter()
        .map(|c| c.start_rate)
        .collect();
    assert_eq!(rates, [0.0, 1.2]);
}

#[test]
fn a_run_can_set_starts_and_rates_by_name() {
    let s = spec::parse(CART_PENDULUM, "c.toml").expect("valid");
    let mut st = s.start_state();
    st.set("x", 0.05, false).unwrap();
    st.set("x", -0.5, true).unwrap();
    assert_eq!(st.q, [Some(0.05), Some(0.3)]);
    assert_eq!(st.qd, [-0.5, 1.2]);
    assert_eq!(
        st.set("thetta", 1.0, false).unwrap_err(),
        "unknown coordinate `thetta` (did you mean `theta`?)"
    );
    assert_eq!(
        st.set("x", f64::NAN, false).unwrap_err(),
        "the start of `x` must be a finite number, found NaN"
    );
}

#[test]
fn the_former_keys_are_refused_with_what_to_write() {
    let src = CART_PENDULUM.replace(
        "x = { guess = 0.2 }",
        "x = { initial = 0.2, rate_initial = 1 }",
    );
    let e = spec::parse(&src, "c.toml").expect_err("former keys");
    assert_eq!(
        e.summary(),
        "c.toml:8:7: `initial` of coordinate `x` is now called `guess`: it was only the starting \
         guess of the static-equilibrium search, not where the run starts (that is `start`)\n\
         c.toml:8:22: `rate_initial` of coordinate `x` is now called `start_rate`: the rate at t = 0"
    );
    assert_eq!(
        e.diagnostics[0].help.as_deref(),
        Some(
            "write `guess = 0.2` for the starting guess of the equilibrium search, or \
             `start = 0.2` to start the run there"
        )
    );
    assert_eq!(
        e.diagnostics[1].help.as_deref(),
        Some("write `start_rate = 1`")
    );
}

#[test]
fn a_coordinate_frozen_in_the_first_phase_starts_at_rest() {
    let frozen = format!(
        "{CART_PENDULUM}[[phase]]\nname = \"held\"\nfrozen = [\"theta\"]\n[[phase]]\nname = \"free\"\n"
    );
    let e = spec::parse(&frozen, "c.toml").expect_err("a rate on a frozen coordinate");
    assert_eq!(
        e.summary(),
        "c.toml:9:37: coordinate `theta` has `start_rate = 1.2`, but the first phase `held` \
         freezes it: a frozen coordinate starts at rest (rate 0) and stays so until the phase ends"
    );
    // Without the rate: held at its start, at rest, and a run cannot give
    // it a rate either.
    let ok = frozen.replace(", start_rate = 1.2", "");
    let s = spec::parse(&ok, "c.toml").expect("valid");
    let mut st = s.start_state();
    assert_eq!(st.frozen, [false, true]);
    assert_eq!(st.held(), [false, true]);
    assert_eq!(st.qd, [0.0, 0.0]);
    assert!(st
        .set("theta", 2.0, true)
        .unwrap_err()
        .contains("frozen in the first phase: it starts at rest"));
    // A start value is fine: it is where the coordinate is held.
    st.set("theta", 0.1, false).unwrap();
}

#[test]
fn the_physics_checks_look_at_the_start() {
    // Polar coordinates: at r = 0 the angle moves no mass.
    let polar = |coords: &str| {
        format!(
            "[parameters]\nm = 1.0\n[coordinates]\n{coords}\n[[body]]\nname = \"b\"\nmass = \"m\"\n\
             position = [\"r*cos(phi)\", \"r*sin(phi)\", \"0\"]\n"
        )
    };
    let check = |coords: &str| {
        let s = spec::parse(&polar(coords), "p.toml").expect("valid");
        codegen::lower::lower(&s, "p.toml").err().map(|e| e.message)
    };
    assert_eq!(check("r = { guess = 1.0 }\nphi = {}"), None);
    let at_start = check("r = { guess = 1.0, start = 0.0 }\nphi = {}").expect("singular");
    assert!(
        at_start.contains("the rate of coordinate `phi` moves no mass"),
        "{at_start}"
    );
}
