//! The stiff test problems of the Bari test set (HIRES, ROBER, VDPOL,
//! POLLU), written by hand with analytic Jacobians, their reference
//! solutions and the baseline counts of Hairer's `rodas.f`
//! (`docs/reference/stiff-problems.md`), plus a non-autonomous
//! problem with a known exact solution.
#![allow(dead_code)]
// Reference digits as published; loops over components index several arrays.
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

use orrery_runtime::System;
use orrery_runtime::math::{cos, sin};

/// scd = −log10(max_i |y_i − ref_i| / |ref_i|).
pub fn scd(y: &[f64], reference: &[f64]) -> f64 {
    let mut m: f64 = 0.0;
    for (a, r) in y.iter().zip(reference) {
        m = m.max((a - r).abs() / r.abs());
    }
    -m.log10()
}

/// mescd = −log10(max_i |y_i − ref_i| / (atol/rtol + |ref_i|)).
pub fn mescd(y: &[f64], reference: &[f64], rtol: f64, atol: f64) -> f64 {
    let mut m: f64 = 0.0;
    for (a, r) in y.iter().zip(reference) {
        m = m.max((a - r).abs() / (atol / rtol + r.abs()));
    }
    -m.log10()
}

/// One line of the `rodas.f` baseline table.
#[derive(Clone, Copy, Debug)]
pub struct Baseline {
    pub m: u32,
    pub scd: f64,
    pub mescd: f64,
    pub nfcn: usize,
    pub njac: usize,
    pub nstep: usize,
    pub naccpt: usize,
    pub nrejct: usize,
}

#[allow(clippy::too_many_arguments)]
const fn b(
    m: u32,
    scd: f64,
    mescd: f64,
    nfcn: usize,
    njac: usize,
    nstep: usize,
    naccpt: usize,
    nrejct: usize,
) -> Baseline {
    Baseline {
        m,
        scd,
        mescd,
        nfcn,
        njac,
        nstep,
        naccpt,
        nrejct,
    }
}

/// rtol = 10^−(4 + m/4).
pub fn rtol_of(m: u32) -> f64 {
    10f64.powf(-(4.0 + m as f64 / 4.0))
}

/// HIRES (n = 8), t in [0, 321.8122].
#[derive(Clone, Copy, Debug)]
pub struct Hires;

impl Hires {
    pub const T_END: f64 = 321.8122;
    pub const Y0: [f64; 8] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057];
    pub const REF: [f64; 8] = [
        0.7371312573325668e-3,
        0.1442485726316185e-3,
        0.5888729740967575e-4,
        0.1175651343283149e-2,
        0.2386356198831331e-2,
        0.6238968252742796e-2,
        0.2849998395185769e-2,
        0.2850001604814231e-2,
    ];
    pub const BASELINE: [Baseline; 4] = [
        b(0, 1.39, 3.60, 178, 28, 30, 28, 2),
        b(8, 4.07, 6.27, 466, 76, 78, 76, 2),
        b(16, 5.90, 8.11, 1512, 252, 252, 252, 0),
        b(24, 8.14, 10.35, 6000, 1000, 1000, 1000, 0),
    ];
}

impl System<8> for Hires {
    fn rhs(&self, _t: f64, y: &[f64; 8], f: &mut [f64; 8]) {
        f[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
        f[1] = 1.71 * y[0] - 8.75 * y[1];
        f[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
        f[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
        f[4] = -1.745 * y[4] + 0.43 * (y[5] + y[6]);
        f[5] = -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
        f[6] = 280.0 * y[5] * y[7] - 1.81 * y[6];
        f[7] = -f[6];
    }

    fn jacobian(&self, _t: f64, y: &[f64; 8], j: &mut [[f64; 8]; 8]) {
        *j = [[0.0; 8]; 8];
        j[0][0] = -1.71;
        j[0][1] = 0.43;
        j[0][2] = 8.32;
        j[1][0] = 1.71;
        j[1][1] = -8.75;
        j[2][2] = -10.03;
        j[2][3] = 0.43;
        j[2][4] = 0.035;
        j[3][1] = 8.32;
        j[3][2] = 1.71;
        j[3][3] = -1.12;
        j[4][4] = -1.745;
        j[4][5] = 0.43;
        j[4][6] = 0.43;
        j[5][3] = 0.69;
        j[5][4] = 1.71;
        j[5][5] = -280.0 * y[7] - 0.43;
        j[5][6] = 0.69;
        j[5][7] = -280.0 * y[5];
        j[6][5] = 280.0 * y[7];
        j[6][6] = -1.81;
        j[6][7] = 280.0 * y[5];
        j[7][5] = -280.0 * y[7];
        j[7][6] = 1.81;
        j[7][7] = -280.0 * y[5];
    }
}

/// ROBER (n = 3), t in [0, 1e11].
#[derive(Clone, Copy, Debug)]
pub struct Rober;

impl Rober {
    pub const T_END: f64 = 1e11;
    pub const Y0: [f64; 3] = [1.0, 0.0, 0.0];
    pub const REF: [f64; 3] = [
        0.2083340149701255e-07,
        0.8333360770334713e-13,
        0.9999999791665050e+00,
    ];
    pub const BASELINE: [Baseline; 4] = [
        b(0, 2.16, 5.84, 677, 112, 113, 112, 1),
        b(8, 3.22, 6.90, 1961, 326, 327, 326, 1),
        b(16, 5.74, 9.42, 6005, 1000, 1001, 1000, 1),
        b(24, 7.66, 11.34, 30820, 5135, 5137, 5135, 2),
    ];
}

impl System<3> for Rober {
    fn rhs(&self, _t: f64, y: &[f64; 3], f: &mut [f64; 3]) {
        f[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        f[2] = 3e7 * y[1] * y[1];
        f[1] = -f[0] - f[2];
    }

    fn jacobian(&self, _t: f64, y: &[f64; 3], j: &mut [[f64; 3]; 3]) {
        j[0] = [-0.04, 1e4 * y[2], 1e4 * y[1]];
        j[1] = [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]];
        j[2] = [0.0, 6e7 * y[1], 0.0];
    }
}

/// VDPOL (n = 2, scaled form, ε = 1e-6), t in [0, 2].
#[derive(Clone, Copy, Debug)]
pub struct Vdpol;

impl Vdpol {
    pub const EPS: f64 = 1e-6;
    pub const T_END: f64 = 2.0;
    pub const Y0: [f64; 2] = [2.0, 0.0];
    pub const REF: [f64; 2] = [0.1706167732170483e+01, -0.8928097010247975e+00];
    pub const BASELINE: [Baseline; 4] = [
        b(0, 4.68, 5.01, 1988, 313, 335, 313, 16),
        b(8, 6.63, 6.95, 6420, 1060, 1072, 1060, 9),
        b(16, 8.90, 9.22, 30064, 5004, 5012, 5004, 8),
        b(24, 10.62, 10.95, 190682, 31777, 31781, 31777, 4),
    ];
}

impl System<2> for Vdpol {
    fn rhs(&self, _t: f64, y: &[f64; 2], f: &mut [f64; 2]) {
        f[0] = y[1];
        f[1] = ((1.0 - y[0] * y[0]) * y[1] - y[0]) / Self::EPS;
    }

    fn jacobian(&self, _t: f64, y: &[f64; 2], j: &mut [[f64; 2]; 2]) {
        j[0] = [0.0, 1.0];
        j[1] = [
            (-2.0 * y[0] * y[1] - 1.0) / Self::EPS,
            (1.0 - y[0] * y[0]) / Self::EPS,
        ];
    }
}

/// POLLU (n = 20), t in [0, 60].
#[derive(Clone, Copy, Debug)]
pub struct Pollu;

const K: [f64; 25] = [
    0.35, 0.266e2, 0.123e5, 0.86e-3, 0.82e-3, 0.15e5, 0.13e-3, 0.24e5, 0.165e5, 0.9e4, 0.22e-1,
    0.12e5, 0.188e1, 0.163e5, 0.48e7, 0.35e-3, 0.175e-1, 0.1e9, 0.444e12, 0.124e4, 0.21e1, 0.578e1,
    0.474e-1, 0.178e4, 0.312e1,
];

/// The reactions of POLLU: rate r = k·y[a] (·y[b]) with 0-based species
/// indices, and the stoichiometry (species, coefficient) read off f.
struct Reaction {
    a: usize,
    b: Option<usize>,
    nu: &'static [(usize, f64)],
}

const fn r(a: usize, b: Option<usize>, nu: &'static [(usize, f64)]) -> Reaction {
    Reaction { a, b, nu }
}

// Species are 1-based in the test set; here y1 -> 0, ..., y20 -> 19.
const REACTIONS: [Reaction; 25] = [
    r(0, None, &[(0, -1.0), (1, 1.0), (2, 1.0)]), // r1 = k1 y1
    r(1, Some(3), &[(0, 1.0), (1, -1.0), (3, -1.0)]), // r2 = k2 y2 y4
    r(4, Some(1), &[(0, 1.0), (1, -1.0), (4, -1.0), (5, 1.0)]), // r3 = k3 y5 y2
    r(6, None, &[(4, 2.0), (6, -1.0), (7, 1.0)]), // r4 = k4 y7
    r(6, None, &[(6, -1.0), (7, 1.0)]),           // r5 = k5 y7
    r(6, Some(5), &[(4, 1.0), (5, -1.0), (6, -1.0), (7, 1.0)]), // r6 = k6 y7 y6
    r(8, None, &[(4, 1.0), (7, 1.0), (8, -1.0), (9, 1.0)]), // r7 = k7 y9
    r(8, Some(5), &[(5, -1.0), (8, -1.0), (10, 1.0)]), // r8 = k8 y9 y6
    r(
        10,
        Some(1),
        &[(0, 1.0), (1, -1.0), (9, 1.0), (10, -1.0), (11, 1.0)],
    ), // r9 = k9 y11 y2
    r(10, Some(0), &[(0, -1.0), (10, -1.0), (12, 1.0)]), // r10 = k10 y11 y1
    r(12, None, &[(0, 1.0), (10, 1.0), (12, -1.0)]), // r11 = k11 y13
    r(9, Some(1), &[(0, 1.0), (1, -1.0), (9, -1.0), (13, 1.0)]), // r12 = k12 y10 y2
    r(13, None, &[(4, 1.0), (6, 1.0), (13, -1.0)]), // r13 = k13 y14
    r(0, Some(5), &[(0, -1.0), (5, -1.0), (14, 1.0)]), // r14 = k14 y1 y6
    r(2, None, &[(2, -1.0), (3, 1.0)]),           // r15 = k15 y3
    r(3, None, &[(3, -1.0), (15, 1.0)]),          // r16 = k16 y4
    r(3, None, &[(2, 1.0), (3, -1.0)]),           // r17 = k17 y4
    r(15, None, &[(5, 2.0), (15, -1.0)]),         // r18 = k18 y16
    r(15, None, &[(2, 1.0), (15, -1.0)]),         // r19 = k19 y16
    r(16, Some(5), &[(4, 1.0), (5, -1.0), (16, -1.0), (17, 1.0)]), // r20 = k20 y17 y6
    r(18, None, &[(1, 1.0), (18, -1.0)]),         // r21 = k21 y19
    r(18, None, &[(0, 1.0), (2, 1.0), (18, -1.0)]), // r22 = k22 y19
    r(0, Some(3), &[(0, -1.0), (3, -1.0), (18, 1.0)]), // r23 = k23 y1 y4
    r(18, Some(0), &[(0, -1.0), (18, -1.0), (19, 1.0)]), // r24 = k24 y19 y1
    r(19, None, &[(0, 1.0), (18, 1.0), (19, -1.0)]), // r25 = k25 y20
];

impl Pollu {
    pub const T_END: f64 = 60.0;
    pub const Y0: [f64; 20] = {
        let mut y = [0.0; 20];
        y[1] = 0.2;
        y[3] = 0.04;
        y[6] = 0.1;
        y[7] = 0.3;
        y[8] = 0.01;
        y[16] = 0.007;
        y
    };
    pub const REF: [f64; 20] = [
        0.5646255480022769e-01,
        0.1342484130422339e+00,
        0.4139734331099427e-08,
        0.5523140207484359e-02,
        0.2018977262302196e-06,
        0.1464541863493966e-06,
        0.7784249118997964e-01,
        0.3245075353396018e+00,
        0.7494013383880406e-02,
        0.1622293157301561e-07,
        0.1135863833257075e-07,
        0.2230505975721359e-02,
        0.2087162882798630e-03,
        0.1396921016840158e-04,
        0.8964884856898295e-02,
        0.4352846369330103e-17,
        0.6899219696263405e-02,
        0.1007803037365946e-03,
        0.1772146513969984e-05,
        0.5682943292316392e-04,
    ];
    pub const BASELINE: [Baseline; 4] = [
        b(0, 3.25, 5.07, 78, 13, 13, 13, 0),
        b(8, 5.15, 7.98, 156, 26, 26, 26, 0),
        b(16, 6.37, 8.54, 377, 62, 63, 62, 1),
        b(24, 8.27, 11.03, 1475, 245, 246, 245, 1),
    ];
}

impl System<20> for Pollu {
    /// The right-hand side transcribed term by term from the test set.
    fn rhs(&self, _t: f64, y: &[f64; 20], f: &mut [f64; 20]) {
        let k = &K;
        let r1 = k[0] * y[0];
        let r2 = k[1] * y[1] * y[3];
        let r3 = k[2] * y[4] * y[1];
        let r4 = k[3] * y[6];
        let r5 = k[4] * y[6];
        let r6 = k[5] * y[6] * y[5];
        let r7 = k[6] * y[8];
        let r8 = k[7] * y[8] * y[5];
        let r9 = k[8] * y[10] * y[1];
        let r10 = k[9] * y[10] * y[0];
        let r11 = k[10] * y[12];
        let r12 = k[11] * y[9] * y[1];
        let r13 = k[12] * y[13];
        let r14 = k[13] * y[0] * y[5];
        let r15 = k[14] * y[2];
        let r16 = k[15] * y[3];
        let r17 = k[16] * y[3];
        let r18 = k[17] * y[15];
        let r19 = k[18] * y[15];
        let r20 = k[19] * y[16] * y[5];
        let r21 = k[20] * y[18];
        let r22 = k[21] * y[18];
        let r23 = k[22] * y[0] * y[3];
        let r24 = k[23] * y[18] * y[0];
        let r25 = k[24] * y[19];
        f[0] = -r1 - r10 - r14 - r23 - r24 + r2 + r3 + r9 + r11 + r12 + r22 + r25;
        f[1] = -r2 - r3 - r9 - r12 + r1 + r21;
        f[2] = -r15 + r1 + r17 + r19 + r22;
        f[3] = -r2 - r16 - r17 - r23 + r15;
        f[4] = -r3 + 2.0 * r4 + r6 + r7 + r13 + r20;
        f[5] = -r6 - r8 - r14 - r20 + r3 + 2.0 * r18;
        f[6] = -r4 - r5 - r6 + r13;
        f[7] = r4 + r5 + r6 + r7;
        f[8] = -r7 - r8;
        f[9] = -r12 + r7 + r9;
        f[10] = -r9 - r10 + r8 + r11;
        f[11] = r9;
        f[12] = -r11 + r10;
        f[13] = -r13 + r12;
        f[14] = r14;
        f[15] = -r18 - r19 + r16;
        f[16] = -r20;
        f[17] = r20;
        f[18] = -r21 - r22 - r24 + r23 + r25;
        f[19] = -r25 + r24;
    }

    /// J = Σ_r ν_r ⊗ ∂r/∂y from the reaction table (checked against finite
    /// differences of the transcribed f in the tests).
    fn jacobian(&self, _t: f64, y: &[f64; 20], j: &mut [[f64; 20]; 20]) {
        *j = [[0.0; 20]; 20];
        for (rx, &k) in REACTIONS.iter().zip(K.iter()) {
            // ∂r/∂y_a and ∂r/∂y_b.
            let (da, db) = match rx.b {
                None => (k, 0.0),
                Some(b) => (k * y[b], k * y[rx.a]),
            };
            for &(s, nu) in rx.nu {
                j[s][rx.a] += nu * da;
                if let Some(b) = rx.b {
                    j[s][b] += nu * db;
                }
            }
        }
    }
}

/// A non-autonomous nonlinear 2-D problem with a known exact solution:
/// x' = F(x) − F(φ(t)) + φ'(t) with F(x) = (−x₀² + x₁, −x₀x₁ − 2x₁) and
/// φ(t) = (1 + sin(t)/2, cos 2t), so x(t) = φ(t) from x(0) = φ(0). The
/// explicit time dependence enters through φ, so ∂f/∂t = −F'(φ)φ' + φ''
/// matters for the order.
#[derive(Clone, Copy, Debug)]
pub struct Manufactured {
    /// Pretend to be autonomous (∂f/∂t = 0) to show the term matters.
    pub drop_dfdt: bool,
}

impl Manufactured {
    pub fn exact(t: f64) -> [f64; 2] {
        [1.0 + 0.5 * sin(t), cos(2.0 * t)]
    }
    fn dexact(t: f64) -> [f64; 2] {
        [0.5 * cos(t), -2.0 * sin(2.0 * t)]
    }
    fn ddexact(t: f64) -> [f64; 2] {
        [-0.5 * sin(t), -4.0 * cos(2.0 * t)]
    }
    fn big_f(x: &[f64; 2]) -> [f64; 2] {
        [-x[0] * x[0] + x[1], -x[0] * x[1] - 2.0 * x[1]]
    }
    fn big_j(x: &[f64; 2]) -> [[f64; 2]; 2] {
        [[-2.0 * x[0], 1.0], [-x[1], -x[0] - 2.0]]
    }
}

impl System<2> for Manufactured {
    fn rhs(&self, t: f64, x: &[f64; 2], dx: &mut [f64; 2]) {
        let (p, dp) = (Self::exact(t), Self::dexact(t));
        let (fx, fp) = (Self::big_f(x), Self::big_f(&p));
        for i in 0..2 {
            dx[i] = fx[i] - fp[i] + dp[i];
        }
    }

    fn jacobian(&self, _t: f64, x: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        *jac = Self::big_j(x);
    }

    fn dfdt(&self, t: f64, _x: &[f64; 2], ft: &mut [f64; 2]) {
        if self.drop_dfdt {
            *ft = [0.0; 2];
            return;
        }
        let (p, dp, ddp) = (Self::exact(t), Self::dexact(t), Self::ddexact(t));
        let jp = Self::big_j(&p);
        for i in 0..2 {
            ft[i] = -(jp[i][0] * dp[0] + jp[i][1] * dp[1]) + ddp[i];
        }
    }
}
