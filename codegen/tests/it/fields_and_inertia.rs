//! The words of the language reference, checked: which axes each
//! angular-velocity field uses, and what the inertia keys `xy`, `xz`, `yz`
//! are (the tensor entries J[0][1], J[0][2], J[1][2], the negated products of
//! inertia), with the tilted rod of `model-spec/README.md`.

use codegen::cas::Sym;

struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A body turned by `R_z(a) R_x(b)`: `w_body = (b', a' sin b, a' cos b)` in
/// its axes, `w = (b' cos a, b' sin a, a')` in ground axes.
#[test]
fn angular_velocity_fields_in_ground_and_body_axes() {
    let src = r#"
[parameters]
J1 = 0.3
J2 = 0.5
J3 = 0.7
[coordinates]
a = {}
b = {}
[[body]]
name = "top"
mass = "1"
rotation = [["z", "a"], ["x", "b"]]
inertia = { xx = "J1", yy = "J2", zz = "J3" }
[outputs]
wx = "top.wx"
wy = "top.wy"
wz = "top.wz"
px = "top.wx_body"
py = "top.wy_body"
pz = "top.wz_body"
energy = "(J1*top.wx_body^2 + J2*top.wy_body^2 + J3*top.wz_body^2)/2"
"#;
    let spec = codegen::spec::parse(src, "top.toml").expect("valid");
    let low = codegen::lower::lower(&spec, "top.toml").expect("lowers");
    let cas = &low.cas;
    let ph = &low.model.phases[0];
    let s = |n: &str| cas.lookup_symbol(n).expect("symbol");
    let (sa, sb, ra, rb) = (s("a"), s("b"), s("a_dot"), s("b_dot"));
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for _ in 0..100 {
        let (a, b, ad, bd) = (
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
        );
        let env = |x: Sym| match x {
            x if x == sa => a,
            x if x == sb => b,
            x if x == ra => ad,
            x if x == rb => bd,
            x => match cas.sym_name(x) {
                "J1" => 0.3,
                "J2" => 0.5,
                "J3" => 0.7,
                _ => 0.0,
            },
        };
        let mut roots = ph.outputs.clone();
        roots.push(ph.eq.kinetic);
        let got = cas.eval_many(&roots, &env);
        let body = [bd, ad * b.sin(), ad * b.cos()];
        let ground = [bd * a.cos(), bd * a.sin(), ad];
        let expected = [
            ground[0],
            ground[1],
            ground[2],
            body[0],
            body[1],
            body[2],
            (0.3 * body[0].powi(2) + 0.5 * body[1].powi(2) + 0.7 * body[2].powi(2)) / 2.0,
        ];
        for (k, (g, e)) in got.iter().zip(&expected).enumerate() {
            assert!((g - e).abs() < 1e-12, "output {k}: {g} vs {e}");
        }
        // The body-axis energy is the kinetic energy the derivation uses.
        assert!((got[7] - expected[6]).abs() < 1e-12);
    }
    // dot() of a body-axis angular velocity would need accelerations.
    let e = codegen::spec::parse(
        &src.replace("top.wx_body\"", "dot(top.wx_body)\""),
        "top.toml",
    )
    .expect_err("refused");
    assert!(e.message.contains("`dot()` of a velocity field"), "{e}");
}

/// The tilted rod of `model-spec/README.md`: a uniform rod (m = 1.2 kg,
/// L = 1 m, so m L^2 / 12 = 0.1 kg m^2) along the direction (cos 30, 0,
/// -sin 30). Written with a rotation of its axes, or with its tensor in the
/// frame's axes (`xx = 0.025, yy = 0.1, zz = 0.075, xz = 0.0433013`, the
/// entry J[0][2] = +m L^2/12 cos 30 sin 30, the negated product of inertia
/// -sum m x z), it gives the same mass matrix and kinetic energy.
#[test]
fn inertia_keys_are_the_tensor_entries() {
    let body = |inertia: &str, rotation: &str| {
        format!(
            "[coordinates]\nphi = {{}}\npsi = {{}}\n[[frame]]\nname = \"f\"\nrotation = [[\"x\", \"phi\"], [\"z\", \"psi\"]]\n\
             [[body]]\nname = \"rod\"\nframe = \"f\"\nmass = \"1.2\"\nposition = [\"0.3\", \"0\", \"0\"]\n{rotation}\ninertia = {inertia}\n"
        )
    };
    let rotated = body(
        "{ yy = \"0.1\", zz = \"0.1\" }",
        "rotation = [[\"y\", \"pi/6\"]]",
    );
    let tilted = body(
        "{ xx = \"0.1*sin(pi/6)^2\", yy = \"0.1\", zz = \"0.1*cos(pi/6)^2\", xz = \"0.1*cos(pi/6)*sin(pi/6)\" }",
        "",
    );
    let wrong_sign = tilted.replace("xz = \"0.1", "xz = \"-0.1");
    let lower = |src: &str| {
        let spec = codegen::spec::parse(src, "rod.toml").expect("valid");
        codegen::lower::lower(&spec, "rod.toml").expect("lowers")
    };
    let (a, b, c) = (lower(&rotated), lower(&tilted), lower(&wrong_sign));
    let mass = |low: &codegen::lower::Lowered, phi: f64, psi: f64| {
        let cas = &low.cas;
        let (p, q) = (
            cas.lookup_symbol("phi").unwrap(),
            cas.lookup_symbol("psi").unwrap(),
        );
        let env = |x: Sym| {
            if x == p {
                phi
            } else if x == q {
                psi
            } else {
                0.0
            }
        };
        let roots: Vec<_> = low.model.phases[0]
            .eq
            .mass
            .iter()
            .flatten()
            .copied()
            .collect();
        cas.eval_many(&roots, &env)
    };
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut differs = 0.0f64;
    for _ in 0..50 {
        let (phi, psi) = (rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
        let (ma, mb, mc) = (mass(&a, phi, psi), mass(&b, phi, psi), mass(&c, phi, psi));
        for k in 0..4 {
            assert!(
                (ma[k] - mb[k]).abs() < 1e-12,
                "A[{k}]: {} vs {}",
                ma[k],
                mb[k]
            );
            differs = differs.max((ma[k] - mc[k]).abs());
        }
    }
    // The opposite sign (the product of inertia itself) is another body.
    assert!(differs > 1e-3, "{differs}");
}
