//! Special functions needed by the closed-form solutions.

/// Complementary error function, `erfc(x) = 1 − erf(x)`.
///
/// Chebyshev fit of Press et al. (Numerical Recipes, `erfcc`): relative error below 1.2e-7
/// everywhere, which is four orders below the verification tolerances it serves.
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let ans = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 {
        ans
    } else {
        2.0 - ans
    }
}

/// `∫₀¹ (1 + t⁴)^(−1/2) dt` by composite Gauss–Legendre (the conformal radius of a square of
/// half-width a about its centre is `a` divided by this, 1.0787·a).
pub fn square_conformal_integral() -> f64 {
    // 5-point Gauss–Legendre on 64 panels: the integrand is smooth, so this is exact to round-off
    let xg = [
        0.0,
        0.538_469_310_105_683,
        -0.538_469_310_105_683,
        0.906_179_845_938_664,
        -0.906_179_845_938_664,
    ];
    let wg = [
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
        0.236_926_885_056_189,
    ];
    let n = 64;
    let h = 1.0 / n as f64;
    let mut s = 0.0;
    for p in 0..n {
        let m = (p as f64 + 0.5) * h;
        for (x, w) in xg.iter().zip(&wg) {
            let t = m + 0.5 * h * x;
            s += 0.5 * h * w / (1.0 + t.powi(4)).sqrt();
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erfc_values() {
        // reference values (Abramowitz & Stegun table 7.1 / high-precision tables)
        let cases = [
            (0.0, 1.0),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_1),
            (2.0, 0.004_677_734_981_047_266),
            (3.0, 2.209_049_699_858_544e-5),
            (-1.0, 1.842_700_792_949_715),
        ];
        for (x, want) in cases {
            let got = erfc(x);
            assert!(((got - want) / want).abs() < 1.2e-7, "erfc({x}) = {got}, want {want}");
        }
    }

    #[test]
    fn conformal_radius_of_square() {
        let re = 1.0 / square_conformal_integral();
        // 1.0787 as quoted (openfoam-v1912.md §4); tolerance: the 5th digit
        assert!((re - 1.0787).abs() < 5e-5, "{re}");
    }
}
