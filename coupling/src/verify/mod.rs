//! Verification problems with closed-form answers. Each returns its metrics so that
//! `cargo test` and `seepdem verify` report the same numbers.
//!
//! * [`thiem`]: steady radial flow to a tunnel in a circular domain (Thiem's solution);
//! * [`thiem_square`]: the study's square domain, against the conformal-radius Thiem solution
//!   near the tunnel and against an exact series solution everywhere;
//! * [`diffusion`]: transient 1D diffusion from a suddenly raised head (erfc solution).
//!
//! [`openfoam`] holds the comparisons with an OpenFOAM backend (`openfoam-thiem`, `openfoam-transient`,
//! `openfoam-damage`), [`special`] the special functions the closed forms need.

pub mod ergun;
pub mod openfoam;
pub mod special;
pub mod three_d;

use crate::darcy::{BoundaryCondition, DarcyOptions, DarcySolver};
use crate::mesh::{annulus, rectangle, square_with_tunnel, RingPlacement, Vec2};
use crate::CouplingError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use special::{erfc, square_conformal_integral};
use std::f64::consts::PI;

/// The tunnel problem of the issue: R0 = 1 m, Re = 10 m, He = 25 m, H0 = 0, K = 1e-6 m/s.
pub const R0: f64 = 1.0;
pub const RE: f64 = 10.0;
pub const HE: f64 = 25.0;
pub const H0: f64 = 0.0;
pub const K_TEST: f64 = 1e-6;

/// Thiem's head at radius r.
pub fn thiem_head(r: f64, r0: f64, re: f64, h0: f64, he: f64) -> f64 {
    h0 + (he - h0) * (r / r0).ln() / (re / r0).ln()
}

/// Result of one Thiem run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThiemResult {
    pub cells: usize,
    pub n_r: usize,
    pub n_theta: usize,
    /// max over all cell centres of |H − Ha| / (He − H0)
    pub max_error: f64,
    /// tunnel inflow computed \[m³/s per m\]
    pub inflow: f64,
    /// 2πK(He − H0)/ln(Re/R0)
    pub inflow_exact: f64,
    /// |inflow − inflow_exact| / inflow_exact
    pub inflow_error: f64,
}

/// Steady radial flow on an `n_r × n_theta` O-grid annulus.
///
/// With [`RingPlacement::FaceCentresOnCircle`] the boundary faces' centres, where the scheme
/// imposes the head, lie on r = R0 and r = Re, and Ha is evaluated at the true cell centroids.
/// With [`RingPlacement::VerticesOnCircle`] the faces are chords whose centres sit at
/// r cos(π/n_θ): the discrete boundary is then the inscribed circle, and the error contains
/// the O((π/n_θ)²) shift ln(cos(π/n_θ))/ln(Re/R0) (see the README for both numbers).
pub fn thiem(n_r: usize, n_theta: usize, placement: RingPlacement) -> Result<ThiemResult, CouplingError> {
    let mesh = annulus(R0, RE, n_r, n_theta, placement)?;
    let mut s = DarcySolver::new(
        mesh,
        &[
            ("tunnel", BoundaryCondition::FixedHead(H0)),
            ("outer", BoundaryCondition::FixedHead(HE)),
        ],
        DarcyOptions::default(),
    )?;
    s.set_uniform_conductivity(K_TEST)?;
    s.solve_steady()?;
    let max_error = s
        .mesh()
        .cell_centres
        .iter()
        .zip(s.head())
        .map(|(c, h)| (h - thiem_head(c.norm(), R0, RE, H0, HE)).abs() / (HE - H0))
        .fold(0.0, f64::max);
    let inflow = s.patch_outflow("tunnel")?;
    let inflow_exact = 2.0 * PI * K_TEST * (HE - H0) / (RE / R0).ln();
    Ok(ThiemResult {
        cells: s.mesh().n_cells(),
        n_r,
        n_theta,
        max_error,
        inflow,
        inflow_exact,
        inflow_error: (inflow - inflow_exact).abs() / inflow_exact,
    })
}

/// Observed orders of accuracy between successive grids (refinement ratio from cell counts).
pub fn observed_orders(cells: &[usize], errors: &[f64]) -> Vec<f64> {
    cells
        .windows(2)
        .zip(errors.windows(2))
        .map(|(c, e)| {
            let ratio = (c[1] as f64 / c[0] as f64).sqrt(); // 2D: h ∝ 1/√cells
            (e[0] / e[1]).ln() / ratio.ln()
        })
        .collect()
}

/// The `thiem` verification: three grids (25², 50², 100² cells), face centres on the circles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThiemStudy {
    pub runs: Vec<ThiemResult>,
    pub orders: Vec<f64>,
    /// the finest grid (≤ 10,000 cells) passes max_error ≤ 1e-4, all orders ≥ 1.9 and the
    /// inflow within 0.1 %
    pub pass: bool,
}

pub fn thiem_study() -> Result<ThiemStudy, CouplingError> {
    let runs: Vec<ThiemResult> = [25, 50, 100]
        .iter()
        .map(|&n| thiem(n, n, RingPlacement::FaceCentresOnCircle))
        .collect::<Result<_, _>>()?;
    let cells: Vec<usize> = runs.iter().map(|r| r.cells).collect();
    let errs: Vec<f64> = runs.iter().map(|r| r.max_error).collect();
    let orders = observed_orders(&cells, &errs);
    let fin = runs.last().unwrap();
    let pass =
        fin.cells <= 10_000 && fin.max_error <= 1e-4 && orders.iter().all(|&p| p >= 1.9) && fin.inflow_error <= 1e-3;
    Ok(ThiemStudy { runs, orders, pass })
}

/// Exact solution of the square problem (head He on the four sides of the square of
/// half-width a, H0 on the circle r = R0) as a Trefftz series with the square's symmetry:
///
/// ```text
///   h = H0 + B ln(r/R0) + Σ_k c_k [ (r/a)^{4k} − (R0/a)^{4k} (R0/r)^{4k} ] cos(4kθ)
/// ```
///
/// Every term is harmonic and vanishes on r = R0; B and c_k are fitted to h = He on the square
/// side by least squares. The series converges geometrically (the nearest singularity of the
/// continued solution is the mirror tunnel at 2a), so 24 terms give about 1e-12.
pub struct SquareSeries {
    pub a: f64,
    pub r0: f64,
    pub h0: f64,
    pub he: f64,
    pub b: f64,
    pub c: Vec<f64>,
    /// max |h − He| on 2000 check points of the side (the series' own error)
    pub boundary_residual: f64,
}

impl SquareSeries {
    pub fn new(a: f64, r0: f64, h0: f64, he: f64, n_terms: usize) -> SquareSeries {
        let m = 400;
        let basis = |p: Vec2| -> Vec<f64> {
            let r = p.norm();
            let t = p.y.atan2(p.x);
            let mut row = vec![(r / r0).ln()];
            for k in 1..=n_terms {
                let e = 4 * k as i32;
                row.push(((r / a).powi(e) - (r0 / a).powi(e) * (r0 / r).powi(e)) * (e as f64 * t).cos());
            }
            row
        };
        // points on the side x = a, 0 ≤ y ≤ a (the rest follows by symmetry), Chebyshev-spaced
        let side = |i: usize, n: usize| {
            let s = 0.5 * (1.0 - (PI * (i as f64 + 0.5) / n as f64).cos());
            Vec2::new(a, a * s)
        };
        let ncol = n_terms + 1;
        let mut mat = DMatrix::<f64>::zeros(m, ncol);
        let mut rhs = DVector::<f64>::zeros(m);
        for i in 0..m {
            let row = basis(side(i, m));
            for (j, v) in row.iter().enumerate() {
                mat[(i, j)] = *v;
            }
            rhs[i] = he - h0;
        }
        // column scaling for conditioning
        let scale: Vec<f64> = (0..ncol).map(|j| mat.column(j).amax().max(1e-300)).collect();
        for (j, s) in scale.iter().enumerate() {
            mat.column_mut(j).scale_mut(1.0 / s);
        }
        let svd = mat.svd(true, true);
        let x = svd.solve(&rhs, 1e-15).expect("SVD solve");
        let coef: Vec<f64> = (0..ncol).map(|j| x[j] / scale[j]).collect();
        let mut sq = SquareSeries {
            a,
            r0,
            h0,
            he,
            b: coef[0],
            c: coef[1..].to_vec(),
            boundary_residual: 0.0,
        };
        sq.boundary_residual = (0..2000)
            .map(|i| (sq.head(Vec2::new(a, a * i as f64 / 1999.0)) - he).abs())
            .fold(0.0, f64::max);
        sq
    }

    pub fn head(&self, p: Vec2) -> f64 {
        let r = p.norm();
        let t = p.y.atan2(p.x);
        let mut h = self.h0 + self.b * (r / self.r0).ln();
        for (k, c) in self.c.iter().enumerate() {
            let e = 4 * (k + 1) as i32;
            h += c * ((r / self.a).powi(e) - (self.r0 / self.a).powi(e) * (self.r0 / r).powi(e)) * (e as f64 * t).cos();
        }
        h
    }

    /// Exact tunnel inflow per unit K: the flux of ∇h through r = R0 is 2πB (the cos terms
    /// integrate to zero).
    pub fn inflow(&self, k: f64) -> f64 {
        2.0 * PI * k * self.b
    }

    /// The radius Re for which Thiem's formula gives the exact inflow: R0 exp((He − H0)/B).
    pub fn equivalent_radius(&self) -> f64 {
        self.r0 * ((self.he - self.h0) / self.b).exp()
    }
}

/// Result of the `thiem-square` verification on one grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThiemSquareResult {
    pub cells: usize,
    pub n_r: usize,
    pub n_theta: usize,
    /// max |H − Ha| / (He − H0) over cells with r ≤ 2 R0, Ha = Thiem with Re = 1.0787 a
    pub near_error_conformal: f64,
    /// the same for the exact series solution (how good the conformal model itself is there)
    pub near_model_error: f64,
    /// max |H − H_exact| / (He − H0) over all cells, H_exact the series solution
    pub max_error_exact: f64,
    /// |inflow − exact inflow| / exact inflow
    pub inflow_error: f64,
    /// Re from the exact inflow, divided by a
    pub equivalent_radius_over_a: f64,
    /// largest non-orthogonality of the mesh \[degrees\]
    pub max_non_orthogonality: f64,
}

/// The square problem's conditions: H0 on the tunnel, He on the four sides.
pub fn square_heads() -> [(&'static str, BoundaryCondition); 5] {
    [
        ("tunnel", BoundaryCondition::FixedHead(H0)),
        ("left", BoundaryCondition::FixedHead(HE)),
        ("right", BoundaryCondition::FixedHead(HE)),
        ("top", BoundaryCondition::FixedHead(HE)),
        ("bottom", BoundaryCondition::FixedHead(HE)),
    ]
}

/// The square problem of the study (a = 10 m, R0 = 1 m, He = 25 m on all four sides, H0 = 0).
pub fn thiem_square(n_r: usize, n_theta: usize, opts: DarcyOptions) -> Result<ThiemSquareResult, CouplingError> {
    let a = 10.0;
    let mesh = square_with_tunnel(a, R0, n_r, n_theta, RingPlacement::FaceCentresOnCircle)?;
    let max_no = mesh.non_orthogonality_deg().into_iter().fold(0.0, f64::max);
    let mut s = DarcySolver::new(mesh, &square_heads(), opts)?;
    s.set_uniform_conductivity(K_TEST)?;
    s.solve_steady()?;
    let re = a / square_conformal_integral();
    let exact = SquareSeries::new(a, R0, H0, HE, 24);
    let mut near = 0.0f64;
    let mut model = 0.0f64;
    let mut all = 0.0f64;
    for (c, h) in s.mesh().cell_centres.iter().zip(s.head()) {
        let r = c.norm();
        let he = exact.head(*c);
        all = all.max((h - he).abs() / (HE - H0));
        if r <= 2.0 * R0 {
            let ha = thiem_head(r, R0, re, H0, HE);
            near = near.max((h - ha).abs() / (HE - H0));
            model = model.max((he - ha).abs() / (HE - H0));
        }
    }
    let q = s.patch_outflow("tunnel")?;
    let qe = exact.inflow(K_TEST);
    Ok(ThiemSquareResult {
        cells: s.mesh().n_cells(),
        n_r,
        n_theta,
        near_error_conformal: near,
        near_model_error: model,
        max_error_exact: all,
        inflow_error: (q - qe).abs() / qe,
        equivalent_radius_over_a: exact.equivalent_radius() / a,
        max_non_orthogonality: max_no,
    })
}

/// Result of one transient run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DiffusionResult {
    pub cells: usize,
    pub steps: usize,
    pub dt: f64,
    /// max over cells of |h − h_exact| / Δh at the final time
    pub max_error: f64,
}

/// 1D diffusion from a suddenly raised head: a strip 0 ≤ x ≤ 1 m (`n_x` cells, one cell
/// high), h = 0 at t = 0, h = 1 m on the left from t = 0 on, no flux elsewhere. D = K/S_s =
/// 1e-2 m²/s (K = 1e-3 m/s, S_s = 0.1 1/m); at t = 2 s the exact semi-infinite answer
/// h = erfc(x / (2√(Dt))) is below 1e-6 at the far end, so the finite strip does not matter.
pub fn diffusion(n_x: usize, steps: usize) -> Result<DiffusionResult, CouplingError> {
    let (k, ss, t_end) = (1e-3, 0.1, 2.0);
    let dcoef = k / ss;
    let mesh = rectangle(1.0, 1.0 / n_x as f64, n_x, 1)?;
    let n = mesh.n_cells();
    let mut s = DarcySolver::new(
        mesh,
        &[
            ("left", BoundaryCondition::FixedHead(1.0)),
            ("right", BoundaryCondition::NoFlux),
            ("bottom", BoundaryCondition::NoFlux),
            ("top", BoundaryCondition::NoFlux),
        ],
        DarcyOptions::default(),
    )?;
    s.set_uniform_conductivity(k)?;
    s.set_storage(&vec![ss; n])?;
    s.set_head(&vec![0.0; n])?;
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        s.step(dt)?;
    }
    let scale = 2.0 * (dcoef * t_end).sqrt();
    let max_error = s
        .mesh()
        .cell_centres
        .iter()
        .zip(s.head())
        .map(|(c, h)| (h - erfc(c.x / scale)).abs())
        .fold(0.0, f64::max);
    Ok(DiffusionResult {
        cells: n,
        steps,
        dt,
        max_error,
    })
}

/// The `diffusion` verification: 500 cells, 100 → 1600 steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiffusionStudy {
    pub runs: Vec<DiffusionResult>,
    /// observed orders in Δt between successive runs (implicit Euler: 1)
    pub orders: Vec<f64>,
    /// the finest run is within 1e-3 and the orders are ≥ 0.9
    pub pass: bool,
}

pub fn diffusion_study() -> Result<DiffusionStudy, CouplingError> {
    let runs: Vec<DiffusionResult> = [100, 200, 400, 800, 1600]
        .iter()
        .map(|&n| diffusion(500, n))
        .collect::<Result<_, _>>()?;
    let orders: Vec<f64> = runs
        .windows(2)
        .map(|w| (w[0].max_error / w[1].max_error).ln() / (w[0].dt / w[1].dt).ln())
        .collect();
    let pass = runs.last().unwrap().max_error <= 1e-3 && orders.iter().all(|&p| p >= 0.9);
    Ok(DiffusionStudy { runs, orders, pass })
}

/// The `thiem-square` verification with the default (accurate) options on three grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThiemSquareStudy {
    pub runs: Vec<ThiemSquareResult>,
    /// observed orders of `max_error_exact`
    pub orders: Vec<f64>,
    /// finest grid: near-tunnel error vs conformal Thiem ≤ 1e-4, error vs the exact series
    /// ≤ 3e-4 everywhere, inflow within 0.1 %, orders ≥ 1.6
    pub pass: bool,
}

pub fn thiem_square_study() -> Result<ThiemSquareStudy, CouplingError> {
    let runs: Vec<ThiemSquareResult> = [(24, 48), (48, 96), (96, 192)]
        .iter()
        .map(|&(nr, nt)| thiem_square(nr, nt, DarcyOptions::default()))
        .collect::<Result<_, _>>()?;
    let cells: Vec<usize> = runs.iter().map(|r| r.cells).collect();
    let errs: Vec<f64> = runs.iter().map(|r| r.max_error_exact).collect();
    let orders = observed_orders(&cells, &errs);
    let f = runs.last().unwrap();
    let pass = f.near_error_conformal <= 1e-4
        && f.max_error_exact <= 3e-4
        && f.inflow_error <= 1e-3
        && orders.iter().all(|&p| p >= 1.6);
    Ok(ThiemSquareStudy { runs, orders, pass })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thiem_verification() {
        let s = thiem_study().unwrap();
        for r in &s.runs {
            println!("thiem {r:?}");
        }
        println!("orders {:?}", s.orders);
        let f = s.runs.last().unwrap();
        assert_eq!(f.cells, 10_000);
        // issue 4: max |H − Ha|/(He − H0) ≤ 1e-4 on ≤ 10,000 cells (measured 2.88e-5)
        assert!(f.max_error <= 1e-4, "{}", f.max_error);
        // observed order ≥ 1.9 (measured 2.00, 2.00)
        assert!(s.orders.iter().all(|&p| p >= 1.9), "{:?}", s.orders);
        // inflow within 0.1 % of 2πK(He − H0)/ln(Re/R0) (measured 0.020 %)
        assert!(f.inflow_error <= 1e-3, "{}", f.inflow_error);
        assert!(s.pass);
    }

    #[test]
    fn thiem_vertices_on_circle_sees_the_inscribed_circle() {
        // with the vertices on the circles the discrete boundary is the chord midpoints' circle
        // r cos(π/n_θ): the error then holds the shift |ln cos(π/n_θ)| / ln(Re/R0) = 2.14e-4
        // for n_θ = 100 on top of the radial error (total measured 2.43e-4)
        let r = thiem(100, 100, RingPlacement::VerticesOnCircle).unwrap();
        let shift = (PI / 100.0).cos().ln().abs() / (RE / R0).ln();
        assert!((r.max_error - shift).abs() < 3.5e-5, "{} vs {}", r.max_error, shift);
        // the flow is the same as with face centres on the circle to 1e-12: only the labels of
        // the radii differ (the two meshes are similar), and the inflow error is 0.020 % again
        let f = thiem(100, 100, RingPlacement::FaceCentresOnCircle).unwrap();
        assert!((r.inflow - f.inflow).abs() / f.inflow < 1e-12);
    }

    #[test]
    fn thiem_square_verification() {
        let s = thiem_square_study().unwrap();
        for r in &s.runs {
            println!("thiem-square {r:?}");
        }
        println!("orders {:?}", s.orders);
        let f = s.runs.last().unwrap();
        // conformal radius of the exact solution: 1.0787 a (tolerance 1e-4)
        assert!((f.equivalent_radius_over_a - 1.0787).abs() < 1e-4);
        // the conformal Thiem model itself is within 5e-5 of the exact series for r ≤ 2 R0
        assert!(f.near_model_error < 5e-5, "{}", f.near_model_error);
        // 18,432 cells: near-tunnel error vs conformal Thiem ≤ 1e-4 (measured 6.7e-5),
        // vs the exact series everywhere ≤ 3e-4 (measured 1.9e-4), inflow ≤ 0.1 % (0.019 %)
        assert!(f.near_error_conformal <= 1e-4, "{}", f.near_error_conformal);
        assert!(f.max_error_exact <= 3e-4, "{}", f.max_error_exact);
        assert!(f.inflow_error <= 1e-3, "{}", f.inflow_error);
        // order ≥ 1.6 on a 43°-non-orthogonal mesh (measured 1.70, 1.87)
        assert!(s.orders.iter().all(|&p| p >= 1.6), "{:?}", s.orders);
        assert!(s.pass);
    }

    #[test]
    fn thiem_square_openfoam_scheme() {
        // laplacianFoam's scheme on the same mesh: Gauss gradients, 3 correctors, no boundary
        // correction. It converges, but slowly, as OpenFOAM's own runs do (1.38e-3 at 9,840
        // cells, 6.98e-4 at 38,880 for r ≤ 2 m, openfoam-v1912.md §4).
        let a = thiem_square(48, 96, DarcyOptions::openfoam()).unwrap();
        let b = thiem_square(96, 192, DarcyOptions::openfoam()).unwrap();
        println!("openfoam scheme {a:?}\n{b:?}");
        // measured 2.14e-3 and 1.39e-3 (near), 4.32e-3 and 3.54e-3 (everywhere): order ~0.6. The three correctors
        // start, as laplacianFoam's, from the gradient of the initial head with its boundary values (before that
        // fix, from a zero gradient: 2.27e-3, 1.49e-3, 4.68e-3, 3.27e-3)
        assert!(a.near_error_conformal < 2.5e-3 && b.near_error_conformal < 1.6e-3);
        assert!(b.near_error_conformal < 0.75 * a.near_error_conformal);
        assert!(b.max_error_exact < 4e-3);
    }

    #[test]
    fn square_series_is_exact() {
        let sq = SquareSeries::new(10.0, 1.0, 0.0, 25.0, 24);
        // boundary residual of the 24-term series: below 1e-10 m on a 25 m head
        assert!(sq.boundary_residual < 1e-10, "{}", sq.boundary_residual);
        // h = H0 on the tunnel circle, exactly by construction
        for i in 0..16 {
            let t = i as f64 * 0.4;
            assert!(sq.head(Vec2::new(t.cos(), t.sin())).abs() < 1e-12);
        }
    }

    #[test]
    fn diffusion_verification() {
        let s = diffusion_study().unwrap();
        for r in &s.runs {
            println!("diffusion {r:?}");
        }
        println!("orders {:?}", s.orders);
        // error ≤ 1e-3 at 1600 steps (measured 9.2e-5), and already at 200 (6.9e-4)
        assert!(s.runs.last().unwrap().max_error <= 1e-3);
        assert!(s.runs[1].max_error <= 1e-3);
        // implicit Euler is first order: orders ≥ 0.9 (measured 0.99, 0.99, 0.97, 0.95;
        // the last one bends towards the spatial floor of the 500-cell strip)
        assert!(s.orders.iter().all(|&p| p >= 0.9), "{:?}", s.orders);
        assert!(s.pass);
    }
}
