//! Hand-written models implementing `Model<N>` for the integration tests,
//! with closed-form solutions where they exist. Each gives what defines it
//! (mass matrix, right-hand side, potential and its gradient, dissipation,
//! forces, outputs, events) and leaves the rest to the trait's defaults;
//! exact Jacobians and Hessians are written out where the linearization
//! tests compare with closed forms to 1e-12.

#![allow(dead_code)]

use launcher_core::{CoordInfo, Direction, EventInfo, Model, ModelInfo, OutputInfo, PhaseInfo};

pub const fn coord(name: &'static str) -> CoordInfo {
    CoordInfo {
        name,
        unit: "",
        description: "",
        range: (-1.0, 1.0),
        rate_range: (-1.0, 1.0),
        start: None,
    }
}

const fn output(name: &'static str) -> OutputInfo {
    OutputInfo {
        name,
        unit: "",
        description: "",
    }
}

const fn event(
    name: &'static str,
    direction: Direction,
    from_phase: Option<usize>,
    to_phase: Option<usize>,
    terminal: bool,
) -> EventInfo {
    EventInfo {
        name,
        description: "",
        direction,
        from_phase,
        to_phase,
        terminal,
    }
}

const fn phase(name: &'static str, frozen: &'static [usize]) -> PhaseInfo {
    PhaseInfo {
        name,
        description: "",
        frozen,
    }
}

const MAIN: &[PhaseInfo] = &[phase("main", &[])];

/// Identity rows/columns of `a` for `frozen`.
fn freeze_matrix<const N: usize>(frozen: &[usize], a: &mut [[f64; N]; N]) {
    for &i in frozen {
        for j in 0..N {
            a[i][j] = 0.0;
            a[j][i] = 0.0;
        }
        a[i][i] = 1.0;
    }
}

/// Zero entries of `s` for `frozen`.
fn freeze_vector<const N: usize>(frozen: &[usize], s: &mut [f64; N]) {
    for &i in frozen {
        s[i] = 0.0;
    }
}

/// Zero rows and columns of a Jacobian for `frozen`.
fn freeze_jacobian<const N: usize>(frozen: &[usize], j: &mut [[f64; N]; N]) {
    for &i in frozen {
        for k in 0..N {
            j[i][k] = 0.0;
            j[k][i] = 0.0;
        }
    }
}

// ---------------------------------------------------------------------------
// Oscillator: m x'' + c x' + k x = 0.

/// Oscillator with the event `down` (x crosses zero downwards, not terminal).
pub static OSC_INFO: ModelInfo = ModelInfo {
    name: "oscillator",
    description: "mass-spring-damper",
    params: &[],
    coordinates: &[coord("x")],
    outputs: &[output("spring_force"), output("energy")],
    events: &[event("down", Direction::Falling, None, None, false)],
    phases: MAIN,
};

/// Oscillator whose `down` event is terminal.
pub static OSC_TERMINAL_INFO: ModelInfo = ModelInfo {
    name: "oscillator_terminal",
    description: "mass-spring-damper, stops at the first downward zero",
    events: &[event("down", Direction::Falling, None, None, true)],
    ..OSC_INFO
};

/// Oscillator with two events on the same zero: `down` (falling, goes on)
/// and `zero` (either way, terminal).
pub static OSC_TWO_INFO: ModelInfo = ModelInfo {
    name: "oscillator_two_events",
    description: "two events at the same time",
    events: &[
        event("down", Direction::Falling, None, None, false),
        event("zero", Direction::Either, None, None, true),
    ],
    ..OSC_INFO
};

/// Mass-spring-damper; with `nan_after` its right-hand side is NaN after
/// that time.
#[derive(Debug, Clone)]
pub struct Oscillator {
    pub m: f64,
    pub k: f64,
    pub c: f64,
    pub nan_after: Option<f64>,
    pub info: &'static ModelInfo,
}

impl Oscillator {
    pub fn new(m: f64, k: f64, c: f64) -> Self {
        Self {
            m,
            k,
            c,
            nan_after: None,
            info: &OSC_INFO,
        }
    }

    pub fn omega(&self) -> f64 {
        (self.k / self.m).sqrt()
    }

    /// Closed-form `(x, v)` from `(x0, v0)` at t = 0 (underdamped or
    /// undamped).
    pub fn exact(&self, x0: f64, v0: f64, t: f64) -> (f64, f64) {
        let w = self.omega();
        let zeta = self.c / (2.0 * (self.k * self.m).sqrt());
        assert!(zeta < 1.0);
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let s = zeta * w;
        let b = (v0 + s * x0) / wd;
        let e = (-s * t).exp();
        let (sn, cs) = (wd * t).sin_cos();
        let x = e * (x0 * cs + b * sn);
        let v = e * (-s * (x0 * cs + b * sn) + (-x0 * wd * sn + b * wd * cs));
        (x, v)
    }
}

impl Model<1> for Oscillator {
    fn info(&self) -> &'static ModelInfo {
        self.info
    }
    fn mass_matrix(&self, _t: f64, _q: &[f64; 1], a: &mut [[f64; 1]; 1]) {
        a[0][0] = self.m;
    }
    fn rhs(&self, t: f64, q: &[f64; 1], qd: &[f64; 1], s: &mut [f64; 1]) {
        s[0] = -self.k * q[0] - self.c * qd[0];
        if self.nan_after.is_some_and(|tn| t > tn) {
            s[0] = f64::NAN;
        }
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 1], g: &mut [f64; 1]) {
        g[0] = self.k * q[0];
    }
    fn potential_hessian(&self, _t: f64, _q: &[f64; 1], h: &mut [[f64; 1]; 1]) {
        h[0][0] = self.k;
    }
    fn rhs_jacobian_q(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = -self.k;
    }
    fn rhs_jacobian_qd(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], j: &mut [[f64; 1]; 1]) {
        j[0][0] = -self.c;
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 1]) -> f64 {
        0.5 * self.k * q[0] * q[0]
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 1], qd: &[f64; 1]) -> f64 {
        0.5 * self.c * qd[0] * qd[0]
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], f: &mut [f64; 1]) {
        f[0] = 0.0;
    }
    fn outputs(&self, t: f64, q: &[f64; 1], qd: &[f64; 1], out: &mut [f64]) {
        out[0] = -self.k * q[0];
        out[1] = self.kinetic_energy(t, q, qd) + self.potential_energy(t, q);
    }
    fn events(&self, _t: f64, q: &[f64; 1], _qd: &[f64; 1], out: &mut [f64]) {
        // Every event of every oscillator variant watches x.
        out.fill(q[0]);
    }
}

// ---------------------------------------------------------------------------
// Spring pendulum in polar coordinates (r, theta), with a constant
// horizontal force fx. Phase 1 freezes theta.

pub static SPRING_PENDULUM_INFO: ModelInfo = ModelInfo {
    name: "spring_pendulum",
    description: "point mass on a linear spring, swinging under gravity",
    params: &[],
    coordinates: &[coord("r"), coord("theta")],
    outputs: &[output("x"), output("y"), output("energy")],
    events: &[],
    phases: &[phase("free", &[]), phase("radial", &[1])],
};

#[derive(Debug, Clone)]
pub struct SpringPendulum {
    pub m: f64,
    pub k: f64,
    pub l0: f64,
    pub g: f64,
    pub fx: f64,
    pub phase: usize,
}

impl SpringPendulum {
    pub fn new(m: f64, k: f64, l0: f64, g: f64, fx: f64) -> Self {
        Self {
            m,
            k,
            l0,
            g,
            fx,
            phase: 0,
        }
    }

    fn frozen(&self) -> &'static [usize] {
        SPRING_PENDULUM_INFO.phases[self.phase].frozen
    }

    /// Total energy `T + V` (conserved: no damping, conservative forces).
    pub fn energy(&self, q: &[f64; 2], qd: &[f64; 2]) -> f64 {
        self.kinetic_energy(0.0, q, qd) + self.potential_energy(0.0, q)
    }
}

impl Model<2> for SpringPendulum {
    fn info(&self) -> &'static ModelInfo {
        &SPRING_PENDULUM_INFO
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
    fn mass_matrix(&self, _t: f64, q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        *a = [[self.m, 0.0], [0.0, self.m * q[0] * q[0]]];
        freeze_matrix(self.frozen(), a);
    }
    fn rhs(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], s: &mut [f64; 2]) {
        let (r, th) = (q[0], q[1]);
        let (rd, thd) = (qd[0], qd[1]);
        let (sn, cs) = th.sin_cos();
        let (m, k, g, fx) = (self.m, self.k, self.g, self.fx);
        s[0] = m * r * thd * thd - k * (r - self.l0) + m * g * cs + fx * sn;
        s[1] = -2.0 * m * r * rd * thd - m * g * r * sn + fx * r * cs;
        freeze_vector(self.frozen(), s);
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        let (r, th) = (q[0], q[1]);
        let (sn, cs) = th.sin_cos();
        g[0] = self.k * (r - self.l0) - self.m * self.g * cs - self.fx * sn;
        g[1] = self.m * self.g * r * sn - self.fx * r * cs;
        freeze_vector(self.frozen(), g);
    }
    fn potential_hessian(&self, _t: f64, q: &[f64; 2], h: &mut [[f64; 2]; 2]) {
        let (r, th) = (q[0], q[1]);
        let (sn, cs) = th.sin_cos();
        let mg = self.m * self.g;
        let rt = mg * sn - self.fx * cs;
        *h = [[self.k, rt], [rt, mg * r * cs + self.fx * r * sn]];
        freeze_matrix(self.frozen(), h);
    }
    fn rhs_jacobian_q(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        let (r, th) = (q[0], q[1]);
        let (rd, thd) = (qd[0], qd[1]);
        let (sn, cs) = th.sin_cos();
        let (m, g, fx) = (self.m, self.g, self.fx);
        *j = [
            [m * thd * thd - self.k, -m * g * sn + fx * cs],
            [
                -2.0 * m * rd * thd - m * g * sn + fx * cs,
                -m * g * r * cs - fx * r * sn,
            ],
        ];
        freeze_jacobian(self.frozen(), j);
    }
    fn rhs_jacobian_qd(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        let r = q[0];
        let m = self.m;
        *j = [
            [0.0, 2.0 * m * r * qd[1]],
            [-2.0 * m * r * qd[1], -2.0 * m * r * qd[0]],
        ];
        freeze_jacobian(self.frozen(), j);
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        let (r, th) = (q[0], q[1]);
        let (sn, cs) = th.sin_cos();
        0.5 * self.k * (r - self.l0).powi(2) - self.m * self.g * r * cs - self.fx * r * sn
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [0.0; 2];
    }
    fn outputs(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], out: &mut [f64]) {
        out[0] = q[0] * q[1].sin();
        out[1] = -q[0] * q[1].cos();
        out[2] = self.energy(q, qd);
    }
}

// ---------------------------------------------------------------------------
// Pendulum hanging from a cart on a spring: a non-diagonal mass matrix.

pub static CART_PENDULUM_INFO: ModelInfo = ModelInfo {
    name: "cart_pendulum",
    description: "cart on a spring carrying a pendulum",
    params: &[],
    coordinates: &[coord("x"), coord("theta")],
    outputs: &[output("energy")],
    events: &[],
    phases: MAIN,
};

#[derive(Debug, Clone)]
pub struct CartPendulum {
    pub mc: f64,
    pub m: f64,
    pub l: f64,
    pub k: f64,
    pub g: f64,
}

impl CartPendulum {
    pub fn new() -> Self {
        Self {
            mc: 3.0,
            m: 1.0,
            l: 0.8,
            k: 40.0,
            g: 9.81,
        }
    }

    pub fn energy(&self, q: &[f64; 2], qd: &[f64; 2]) -> f64 {
        self.kinetic_energy(0.0, q, qd) + self.potential_energy(0.0, q)
    }
}

impl Model<2> for CartPendulum {
    fn info(&self) -> &'static ModelInfo {
        &CART_PENDULUM_INFO
    }
    fn mass_matrix(&self, _t: f64, q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        let c = self.m * self.l * q[1].cos();
        *a = [[self.mc + self.m, c], [c, self.m * self.l * self.l]];
    }
    fn rhs(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], s: &mut [f64; 2]) {
        let sn = q[1].sin();
        s[0] = self.m * self.l * qd[1] * qd[1] * sn - self.k * q[0];
        s[1] = -self.m * self.g * self.l * sn;
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        g[0] = self.k * q[0];
        g[1] = self.m * self.g * self.l * q[1].sin();
    }
    fn potential_hessian(&self, _t: f64, q: &[f64; 2], h: &mut [[f64; 2]; 2]) {
        *h = [[self.k, 0.0], [0.0, self.m * self.g * self.l * q[1].cos()]];
    }
    fn rhs_jacobian_q(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        let cs = q[1].cos();
        *j = [
            [-self.k, self.m * self.l * qd[1] * qd[1] * cs],
            [0.0, -self.m * self.g * self.l * cs],
        ];
    }
    fn rhs_jacobian_qd(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        *j = [
            [0.0, 2.0 * self.m * self.l * qd[1] * q[1].sin()],
            [0.0, 0.0],
        ];
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        0.5 * self.k * q[0] * q[0] - self.m * self.g * self.l * q[1].cos()
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [0.0; 2];
    }
    fn outputs(&self, _t: f64, q: &[f64; 2], qd: &[f64; 2], out: &mut [f64]) {
        out[0] = self.energy(q, qd);
    }
}

// ---------------------------------------------------------------------------
// Two masses in a chain: ground -k1- m1 -k2- m2.

pub static CHAIN_INFO: ModelInfo = ModelInfo {
    name: "chain2",
    description: "two masses, two springs",
    params: &[],
    coordinates: &[coord("x1"), coord("x2")],
    outputs: &[],
    events: &[],
    phases: &[phase("free", &[]), phase("first_held", &[0])],
};

#[derive(Debug, Clone)]
pub struct Chain2 {
    pub m1: f64,
    pub m2: f64,
    pub k1: f64,
    pub k2: f64,
    pub phase: usize,
}

impl Chain2 {
    pub fn new(m1: f64, m2: f64, k1: f64, k2: f64) -> Self {
        Self {
            m1,
            m2,
            k1,
            k2,
            phase: 0,
        }
    }
    fn frozen(&self) -> &'static [usize] {
        CHAIN_INFO.phases[self.phase].frozen
    }
    fn stiffness(&self) -> [[f64; 2]; 2] {
        [[self.k1 + self.k2, -self.k2], [-self.k2, self.k2]]
    }
}

impl Model<2> for Chain2 {
    fn info(&self) -> &'static ModelInfo {
        &CHAIN_INFO
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
    fn mass_matrix(&self, _t: f64, _q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        *a = [[self.m1, 0.0], [0.0, self.m2]];
        freeze_matrix(self.frozen(), a);
    }
    fn rhs(&self, t: f64, q: &[f64; 2], _qd: &[f64; 2], s: &mut [f64; 2]) {
        self.potential_gradient(t, q, s);
        *s = [-s[0], -s[1]];
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        let k = self.stiffness();
        g[0] = k[0][0] * q[0] + k[0][1] * q[1];
        g[1] = k[1][0] * q[0] + k[1][1] * q[1];
        freeze_vector(self.frozen(), g);
    }
    fn potential_hessian(&self, _t: f64, _q: &[f64; 2], h: &mut [[f64; 2]; 2]) {
        *h = self.stiffness();
        freeze_matrix(self.frozen(), h);
    }
    fn rhs_jacobian_q(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        let k = self.stiffness();
        *j = [[-k[0][0], -k[0][1]], [-k[1][0], -k[1][1]]];
        freeze_jacobian(self.frozen(), j);
    }
    fn rhs_jacobian_qd(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        *j = [[0.0; 2]; 2];
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        0.5 * (self.k1 * q[0] * q[0] + self.k2 * (q[1] - q[0]).powi(2))
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [0.0; 2];
    }
}

// ---------------------------------------------------------------------------
// A ball held at a height, released at t_release, stopped when it reaches
// the ground (terminal).

pub static BALL_INFO: ModelInfo = ModelInfo {
    name: "ball",
    description: "held, released at t_release, falls to the ground",
    params: &[],
    coordinates: &[coord("y")],
    outputs: &[output("height")],
    events: &[
        event("release", Direction::Rising, Some(0), Some(1), false),
        event("ground", Direction::Falling, Some(1), None, true),
    ],
    phases: &[phase("held", &[0]), phase("falling", &[])],
};

#[derive(Debug, Clone)]
pub struct Ball {
    pub m: f64,
    pub g: f64,
    pub t_release: f64,
    pub phase: usize,
}

impl Ball {
    pub fn new(t_release: f64) -> Self {
        Self {
            m: 0.5,
            g: 9.81,
            t_release,
            phase: 0,
        }
    }
    fn held(&self) -> bool {
        self.phase == 0
    }
}

impl Model<1> for Ball {
    fn info(&self) -> &'static ModelInfo {
        &BALL_INFO
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
    fn mass_matrix(&self, _t: f64, _q: &[f64; 1], a: &mut [[f64; 1]; 1]) {
        a[0][0] = if self.held() { 1.0 } else { self.m };
    }
    fn rhs(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], s: &mut [f64; 1]) {
        s[0] = if self.held() { 0.0 } else { -self.m * self.g };
    }
    fn potential_gradient(&self, _t: f64, _q: &[f64; 1], g: &mut [f64; 1]) {
        g[0] = if self.held() { 0.0 } else { self.m * self.g };
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 1]) -> f64 {
        self.m * self.g * q[0]
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], f: &mut [f64; 1]) {
        f[0] = 0.0;
    }
    fn outputs(&self, _t: f64, q: &[f64; 1], _qd: &[f64; 1], out: &mut [f64]) {
        out[0] = q[0];
    }
    fn events(&self, t: f64, q: &[f64; 1], _qd: &[f64; 1], out: &mut [f64]) {
        out[0] = t - self.t_release;
        out[1] = q[0];
    }
}

// ---------------------------------------------------------------------------
// A block pushed by a constant force until it reaches x = l, where it is
// stopped (frozen), next to an independent oscillator y'' = -w^2 y that
// keeps running. The event `y_down` (y crosses zero downwards) is watched
// in every phase and changes nothing.

pub static BLOCK_INFO: ModelInfo = ModelInfo {
    name: "block",
    description: "block sliding to a stop, plus an independent oscillator",
    params: &[],
    coordinates: &[coord("x"), coord("y")],
    outputs: &[output("x_plus_y")],
    events: &[
        event("stop", Direction::Rising, Some(0), Some(1), false),
        event("y_down", Direction::Falling, None, None, false),
    ],
    phases: &[phase("sliding", &[]), phase("stopped", &[0])],
};

#[derive(Debug, Clone)]
pub struct Block {
    pub m: f64,
    pub f: f64,
    pub l: f64,
    pub w: f64,
    pub phase: usize,
}

impl Block {
    pub fn new() -> Self {
        Self {
            m: 2.0,
            f: 3.0,
            l: 1.0,
            w: 5.0,
            phase: 0,
        }
    }
    fn frozen(&self) -> &'static [usize] {
        BLOCK_INFO.phases[self.phase].frozen
    }
}

impl Model<2> for Block {
    fn info(&self) -> &'static ModelInfo {
        &BLOCK_INFO
    }
    fn phase(&self) -> usize {
        self.phase
    }
    fn set_phase(&mut self, phase: usize) {
        self.phase = phase;
    }
    fn mass_matrix(&self, _t: f64, _q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        *a = [[self.m, 0.0], [0.0, 1.0]];
        freeze_matrix(self.frozen(), a);
    }
    fn rhs(&self, _t: f64, q: &[f64; 2], _qd: &[f64; 2], s: &mut [f64; 2]) {
        *s = [self.f, -self.w * self.w * q[1]];
        freeze_vector(self.frozen(), s);
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        *g = [0.0, self.w * self.w * q[1]];
        freeze_vector(self.frozen(), g);
    }
    fn potential_hessian(&self, _t: f64, _q: &[f64; 2], h: &mut [[f64; 2]; 2]) {
        *h = [[0.0, 0.0], [0.0, self.w * self.w]];
        freeze_matrix(self.frozen(), h);
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        0.5 * self.w * self.w * q[1] * q[1]
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [self.f, 0.0];
        freeze_vector(self.frozen(), f);
    }
    fn outputs(&self, _t: f64, q: &[f64; 2], _qd: &[f64; 2], out: &mut [f64]) {
        out[0] = q[0] + q[1];
    }
    fn events(&self, _t: f64, q: &[f64; 2], _qd: &[f64; 2], out: &mut [f64]) {
        out[0] = q[0] - self.l;
        out[1] = q[1];
    }
}

// ---------------------------------------------------------------------------
// A model whose second mass vanishes from t_singular on:
// A = diag(1, 1 if t < ts else 0).

pub static VANISHING_INFO: ModelInfo = ModelInfo {
    name: "vanishing_mass",
    description: "the mass of the second coordinate drops to zero",
    params: &[],
    coordinates: &[coord("a"), coord("b")],
    outputs: &[],
    events: &[],
    phases: MAIN,
};

#[derive(Debug, Clone)]
pub struct VanishingMass {
    pub t_singular: f64,
}

impl Model<2> for VanishingMass {
    fn info(&self) -> &'static ModelInfo {
        &VANISHING_INFO
    }
    fn mass_matrix(&self, t: f64, _q: &[f64; 2], a: &mut [[f64; 2]; 2]) {
        let m2 = if t < self.t_singular { 1.0 } else { 0.0 };
        *a = [[1.0, 0.0], [0.0, m2]];
    }
    fn rhs(&self, _t: f64, q: &[f64; 2], _qd: &[f64; 2], s: &mut [f64; 2]) {
        *s = [-q[0], 1.0];
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 2], g: &mut [f64; 2]) {
        *g = [q[0], -1.0];
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 2]) -> f64 {
        0.5 * q[0] * q[0] - q[1]
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 2], _qd: &[f64; 2], f: &mut [f64; 2]) {
        *f = [0.0; 2];
    }
}

// ---------------------------------------------------------------------------
// x'' = 6 x^2: from x(0) = 1, x'(0) = 2 the solution 1/(1 - t)^2 blows up
// at t = 1.

pub static BLOW_UP_INFO: ModelInfo = ModelInfo {
    name: "blow_up",
    description: "finite-time blow-up",
    params: &[],
    coordinates: &[coord("x")],
    outputs: &[],
    events: &[],
    phases: MAIN,
};

#[derive(Debug, Clone)]
pub struct BlowUp;

impl Model<1> for BlowUp {
    fn info(&self) -> &'static ModelInfo {
        &BLOW_UP_INFO
    }
    fn mass_matrix(&self, _t: f64, _q: &[f64; 1], a: &mut [[f64; 1]; 1]) {
        a[0][0] = 1.0;
    }
    fn rhs(&self, _t: f64, q: &[f64; 1], _qd: &[f64; 1], s: &mut [f64; 1]) {
        s[0] = 6.0 * q[0] * q[0];
    }
    fn potential_gradient(&self, _t: f64, q: &[f64; 1], g: &mut [f64; 1]) {
        g[0] = -2.0 * q[0].powi(3);
    }
    fn potential_energy(&self, _t: f64, q: &[f64; 1]) -> f64 {
        -0.5 * q[0].powi(4)
    }
    fn dissipation(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1]) -> f64 {
        0.0
    }
    fn generalized_forces(&self, _t: f64, _q: &[f64; 1], _qd: &[f64; 1], f: &mut [f64; 1]) {
        f[0] = 0.0;
    }
}

/// Runs `stepper` to its stop time, applying transitions, and returns the
/// number of events seen.
pub fn run_to_end<const N: usize, S: launcher_core::Stepper<N>>(stepper: &mut S) -> usize {
    let mut events = 0;
    loop {
        match stepper.step().expect("step failed") {
            launcher_core::StepOutcome::Step => {}
            launcher_core::StepOutcome::Event { terminal, .. } => {
                events += 1;
                if terminal {
                    return events;
                }
            }
            launcher_core::StepOutcome::StopTime | launcher_core::StepOutcome::Terminated => {
                return events
            }
        }
    }
}
