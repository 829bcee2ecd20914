//! A kinetic energy that gives a singular or indefinite mass matrix fails
//! when the spec is lowered (and so the build), with a located message.

fn lower(src: &str) -> Result<codegen::lower::Lowered, codegen::spec::SpecError> {
    let spec = codegen::spec::parse(src, "m.toml").expect("the spec itself is valid");
    codegen::lower::lower(&spec, "m.toml")
}

const CART: &str = r#"
[parameters]
M = { value = 2.0 }
m = { value = MASS }
l = { value = 1.0 }
[coordinates]
x = {}
theta = {}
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
"#;

#[test]
fn a_negative_mass_is_rejected_with_the_coordinate() {
    let e = lower(&CART.replace("MASS", "-0.5")).expect_err("rejected");
    let msg = e.to_string();
    assert!(msg.contains("not positive definite"), "{msg}");
    assert!(msg.contains("`theta`"), "{msg}");
    assert!(msg.starts_with("m.toml:8:1:"), "{msg}");
}

#[test]
fn a_coordinate_without_inertia_is_rejected() {
    let e = lower(&CART.replace("MASS", "0.0")).expect_err("rejected");
    let msg = e.to_string();
    assert!(msg.contains("singular"), "{msg}");
    assert!(msg.contains("`theta`"), "{msg}");
}

#[test]
fn a_positive_mass_is_accepted() {
    assert!(lower(&CART.replace("MASS", "0.5")).is_ok());
}
