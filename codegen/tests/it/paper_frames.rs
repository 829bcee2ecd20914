//! The paper's rotation matrices (eq. 13): the exact chassis rotation
//! `T10 = R_y(theta) R_x(phi)`, its first-order small-angle form, and the
//! ramp's `T30 = T10 T32` with the azimuth rotation `T32 = R_z(psi)`.

use std::collections::BTreeSet;

use codegen::cas::{Cas, Id, SymKind};
use codegen::mechanics::{elementary, mat_mul, Axis, Mat3};

fn infix(cas: &Cas, m: &Mat3) -> Vec<Vec<String>> {
    m.iter()
        .map(|row| row.iter().map(|&e| cas.to_infix(e)).collect())
        .collect()
}

fn expand(cas: &mut Cas, m: &Mat3, small: &BTreeSet<codegen::cas::Sym>) -> Mat3 {
    let mut out = *m;
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = cas.small_angle(m[i][j], small, 1).unwrap();
        }
    }
    out
}

#[test]
fn t10_exact_and_first_order() {
    let mut cas = Cas::new();
    let phi = cas.symbol("phi", SymKind::Coord(1));
    let theta = cas.symbol("theta", SymKind::Coord(2));
    let (p, t) = (cas.sym(phi), cas.sym(theta));
    let ry = elementary(&mut cas, Axis::Y, t);
    let rx = elementary(&mut cas, Axis::X, p);
    let t10 = mat_mul(&mut cas, &ry, &rx);
    // Eq. 13, exact (factors print in the order the arena sorts them).
    assert_eq!(
        infix(&cas, &t10),
        [
            ["cos(theta)", "sin(theta)*sin(phi)", "sin(theta)*cos(phi)"],
            ["0", "cos(phi)", "-sin(phi)"],
            ["-sin(theta)", "cos(theta)*sin(phi)", "cos(theta)*cos(phi)"],
        ]
    );
    // Eq. 13, the approximated form: products of small angles dropped.
    let small: BTreeSet<_> = [phi, theta].into_iter().collect();
    let approx = expand(&mut cas, &t10, &small);
    assert_eq!(
        infix(&cas, &approx),
        [
            ["1", "0", "theta"],
            ["0", "1", "-phi"],
            ["-theta", "phi", "1"]
        ]
    );
}

#[test]
fn t30_first_order_matches_the_paper() {
    let mut cas = Cas::new();
    let phi = cas.symbol("phi", SymKind::Coord(1));
    let theta = cas.symbol("theta", SymKind::Coord(2));
    let psi = cas.symbol("psi", SymKind::Param);
    let (p, t, s) = (cas.sym(phi), cas.sym(theta), cas.sym(psi));
    let ry = elementary(&mut cas, Axis::Y, t);
    let rx = elementary(&mut cas, Axis::X, p);
    let t10 = mat_mul(&mut cas, &ry, &rx);
    let t32 = elementary(&mut cas, Axis::Z, s);
    let t30 = mat_mul(&mut cas, &t10, &t32);
    let small: BTreeSet<_> = [phi, theta].into_iter().collect();
    let approx = expand(&mut cas, &t30, &small);
    // The paper's T30, written with the CAS to compare canonical forms.
    let (cs, sn) = (cas.cos(s), cas.sin(s));
    let (zero, one) = (cas.zero(), cas.one());
    let msn = cas.neg(sn);
    let mp = cas.neg(p);
    let tc = cas.mul(t, cs);
    let ps = cas.mul(p, sn);
    let ts = cas.mul(t, sn);
    let pc = cas.mul(p, cs);
    let mtc = cas.neg(tc);
    let e20 = cas.add(mtc, ps);
    let e21 = cas.add(ts, pc);
    let paper: [[Id; 3]; 3] = [[cs, msn, t], [sn, cs, mp], [e20, e21, one]];
    let _ = zero;
    assert_eq!(infix(&cas, &approx), infix(&cas, &paper));
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(
                approx[i][j], paper[i][j],
                "entry ({i}, {j}) is the same node"
            );
        }
    }
}
