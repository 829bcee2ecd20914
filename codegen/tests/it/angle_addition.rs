//! Rotations about a common axis compose by adding their angles
//! (`codegen::mechanics`, `Pose::single_axis`): a chain of planar links
//! with relative joint angles gets `cos(th_1 + th_2 + th_3)` in its poses,
//! not products of one sine or cosine per joint, and so costs about what
//! the same chain written against the ground costs, with the same
//! equations.

use codegen::cas::{Cas, Func, Id, Node, Sym};
use codegen::lower::{lower, lower_with, lower_with_chains, Chains, Lowered};
use codegen::mechanics::{Axis, Formulation, Mat3, Vec3};

/// How the link frames of the chain are declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Frames {
    /// Chained frames, `link_k` rotated by `R_y(th_k)` relative to
    /// `link_{k-1}`: `th_k` is the angle relative to the previous rod.
    Relative,
    /// Every link frame on the ground with the relative angles of
    /// `Relative` summed by hand: the same coordinates, the same equations.
    GroundRelative,
    /// Chained frames rotated by `R_y(th_k - th_{k-1})`: `th_k` is the
    /// absolute angle of rod k (as `model-spec/double_pendulum.toml`).
    Absolute,
    /// Every link frame on the ground, absolute angles: the same
    /// coordinates and equations as `Absolute`.
    Ground,
}

/// The spec of a cart with a damper carrying a chain of `n` uniform rods in
/// the x-z plane (z down), as `examples/scaling.rs` writes it.
fn chain(n: usize, frames: Frames) -> String {
    let mut s = String::from("[model]\nname = \"chain\"\n\n[parameters]\n");
    s += "M = { value = 2.0 }\nb = { value = 0.5 }\ng = { value = 9.81 }\n";
    for k in 1..=n {
        let m = 1.0 / (1.0 + 0.1 * k as f64);
        let l = 0.5 + 0.05 * k as f64;
        s += &format!("m_{k} = {{ value = {m:.4} }}\nl_{k} = {{ value = {l:.4} }}\n");
    }
    s += "\n[coordinates]\nx = { range = [-1.0, 1.0], rate_range = [-1.0, 1.0] }\n";
    for k in 1..=n {
        s += &format!("th_{k} = {{ range = [-1.5, 1.5], rate_range = [-2.0, 2.0] }}\n");
    }
    s += "\n[[frame]]\nname = \"cart\"\norigin = [\"x\", \"0\", \"0\"]\n";
    // Absolute angle of rod k in the coordinates of `frames`.
    let angle = |k: usize| match frames {
        Frames::GroundRelative => (1..=k)
            .map(|j| format!("th_{j}"))
            .collect::<Vec<_>>()
            .join(" + "),
        _ => format!("th_{k}"),
    };
    for k in 1..=n {
        s += &format!("\n[[frame]]\nname = \"link_{k}\"\n");
        match frames {
            Frames::Relative | Frames::Absolute => {
                if k == 1 {
                    s += "parent = \"cart\"\nrotation = [[\"y\", \"th_1\"]]\n";
                } else {
                    let rel = if frames == Frames::Relative {
                        format!("th_{k}")
                    } else {
                        format!("th_{k} - th_{}", k - 1)
                    };
                    s += &format!(
                        "parent = \"link_{}\"\norigin = [\"0\", \"0\", \"l_{}\"]\n\
                         rotation = [[\"y\", \"{rel}\"]]\n",
                        k - 1,
                        k - 1
                    );
                }
            }
            Frames::Ground | Frames::GroundRelative => {
                let mut ox = String::from("x");
                let mut oz = Vec::new();
                for j in 1..k {
                    ox += &format!(" + l_{j}*sin({})", angle(j));
                    oz.push(format!("l_{j}*cos({})", angle(j)));
                }
                let oz = if oz.is_empty() {
                    "0".to_string()
                } else {
                    oz.join(" + ")
                };
                s += &format!(
                    "origin = [\"{ox}\", \"0\", \"{oz}\"]\nrotation = [[\"y\", \"{}\"]]\n",
                    angle(k)
                );
            }
        }
    }
    s += "\n[[body]]\nname = \"cart_body\"\nframe = \"cart\"\nmass = \"M\"\n";
    for k in 1..=n {
        s += &format!(
            "\n[[body]]\nname = \"rod_{k}\"\nframe = \"link_{k}\"\nmass = \"m_{k}\"\n\
             position = [\"0\", \"0\", \"l_{k}/2\"]\n\
             inertia = {{ xx = \"m_{k}*l_{k}^2/12\", yy = \"m_{k}*l_{k}^2/12\" }}\n"
        );
    }
    s += "\n[gravity]\nacceleration = \"g\"\n";
    s += "\n[[damper]]\nname = \"cart_damper\"\ncoefficient = \"b\"\ndeflection = \"x\"\n";
    s
}

fn lowered(text: &str, formulation: Option<Formulation>) -> Lowered {
    let spec = codegen::spec::parse(text, "chain.toml").expect("the spec parses");
    lower_with(&spec, "chain.toml", formulation).expect("the spec lowers")
}

/// A small xorshift generator, so the samples are the same on every run.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Values by symbol name: parameters at their defaults, the state random.
fn random_state(low: &Lowered, rng: &mut Rng) -> Vec<(String, f64)> {
    let mut v = Vec::new();
    for (k, &s) in low.params.iter().enumerate() {
        v.push((
            low.cas.sym_name(s).to_string(),
            low.model.info.params[k].default,
        ));
    }
    for (i, c) in low.model.info.coordinates.iter().enumerate() {
        let q = rng.uniform(c.range.0, c.range.1);
        let qd = rng.uniform(c.rate_range.0, c.rate_range.1);
        v.push((low.cas.sym_name(low.state.coords[i]).to_string(), q));
        v.push((low.cas.sym_name(low.state.rates[i]).to_string(), qd));
    }
    v.push((low.cas.sym_name(low.state.time).to_string(), 0.0));
    v
}

fn eval(cas: &Cas, roots: &[Id], values: &[(String, f64)]) -> Vec<f64> {
    let env = |s: Sym| {
        let name = cas.sym_name(s);
        values
            .iter()
            .find(|(x, _)| x == name)
            .map(|(_, v)| *v)
            .unwrap_or_else(|| panic!("no value for {name}"))
    };
    cas.eval_many(roots, &env)
}

/// The mass matrix, row by row, then the right-hand side.
fn mass_and_rhs(low: &Lowered) -> Vec<Id> {
    let eq = &low.model.phases[0].eq;
    let mut r: Vec<Id> = eq.mass.iter().flatten().copied().collect();
    r.extend(eq.rhs.iter().copied());
    r
}

/// A and S of `a` and `b` agree at random states within `tol` relative to
/// the largest entry.
fn assert_same_equations(a: &Lowered, b: &Lowered, tol: f64, what: &str) {
    let (ra, rb) = (mass_and_rhs(a), mass_and_rhs(b));
    assert_eq!(ra.len(), rb.len());
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..200 {
        let values = random_state(a, &mut rng);
        let xa = eval(&a.cas, &ra, &values);
        let xb = eval(&b.cas, &rb, &values);
        let scale = xa.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for (k, (p, q)) in xa.iter().zip(&xb).enumerate() {
            assert!(
                (p - q).abs() <= tol * scale,
                "{what}, entry {k}: {p} vs {q} (scale {scale})"
            );
        }
    }
}

/// Operations of the expression DAG of `roots`: every distinct node once,
/// as common subexpression elimination leaves them (an n-ary sum or
/// product of k operands is k - 1 operations, a call or power one).
fn dag_ops(cas: &Cas, roots: &[Id]) -> usize {
    cas.reachable(roots)
        .into_iter()
        .map(|id| match cas.node(id) {
            Node::Const(_) | Node::Sym(_) | Node::Keep(_) => 0,
            Node::Add(xs) | Node::Mul(xs) => xs.len() - 1,
            _ => 1,
        })
        .sum()
}

/// The largest number of sine and cosine factors multiplied together in
/// any term of `roots` (through sums, products and integer powers, as the
/// expressions would be expanded).
fn trig_degree(cas: &Cas, roots: &[Id]) -> usize {
    let order = cas.reachable(roots);
    let max = order.last().map_or(0, |id| id.index() + 1);
    let mut deg = vec![0usize; max];
    for id in order {
        deg[id.index()] = match cas.node(id) {
            Node::Func(Func::Sin | Func::Cos, _) => 1,
            Node::Keep(x) => deg[x.index()],
            Node::Add(xs) => xs.iter().map(|x| deg[x.index()]).max().unwrap_or(0),
            Node::Mul(xs) => xs.iter().map(|x| deg[x.index()]).sum(),
            Node::Pow(b, e) => match cas.as_const(*e) {
                Some(k) if k >= 0.0 && k.fract() == 0.0 => deg[b.index()] * k as usize,
                _ => deg[b.index()],
            },
            _ => 0,
        };
    }
    roots.iter().map(|r| deg[r.index()]).max().unwrap_or(0)
}

fn sym(low: &mut Lowered, name: &str) -> Id {
    let s = low.cas.lookup_symbol(name).expect("a symbol of the spec");
    low.cas.sym(s)
}

#[test]
fn relative_chain_equals_the_chain_written_against_the_ground() {
    let a = lowered(&chain(3, Frames::Relative), None);
    let b = lowered(&chain(3, Frames::GroundRelative), None);
    assert_same_equations(&a, &b, 1e-12, "relative vs ground, relative angles");
}

#[test]
fn absolute_chain_equals_the_chain_written_against_the_ground() {
    let a = lowered(&chain(3, Frames::Absolute), None);
    let b = lowered(&chain(3, Frames::Ground), None);
    assert_same_equations(&a, &b, 1e-12, "absolute vs ground");
}

#[test]
fn both_formulations_agree_on_merged_rotations() {
    for frames in [Frames::Relative, Frames::Absolute] {
        let text = chain(3, frames);
        let a = lowered(&text, Some(Formulation::Lagrange));
        let b = lowered(&text, Some(Formulation::Jacobian));
        assert_same_equations(&a, &b, 1e-10, &format!("{frames:?}: Lagrange vs Jacobian"));
        let c = lowered(&text, None);
        assert_eq!(c.model.phases[0].eq.formulation, Formulation::Jacobian);
    }
}

#[test]
fn rotations_about_one_axis_add_their_angles() {
    let mut low = lowered(&chain(3, Frames::Relative), None);
    let th: Vec<Id> = (1..=3).map(|k| sym(&mut low, &format!("th_{k}"))).collect();
    let rates: Vec<Id> = (1..=3)
        .map(|k| sym(&mut low, &format!("th_{k}_dot")))
        .collect();
    let kin = low.kinematics[0].clone();
    let cas = &mut low.cas;
    let (z, o) = (cas.zero(), cas.one());
    // Frames: cart, link_1, link_2, link_3; bodies: the cart, rod_1 .. rod_3.
    assert_eq!(kin.frames[0].single_axis.map(|s| s.1), Some(z));
    for k in 1..=3 {
        let angle = cas.sum(&th[..k]);
        let rate = cas.sum(&rates[..k]);
        let (c, s) = (cas.cos(angle), cas.sin(angle));
        let ms = cas.neg(s);
        let expected: Mat3 = [[c, z, s], [z, o, z], [ms, z, c]];
        let omega: Vec3 = [z, rate, z];
        for pose in [&kin.frames[k], &kin.bodies[k]] {
            assert_eq!(pose.single_axis, Some((Axis::Y, angle)), "link {k}");
            assert_eq!(pose.rot, expected, "link {k}");
            // The angular velocity is the sum of the joint rates, exactly.
            assert_eq!(pose.omega_body, omega, "link {k}");
        }
    }
    // Differenced absolute angles cancel: link 3 is rotated by th_3 itself.
    let mut low = lowered(&chain(3, Frames::Absolute), None);
    let th3 = sym(&mut low, "th_3");
    let c3 = low.cas.cos(th3);
    let pose = &low.kinematics[0].frames[3];
    assert_eq!(pose.single_axis, Some((Axis::Y, th3)));
    assert_eq!(pose.rot[0][0], c3);
}

#[test]
fn the_mass_matrix_has_cosines_of_angle_sums_not_products_of_trig_factors() {
    for n in [3, 6] {
        for frames in [Frames::Relative, Frames::Absolute] {
            let low = lowered(&chain(n, frames), None);
            let a: Vec<Id> = low.model.phases[0]
                .eq
                .mass
                .iter()
                .flatten()
                .copied()
                .collect();
            // Each rod contributes products of two velocity components, each
            // one sine or cosine (of an angle sum) times a rate.
            assert_eq!(trig_degree(&low.cas, &a), 2, "n = {n}, {frames:?}");
        }
    }
}

/// Operations after common subexpression elimination of A, and of A and S,
/// for the chained frames against the same chain written on the ground.
#[test]
fn chained_frames_cost_what_frames_on_the_ground_cost() {
    for n in [3, 6] {
        let ops = |frames: Frames| {
            let low = lowered(&chain(n, frames), None);
            let eq = &low.model.phases[0].eq;
            let a: Vec<Id> = eq.mass.iter().flatten().copied().collect();
            (
                dag_ops(&low.cas, &a),
                dag_ops(&low.cas, &mass_and_rhs(&low)),
            )
        };
        let (rel, grel, abs, gnd) = (
            ops(Frames::Relative),
            ops(Frames::GroundRelative),
            ops(Frames::Absolute),
            ops(Frames::Ground),
        );
        eprintln!(
            "n = {n}: A, A+S ops: relative {rel:?}, ground (relative angles) {grel:?}, \
             absolute {abs:?}, ground {gnd:?}"
        );
        // Rotation matrices multiplied out (one sine or cosine per joint)
        // cost 1.2 to 2.4 times the frames on the ground at these n; with the
        // angles added, the chained frames give the same expressions.
        let within = |x: usize, y: usize| (x as f64) <= 1.1 * y as f64;
        assert!(
            within(rel.0, grel.0) && within(rel.1, grel.1),
            "n = {n}: {rel:?} vs {grel:?}"
        );
        assert!(
            within(abs.0, gnd.0) && within(abs.1, gnd.1),
            "n = {n}: {abs:?} vs {gnd:?}"
        );
    }
}

/// Frames and bodies with rotation sequences about several axes: only the
/// leading factors about the parent's single axis merge.
const SEQUENCES: &str = r#"
[parameters]
m = { value = 1.0 }
l = { value = 0.8 }
g = { value = 9.81 }
[coordinates]
p = { range = [-1.5, 1.5], rate_range = [-2.0, 2.0] }
q = { range = [-1.5, 1.5], rate_range = [-2.0, 2.0] }
r = { range = [-1.5, 1.5], rate_range = [-2.0, 2.0] }
s = { range = [-1.5, 1.5], rate_range = [-2.0, 2.0] }
[[frame]]
name = "a"
rotation = [["z", "p"]]
[[frame]]
name = "b"
parent = "a"
origin = ["l", "0", "0"]
rotation = [["z", "q"], ["x", "r"]]
[[frame]]
name = "c"
parent = "b"
origin = ["0", "l", "0"]
rotation = [["x", "s"]]
[[frame]]
name = "d"
parent = "a"
origin = ["0", "0", "l"]
[[body]]
name = "body_a"
frame = "a"
mass = "m"
position = ["l/2", "0", "0"]
inertia = { xx = "1", yy = "2", zz = "3" }
[[body]]
name = "body_b"
frame = "b"
mass = "m"
position = ["0", "l/2", "0.1"]
inertia = { xx = "1", yy = "2", zz = "3", xy = "0.1" }
[[body]]
name = "body_c"
frame = "c"
mass = "m"
position = ["0.1", "0.2", "0.3"]
inertia = { xx = "1.5", yy = "2", zz = "3", xz = "0.2" }
[[body]]
name = "body_d"
frame = "d"
mass = "m"
position = ["0.2", "0", "0"]
rotation = [["z", "q"], ["z", "r"]]
inertia = { xx = "1.5", yy = "2", zz = "3", yz = "0.1" }
[gravity]
acceleration = "g"
direction = ["0.6", "0", "0.8"]
"#;

type M3 = [[f64; 3]; 3];

fn elementary(axis: Axis, a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    match axis {
        Axis::X => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        Axis::Y => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        Axis::Z => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

fn product(ms: &[M3]) -> M3 {
    let mut r = elementary(Axis::X, 0.0);
    for m in ms {
        let mut o = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                o[i][j] = (0..3).map(|k| r[i][k] * m[k][j]).sum();
            }
        }
        r = o;
    }
    r
}

#[test]
fn merged_sequences_give_the_rotations_and_angular_velocities_of_the_product() {
    let spec = codegen::spec::parse(SEQUENCES, "seq.toml").expect("parses");
    let mut low = lower(&spec, "seq.toml").expect("lowers");
    let kin = low.kinematics[0].clone();
    let angles: Vec<Id> = ["p", "q", "r"].iter().map(|n| sym(&mut low, n)).collect();
    let pqr = low.cas.sum(&angles);
    let p = angles[0];
    // Frames a, b, c, d; bodies body_a .. body_d.
    let poses = [
        &kin.frames[0],
        &kin.frames[1],
        &kin.frames[2],
        &kin.frames[3],
        &kin.bodies[0],
        &kin.bodies[1],
        &kin.bodies[2],
        &kin.bodies[3],
    ];
    let single: Vec<_> = poses.iter().map(|pose| pose.single_axis).collect();
    let z = Some((Axis::Z, p));
    assert_eq!(
        single,
        [z, None, None, z, z, None, None, Some((Axis::Z, pqr))]
    );
    // R^T dR/dt, symbolically, for the angular velocities.
    let st = low.state.clone();
    let mut rates: Vec<Mat3> = Vec::new();
    for pose in &poses {
        let mut rd = pose.rot;
        for i in 0..3 {
            for j in 0..3 {
                rd[i][j] = low
                    .cas
                    .time_derivative(pose.rot[i][j], &st.coords, &st.rates, st.time)
                    .expect("positional");
            }
        }
        rates.push(rd);
    }
    let mut roots: Vec<Id> = Vec::new();
    for (pose, rd) in poses.iter().zip(&rates) {
        roots.extend(pose.rot.iter().flatten());
        roots.extend(rd.iter().flatten());
        roots.extend(pose.omega_body);
    }
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for _ in 0..100 {
        let values = random_state(&low, &mut rng);
        let get = |n: &str| values.iter().find(|(x, _)| x == n).map(|v| v.1).unwrap();
        let (p, q, r, s) = (get("p"), get("q"), get("r"), get("s"));
        let (rz, rx) = (|a| elementary(Axis::Z, a), |a| elementary(Axis::X, a));
        let fa = product(&[rz(p)]);
        let fb = product(&[rz(p), rz(q), rx(r)]);
        let fc = product(&[rz(p), rz(q), rx(r), rx(s)]);
        let bd = product(&[rz(p), rz(q), rz(r)]);
        let expected = [fa, fb, fc, fa, fa, fb, fc, bd];
        let x = eval(&low.cas, &roots, &values);
        for (k, chunk) in x.chunks(21).enumerate() {
            let (rot, rest) = chunk.split_at(9);
            let (rd, omega) = rest.split_at(9);
            let w = |i: usize, j: usize| (0..3).map(|k| rot[3 * k + i] * rd[3 * k + j]).sum();
            let vee: [f64; 3] = [w(2, 1), w(0, 2), w(1, 0)];
            for i in 0..3 {
                for j in 0..3 {
                    let e: f64 = expected[k][i][j];
                    assert!((rot[3 * i + j] - e).abs() < 1e-12, "pose {k}: R[{i}][{j}]");
                }
                assert!((omega[i] - vee[i]).abs() < 1e-12, "pose {k}: omega[{i}]");
            }
        }
    }
    let a = lower_with(&spec, "seq.toml", Some(Formulation::Lagrange)).expect("lowers");
    let b = lower_with(&spec, "seq.toml", Some(Formulation::Jacobian)).expect("lowers");
    assert_same_equations(&a, &b, 1e-10, "sequences: Lagrange vs Jacobian");
    assert_eq!(low.model.phases[0].eq.formulation, Formulation::Jacobian);
}

/// Small-angle expansions are truncated series, not rotations: they keep
/// their matrices and end the single-axis form.
#[test]
fn a_small_angle_rotation_is_not_merged() {
    let text = r#"
[parameters]
m = { value = 1.0 }
l = { value = 1.0 }
[coordinates]
a = {}
b = {}
[[frame]]
name = "arm"
rotation = [["y", "a"]]
[[frame]]
name = "tip"
parent = "arm"
origin = ["0", "0", "l"]
rotation = [["y", "b"]]
small_angle = { coordinates = ["b"], order = 1 }
[[body]]
name = "bob1"
frame = "arm"
mass = "m"
position = ["0", "0", "l"]
[[body]]
name = "bob2"
frame = "tip"
mass = "m"
position = ["0", "0", "l"]
"#;
    let spec = codegen::spec::parse(text, "m.toml").expect("parses");
    let low = lower(&spec, "m.toml").expect("lowers");
    let kin = &low.kinematics[0];
    assert_eq!(kin.frames[0].single_axis.map(|s| s.0), Some(Axis::Y));
    // The expanded matrix of `tip` is not a rotation about y by a + b, and
    // neither is anything placed in it.
    assert_eq!(kin.frames[1].single_axis, None);
    assert_eq!(kin.bodies[1].single_axis, None);
    assert_eq!(low.model.phases[0].eq.formulation, Formulation::Lagrange);
}

/// The chain of `chain(n, Frames::Relative)` with more on its joints: a
/// spring and a damper on a relative joint angle, a torque on one, a force
/// at the tip of the last rod, a two-point spring from the ground to the
/// last rod and a second phase with the cart frozen.
fn loaded_chain(n: usize) -> String {
    let mut s = chain(n, Frames::Relative).replace(
        "[parameters]\n",
        "[parameters]\nk_j = { value = 3.0 }\nc_j = { value = 0.2 }\nt_a = { value = 0.3 }\n\
         t_c = { value = 0.1 }\nf_x = { value = 1.5 }\nf_z = { value = 0.5 }\nk_t = { value = 2.0 }\n",
    );
    s += "\n[[spring]]\nname = \"joint_2\"\nstiffness = \"k_j\"\ndeflection = \"th_2\"\npreload = \"0.1\"\n";
    s += "\n[[damper]]\nname = \"joint_1\"\ncoefficient = \"c_j\"\ndeflection = \"th_1\"\n";
    s += "\n[[force]]\nname = \"torque\"\ncoordinate = \"th_2\"\nvalue = \"t_a*cos(th_1 + th_2) - t_c*dot(th_2)\"\n";
    s += &format!(
        "\n[[force]]\nname = \"push\"\nbody = \"rod_{n}\"\npoint = [\"0\", \"0\", \"l_{n}/2\"]\n\
         vector = [\"f_x\", \"0\", \"f_z*th_1\"]\nframe = \"link_{n}\"\n"
    );
    s += &format!(
        "\n[[spring]]\nname = \"tether\"\nbetween = [\"ground\", {{ at = \"rod_{n}\", point = [\"0\", \"0\", \"l_{n}/2\"] }}]\n\
         stiffness = \"k_t\"\n"
    );
    s += "\n[[phase]]\nname = \"rolling\"\n\n[[phase]]\nname = \"held\"\nfrozen = [\"x\"]\n";
    s
}

fn lowered_chains(text: &str, chains: Chains) -> Lowered {
    let spec = codegen::spec::parse(text, "chain.toml").expect("the spec parses");
    lower_with_chains(&spec, "chain.toml", None, chains).expect("the spec lowers")
}

/// Every function of a phase's equations: the energies, the forces, A, S,
/// the potential's gradient and Hessian, the Jacobians of S.
fn all_of(low: &Lowered, phase: usize) -> Vec<Id> {
    let eq = &low.model.phases[phase].eq;
    let mut r = vec![eq.kinetic, eq.potential, eq.dissipation];
    r.extend(&eq.forces);
    r.extend(eq.mass.iter().flatten());
    r.extend(&eq.rhs);
    r.extend(&eq.potential_gradient);
    r.extend(eq.potential_hessian.iter().flatten());
    r.extend(eq.rhs_jacobian_q.iter().flatten());
    r.extend(eq.rhs_jacobian_qd.iter().flatten());
    r
}

/// The largest difference of `a` and `b` at 100 random states relative to
/// the largest entry of each function.
fn worst_difference(a: &Lowered, b: &Lowered, phase: usize) -> f64 {
    let (ra, rb) = (all_of(a, phase), all_of(b, phase));
    assert_eq!(ra.len(), rb.len());
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut worst = 0.0f64;
    for _ in 0..100 {
        let values = random_state(a, &mut rng);
        let xa = eval(&a.cas, &ra, &values);
        let xb = eval(&b.cas, &rb, &values);
        let scale = xa.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for (p, q) in xa.iter().zip(&xb) {
            assert!(p.is_finite() && q.is_finite());
            worst = worst.max((p - q).abs() / scale);
        }
    }
    worst
}

/// Derived in the chain's absolute angles and transformed (A = L^T A_phi L,
/// S = L^T S_phi, ...), the equations are those of the direct derivation to
/// rounding: every function, at random states, with springs, dampers and
/// forces on the relative joints, forces at body points and a frozen
/// coordinate.
#[test]
fn the_chain_formulation_gives_the_direct_equations() {
    for (n, text) in [
        (1, chain(1, Frames::Relative)),
        (4, chain(4, Frames::Relative)),
        (9, chain(9, Frames::Relative)),
        (3, loaded_chain(3)),
        (5, loaded_chain(5)),
    ] {
        let direct = lowered_chains(&text, Chains::Direct);
        let chained = lowered_chains(&text, Chains::Absolute);
        for (p, ph) in chained.model.phases.iter().enumerate() {
            assert!(!direct.model.phases[p].eq.chain);
            // One link has no composed angle: nothing to transform.
            assert_eq!(ph.eq.chain, n > 1, "n = {n}, phase {p}");
            let worst = worst_difference(&direct, &chained, p);
            eprintln!("n = {n}, phase {p}: largest relative difference {worst:e}");
            assert!(worst < 1e-12, "n = {n}, phase {p}: {worst:e}");
        }
    }
}

/// The frozen coordinate keeps its identity row in A and its zero in S in
/// the transformed equations.
#[test]
fn a_frozen_coordinate_keeps_its_rows_through_the_transformation() {
    let low = lowered_chains(&loaded_chain(4), Chains::Absolute);
    let eq = &low.model.phases[1].eq;
    assert!(eq.chain);
    let n = eq.rhs.len();
    for j in 0..n {
        let want = if j == 0 { 1.0 } else { 0.0 };
        assert!(low.cas.is_const(eq.mass[0][j], want), "A[0][{j}]");
        assert!(low.cas.is_const(eq.mass[j][0], want), "A[{j}][0]");
    }
    assert!(low.cas.is_const(eq.rhs[0], 0.0));
    assert!(low.cas.is_const(eq.forces[0], 0.0));
}

/// Solves `a x = b` (Gaussian elimination with partial pivoting).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// The energy balance of the transformed equations: with `q'' = A^-1 S`,
/// `d(T + V)/dt = q' . (Q - dR/dq')`, where T, V, R and Q are the printed
/// energies, dissipation and forces of the same equations (T and V do not
/// depend on t). The balance holds to rounding at random states.
#[test]
fn the_chain_formulation_keeps_the_energy_balance() {
    let mut low = lowered_chains(&loaded_chain(5), Chains::Absolute);
    let eq = low.model.phases[0].eq.clone();
    assert!(eq.chain);
    let n = eq.rhs.len();
    let st = low.state.clone();
    let cas = &mut low.cas;
    let e = cas.add(eq.kinetic, eq.potential);
    let de_dq: Vec<Id> = st.coords.iter().map(|&q| cas.diff(e, q)).collect();
    let de_dqd: Vec<Id> = st.rates.iter().map(|&r| cas.diff(e, r)).collect();
    let dr_dqd: Vec<Id> = st
        .rates
        .iter()
        .map(|&r| cas.diff(eq.dissipation, r))
        .collect();
    let mut roots: Vec<Id> = eq.mass.iter().flatten().copied().collect();
    roots.extend(&eq.rhs);
    roots.extend(&de_dq);
    roots.extend(&de_dqd);
    roots.extend(&dr_dqd);
    roots.extend(&eq.forces);
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for _ in 0..50 {
        let values = random_state(&low, &mut rng);
        let v = eval(&low.cas, &roots, &values);
        let a: Vec<Vec<f64>> = (0..n).map(|i| v[i * n..(i + 1) * n].to_vec()).collect();
        let o = n * n;
        let qdd = solve(a, v[o..o + n].to_vec());
        let qd: Vec<f64> = (0..n)
            .map(|i| {
                let name = low.cas.sym_name(st.rates[i]);
                values.iter().find(|(x, _)| x == name).unwrap().1
            })
            .collect();
        let (mut de, mut power, mut scale) = (0.0, 0.0, 0.0f64);
        for i in 0..n {
            let (dq, dqd, dr, f) = (
                v[o + n + i],
                v[o + 2 * n + i],
                v[o + 3 * n + i],
                v[o + 4 * n + i],
            );
            de += dq * qd[i] + dqd * qdd[i];
            power += qd[i] * (f - dr);
            scale = scale.max((dq * qd[i]).abs()).max((dqd * qdd[i]).abs());
        }
        assert!(
            (de - power).abs() <= 1e-11 * scale,
            "dE/dt = {de}, power {power} (scale {scale})"
        );
    }
}

/// Lowering keeps the cheaper derivation: the chain formulation for
/// relative angles, the direct one where the rotations do not combine
/// coordinates (absolute angles, the shipped specs), so that those derive
/// exactly as before.
#[test]
fn the_cheaper_derivation_is_kept() {
    for n in [3, 8] {
        let low = lowered(&chain(n, Frames::Relative), None);
        assert!(low.model.phases[0].eq.chain, "relative, n = {n}");
        for frames in [Frames::Absolute, Frames::Ground] {
            let low = lowered(&chain(n, frames), None);
            assert!(!low.model.phases[0].eq.chain, "{frames:?}, n = {n}");
        }
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../model-spec");
    for name in [
        "launcher.toml",
        "launcher_burst.toml",
        "double_pendulum.toml",
        "cart_pole.toml",
        "elastic_pendulum.toml",
    ] {
        let text = std::fs::read_to_string(dir.join(name)).expect("a shipped spec");
        let spec = codegen::spec::parse(&text, name).expect("parses");
        let low = lower(&spec, name).expect("lowers");
        for ph in &low.model.phases {
            assert!(!ph.eq.chain, "{name}, phase {}", ph.name);
        }
    }
}

/// The operations of `mass_matrix_rhs` after CSE (the tape the generated
/// code and the interpreter run) of the relative-angle chain at n = 20 are
/// within 1.3 times those of the same chain in ground frames.
#[test]
fn relative_angles_cost_what_ground_frames_cost_at_twenty_links() {
    let ops = |frames: Frames| {
        let low = lowered(&chain(20, frames), None);
        let opts = codegen::emit::EmitOptions::default();
        let (_, stats) = codegen::emit::emit_model_with(&low.cas, &low.model, &opts);
        let f = (stats.functions.iter())
            .find(|f| f.function == Some(codegen::emit::Function::MassMatrixRhs))
            .expect("mass_matrix_rhs");
        f.after.total()
    };
    let (rel, gnd) = (ops(Frames::Relative), ops(Frames::Ground));
    eprintln!("n = 20: A+S ops after CSE: relative {rel}, ground {gnd}");
    assert!(rel <= 1.3 * gnd, "relative {rel} vs ground {gnd}");
}

/// The tapes of the chain-formulated equations (what the generated code,
/// the interpreter and the native code compute, kept sums and all) equal
/// the CAS's evaluation of the same expressions to rounding, for every
/// function of both phases.
#[test]
fn the_tapes_of_the_chain_formulation_compute_its_equations() {
    use codegen::emit::Function;
    let low = lowered_chains(&loaded_chain(6), Chains::Absolute);
    let tapes = codegen::emit::tapes(&low.cas, &low.model);
    let params: Vec<f64> = low.model.info.params.iter().map(|p| p.default).collect();
    let pre = tapes.precompute_values(&params);
    let mut rng = Rng(0x0bad_c0de_dead_beef);
    let n = low.state.coords.len();
    for (p, phase) in low.model.phases.iter().enumerate() {
        assert!(phase.eq.chain);
        for f in Function::ALL {
            let roots = f.roots(phase);
            let tape = tapes.get(p, f);
            for _ in 0..20 {
                let values = random_state(&low, &mut rng);
                let get = |s: codegen::cas::Sym| {
                    let name = low.cas.sym_name(s);
                    values.iter().find(|(x, _)| x == name).unwrap().1
                };
                let q: Vec<f64> = (0..n).map(|i| get(low.state.coords[i])).collect();
                let qd: Vec<f64> = (0..n).map(|i| get(low.state.rates[i])).collect();
                let inputs = codegen::tape::Inputs {
                    params: &params,
                    pre: &pre,
                    t: 0.0,
                    q: &q,
                    qd: &qd,
                };
                let mut out = vec![0.0; roots.len()];
                tape.eval(&inputs, &mut Vec::new(), &mut out);
                let want = eval(&low.cas, &roots, &values);
                let scale = want.iter().fold(1.0f64, |m, x| m.max(x.abs()));
                for (k, (a, b)) in out.iter().zip(&want).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-12 * scale,
                        "phase {p}, {f:?}, output {k}: tape {a}, CAS {b}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_beam_on_a_chain_is_derived_alike_through_the_chain_map_and_directly() {
    // A beam's kinetic energy is written in the coordinates (from its frame's
    // motion): the chain derivation adds it in q beside the rods' terms
    // transformed from the absolute angles.
    let mut text = chain(2, Frames::Relative);
    text = text.replacen(
        "[parameters]\n",
        "[parameters]\nL_b = { value = 0.8, unit = \"m\" }\nmp = { value = 1.5, unit = \"kg/m\" }\n\
         EI = { value = 40.0, unit = \"N m^2\" }\nGJ = { value = 30.0, unit = \"N m^2\" }\n\
         Jp = { value = 0.01, unit = \"kg m\" }\n",
        1,
    );
    text += "\n[[beam]]\nname = \"arm\"\nframe = \"link_2\"\nlength = \"L_b\"\nmass_per_length = \"mp\"\n\
             vertical = { modes = 2, EI = \"EI\" }\nlateral = { modes = 1, EI = \"EI\" }\n\
             torsion = { modes = 1, GJ = \"GJ\", polar = \"Jp\" }\n";
    let spec = codegen::spec::parse_without_dimensions(&text, "chain.toml").expect("parses");
    let chained = lower_with_chains(&spec, "chain.toml", None, Chains::Absolute).expect("lowers");
    assert!(chained.model.phases[0].eq.chain, "the chain map is used");
    let direct = lower_with_chains(&spec, "chain.toml", None, Chains::Direct).expect("lowers");
    assert_same_equations(&chained, &direct, 1e-12, "a beam on a chain");
}
