//! Coefficients of the Rosenbrock methods, in the W-transformed form of
//! Hairer's `rodas.f`.
//!
//! A step of size h from (t, y) with J = ∂f/∂y and f_t = ∂f/∂t solves, for
//! the stages i = 1 … s, with one LU decomposition of (1/(hγ)·I − J):
//!
//! ```text
//! (1/(hγ)·I − J) uᵢ = f(t + αᵢh, y + Σⱼ<ᵢ aᵢⱼ uⱼ) + Σⱼ<ᵢ (cᵢⱼ/h) uⱼ + h γᵢ f_t
//! y₁  = y + Σᵢ mᵢ uᵢ            (the solution)
//! err = Σᵢ eᵢ uᵢ                (the embedded error estimate, y₁ − ŷ₁)
//! ```
//!
//! The stage vectors uᵢ are the classical kᵢ transformed by the Γ matrix of
//! the method (Hairer & Wanner, *Solving Ordinary Differential Equations
//! II*, 2nd ed., Sec. IV.7, eq. (7.4'')): with the classical coefficients
//! (αᵢⱼ, γᵢⱼ, bᵢ), a = (αᵢⱼ)Γ⁻¹, C = diag(1/γ) − Γ⁻¹, m = bΓ⁻¹, αᵢ = Σⱼαᵢⱼ,
//! γᵢ = Σⱼγᵢⱼ. The first stage uses f(t, y), which the driver evaluates once
//! per Jacobian, so a step costs s − 1 further f evaluations.
//!
//! Dense output on the step is
//! `y(t + θh) = (1−θ)·y₀ + θ·(y₁ + (1−θ)·(k₁ + θ·(k₂ + θ·k₃)))`, either with
//! kᵣ = Σⱼ hᵣⱼ uⱼ (the methods' own continuous extensions) or with the cubic
//! Hermite interpolant through y₀, y₁, f(t, y₀), f(t + h, y₁).

// The coefficients are written with the digits of their sources, some of
// which carry more digits than an f64 holds.
#![allow(clippy::excessive_precision)]

/// Most stages of any method here (Rodas5P has 8).
pub const MAX_STAGES: usize = 8;

/// How a method produces dense output on an accepted step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dense<const S: usize> {
    /// The method's continuous extension: kᵣ = Σⱼ `coef[r][j]`·uⱼ (r = 0, 1, 2;
    /// unused rows are zero).
    Stages([[f64; S]; 3]),
    /// Cubic Hermite interpolation of y₀, y₁ and the derivatives f(t, y₀),
    /// f(t + h, y₁) (third order; f(t + h, y₁) is reused by the next step).
    Hermite,
}

/// A Rosenbrock method with `S` stages in W-transformed form (see the module
/// documentation for the meaning of every coefficient).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tableau<const S: usize> {
    /// Name used in messages and benchmarks.
    pub name: &'static str,
    /// Order p of the solution y₁.
    pub order: u8,
    /// Order p̂ of the embedded solution; the step-size controller uses the
    /// exponent 1/(p̂ + 1).
    pub embedded_order: u8,
    /// Order of the dense output.
    pub dense_order: u8,
    /// The diagonal coefficient γ.
    pub gamma: f64,
    /// Stage times αᵢ: stage i evaluates f at t + αᵢh.
    pub alpha: [f64; S],
    /// Row sums γᵢ of Γ: stage i adds h·γᵢ·∂f/∂t to its right-hand side.
    pub gamma_sum: [f64; S],
    /// Stage arguments: stage i evaluates f at y + Σⱼ<ᵢ `a[i][j]`·uⱼ.
    pub a: [[f64; S]; S],
    /// Stage couplings: stage i adds Σⱼ<ᵢ (`c[i][j]`/h)·uⱼ.
    pub c: [[f64; S]; S],
    /// Solution weights: y₁ = y + Σ `m[i]`·uᵢ.
    pub m: [f64; S],
    /// Error weights: err = Σ `e[i]`·uᵢ.
    pub e: [f64; S],
    /// Dense output.
    pub dense: Dense<S>,
}

/// Rodas4: Hairer & Wanner's 6-stage, order 4(3), stiffly accurate,
/// L-stable method with a dense output of order 3.
///
/// Source: E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*,
/// 2nd ed., Springer 1996 (method RODAS), with the coefficients exactly as in
/// subroutine `ROCOE` of Hairer's `rodas.f` (version of 28 Oct 1996) for
/// `METH = 1` (`IWORK(2) = 1`, "the original Rodas4"), including its dense
/// output coefficients D21…D35. Stages 5 and 6 follow `rodas.f`:
/// stage 6 is evaluated at y + Σa₅ⱼuⱼ + u₅ (the embedded solution) and the
/// error estimate is u₆.
pub const RODAS4: Tableau<6> = {
    let a21 = 0.1544000000000000e+01;
    let a31 = 0.9466785280815826e+00;
    let a32 = 0.2557011698983284e+00;
    let a41 = 0.3314825187068521e+01;
    let a42 = 0.2896124015972201e+01;
    let a43 = 0.9986419139977817e+00;
    let a51 = 0.1221224509226641e+01;
    let a52 = 0.6019134481288629e+01;
    let a53 = 0.1253708332932087e+02;
    let a54 = -0.6878860361058950e+00;
    Tableau {
        name: "Rodas4",
        order: 4,
        embedded_order: 3,
        dense_order: 3,
        gamma: 0.25,
        alpha: [0.0, 0.386, 0.21, 0.63, 1.0, 1.0],
        gamma_sum: [0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0],
        a: [
            [0.0; 6],
            [a21, 0.0, 0.0, 0.0, 0.0, 0.0],
            [a31, a32, 0.0, 0.0, 0.0, 0.0],
            [a41, a42, a43, 0.0, 0.0, 0.0],
            [a51, a52, a53, a54, 0.0, 0.0],
            [a51, a52, a53, a54, 1.0, 0.0],
        ],
        c: [
            [0.0; 6],
            [-0.5668800000000000e+01, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -0.2430093356833875e+01,
                -0.2063599157091915e+00,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                -0.1073529058151375e+00,
                -0.9594562251023355e+01,
                -0.2047028614809616e+02,
                0.0,
                0.0,
                0.0,
            ],
            [
                0.7496443313967647e+01,
                -0.1024680431464352e+02,
                -0.3399990352819905e+02,
                0.1170890893206160e+02,
                0.0,
                0.0,
            ],
            [
                0.8083246795921522e+01,
                -0.7981132988064893e+01,
                -0.3152159432874371e+02,
                0.1631930543123136e+02,
                -0.6058818238834054e+01,
                0.0,
            ],
        ],
        m: [a51, a52, a53, a54, 1.0, 1.0],
        e: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        dense: Dense::Stages([
            [
                0.1012623508344586e+02,
                -0.7487995877610167e+01,
                -0.3480091861555747e+02,
                -0.7992771707568823e+01,
                0.1025137723295662e+01,
                0.0,
            ],
            [
                -0.6762803392801253e+00,
                0.6087714651680015e+01,
                0.1643084320892478e+02,
                0.2476722511418386e+02,
                -0.6594389125716872e+01,
                0.0,
            ],
            [0.0; 6],
        ]),
    }
};

/// Rodas5P: Steinebach's 8-stage, order 5(4), stiffly accurate method with a
/// dense output of order 4.
///
/// Source: G. Steinebach, "Construction of Rosenbrock–Wanner method Rodas5P
/// and numerical benchmarks within the Julia Differential Equations package",
/// BIT Numerical Mathematics 63, 27 (2023). The W-transformed coefficients
/// (a, C, c, d and the dense output matrix H) are those of
/// `Rodas5PTableau` in OrdinaryDiffEq.jl (`rosenbrock_tableaus.jl`); stages 7
/// and 8 are evaluated at the previous stage argument plus u₆ resp. u₇, and
/// the error estimate is u₈.
pub const RODAS5P: Tableau<8> = {
    let a61 = -7.502846399306121;
    let a62 = 2.561846144803919;
    let a63 = -11.627539656261098;
    let a64 = -0.18268767659942256;
    let a65 = 0.030198172008377946;
    Tableau {
        name: "Rodas5P",
        order: 5,
        embedded_order: 4,
        dense_order: 4,
        gamma: 0.21193756319429014,
        alpha: [
            0.0,
            0.6358126895828704,
            0.4095798393397535,
            0.9769306725060716,
            0.4288403609558664,
            1.0,
            1.0,
            1.0,
        ],
        gamma_sum: [
            0.21193756319429014,
            -0.42387512638858027,
            -0.3384627126235924,
            1.8046452872882734,
            2.325825639765069,
            0.0,
            0.0,
            0.0,
        ],
        a: [
            [0.0; 8],
            [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                2.849394379747939,
                0.45842242204463923,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                -6.954028509809101,
                2.489845061869568,
                -10.358996098473584,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                2.8029986275628964,
                0.5072464736228206,
                -0.3988312541770524,
                -0.04721187230404641,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [a61, a62, a63, a64, a65, 0.0, 0.0, 0.0],
            [a61, a62, a63, a64, a65, 1.0, 0.0, 0.0],
            [a61, a62, a63, a64, a65, 1.0, 1.0, 0.0],
        ],
        c: [
            [0.0; 8],
            [-14.155112264123755, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -17.97296035885952,
                -2.859693295451294,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                147.12150275711716,
                -1.41221402718213,
                71.68940251302358,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                165.43517024871676,
                -0.4592823456491126,
                42.90938336958603,
                -5.961986721573306,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            [
                24.854864614690072,
                -3.0009227002832186,
                47.4931110020768,
                5.5814197821558125,
                -0.6610691825249471,
                0.0,
                0.0,
                0.0,
            ],
            [
                30.91273214028599,
                -3.1208243349937974,
                77.79954646070892,
                34.28646028294783,
                -19.097331116725623,
                -28.087943162872662,
                0.0,
                0.0,
            ],
            [
                37.80277123390563,
                -3.2571969029072276,
                112.26918849496327,
                66.9347231244047,
                -40.06618937091002,
                -54.66780262877968,
                -9.48861652309627,
                0.0,
            ],
        ],
        m: [a61, a62, a63, a64, a65, 1.0, 1.0, 1.0],
        e: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        dense: Dense::Stages([
            [
                25.948786856663858,
                -2.5579724845846235,
                10.433815404888879,
                -2.3679251022685204,
                0.524948541321073,
                1.1241088310450404,
                0.4272876194431874,
                -0.17202221070155493,
            ],
            [
                -9.91568850695171,
                -0.9689944594115154,
                3.0438037242978453,
                -24.495224566215796,
                20.176138334709044,
                15.98066361424651,
                -6.789040303419874,
                -6.710236069923372,
            ],
            [
                11.419903575922262,
                2.8879645146136994,
                72.92137995996029,
                80.12511834622643,
                -52.072871366152654,
                -59.78993625266729,
                -0.15582684282751913,
                4.883087185713722,
            ],
        ]),
    }
};

/// ROS34PW2: Rang & Angermann's 4-stage, order 3(2), stiffly accurate
/// Rosenbrock-W method (order 3 even with an inexact Jacobian), with cubic
/// Hermite dense output.
///
/// Source: J. Rang, L. Angermann, "New Rosenbrock W-methods of order 3 for
/// partial differential algebraic equations of index 1", BIT Numerical
/// Mathematics 45 (2005) 761–787, method ROS34PW2; the classical
/// coefficients (αᵢⱼ, γᵢⱼ, b, b̂) as tabulated to 17 digits for
/// `TSROSWRA34PW2` in PETSc (`src/ts/impls/rosw/rosw.c`). Transformed here to
/// the W form (a = αΓ⁻¹, C = diag(1/γ) − Γ⁻¹, m = bΓ⁻¹, e = (b − b̂)Γ⁻¹) in
/// exact rational arithmetic from those decimals; γ₄ = Σⱼγ₄ⱼ = 0 exactly.
pub const ROS34PW2: Tableau<4> = {
    let a41 = 4.18476048231916042e+00;
    let a42 = -2.85192017355495930e-01;
    let a43 = 2.29428036027904181e+00;
    Tableau {
        name: "ROS34PW2",
        order: 3,
        embedded_order: 2,
        dense_order: 3,
        gamma: 4.3586652150845900e-01,
        alpha: [0.0, 8.71733043016918008e-01, 7.31579957788852431e-01, 1.0],
        gamma_sum: [
            4.35866521508459004e-01,
            -4.35866521508459004e-01,
            -4.13333376233886496e-01,
            0.0,
        ],
        a: [
            [0.0; 4],
            [2.0, 0.0, 0.0, 0.0],
            [1.41921731745576474e+00, -2.59232211672969726e-01, 0.0, 0.0],
            [a41, a42, a43, 0.0],
        ],
        c: [
            [0.0; 4],
            [-4.58856072055808362e+00, 0.0, 0.0, 0.0],
            [-4.18476048231916042e+00, 2.85192017355495930e-01, 0.0, 0.0],
            [
                -6.36817920012835792e+00,
                -6.79562094446683584e+00,
                2.87009860433105590e+00,
                0.0,
            ],
        ],
        m: [a41, a42, a43, 1.0],
        e: [
            2.77749947647968121e-01,
            -1.40323989517599901e+00,
            1.77263012766755068e+00,
            5.0e-01,
        ],
        dense: Dense::Hermite,
    }
};

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// Order conditions of the transformed methods up to order 3, for the
    /// autonomous and the non-autonomous case, in the W form. With
    /// β = a + ... it is simpler to check them on the classical form; here we
    /// check the two cheapest: consistency (order 1) and order 2.
    fn check_low_order<const S: usize>(t: &Tableau<S>) {
        // Recover the classical weights b = mΓ and Γ from C: Γ⁻¹ = diag(1/γ) − C.
        let mut ginv = [[0.0; S]; S];
        for i in 0..S {
            for j in 0..S {
                ginv[i][j] = if i == j { 1.0 / t.gamma } else { 0.0 } - t.c[i][j];
            }
        }
        // Γ by forward substitution (lower triangular inverse).
        let mut g = [[0.0; S]; S];
        for j in 0..S {
            for i in 0..S {
                let mut s = if i == j { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= ginv[i][k] * g[k][j];
                }
                g[i][j] = s / ginv[i][i];
            }
        }
        let mut b = [0.0; S];
        for j in 0..S {
            for i in 0..S {
                b[j] += t.m[i] * g[i][j];
            }
        }
        let sum_b: f64 = b.iter().sum();
        assert!((sum_b - 1.0).abs() < 1e-12, "{}: Σb = {sum_b}", t.name);
        // Order 2: Σ bᵢ(αᵢ + γᵢ) = 1/2 with βᵢ = Σⱼ (αᵢⱼ + γᵢⱼ) over j < i, i.e.
        // Σ bᵢ βᵢ' = 1/2 − γ where βᵢ' = Σⱼ<ᵢ(αᵢⱼ + γᵢⱼ) = αᵢ + γᵢ − γ.
        let mut s2 = 0.0;
        for i in 0..S {
            s2 += b[i] * (t.alpha[i] + t.gamma_sum[i] - t.gamma);
        }
        assert!(
            (s2 - (0.5 - t.gamma)).abs() < 1e-10,
            "{}: order 2 sum {s2}",
            t.name
        );
        // The stage arguments agree with the stage times: a·Γ gives the
        // classical αᵢⱼ whose row sums are αᵢ.
        for i in 0..S {
            let mut alpha_i = 0.0;
            for k in 0..S {
                for j in 0..S {
                    alpha_i += t.a[i][k] * g[k][j];
                }
            }
            assert!((alpha_i - t.alpha[i]).abs() < 1e-10, "{}: α{i}", t.name);
        }
    }

    #[test]
    fn tableaux_satisfy_low_order_conditions() {
        check_low_order(&RODAS4);
        check_low_order(&RODAS5P);
        check_low_order(&ROS34PW2);
    }

    #[test]
    fn tableaux_are_stiffly_accurate() {
        // The last stage argument plus the last stage gives the solution.
        fn check<const S: usize>(t: &Tableau<S>) {
            for j in 0..S - 1 {
                assert_eq!(t.m[j], t.a[S - 1][j], "{} m[{j}]", t.name);
            }
            assert_eq!(t.m[S - 1], 1.0);
        }
        check(&RODAS4);
        check(&RODAS5P);
        check(&ROS34PW2);
    }

    #[test]
    fn the_rodas_error_estimates_are_their_last_stage() {
        // The integrator reads such an estimate in place (`attempt`).
        fn last_only<const S: usize>(t: &Tableau<S>) -> bool {
            t.e[S - 1] == 1.0 && t.e[..S - 1].iter().all(|&e| e == 0.0)
        }
        assert!(last_only(&RODAS4));
        assert!(last_only(&RODAS5P));
        assert!(!last_only(&ROS34PW2));
    }
}
