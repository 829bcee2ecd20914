use launcher::core::Model;
use launcher::models::launcher as lm;
use std::hint::black_box;
fn main() {
    let mut m = lm::Model::new();
    m.set_phase(1);
    let q = [0.001, 0.0001, 0.002, 0.5, 0.03];
    let qd = [0.01, 0.001, 0.02, 10.0, 0.1];
    let mut a = [[0.0; 5]; 5];
    let mut s = [0.0; 5];
    let n = 2_000_000;
    let t0 = std::time::Instant::now();
    for i in 0..n {
        let mut qq = q;
        qq[3] += (i % 7) as f64 * 1e-3;
        m.mass_matrix_rhs(
            black_box(0.05),
            black_box(&qq),
            black_box(&qd),
            &mut a,
            &mut s,
        );
        black_box(&a);
        black_box(&s);
    }
    println!("A+S: {:.1} ns", t0.elapsed().as_nanos() as f64 / n as f64);
    let t0 = std::time::Instant::now();
    for i in 0..n {
        let mut qq = q;
        qq[3] += (i % 7) as f64 * 1e-3;
        m.mass_matrix(black_box(0.05), black_box(&qq), &mut a);
        black_box(&a);
    }
    println!("A: {:.1} ns", t0.elapsed().as_nanos() as f64 / n as f64);
}
