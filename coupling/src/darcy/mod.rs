//! The embedded seepage solver: cell-centred finite volumes for
//!
//! ```text
//!   S_s ∂h/∂t = ∇·(K ∇h) + q        (transient, implicit Euler)
//!           0 = ∇·(K ∇h)            (steady)
//! ```
//!
//! with `h` the hydraulic head \[m\], `K` the hydraulic conductivity per cell \[m/s\], `S_s` the
//! specific storage per cell \[1/m\] and `q` a volumetric source per cell \[1/s\].
//!
//! # Discretisation (OpenFOAM's `laplacian(K, h)` with `Gauss linear corrected`)
//!
//! The flux of `K∇h` through face `f` (area `A`, unit normal `n` from owner P to neighbour N,
//! centre-to-centre vector `d`) is split as OpenFOAM's over-relaxed `corrected` scheme does:
//!
//! ```text
//!   K_f A ∂h/∂n ≈ K_f A [ δ (h_N − h_P)  +  k · (∇h)_f ],   δ = 1/max(n·d, 0.05|d|),  k = n − δ d
//! ```
//!
//! The two-point part is implicit (it gives a symmetric positive-definite matrix), the
//! non-orthogonal part `k·(∇h)_f` is explicit and deferred: it is evaluated from the latest
//! solution and the system is re-solved `n_non_orth_correctors` times (OpenFOAM's
//! `nNonOrthogonalCorrectors`). On an orthogonal mesh `k = 0` and no corrector runs.
//! `(∇h)_f` is the linear interpolation of the cell gradients (Gauss linear, or least squares).
//!
//! The face conductivity is harmonic by default, `d/K_f = d_P/K_P + d_N/K_N` with `d_P`, `d_N`
//! the normal distances from the cell centres to the face: OpenFOAM's `harmonic` (a reverse-linear
//! interpolation of 1/K), the choice that keeps the flux continuous across a jump in K.
//!
//! # Boundary conditions, per patch name
//!
//! * `FixedHead(h_b)`: `K_P A δ_b (h_b − h_P)` with `δ_b = 1/(n·d_b)`, `d_b` from the cell centre
//!   to the face centre (OpenFOAM's `fixedValue`). OpenFOAM applies no non-orthogonal correction
//!   on such faces; [`DarcyOptions::correct_boundary`] adds `k_b·∇h_P` (off by default, so the
//!   results match laplacianFoam on the same mesh).
//! * `FixedFlux(q_in)`: a prescribed Darcy flux into the domain \[m/s\] (OpenFOAM's
//!   `fixedGradient` with gradient `q_in/K`).
//! * `NoFlux`: `FixedFlux(0)` (`zeroGradient`).
//!
//! # Linear algebra
//!
//! The matrix pattern is fixed by the mesh. Cells are renumbered once by approximate minimum
//! degree (AMD, Amestoy–Davis–Duff) to keep the fill of the Cholesky factor small (on the
//! 20,480-cell square tunnel: 0.56 M non-zeros against 2.6 M with a banded reverse
//! Cuthill–McKee order); the symbolic factorisation ([`cholesky`]) is computed on the
//! first solve and kept;
//! when K, S_s, Δt or a boundary type change only the numeric factorisation is redone, and
//! when only the right-hand side changes (boundary values, sources, the previous time level,
//! the deferred correction) only the two triangular solves run.
//! [`DarcySolver::factorisation_counts`] reports how often each happened.
//!
//! # Converging the deferred correction
//!
//! With the accurate options the correctors run until the head stops changing. The plain
//! sweep `h ← A⁻¹(b + C h)` (what OpenFOAM's correctors do) contracts slowly on strongly skewed
//! cells (about 0.6 per sweep on the study's square mesh); Anderson acceleration (Walker & Ni
//! 2011: each new iterate mixes the last `m` sweeps by a small least-squares fit of their
//! residuals, which for this affine map is equivalent to GMRES) reaches the same fixed point in
//! far fewer sweeps. [`DarcyOptions::anderson_depth`] = 0 gives the plain sweeps. A transient
//! step's sweeps also stop when they change the head by less than [`DarcyOptions::step_tolerance`]
//! of the step's first change (its predictor–corrector difference, the scale of its time error).

mod anderson;
pub mod cholesky;
mod geometry;
mod ordering;
pub mod pcg;
pub mod supernodal;
#[cfg(test)]
mod tests;

use crate::mesh::{FvMesh, FvVector, Mesh};
use crate::CouplingError;
use anderson::Anderson;
use cholesky::SparseCholesky;
use geometry::Geometry;
use pcg::Pcg;
use serde::{Deserialize, Serialize};
use supernodal::Supernodal;

pub use ordering::{cell_order, fill_reducing_order};

/// Boundary condition of one patch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BoundaryCondition {
    /// Prescribed head \[m\].
    FixedHead(f64),
    /// Prescribed Darcy flux into the domain \[m/s\] (volume per face area per time).
    FixedFlux(f64),
    /// Impermeable wall.
    NoFlux,
}

impl BoundaryCondition {
    fn same_kind(&self, other: &BoundaryCondition) -> bool {
        matches!(
            (self, other),
            (BoundaryCondition::FixedHead(_), BoundaryCondition::FixedHead(_))
                | (BoundaryCondition::FixedFlux(_), BoundaryCondition::FixedFlux(_))
                | (BoundaryCondition::NoFlux, BoundaryCondition::NoFlux)
                | (BoundaryCondition::FixedFlux(_), BoundaryCondition::NoFlux)
                | (BoundaryCondition::NoFlux, BoundaryCondition::FixedFlux(_))
        )
    }
}

/// How K is interpolated to a face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FaceConductivity {
    /// `d/K_f = d_P/K_P + d_N/K_N` (OpenFOAM `harmonic`); flux-continuous.
    Harmonic,
    /// `K_f = w K_P + (1 − w) K_N` (OpenFOAM `linear`).
    Linear,
}

/// Cell-gradient scheme (used by the non-orthogonal correction and the outputs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GradientScheme {
    /// Green–Gauss with linearly interpolated face values (OpenFOAM `Gauss linear`).
    Gauss,
    /// Weighted least squares over the face neighbours (weights 1/|d|², OpenFOAM `leastSquares`).
    LeastSquares,
}

/// Which linear solver solves the system: a sparse Cholesky factor where it fits, else a Krylov solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolver {
    /// The simplicial factor on plane meshes; in 3D the supernodal one where its factor's values fit in
    /// [`DIRECT_LIMIT_BYTES`] (measured by its symbolic factorisation, before any value is computed), else PCG.
    #[default]
    Auto,
    /// [`cholesky::SparseCholesky`]: left-looking, column by column (fast on the plane meshes' factors).
    Simplicial,
    /// [`supernodal::Supernodal`]: faer's supernodal factor, dense blocks (fast on 3D meshes' factors).
    Supernodal,
    /// [`pcg::Pcg`]: faer's conjugate gradient with OpenFOAM's DIC preconditioner (laplacianFoam's `PCG`/`DIC`),
    /// to a relative residual of [`pcg::REL_TOLERANCE`]; one value per cell beyond the matrix.
    Pcg,
}

/// The most memory the direct factor's values may take before `Auto` turns to PCG: 2 GiB, about the factor of
/// 270,000 hexahedra (BENCHMARKS.md "the Cholesky factor's fill": 1.9 GB at 262,144, 18 s per numeric
/// factorisation — beyond it a factorisation costs more than the coupled intervals it would serve).
pub const DIRECT_LIMIT_BYTES: usize = 2 << 30;

/// The factor the solver holds (PCG's "factor" is the matrix and its DIC diagonal).
enum Factor {
    Simplicial(SparseCholesky),
    Supernodal(Supernodal),
    Pcg(Pcg),
}

impl Factor {
    /// The solver of `kind` for the pattern; `Auto` in 3D measures the supernodal factor's values against
    /// `direct_limit` bytes.
    fn symbolic(
        kind: LinearSolver,
        dim: usize,
        n: usize,
        offsets: &[usize],
        rows: &[usize],
        direct_limit: usize,
    ) -> Result<Factor, CouplingError> {
        Ok(match (kind, dim) {
            (LinearSolver::Simplicial, _) | (LinearSolver::Auto, 2) => {
                Factor::Simplicial(SparseCholesky::symbolic(n, offsets, rows)?)
            }
            (LinearSolver::Pcg, _) => Factor::Pcg(Pcg::symbolic(n, offsets, rows)?),
            (LinearSolver::Supernodal, _) => Factor::Supernodal(Supernodal::symbolic(n, offsets, rows)?),
            (LinearSolver::Auto, _) => {
                let direct = Supernodal::symbolic(n, offsets, rows)?;
                if direct.nnz().saturating_mul(std::mem::size_of::<f64>()) <= direct_limit {
                    Factor::Supernodal(direct)
                } else {
                    Factor::Pcg(Pcg::symbolic(n, offsets, rows)?)
                }
            }
        })
    }
    fn refactor(&mut self, values: &[f64]) -> Result<(), CouplingError> {
        match self {
            Factor::Simplicial(f) => f.refactor(values),
            Factor::Supernodal(f) => f.refactor(values),
            Factor::Pcg(f) => f.refactor(values),
        }
    }
    fn solve_in_place(&mut self, x: &mut [f64]) -> Result<(), CouplingError> {
        match self {
            Factor::Simplicial(f) => f.solve_in_place(x),
            Factor::Supernodal(f) => f.solve_in_place(x),
            Factor::Pcg(f) => return f.solve_in_place(x),
        }
        Ok(())
    }
    fn nnz(&self) -> usize {
        match self {
            Factor::Simplicial(f) => f.nnz(),
            Factor::Supernodal(f) => f.nnz(),
            Factor::Pcg(f) => f.nnz(),
        }
    }
    /// Which solver this is (the `Auto` choice resolved).
    fn kind(&self) -> LinearSolver {
        match self {
            Factor::Simplicial(_) => LinearSolver::Simplicial,
            Factor::Supernodal(_) => LinearSolver::Supernodal,
            Factor::Pcg(_) => LinearSolver::Pcg,
        }
    }
}

/// Solver options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DarcyOptions {
    pub face_conductivity: FaceConductivity,
    pub gradient: GradientScheme,
    /// Deferred non-orthogonal correction sweeps after the first solve (OpenFOAM's
    /// `nNonOrthogonalCorrectors`); skipped on orthogonal meshes.
    pub n_non_orth_correctors: usize,
    /// Stop the correctors early when the largest head change of a sweep falls below this
    /// fraction of the head range of the solution (max − min over the cells; 1 m when the
    /// head is uniform). 0 runs all `n_non_orth_correctors`.
    pub non_orth_tolerance: f64,
    /// Apply the non-orthogonal correction on fixed-head boundary faces too.
    pub correct_boundary: bool,
    /// Anderson acceleration of the corrector sweeps: the number of earlier sweeps mixed
    /// into each iterate (0: plain sweeps, as OpenFOAM's correctors).
    #[serde(default)]
    pub anderson_depth: usize,
    /// Transient steps: the correctors also stop when a sweep changes the head by less than this
    /// fraction of the step's first change (the predictor–corrector difference, about twice
    /// the step's local time error): the iteration error is then a small part of the time
    /// error the step makes anyway. 0: only `non_orth_tolerance`.
    #[serde(default)]
    pub step_tolerance: f64,
    /// Keep the Cholesky factor through changes of K while every cell's K stays within this
    /// factor of the K it was factored with (|ln K/K_f| ≤ ln(1 + tolerance)); the solves then
    /// correct the defect of the current matrix with the kept factor (`h += F⁻¹(b − A h)`,
    /// converging to the same solution). 0 refactors on every change of K.
    #[serde(default)]
    pub refactor_tolerance: f64,
    /// The sparse Cholesky factor (`auto`: simplicial in 2D, supernodal in 3D).
    #[serde(default)]
    pub linear_solver: LinearSolver,
}

impl Default for DarcyOptions {
    /// The accurate set: harmonic K, least-squares gradients, the correction on boundary faces
    /// too, and Anderson-accelerated correctors until a sweep changes the head by less than 1e-6
    /// of its range (at most 30; the iteration error is then ~100× below the discretisation
    /// error of the verification meshes). On the study's square mesh (43° non-orthogonality) this converges at
    /// second order, where the OpenFOAM set ([`DarcyOptions::openfoam`]) stalls near first
    /// order (README).
    fn default() -> Self {
        DarcyOptions {
            face_conductivity: FaceConductivity::Harmonic,
            gradient: GradientScheme::LeastSquares,
            n_non_orth_correctors: 30,
            non_orth_tolerance: 1e-6,
            correct_boundary: true,
            anderson_depth: 5,
            step_tolerance: 0.01,
            refactor_tolerance: 0.1,
            linear_solver: LinearSolver::Auto,
        }
    }
}

impl DarcyOptions {
    /// laplacianFoam's set: `laplacianSchemes Gauss linear corrected` (linear K),
    /// `gradSchemes Gauss linear`, `nNonOrthogonalCorrectors 3`, no correction on fixed-value
    /// patches. Use `face_conductivity: Harmonic` for `Gauss harmonic corrected`.
    pub fn openfoam() -> Self {
        DarcyOptions {
            face_conductivity: FaceConductivity::Linear,
            gradient: GradientScheme::Gauss,
            n_non_orth_correctors: 3,
            non_orth_tolerance: 0.0,
            correct_boundary: false,
            anderson_depth: 0,
            step_tolerance: 0.0,
            refactor_tolerance: 0.0,
            linear_solver: LinearSolver::Auto,
        }
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// Linear solves done (1 + non-orthogonal correctors run).
    pub linear_solves: usize,
    /// Largest head change in the last corrector sweep \[m\] (0 when none ran).
    pub last_correction: f64,
}

/// The embedded Darcy solver on one mesh.
pub struct DarcySolver<M: FvMesh = Mesh> {
    mesh: M,
    opts: DarcyOptions,
    geo: Geometry<M::V>,
    bcs: Vec<BoundaryCondition>,
    k: Vec<f64>,
    ss: Vec<f64>,
    source: Vec<f64>,
    head: Vec<f64>,
    grad: Vec<M::V>,
    /// K or a boundary condition changed since `grad` was computed: the next solve recomputes it first, so that
    /// its first deferred correction comes from the current head with the current K and boundary values, as
    /// laplacianFoam evaluates it (`gradient()` stays the last solution's until then).
    grad_stale: bool,
    // linear algebra
    perm: Vec<usize>,
    iperm: Vec<usize>,
    pattern_offsets: Vec<usize>,
    pattern_rows: Vec<usize>,
    diag_pos: Vec<usize>,
    /// per internal face: positions of (N,P) and (P,N) in the value array
    off_pos: Vec<[usize; 2]>,
    values: Vec<f64>,
    factor: Option<Factor>,
    /// the assembled matrix (`values`) is valid for this Δt (None inside: steady)
    matrix_for: Option<Option<f64>>,
    /// the factor was built for this Δt with S_s and the boundary kinds as they are, from K = `factor_k`
    factor_for: Option<Option<f64>>,
    factor_k: Vec<f64>,
    /// the factor is of `values` itself (not of an earlier K kept within `refactor_tolerance`)
    factor_exact: bool,
    /// the head in the factor's order, for the defect correction with a kept factor
    work_h: Vec<f64>,
    n_symbolic: usize,
    n_numeric: usize,
    n_solves: usize,
    work: Vec<f64>,
    rhs: Vec<f64>,
    rhs_base: Vec<f64>,
    /// the head at the start of the current transient step (the old time level)
    h_old: Vec<f64>,
    /// the gradient whose non-orthogonal correction entered the last solve (for the fluxes)
    grad_flux: Vec<M::V>,
    /// face conductivity × face area per face \[m³/s per m of head gradient\]
    kf_area: Vec<f64>,
    /// the deferred correction's coefficients per face (see `refresh_face_conductance`)
    corr_p: Vec<M::V>,
    corr_n: Vec<M::V>,
    /// the previous step's old level and Δt, to extrapolate the first correction of a step
    /// (forgotten, with the Anderson history, when the matrix changes)
    /// (`h_prev` is reused from step to step; `dt_prev` is None when there is no previous step)
    h_prev: Vec<f64>,
    dt_prev: Option<f64>,
    /// corrector acceleration; its history depends only on the matrix and the correction
    /// operator, so it is kept from solve to solve until K, Δt or a boundary kind change
    anderson: Anderson,
}

impl<M: FvMesh> DarcySolver<M> {
    /// A solver on `mesh` with one boundary condition per patch name (every patch needs one).
    /// K starts at 1 m/s, S_s at 1 1/m, sources and head at 0.
    pub fn new<S: AsRef<str>>(
        mesh: M,
        bcs: &[(S, BoundaryCondition)],
        opts: DarcyOptions,
    ) -> Result<DarcySolver<M>, CouplingError> {
        let bc_list = patch_conditions(&mesh, bcs)?;
        let n = mesh.n_cells();
        let geo = Geometry::new(&mesh, opts.gradient, &flux_faces(&mesh, &bc_list));
        let MatrixPattern {
            perm,
            iperm,
            offsets: pattern_offsets,
            rows: pattern_rows,
            diag_pos,
            off_pos,
        } = MatrixPattern::new(&mesh);
        let nnz = pattern_rows.len();
        let mut solver = DarcySolver {
            opts,
            geo,
            bcs: bc_list,
            k: vec![1.0; n],
            ss: vec![1.0; n],
            source: vec![0.0; n],
            head: vec![0.0; n],
            grad: vec![<M::V>::zeros(); n],
            // the first solve corrects from the gradient of the initial head with the boundary values, as laplacianFoam
            // evaluates it from the initial field (it was zero until a head was set: a steady solve on a non-orthogonal mesh
            // then differed from laplacianFoam by 1.8e-3 of the range on tetrahedra)
            grad_stale: true,
            perm,
            iperm,
            pattern_offsets,
            pattern_rows,
            diag_pos,
            off_pos,
            values: vec![0.0; nnz],
            factor: None,
            matrix_for: None,
            factor_for: None,
            factor_k: Vec::new(),
            factor_exact: false,
            work_h: vec![0.0; n],
            n_symbolic: 0,
            n_numeric: 0,
            n_solves: 0,
            work: vec![0.0; n],
            rhs: vec![0.0; n],
            rhs_base: vec![0.0; n],
            h_old: vec![0.0; n],
            kf_area: Vec::new(),
            corr_p: Vec::new(),
            corr_n: Vec::new(),
            grad_flux: vec![<M::V>::zeros(); n],
            h_prev: vec![0.0; n],
            dt_prev: None,
            anderson: Anderson::new(opts.anderson_depth, n),
            mesh,
        };
        solver.refresh_face_conductance();
        Ok(solver)
    }

    pub fn mesh(&self) -> &M {
        &self.mesh
    }

    pub fn options(&self) -> &DarcyOptions {
        &self.opts
    }

    fn check_len(&self, what: &'static str, len: usize) -> Result<(), CouplingError> {
        if len != self.mesh.n_cells() {
            return Err(CouplingError::LengthMismatch {
                what,
                expected: self.mesh.n_cells(),
                got: len,
            });
        }
        Ok(())
    }

    /// Hydraulic conductivity per cell \[m/s\] (must be positive and finite).
    pub fn set_conductivity(&mut self, k: &[f64]) -> Result<(), CouplingError> {
        self.check_len("K", k.len())?;
        if let Some(c) = k.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(CouplingError::NonPositive { what: "K", cell: c });
        }
        self.k.copy_from_slice(k);
        self.refresh_face_conductance();
        self.matrix_for = None;
        // a fixed-flux patch's boundary head in the gradient is extrapolated with the owner's K (a stale one put a
        // flux side 2e-3 of the range off laplacianFoam on the study's square); a fixed head's does not depend on K
        if self.bcs.iter().any(|b| matches!(b, BoundaryCondition::FixedFlux(_))) {
            self.grad_stale = true;
        }
        Ok(())
    }

    /// Uniform hydraulic conductivity.
    pub fn set_uniform_conductivity(&mut self, k: f64) -> Result<(), CouplingError> {
        let v = vec![k; self.mesh.n_cells()];
        self.set_conductivity(&v)
    }

    /// Specific storage per cell \[1/m\] (positive).
    pub fn set_storage(&mut self, ss: &[f64]) -> Result<(), CouplingError> {
        self.check_len("S_s", ss.len())?;
        if let Some(c) = ss.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(CouplingError::NonPositive { what: "S_s", cell: c });
        }
        self.ss.copy_from_slice(ss);
        if matches!(self.matrix_for, Some(Some(_))) {
            self.matrix_for = None;
        }
        if matches!(self.factor_for, Some(Some(_))) {
            self.factor_for = None;
        }
        Ok(())
    }

    /// Volumetric source per cell \[1/s\] (positive adds water).
    pub fn set_source(&mut self, q: &[f64]) -> Result<(), CouplingError> {
        self.check_len("q", q.len())?;
        self.source.copy_from_slice(q);
        Ok(())
    }

    /// Set the head (the initial condition of a transient run).
    pub fn set_head(&mut self, h: &[f64]) -> Result<(), CouplingError> {
        self.check_len("h", h.len())?;
        self.head.copy_from_slice(h);
        self.dt_prev = None;
        self.update_gradient();
        self.grad_flux.copy_from_slice(&self.grad);
        Ok(())
    }

    /// Change one patch's condition. A change of value only changes the right-hand side; a
    /// change of kind (head ↔ flux) needs a numeric refactorisation, done on the next solve.
    pub fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        let p = conditioned_patch(&self.mesh, patch, &bc)?;
        let kind_changed = !self.bcs[p].same_kind(&bc);
        if kind_changed {
            self.matrix_for = None;
            self.factor_for = None;
        }
        self.bcs[p] = bc;
        if kind_changed {
            // a flux face's least-squares row is the normal part of its centre vector, a fixed head's the whole
            let flux = flux_faces(&self.mesh, &self.bcs);
            self.geo.set_gradient_weights(&self.mesh, self.opts.gradient, &flux);
        }
        // a boundary head in the gradient (a stale one made a head that changes every interval differ from
        // laplacianFoam by 1e-4 of the range on the study's square)
        self.grad_stale = true;
        Ok(())
    }

    pub fn boundary(&self, patch: &str) -> Option<BoundaryCondition> {
        self.mesh.patch_by_name(patch).map(|p| self.bcs[p])
    }

    pub fn conductivity(&self) -> &[f64] {
        &self.k
    }

    /// Head per cell \[m\].
    pub fn head(&self) -> &[f64] {
        &self.head
    }

    /// Head gradient per cell (of the latest solution, with the configured scheme).
    pub fn gradient(&self) -> &[M::V] {
        &self.grad
    }

    /// Darcy velocity per cell, `q = −K ∇h` \[m/s\].
    pub fn darcy_velocity(&self) -> Vec<M::V> {
        self.grad.iter().zip(&self.k).map(|(g, k)| -*g * *k).collect()
    }

    /// (symbolic factorisations, numeric factorisations, triangular solves) so far.
    pub fn factorisation_counts(&self) -> (usize, usize, usize) {
        (self.n_symbolic, self.n_numeric, self.n_solves)
    }

    /// Number of non-zeros of the Cholesky factor (after the first solve; PCG: the matrix's and its DIC
    /// diagonal).
    pub fn factor_nnz(&self) -> Option<usize> {
        self.factor.as_ref().map(|f| f.nnz())
    }

    /// The linear solver in use (after the first solve: `Auto` resolved by the mesh's dimension and fill).
    pub fn linear_solver_used(&self) -> Option<LinearSolver> {
        self.factor.as_ref().map(Factor::kind)
    }

    /// Face conductivity times face area, per face, from the current K (cached in `kf_area`),
    /// and the correction coefficients that depend on it: `corr_p`/`corr_n` =
    /// `K_f A k` × the owner's / neighbour's interpolation weight (boundary faces: `K_P A k_b`).
    fn refresh_face_conductance(&mut self) {
        let nif = self.mesh.n_internal_faces();
        let kf: Vec<f64> = (0..self.mesh.n_faces())
            .map(|fi| self.face_k(fi) * self.geo.area[fi])
            .collect();
        self.corr_p = (0..self.mesh.n_faces())
            .map(|fi| {
                let c = self.geo.corr[fi] * kf[fi];
                if fi < nif {
                    c * self.geo.w[fi]
                } else {
                    c
                }
            })
            .collect();
        self.corr_n = (0..nif)
            .map(|fi| self.geo.corr[fi] * (kf[fi] * (1.0 - self.geo.w[fi])))
            .collect();
        self.kf_area = kf;
    }

    fn face_k(&self, fi: usize) -> f64 {
        match self.geo.pn.get(fi) {
            None => self.k[self.geo.owner[fi]],
            Some(&[p, nb]) => {
                let (kp, kn) = (self.k[p as usize], self.k[nb as usize]);
                match self.opts.face_conductivity {
                    FaceConductivity::Harmonic => {
                        let (dp, dn) = (self.geo.dp[fi], self.geo.dn[fi]);
                        (dp + dn) / (dp / kp + dn / kn)
                    }
                    FaceConductivity::Linear => {
                        let w = self.geo.w[fi];
                        w * kp + (1.0 - w) * kn
                    }
                }
            }
        }
    }

    fn assemble(&mut self, dt: Option<f64>) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for (fi, &[p, nb]) in self.geo.pn.iter().enumerate() {
            let c = self.kf_area[fi] * self.geo.delta[fi];
            let (p, nb) = (p as usize, nb as usize);
            self.values[self.diag_pos[p]] += c;
            self.values[self.diag_pos[nb]] += c;
            let [a, b] = self.off_pos[fi];
            self.values[a] -= c;
            self.values[b] -= c;
        }
        for &pi in &self.geo.patches {
            if let BoundaryCondition::FixedHead(_) = self.bcs[pi] {
                for fi in self.mesh.patch_faces(pi) {
                    let o = self.geo.owner[fi];
                    let c = self.k[o] * self.geo.area[fi] * self.geo.delta[fi];
                    self.values[self.diag_pos[o]] += c;
                }
            }
        }
        if let Some(dt) = dt {
            let volumes = self.mesh.cell_volumes();
            for ((&pos, ss), v) in self.diag_pos.iter().zip(&self.ss).zip(volumes) {
                self.values[pos] += ss * v / dt;
            }
        }
    }

    /// Whether the factor's K is within `refactor_tolerance` of the current K in every cell, and
    /// its Δt of `dt` (S_s/Δt enters the matrix as K does).
    fn factor_close(&self, dt: Option<f64>) -> bool {
        let tol = self.opts.refactor_tolerance;
        let (hi, lo) = (1.0 + tol, 1.0 / (1.0 + tol));
        let close = |r: f64| (lo..=hi).contains(&r);
        let dt_close = match (self.factor_for, dt) {
            (Some(None), None) => true,
            (Some(Some(a)), Some(b)) => close(a / b),
            _ => false,
        };
        // the sweeps that converge a kept factor's solves must be allowed to run; PCG's "factor" (the matrix's
        // DIC diagonal) costs less to rebuild than the sweeps a kept one would need
        !matches!(self.factor, Some(Factor::Pcg(_)))
            && tol > 0.0
            && self.opts.n_non_orth_correctors > 0
            && dt_close
            && self.factor_k.len() == self.k.len()
            && self.k.iter().zip(&self.factor_k).all(|(k, kf)| close(k / kf))
    }

    /// Assemble the current matrix for `dt`. What the correctors learnt belongs to the old
    /// operator; forgetting it here also keeps a coupled run (K new every interval) a function of
    /// the head and the factor's origin alone, so a resumed run from a checkpoint of both is
    /// bit-identical.
    fn assemble_for(&mut self, dt: Option<f64>) {
        self.assemble(dt);
        self.matrix_for = Some(dt);
        self.anderson.clear_history();
        self.dt_prev = None;
    }

    fn ensure_factor(&mut self, dt: Option<f64>) -> Result<(), CouplingError> {
        if self.matrix_for == Some(dt) && self.factor.is_some() {
            return Ok(());
        }
        self.assemble_for(dt);
        if self.factor.is_some() && self.factor_close(dt) {
            self.factor_exact = false;
            return Ok(());
        }
        self.factor_assembled(self.k.clone(), dt)?;
        self.factor_exact = true;
        Ok(())
    }

    /// Factor the assembled matrix (`values`), built from conductivity `k` for `dt`.
    fn factor_assembled(&mut self, k: Vec<f64>, dt: Option<f64>) -> Result<(), CouplingError> {
        if self.factor.is_none() {
            let n = self.mesh.n_cells();
            self.factor = Some(Factor::symbolic(
                self.opts.linear_solver,
                <M::V as FvVector>::DIM,
                n,
                &self.pattern_offsets,
                &self.pattern_rows,
                DIRECT_LIMIT_BYTES,
            )?);
            self.n_symbolic += 1;
        }
        if let Err(e) = self.factor.as_mut().unwrap().refactor(&self.values) {
            self.matrix_for = None;
            self.factor_for = None;
            return Err(e);
        }
        self.n_numeric += 1;
        self.factor_for = Some(dt);
        self.factor_k = k;
        Ok(())
    }

    /// What the Cholesky factor was built from: its conductivity (empty before the first solve)
    /// and Δt (None: steady). With [`DarcyOptions::refactor_tolerance`] it lags the current ones,
    /// and a resumed run needs it back ([`DarcySolver::restore_factor`]) to repeat the solves bit
    /// for bit.
    pub fn factor_origin(&self) -> (&[f64], Option<f64>) {
        (&self.factor_k, self.factor_for.flatten())
    }

    /// Rebuild the factor from the conductivity `k` and Δt it was built from (see
    /// [`DarcySolver::factor_origin`]).
    pub fn restore_factor(&mut self, k: &[f64], dt: Option<f64>) -> Result<(), CouplingError> {
        self.check_len("factor K", k.len())?;
        if let Some(c) = k.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(CouplingError::NonPositive {
                what: "factor K",
                cell: c,
            });
        }
        // the matrix of the factor's K, factored; then the current matrix back in `values`
        let k_now = std::mem::replace(&mut self.k, k.to_vec());
        self.refresh_face_conductance();
        self.assemble(dt);
        let factored = self.factor_assembled(k.to_vec(), dt);
        self.k = k_now;
        self.refresh_face_conductance();
        self.assemble_for(dt);
        if let Err(e) = factored {
            self.matrix_for = None;
            return Err(e);
        }
        self.factor_exact = self.factor_k == self.k;
        Ok(())
    }

    /// Boundary-face head used by the gradient (fixed head: its value; flux: extrapolated).
    fn boundary_face_head(&self, fi: usize, bc: BoundaryCondition) -> f64 {
        let o = self.geo.owner[fi];
        let hp = self.head[o];
        match bc {
            BoundaryCondition::FixedHead(h) => h,
            BoundaryCondition::FixedFlux(q) => hp + q / self.k[o] / self.geo.delta[fi],
            BoundaryCondition::NoFlux => hp,
        }
    }

    fn update_gradient(&mut self) {
        self.grad_stale = false;
        let mesh = &self.mesh;
        let geo = &self.geo;
        let mut grad = std::mem::take(&mut self.grad);
        grad.iter_mut().for_each(|g| *g = <M::V>::zeros());
        let h = &self.head;
        let ls = self.opts.gradient == GradientScheme::LeastSquares;
        for (fi, &[p, n]) in geo.pn.iter().enumerate() {
            let (p, n) = (p as usize, n as usize);
            let s = if ls {
                h[n] - h[p]
            } else {
                let w = geo.w[fi];
                w * h[p] + (1.0 - w) * h[n]
            };
            grad[p] += geo.grad_p[fi] * s;
            grad[n] += geo.grad_n[fi] * s;
        }
        for &pi in &geo.patches {
            let bc = self.bcs[pi];
            if ls && bc == BoundaryCondition::NoFlux {
                continue;
            }
            for fi in mesh.patch_faces(pi) {
                let o = geo.owner[fi];
                let hb = self.boundary_face_head(fi, bc);
                let s = if ls { hb - h[o] } else { hb };
                grad[o] += geo.grad_p[fi] * s;
            }
        }
        self.grad = grad;
    }

    /// Explicit (deferred) part of the face flux of K∇h, owner → neighbour (outward on the
    /// boundary), from the gradient `grad`: `K_f A k·(∇h)_f` with `(∇h)_f` interpolated linearly.
    fn correction_flux(&self, fi: usize, grad: &[M::V]) -> f64 {
        match self.geo.pn.get(fi) {
            Some(&[p, n]) => self.corr_p[fi].dot(&grad[p as usize]) + self.corr_n[fi].dot(&grad[n as usize]),
            None => self.corr_p[fi].dot(&grad[self.geo.owner[fi]]),
        }
    }

    /// The right-hand side without the deferred correction (sources, the old time level,
    /// boundary values): constant through the correctors of one solve, so built once per solve.
    fn build_rhs_base(&mut self, dt: Option<f64>) {
        let mesh = &self.mesh;
        let volumes = mesh.cell_volumes();
        let mut rhs = std::mem::take(&mut self.rhs_base);
        for (c, r) in rhs.iter_mut().enumerate() {
            *r = self.source[c] * volumes[c];
            if let Some(dt) = dt {
                *r += self.ss[c] * volumes[c] / dt * self.h_old[c];
            }
        }
        for &pi in &self.geo.patches {
            for fi in mesh.patch_faces(pi) {
                let (o, area) = (self.geo.owner[fi], self.geo.area[fi]);
                match self.bcs[pi] {
                    BoundaryCondition::FixedHead(h) => {
                        rhs[o] += self.k[o] * area * self.geo.delta[fi] * h;
                    }
                    BoundaryCondition::FixedFlux(q) => rhs[o] += q * area,
                    BoundaryCondition::NoFlux => {}
                }
            }
        }
        self.rhs_base = rhs;
    }

    /// The right-hand side of the next linear solve: the base plus, `with_correction`, the
    /// deferred correction from the current gradient.
    fn build_rhs(&mut self, with_correction: bool) {
        let mut rhs = std::mem::take(&mut self.rhs);
        rhs.copy_from_slice(&self.rhs_base);
        if with_correction && self.geo.non_orthogonal {
            let grad = &self.grad;
            for (fi, &[p, n]) in self.geo.pn.iter().enumerate() {
                let (p, n) = (p as usize, n as usize);
                let cf = self.corr_p[fi].dot(&grad[p]) + self.corr_n[fi].dot(&grad[n]);
                rhs[p] += cf;
                rhs[n] -= cf;
            }
        }
        if with_correction && self.opts.correct_boundary {
            let mesh = &self.mesh;
            for &pi in &self.geo.patches {
                if let BoundaryCondition::FixedHead(_) = self.bcs[pi] {
                    for fi in mesh.patch_faces(pi) {
                        let o = self.geo.owner[fi];
                        rhs[o] += self.corr_p[fi].dot(&self.grad[o]);
                    }
                }
            }
        }
        self.rhs = rhs;
    }

    fn linear_solve(&mut self) -> Result<f64, CouplingError> {
        for (c, &r) in self.rhs.iter().enumerate() {
            self.work[self.iperm[c]] = r;
        }
        self.n_solves += 1;
        let mut change = 0.0f64;
        if self.factor_exact {
            self.factor.as_mut().unwrap().solve_in_place(&mut self.work)?;
            for (new, &old) in self.perm.iter().enumerate() {
                let v = self.work[new];
                change = change.max((v - self.head[old]).abs());
                self.head[old] = v;
            }
        } else {
            // a kept factor F of an earlier K: h += F⁻¹ (b − A h), A the current matrix
            for (new, &old) in self.perm.iter().enumerate() {
                self.work_h[new] = self.head[old];
            }
            let (offsets, rows) = (&self.pattern_offsets, &self.pattern_rows);
            for (j, &hj) in self.work_h.iter().enumerate() {
                let (a, b) = (offsets[j], offsets[j + 1]);
                for (&i, &v) in rows[a..b].iter().zip(&self.values[a..b]) {
                    self.work[i] -= v * hj;
                }
            }
            self.factor.as_mut().unwrap().solve_in_place(&mut self.work)?;
            for (new, &old) in self.perm.iter().enumerate() {
                let dv = self.work[new];
                change = change.max(dv.abs());
                self.head[old] = self.work_h[new] + dv;
            }
        }
        Ok(change)
    }

    fn needs_correction(&self) -> bool {
        self.geo.non_orthogonal || (self.opts.correct_boundary && self.geo.boundary_non_orthogonal)
    }

    /// One sweep of the deferred correction, `h ← A⁻¹(b + C h)`: the correction from the
    /// gradient of the current head (when `correct`), then the linear solve (with a kept factor
    /// F, `h += F⁻¹(b + C h − A h)`). Returns the largest head change.
    fn sweep(&mut self, correct: bool) -> Result<f64, CouplingError> {
        self.update_gradient();
        self.build_rhs(correct);
        self.linear_solve()
    }

    /// A sweep that changed the head by `change` ends the correctors: at most the tolerance
    /// times the head range (never with a zero tolerance).
    fn corrections_converged(&self, change: f64, step_scale: f64) -> bool {
        let (lo, hi) = self
            .head
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
        let range = if hi > lo { hi - lo } else { 1.0 };
        change <= self.opts.non_orth_tolerance * range || change < self.opts.step_tolerance * step_scale
    }

    fn solve_with(&mut self, dt: Option<f64>) -> Result<SolveReport, CouplingError> {
        self.ensure_factor(dt)?;
        if self.grad_stale {
            self.update_gradient();
        }
        let correct = self.needs_correction();
        let dt_prev = self.dt_prev.take();
        if let Some(dt) = dt {
            self.h_old.copy_from_slice(&self.head);
            // first solve: the deferred correction from the head extrapolated to the new level
            // (the converged result does not depend on it; it saves correctors)
            if let (true, Some(dt_prev)) = (correct && self.opts.anderson_depth > 0, dt_prev) {
                let r = dt / dt_prev;
                for (h, p) in self.head.iter_mut().zip(&self.h_prev) {
                    *h += r * (*h - p);
                }
                self.update_gradient();
            }
            self.h_prev.copy_from_slice(&self.h_old);
            self.dt_prev = Some(dt);
        }
        self.build_rhs_base(dt);
        self.build_rhs(correct);
        let mut report = SolveReport {
            linear_solves: 0,
            last_correction: 0.0,
        };
        // the first solve's change is measured from the head its correction came from, so
        // when it is within the tolerance the correction is already converged
        let change0 = self.linear_solve()?;
        report.linear_solves += 1;
        // transient: the first change is the predictor–corrector difference, the scale of the step's time error
        let step_scale = if dt.is_some() { change0 } else { 0.0 };
        // sweeps: the deferred correction's, and a kept factor's defect correction (on an orthogonal mesh too)
        let iterate = correct || !self.factor_exact;
        if iterate && self.opts.n_non_orth_correctors > 0 && !self.corrections_converged(change0, 0.0) {
            let mut anderson = std::mem::replace(&mut self.anderson, Anderson::new(0, 0));
            anderson.start_solve();
            let n_corr = self.opts.n_non_orth_correctors;
            for it in 0..n_corr {
                anderson.remember_input(&self.head);
                let change = self.sweep(correct)?;
                report.linear_solves += 1;
                report.last_correction = change;
                if self.corrections_converged(change, step_scale) {
                    break;
                }
                if it + 1 < n_corr {
                    anderson.mix(&mut self.head);
                }
            }
            self.anderson = anderson;
        }
        // the fluxes keep the correction the last solve used, so they balance to round-off
        // whatever the corrector tolerance (OpenFOAM's fvMatrix::flux() does the same)
        self.grad_flux.copy_from_slice(&self.grad);
        self.update_gradient();
        Ok(report)
    }

    /// Solve the steady problem ∇·(K∇h) + q = 0. Needs at least one fixed-head patch.
    pub fn solve_steady(&mut self) -> Result<SolveReport, CouplingError> {
        if !self.bcs.iter().any(|b| matches!(b, BoundaryCondition::FixedHead(_))) {
            return Err(CouplingError::NoFixedHead);
        }
        self.solve_with(None)
    }

    /// Advance the transient problem by one implicit-Euler step of `dt` seconds.
    pub fn step(&mut self, dt: f64) -> Result<SolveReport, CouplingError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CouplingError::NonPositive { what: "dt", cell: 0 });
        }
        self.solve_with(Some(dt))
    }

    /// Flux of K∇h through every face (owner → neighbour, outward on the boundary) \[m³/s\],
    /// the last solve's discrete flux: its two-point part from the head, its non-orthogonal
    /// part from the gradient that solve was corrected with. The Darcy discharge is its negative.
    fn face_gradient_flux(&self) -> Vec<f64> {
        let mesh = &self.mesh;
        let correct = self.needs_correction();
        let mut out = vec![0.0; mesh.n_faces()];
        for (fi, (o, &[p, nb])) in out.iter_mut().zip(&self.geo.pn).enumerate() {
            let mut v = self.kf_area[fi] * self.geo.delta[fi] * (self.head[nb as usize] - self.head[p as usize]);
            if correct && self.geo.non_orthogonal {
                v += self.correction_flux(fi, &self.grad_flux);
            }
            *o = v;
        }
        for &pi in &self.geo.patches {
            for fi in mesh.patch_faces(pi) {
                let (ow, area) = (self.geo.owner[fi], self.geo.area[fi]);
                out[fi] = match self.bcs[pi] {
                    BoundaryCondition::FixedHead(h) => {
                        let mut v = self.k[ow] * area * self.geo.delta[fi] * (h - self.head[ow]);
                        if correct && self.opts.correct_boundary {
                            v += self.correction_flux(fi, &self.grad_flux);
                        }
                        v
                    }
                    BoundaryCondition::FixedFlux(q) => q * area,
                    BoundaryCondition::NoFlux => 0.0,
                };
            }
        }
        out
    }

    /// Darcy discharge through every face \[m³/s\]: positive along the face normal (owner →
    /// neighbour; out of the domain on the boundary).
    pub fn face_discharge(&self) -> Vec<f64> {
        self.face_gradient_flux().into_iter().map(|v| -v).collect()
    }

    /// Volumetric flow rate leaving the domain through a patch \[m³/s\] (for the tunnel wall:
    /// the tunnel inflow). Uses the same discrete fluxes as the solve, so the patch flows of a
    /// steady solution add up to the sources.
    pub fn patch_outflow(&self, patch: &str) -> Result<f64, CouplingError> {
        let p = self
            .mesh
            .patch_by_name(patch)
            .ok_or_else(|| CouplingError::UnknownPatch(patch.to_string()))?;
        let q = self.face_discharge();
        Ok(self.mesh.patch_faces(p).map(|f| q[f]).sum())
    }

    /// Outflow of every patch, in patch order (an `empty` patch's is zero).
    pub fn patch_outflows(&self) -> Vec<(String, f64)> {
        let q = self.face_discharge();
        (0..self.mesh.n_patches())
            .map(|p| {
                (
                    self.mesh.patch_name(p).to_string(),
                    self.mesh.patch_faces(p).map(|f| q[f]).sum(),
                )
            })
            .collect()
    }
}

/// One boundary condition per patch of `mesh`, in patch order, from `bcs` by patch name (each
/// checked; every patch needs one).
fn patch_conditions<M: FvMesh, S: AsRef<str>>(
    mesh: &M,
    bcs: &[(S, BoundaryCondition)],
) -> Result<Vec<BoundaryCondition>, CouplingError> {
    // an `empty` patch bounds no direction of the solution: it takes no condition (OpenFOAM's `empty`)
    let mut patch_bc: Vec<Option<BoundaryCondition>> = (0..mesh.n_patches())
        .map(|p| mesh.patch_is_empty(p).then_some(BoundaryCondition::NoFlux))
        .collect();
    for (name, bc) in bcs {
        let p = conditioned_patch(mesh, name.as_ref(), bc)?;
        patch_bc[p] = Some(*bc);
    }
    let mut bc_list = Vec::with_capacity(patch_bc.len());
    for (p, bc) in patch_bc.into_iter().enumerate() {
        bc_list.push(bc.ok_or_else(|| CouplingError::MissingBoundaryCondition(mesh.patch_name(p).to_string()))?);
    }
    Ok(bc_list)
}

/// The index of the patch `name` for the condition `bc`: a patch of the mesh, not `empty`, and a finite value.
fn conditioned_patch<M: FvMesh>(mesh: &M, name: &str, bc: &BoundaryCondition) -> Result<usize, CouplingError> {
    let p = mesh
        .patch_by_name(name)
        .ok_or_else(|| CouplingError::UnknownPatch(name.to_string()))?;
    validate_bc(name, bc)?;
    if mesh.patch_is_empty(p) {
        return Err(CouplingError::EmptyPatch(name.to_string()));
    }
    Ok(p)
}

/// Per face: whether it is a boundary face with a flux condition (`FixedFlux`, `NoFlux`; an `empty` patch's faces
/// count too, and the geometry leaves them out).
fn flux_faces<M: FvMesh>(mesh: &M, bcs: &[BoundaryCondition]) -> Vec<bool> {
    let mut out = vec![false; mesh.n_faces()];
    for (p, bc) in bcs.iter().enumerate() {
        if !matches!(bc, BoundaryCondition::FixedHead(_)) {
            mesh.patch_faces(p).for_each(|f| out[f] = true);
        }
    }
    out
}

/// The system matrix's cell order and sparsity pattern (the fields of the same names, `pattern_`
/// for `offsets` and `rows`, of [`DarcySolver`]).
struct MatrixPattern {
    /// the cells' fill-reducing order, `perm[new] = old`, and its inverse, `iperm[old] = new`
    perm: Vec<usize>,
    iperm: Vec<usize>,
    /// compressed columns in the new order, both triangles and the diagonal
    offsets: Vec<usize>,
    rows: Vec<usize>,
    /// where each cell's diagonal entry sits in the values
    diag_pos: Vec<usize>,
    /// per internal face: positions of (N,P) and (P,N) in the values
    off_pos: Vec<[usize; 2]>,
}

impl MatrixPattern {
    /// The cells' graph, its fill-reducing order ([`cell_order`]) and the pattern in that order.
    fn new<M: FvMesh>(mesh: &M) -> MatrixPattern {
        let n = mesh.n_cells();
        let (adj, perm, iperm) = cell_order(mesh);
        let mut pattern_offsets = Vec::with_capacity(n + 1);
        let mut pattern_rows = Vec::new();
        pattern_offsets.push(0);
        for &old in &perm {
            let mut rows: Vec<usize> = adj[old].iter().map(|&o| iperm[o]).collect();
            rows.push(iperm[old]);
            rows.sort_unstable();
            rows.dedup();
            pattern_rows.extend_from_slice(&rows);
            pattern_offsets.push(pattern_rows.len());
        }
        let find = |col: usize, row: usize| -> usize {
            let s = pattern_offsets[col];
            let e = pattern_offsets[col + 1];
            s + pattern_rows[s..e].binary_search(&row).unwrap()
        };
        let diag_pos: Vec<usize> = (0..n).map(|c| find(iperm[c], iperm[c])).collect();
        let off_pos: Vec<[usize; 2]> = (0..mesh.n_internal_faces())
            .map(|f| {
                let (p, q) = (iperm[mesh.owner(f)], iperm[mesh.neighbour(f).unwrap_or(mesh.owner(f))]);
                [find(p, q), find(q, p)]
            })
            .collect();
        MatrixPattern {
            perm,
            iperm,
            offsets: pattern_offsets,
            rows: pattern_rows,
            diag_pos,
            off_pos,
        }
    }
}

fn validate_bc(name: &str, bc: &BoundaryCondition) -> Result<(), CouplingError> {
    let v = match bc {
        BoundaryCondition::FixedHead(v) | BoundaryCondition::FixedFlux(v) => *v,
        BoundaryCondition::NoFlux => 0.0,
    };
    if !v.is_finite() {
        return Err(CouplingError::BadBoundaryValue(name.to_string()));
    }
    Ok(())
}
