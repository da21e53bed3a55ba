//! ARK4(3)6L[2]SA: C. A. Kennedy and M. H. Carpenter, "Additive Runge–Kutta schemes for
//! convection–diffusion–reaction equations", Appl. Numer. Math. 44 (2003) 139–181, Table
//! "ARK4(3)6L[2]SA". Explicit (ERK) and implicit (ESDIRK, γ = 1/4, stiffly accurate) tables share
//! b (order 4) and the embedded b̂ (order 3).

/// Number of stages.
pub const S: usize = 6;
/// Diagonal of the ESDIRK table.
pub const GAMMA: f64 = 0.25;

const fn r(a: f64, b: f64) -> f64 {
    a / b
}

/// Explicit table a^E (strictly lower triangular).
pub const AE: [[f64; S]; S] = [
    [0.0; S],
    [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [r(13861.0, 62500.0), r(6889.0, 62500.0), 0.0, 0.0, 0.0, 0.0],
    [
        r(-116923316275.0, 2393684061468.0),
        r(-2731218467317.0, 15368042101831.0),
        r(9408046702089.0, 11113171139209.0),
        0.0,
        0.0,
        0.0,
    ],
    [
        r(-451086348788.0, 2902428689909.0),
        r(-2682348792572.0, 7519795681897.0),
        r(12662868775082.0, 11960479115383.0),
        r(3355817975965.0, 11060851509271.0),
        0.0,
        0.0,
    ],
    [
        r(647845179188.0, 3216320057751.0),
        r(73281519250.0, 8382639484533.0),
        r(552539513391.0, 3454668386233.0),
        r(3354512671639.0, 8306763924573.0),
        r(4040.0, 17871.0),
        0.0,
    ],
];

/// Implicit table a^I (lower triangular, diagonal γ except the explicit first stage).
pub const AI: [[f64; S]; S] = [
    [0.0; S],
    [0.25, 0.25, 0.0, 0.0, 0.0, 0.0],
    [r(8611.0, 62500.0), r(-1743.0, 31250.0), 0.25, 0.0, 0.0, 0.0],
    [
        r(5012029.0, 34652500.0),
        r(-654441.0, 2922500.0),
        r(174375.0, 388108.0),
        0.25,
        0.0,
        0.0,
    ],
    [
        r(15267082809.0, 155376265600.0),
        r(-71443401.0, 120774400.0),
        r(730878875.0, 902184768.0),
        r(2285395.0, 8070912.0),
        0.25,
        0.0,
    ],
    B,
];

/// Weights of the 4th-order solution (both tables).
pub const B: [f64; S] = [
    r(82889.0, 524892.0),
    0.0,
    r(15625.0, 83664.0),
    r(69875.0, 102672.0),
    r(-2260.0, 8211.0),
    0.25,
];

/// Weights of the embedded 3rd-order solution.
pub const BHAT: [f64; S] = [
    r(4586570599.0, 29645900160.0),
    0.0,
    r(178811875.0, 945068544.0),
    r(814220225.0, 1159782912.0),
    r(-3700637.0, 11593932.0),
    r(61727.0, 225920.0),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_consistent() {
        let c: Vec<f64> = AE.iter().map(|row| row.iter().sum()).collect();
        for i in 0..S {
            let ci: f64 = AI[i].iter().sum();
            assert!(
                (ci - c[i]).abs() < 1e-12,
                "row {i}: c^E = {} c^I = {ci}",
                c[i]
            );
        }
        let sb: f64 = B.iter().sum();
        let sbh: f64 = BHAT.iter().sum();
        assert!((sb - 1.0).abs() < 1e-14 && (sbh - 1.0).abs() < 1e-12);
        // order conditions up to 4 for the weights against c (bushy trees)
        for (p, exact) in [(1, 0.5), (2, 1.0 / 3.0), (3, 0.25)] {
            let s: f64 = (0..S).map(|i| B[i] * c[i].powi(p)).sum();
            assert!((s - exact).abs() < 1e-12, "sum b c^{p} = {s}");
        }
        for (p, exact) in [(1, 0.5), (2, 1.0 / 3.0)] {
            let s: f64 = (0..S).map(|i| BHAT[i] * c[i].powi(p)).sum();
            assert!((s - exact).abs() < 1e-10, "sum bhat c^{p} = {s}");
        }
    }
}
