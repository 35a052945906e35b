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
//! The matrix pattern is fixed by the mesh. Cells are renumbered once by reverse Cuthill–McKee
//! to keep the fill of the Cholesky factor small; the symbolic factorisation is computed on the
//! first solve and kept; when K, S_s, Δt or a boundary type change only the numeric
//! factorisation is redone, and when only the right-hand side changes (boundary values,
//! sources, the previous time level, the deferred correction) only the two triangular solves
//! run. [`DarcySolver::factorisation_counts`] reports how often each happened.

use crate::mesh::{Mesh, Vec2};
use crate::CouplingError;
use nalgebra::DMatrix;
use nalgebra_sparse::factorization::{CholeskyError, CscCholesky};
use nalgebra_sparse::CscMatrix;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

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

/// Solver options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DarcyOptions {
    pub face_conductivity: FaceConductivity,
    pub gradient: GradientScheme,
    /// Deferred non-orthogonal correction sweeps after the first solve (OpenFOAM's
    /// `nNonOrthogonalCorrectors`); skipped on orthogonal meshes.
    pub n_non_orth_correctors: usize,
    /// Stop the correctors early when the largest head change of a sweep falls below this
    /// (absolute, in metres).
    pub non_orth_tolerance: f64,
    /// Apply the non-orthogonal correction on fixed-head boundary faces too.
    pub correct_boundary: bool,
}

impl Default for DarcyOptions {
    /// The accurate set: harmonic K, least-squares gradients, the correction on boundary faces
    /// too, and correctors until the head changes by less than 1e-9 m (at most 20). On the
    /// study's square mesh (43° non-orthogonality) this converges at second order, where the
    /// OpenFOAM set ([`DarcyOptions::openfoam`]) stalls near first order (README).
    fn default() -> Self {
        DarcyOptions {
            face_conductivity: FaceConductivity::Harmonic,
            gradient: GradientScheme::LeastSquares,
            n_non_orth_correctors: 20,
            non_orth_tolerance: 1e-9,
            correct_boundary: true,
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

/// Reverse Cuthill–McKee ordering of a graph given as adjacency lists: returns `perm` with
/// `perm[new] = old`.
pub fn reverse_cuthill_mckee(adj: &[Vec<usize>]) -> Vec<usize> {
    let n = adj.len();
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let bfs = |start: usize, visited: &mut [bool], out: &mut Vec<usize>| -> usize {
        // returns the last node of the last level with the smallest degree
        let mut q = VecDeque::new();
        q.push_back(start);
        visited[start] = true;
        let first = out.len();
        while let Some(v) = q.pop_front() {
            out.push(v);
            let mut nb: Vec<usize> = adj[v].iter().cloned().filter(|&u| !visited[u]).collect();
            nb.sort_by_key(|&u| (adj[u].len(), u));
            for u in nb {
                visited[u] = true;
                q.push_back(u);
            }
        }
        *out[first..]
            .iter()
            .rev()
            .take(8)
            .min_by_key(|&&u| adj[u].len())
            .unwrap()
    };
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&v| (adj[v].len(), v));
    for &s in &by_degree {
        if visited[s] {
            continue;
        }
        // pseudo-peripheral start: one extra BFS from the far end of a first sweep
        let mut scratch = Vec::new();
        let mut vis2 = visited.clone();
        let far = bfs(s, &mut vis2, &mut scratch);
        bfs(far, &mut visited, &mut order);
    }
    order.reverse();
    order
}

struct Geometry {
    /// 1/max(n·d, 0.05|d|) per face (boundary: centre to face centre)
    delta: Vec<f64>,
    /// non-orthogonal correction vector per face
    corr: Vec<Vec2>,
    /// linear weight of the owner per internal face
    w: Vec<f64>,
    /// normal distances owner→face and face→neighbour (internal faces)
    dp: Vec<f64>,
    dn: Vec<f64>,
    non_orthogonal: bool,
    boundary_non_orthogonal: bool,
}

impl Geometry {
    fn new(mesh: &Mesh) -> Geometry {
        let nf = mesh.n_faces();
        let mut g = Geometry {
            delta: vec![0.0; nf],
            corr: vec![Vec2::zeros(); nf],
            w: vec![0.5; mesh.n_internal_faces],
            dp: vec![0.0; mesh.n_internal_faces],
            dn: vec![0.0; mesh.n_internal_faces],
            non_orthogonal: false,
            boundary_non_orthogonal: false,
        };
        for (fi, f) in mesh.faces.iter().enumerate() {
            let xp = mesh.cell_centres[f.owner];
            let d = match f.neighbour {
                Some(nb) => mesh.cell_centres[nb] - xp,
                None => f.centre - xp,
            };
            let nd = f.normal.dot(&d);
            let delta = 1.0 / nd.max(0.05 * d.norm());
            g.delta[fi] = delta;
            let k = f.normal - d * delta;
            if k.norm() > 1e-10 {
                if f.neighbour.is_some() {
                    g.non_orthogonal = true;
                } else {
                    g.boundary_non_orthogonal = true;
                }
            }
            g.corr[fi] = k;
            if let Some(nb) = f.neighbour {
                let dp = f.normal.dot(&(f.centre - xp)).abs();
                let dn = f.normal.dot(&(mesh.cell_centres[nb] - f.centre)).abs();
                g.dp[fi] = dp;
                g.dn[fi] = dn;
                g.w[fi] = dn / (dp + dn);
            }
        }
        g
    }
}

/// The embedded Darcy solver on one mesh.
pub struct DarcySolver {
    mesh: Mesh,
    opts: DarcyOptions,
    geo: Geometry,
    bcs: Vec<BoundaryCondition>,
    k: Vec<f64>,
    ss: Vec<f64>,
    source: Vec<f64>,
    head: Vec<f64>,
    grad: Vec<Vec2>,
    // linear algebra
    perm: Vec<usize>,
    iperm: Vec<usize>,
    pattern_offsets: Vec<usize>,
    pattern_rows: Vec<usize>,
    diag_pos: Vec<usize>,
    /// per internal face: positions of (N,P) and (P,N) in the value array
    off_pos: Vec<[usize; 2]>,
    values: Vec<f64>,
    factor: Option<CscCholesky<f64>>,
    /// (matrix valid, Δt it was built for; None = steady)
    matrix_for: Option<Option<f64>>,
    n_symbolic: usize,
    n_numeric: usize,
    n_solves: usize,
    work: DMatrix<f64>,
    rhs: Vec<f64>,
}

impl DarcySolver {
    /// A solver on `mesh` with one boundary condition per patch name (every patch needs one).
    /// K starts at 1 m/s, S_s at 1 1/m, sources and head at 0.
    pub fn new(
        mesh: Mesh,
        bcs: &[(&str, BoundaryCondition)],
        opts: DarcyOptions,
    ) -> Result<DarcySolver, CouplingError> {
        let mut patch_bc: Vec<Option<BoundaryCondition>> = vec![None; mesh.patches.len()];
        for (name, bc) in bcs {
            let p = mesh
                .patch_index(name)
                .ok_or_else(|| CouplingError::UnknownPatch(name.to_string()))?;
            validate_bc(name, bc)?;
            patch_bc[p] = Some(*bc);
        }
        let mut bc_list = Vec::with_capacity(patch_bc.len());
        for (p, bc) in patch_bc.into_iter().enumerate() {
            bc_list.push(bc.ok_or_else(|| CouplingError::MissingBoundaryCondition(mesh.patches[p].name.clone()))?);
        }
        let n = mesh.n_cells();
        let geo = Geometry::new(&mesh);

        // graph, ordering, pattern
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
        for f in &mesh.faces[..mesh.n_internal_faces] {
            let nb = f.neighbour.unwrap();
            adj[f.owner].push(nb);
            adj[nb].push(f.owner);
        }
        let perm = reverse_cuthill_mckee(&adj);
        let mut iperm = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            iperm[old] = new;
        }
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
        let off_pos: Vec<[usize; 2]> = mesh.faces[..mesh.n_internal_faces]
            .iter()
            .map(|f| {
                let (p, q) = (iperm[f.owner], iperm[f.neighbour.unwrap()]);
                [find(p, q), find(q, p)]
            })
            .collect();
        let nnz = pattern_rows.len();
        Ok(DarcySolver {
            opts,
            geo,
            bcs: bc_list,
            k: vec![1.0; n],
            ss: vec![1.0; n],
            source: vec![0.0; n],
            head: vec![0.0; n],
            grad: vec![Vec2::zeros(); n],
            perm,
            iperm,
            pattern_offsets,
            pattern_rows,
            diag_pos,
            off_pos,
            values: vec![0.0; nnz],
            factor: None,
            matrix_for: None,
            n_symbolic: 0,
            n_numeric: 0,
            n_solves: 0,
            work: DMatrix::zeros(n, 1),
            rhs: vec![0.0; n],
            mesh,
        })
    }

    pub fn mesh(&self) -> &Mesh {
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
        self.matrix_for = None;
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
        self.update_gradient();
        Ok(())
    }

    /// Change one patch's condition. A change of value only changes the right-hand side; a
    /// change of kind (head ↔ flux) needs a numeric refactorisation, done on the next solve.
    pub fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        let p = self
            .mesh
            .patch_index(patch)
            .ok_or_else(|| CouplingError::UnknownPatch(patch.to_string()))?;
        validate_bc(patch, &bc)?;
        if !self.bcs[p].same_kind(&bc) {
            self.matrix_for = None;
        }
        self.bcs[p] = bc;
        Ok(())
    }

    pub fn boundary(&self, patch: &str) -> Option<BoundaryCondition> {
        self.mesh.patch_index(patch).map(|p| self.bcs[p])
    }

    pub fn conductivity(&self) -> &[f64] {
        &self.k
    }

    /// Head per cell \[m\].
    pub fn head(&self) -> &[f64] {
        &self.head
    }

    /// Head gradient per cell (of the latest solution, with the configured scheme).
    pub fn gradient(&self) -> &[Vec2] {
        &self.grad
    }

    /// Darcy velocity per cell, `q = −K ∇h` \[m/s\].
    pub fn darcy_velocity(&self) -> Vec<Vec2> {
        self.grad.iter().zip(&self.k).map(|(g, k)| -g * *k).collect()
    }

    /// (symbolic factorisations, numeric factorisations, triangular solves) so far.
    pub fn factorisation_counts(&self) -> (usize, usize, usize) {
        (self.n_symbolic, self.n_numeric, self.n_solves)
    }

    /// Number of non-zeros of the Cholesky factor (after the first solve).
    pub fn factor_nnz(&self) -> Option<usize> {
        self.factor.as_ref().map(|f| f.l().nnz())
    }

    fn face_k(&self, fi: usize) -> f64 {
        let f = &self.mesh.faces[fi];
        let kp = self.k[f.owner];
        match f.neighbour {
            None => kp,
            Some(nb) => {
                let kn = self.k[nb];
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
        for fi in 0..self.mesh.n_internal_faces {
            let f = &self.mesh.faces[fi];
            let c = self.face_k(fi) * f.area * self.geo.delta[fi];
            let (p, nb) = (f.owner, f.neighbour.unwrap());
            self.values[self.diag_pos[p]] += c;
            self.values[self.diag_pos[nb]] += c;
            let [a, b] = self.off_pos[fi];
            self.values[a] -= c;
            self.values[b] -= c;
        }
        for (pi, patch) in self.mesh.patches.iter().enumerate() {
            if let BoundaryCondition::FixedHead(_) = self.bcs[pi] {
                for fi in patch.faces() {
                    let f = &self.mesh.faces[fi];
                    let c = self.k[f.owner] * f.area * self.geo.delta[fi];
                    self.values[self.diag_pos[f.owner]] += c;
                }
            }
        }
        if let Some(dt) = dt {
            for c in 0..self.mesh.n_cells() {
                self.values[self.diag_pos[c]] += self.ss[c] * self.mesh.cell_volumes[c] / dt;
            }
        }
    }

    fn ensure_factor(&mut self, dt: Option<f64>) -> Result<(), CouplingError> {
        if self.matrix_for == Some(dt) && self.factor.is_some() {
            return Ok(());
        }
        self.assemble(dt);
        let map_err = |e: CholeskyError| match e {
            CholeskyError::NotPositiveDefinite => CouplingError::NotPositiveDefinite,
            _ => CouplingError::NotPositiveDefinite,
        };
        match self.factor.as_mut() {
            Some(f) => {
                f.refactor(&self.values).map_err(map_err)?;
            }
            None => {
                let n = self.mesh.n_cells();
                let m = CscMatrix::try_from_csc_data(
                    n,
                    n,
                    self.pattern_offsets.clone(),
                    self.pattern_rows.clone(),
                    self.values.clone(),
                )
                .map_err(|e| CouplingError::Mesh(format!("matrix pattern: {e}")))?;
                self.factor = Some(CscCholesky::factor(&m).map_err(map_err)?);
                self.n_symbolic += 1;
            }
        }
        self.n_numeric += 1;
        self.matrix_for = Some(dt);
        Ok(())
    }

    /// Boundary-face head used by the gradient (fixed head: its value; flux: extrapolated).
    fn boundary_face_head(&self, fi: usize, bc: BoundaryCondition) -> f64 {
        let f = &self.mesh.faces[fi];
        let hp = self.head[f.owner];
        match bc {
            BoundaryCondition::FixedHead(h) => h,
            BoundaryCondition::FixedFlux(q) => hp + q / self.k[f.owner] / self.geo.delta[fi],
            BoundaryCondition::NoFlux => hp,
        }
    }

    fn update_gradient(&mut self) {
        let mesh = &self.mesh;
        let n = mesh.n_cells();
        let mut grad = std::mem::take(&mut self.grad);
        grad.iter_mut().for_each(|g| *g = Vec2::zeros());
        match self.opts.gradient {
            GradientScheme::Gauss => {
                for fi in 0..mesh.n_internal_faces {
                    let f = &mesh.faces[fi];
                    let nb = f.neighbour.unwrap();
                    let w = self.geo.w[fi];
                    let hf = w * self.head[f.owner] + (1.0 - w) * self.head[nb];
                    let s = f.normal * (f.area * hf);
                    grad[f.owner] += s;
                    grad[nb] -= s;
                }
                for (pi, patch) in mesh.patches.iter().enumerate() {
                    for fi in patch.faces() {
                        let f = &mesh.faces[fi];
                        let hf = self.boundary_face_head(fi, self.bcs[pi]);
                        grad[f.owner] += f.normal * (f.area * hf);
                    }
                }
                for (g, v) in grad.iter_mut().zip(&mesh.cell_volumes) {
                    *g /= *v;
                }
            }
            GradientScheme::LeastSquares => {
                let mut mats = vec![nalgebra::Matrix2::<f64>::zeros(); n];
                let mut add = |c: usize, d: Vec2, dh: f64, grad: &mut Vec<Vec2>| {
                    let w = 1.0 / d.norm_squared();
                    mats[c] += d * d.transpose() * w;
                    grad[c] += d * (w * dh);
                };
                for f in &mesh.faces[..mesh.n_internal_faces] {
                    let nb = f.neighbour.unwrap();
                    let d = mesh.cell_centres[nb] - mesh.cell_centres[f.owner];
                    let dh = self.head[nb] - self.head[f.owner];
                    add(f.owner, d, dh, &mut grad);
                    add(nb, -d, -dh, &mut grad);
                }
                for (pi, patch) in mesh.patches.iter().enumerate() {
                    for fi in patch.faces() {
                        let f = &mesh.faces[fi];
                        let d = f.centre - mesh.cell_centres[f.owner];
                        let dh = self.boundary_face_head(fi, self.bcs[pi]) - self.head[f.owner];
                        add(f.owner, d, dh, &mut grad);
                    }
                }
                for c in 0..n {
                    grad[c] = mats[c].try_inverse().map(|m| m * grad[c]).unwrap_or_else(Vec2::zeros);
                }
            }
        }
        self.grad = grad;
    }

    /// Explicit (deferred) part of the face flux of K∇h, owner → neighbour (outward on the
    /// boundary), from the current gradient.
    fn correction_flux(&self, fi: usize) -> f64 {
        let f = &self.mesh.faces[fi];
        let k = self.geo.corr[fi];
        match f.neighbour {
            Some(nb) => {
                let w = self.geo.w[fi];
                let gf = self.grad[f.owner] * w + self.grad[nb] * (1.0 - w);
                self.face_k(fi) * f.area * k.dot(&gf)
            }
            None => self.k[f.owner] * f.area * k.dot(&self.grad[f.owner]),
        }
    }

    fn build_rhs(&mut self, dt: Option<f64>, with_correction: bool) {
        let mesh = &self.mesh;
        let mut rhs = std::mem::take(&mut self.rhs);
        for (c, r) in rhs.iter_mut().enumerate() {
            *r = self.source[c] * mesh.cell_volumes[c];
            if let Some(dt) = dt {
                *r += self.ss[c] * mesh.cell_volumes[c] / dt * self.head[c];
            }
        }
        if with_correction && self.geo.non_orthogonal {
            for fi in 0..mesh.n_internal_faces {
                let f = &mesh.faces[fi];
                let cf = self.correction_flux(fi);
                rhs[f.owner] += cf;
                rhs[f.neighbour.unwrap()] -= cf;
            }
        }
        for (pi, patch) in mesh.patches.iter().enumerate() {
            for fi in patch.faces() {
                let f = &mesh.faces[fi];
                match self.bcs[pi] {
                    BoundaryCondition::FixedHead(h) => {
                        rhs[f.owner] += self.k[f.owner] * f.area * self.geo.delta[fi] * h;
                        if with_correction && self.opts.correct_boundary {
                            rhs[f.owner] += self.correction_flux(fi);
                        }
                    }
                    BoundaryCondition::FixedFlux(q) => rhs[f.owner] += q * f.area,
                    BoundaryCondition::NoFlux => {}
                }
            }
        }
        self.rhs = rhs;
    }

    fn linear_solve(&mut self) -> f64 {
        let n = self.mesh.n_cells();
        for c in 0..n {
            self.work[(self.iperm[c], 0)] = self.rhs[c];
        }
        self.factor.as_ref().unwrap().solve_mut(&mut self.work);
        self.n_solves += 1;
        let mut change = 0.0f64;
        for (new, &old) in self.perm.iter().enumerate() {
            let v = self.work[(new, 0)];
            change = change.max((v - self.head[old]).abs());
            self.head[old] = v;
        }
        change
    }

    fn needs_correction(&self) -> bool {
        self.geo.non_orthogonal || (self.opts.correct_boundary && self.geo.boundary_non_orthogonal)
    }

    fn solve_with(&mut self, dt: Option<f64>) -> Result<SolveReport, CouplingError> {
        self.ensure_factor(dt)?;
        let h_old = if dt.is_some() { Some(self.head.clone()) } else { None };
        // first solve: deferred correction from the gradient of the current (previous) head
        let correct = self.needs_correction();
        self.build_rhs(dt, correct);
        let mut report = SolveReport {
            linear_solves: 0,
            last_correction: 0.0,
        };
        let restore = |s: &mut DarcySolver| {
            if let Some(h) = &h_old {
                s.head.copy_from_slice(h);
            }
        };
        let _ = self.linear_solve();
        report.linear_solves += 1;
        if correct {
            for _ in 0..self.opts.n_non_orth_correctors {
                self.update_gradient();
                // the right-hand side needs the old time level, not the new iterate
                let h_new = self.head.clone();
                restore(self);
                self.build_rhs(dt, true);
                self.head.copy_from_slice(&h_new);
                let change = self.linear_solve();
                report.linear_solves += 1;
                report.last_correction = change;
                if change <= self.opts.non_orth_tolerance {
                    break;
                }
            }
        }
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

    /// Flux of K∇h through every face (owner → neighbour, outward on the boundary) \[m³/s\].
    /// The Darcy discharge is its negative.
    fn face_gradient_flux(&self) -> Vec<f64> {
        let mesh = &self.mesh;
        let correct = self.needs_correction();
        let mut out = vec![0.0; mesh.n_faces()];
        for (fi, o) in out.iter_mut().enumerate().take(mesh.n_internal_faces) {
            let f = &mesh.faces[fi];
            let nb = f.neighbour.unwrap();
            let mut v = self.face_k(fi) * f.area * self.geo.delta[fi] * (self.head[nb] - self.head[f.owner]);
            if correct && self.geo.non_orthogonal {
                v += self.correction_flux(fi);
            }
            *o = v;
        }
        for (pi, patch) in mesh.patches.iter().enumerate() {
            for fi in patch.faces() {
                let f = &mesh.faces[fi];
                out[fi] = match self.bcs[pi] {
                    BoundaryCondition::FixedHead(h) => {
                        let mut v = self.k[f.owner] * f.area * self.geo.delta[fi] * (h - self.head[f.owner]);
                        if correct && self.opts.correct_boundary {
                            v += self.correction_flux(fi);
                        }
                        v
                    }
                    BoundaryCondition::FixedFlux(q) => q * f.area,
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
            .patch_index(patch)
            .ok_or_else(|| CouplingError::UnknownPatch(patch.to_string()))?;
        let q = self.face_discharge();
        Ok(self.mesh.patches[p].faces().map(|f| q[f]).sum())
    }

    /// Outflow of every patch, in patch order.
    pub fn patch_outflows(&self) -> Vec<(String, f64)> {
        let q = self.face_discharge();
        self.mesh
            .patches
            .iter()
            .map(|p| (p.name.clone(), p.faces().map(|f| q[f]).sum()))
            .collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{annulus, rectangle, square_with_tunnel, RingPlacement};

    #[test]
    fn rcm_is_a_permutation_and_narrows_the_band() {
        // a 30 x 30 grid numbered in a scrambled order
        let n = 30;
        let scramble = |i: usize| (i * 7919) % (n * n);
        let mut adj = vec![Vec::new(); n * n];
        for j in 0..n {
            for i in 0..n {
                let a = scramble(j * n + i);
                if i + 1 < n {
                    let b = scramble(j * n + i + 1);
                    adj[a].push(b);
                    adj[b].push(a);
                }
                if j + 1 < n {
                    let b = scramble((j + 1) * n + i);
                    adj[a].push(b);
                    adj[b].push(a);
                }
            }
        }
        let perm = reverse_cuthill_mckee(&adj);
        let mut seen = perm.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n * n).collect::<Vec<_>>());
        let mut iperm = vec![0; n * n];
        for (k, &o) in perm.iter().enumerate() {
            iperm[o] = k;
        }
        let bw = |map: &dyn Fn(usize) -> usize| {
            let mut b = 0usize;
            for (v, nb) in adj.iter().enumerate() {
                for &u in nb {
                    b = b.max(map(v).abs_diff(map(u)));
                }
            }
            b
        };
        let before = bw(&|v| v);
        let after = bw(&|v| iperm[v]);
        // a 30 x 30 grid has an optimal bandwidth of 30; RCM gets within 2x of it
        assert!(after <= 60, "bandwidth {after} (was {before})");
        assert!(before > 500);
    }

    #[test]
    fn linear_head_is_exact_and_flows_balance() {
        // 1D flow in a strip: h linear, exact for the two-point flux to round-off
        let m = rectangle(10.0, 1.0, 20, 3).unwrap();
        let mut s = DarcySolver::new(
            m,
            &[
                ("left", BoundaryCondition::FixedHead(5.0)),
                ("right", BoundaryCondition::FixedHead(1.0)),
                ("bottom", BoundaryCondition::NoFlux),
                ("top", BoundaryCondition::NoFlux),
            ],
            DarcyOptions::default(),
        )
        .unwrap();
        s.set_uniform_conductivity(2e-5).unwrap();
        s.solve_steady().unwrap();
        for (c, h) in s.head().iter().enumerate() {
            let x = s.mesh().cell_centres[c].x;
            assert!((h - (5.0 - 0.4 * x)).abs() < 1e-12);
        }
        // q = -K dh/dx = 0.4 * 2e-5 = 8e-6 m/s through a 1 m high section
        let out = s.patch_outflow("right").unwrap();
        assert!((out - 8e-6).abs() < 1e-17, "{out}");
        assert!((s.patch_outflow("left").unwrap() + 8e-6).abs() < 1e-17);
        for v in s.darcy_velocity() {
            assert!((v.x - 8e-6).abs() < 1e-15 && v.y.abs() < 1e-15);
        }
    }

    #[test]
    fn two_layer_conductivity_is_flux_continuous() {
        // OpenFOAM reference case (openfoam-v1912.md §3): K = 1 for x < 0.5, 0.1 beyond,
        // h = 1 | 0; the interface head is 1/1.1 and the profile piecewise linear.
        let m = rectangle(1.0, 0.01, 100, 1).unwrap();
        let k: Vec<f64> = m
            .cell_centres
            .iter()
            .map(|c| if c.x < 0.5 { 1.0 } else { 0.1 })
            .collect();
        let mut s = DarcySolver::new(
            m,
            &[
                ("left", BoundaryCondition::FixedHead(1.0)),
                ("right", BoundaryCondition::FixedHead(0.0)),
                ("bottom", BoundaryCondition::NoFlux),
                ("top", BoundaryCondition::NoFlux),
            ],
            DarcyOptions::default(),
        )
        .unwrap();
        s.set_conductivity(&k).unwrap();
        s.solve_steady().unwrap();
        let hm = 1.0 / 1.1;
        for (c, h) in s.head().iter().enumerate() {
            let x = s.mesh().cell_centres[c].x;
            let exact = if x < 0.5 {
                1.0 - (1.0 - hm) * x / 0.5
            } else {
                hm * (1.0 - x) / 0.5
            };
            // OpenFOAM reached 4.5e-11 on this case; we require 1e-12
            assert!((h - exact).abs() < 1e-12, "x={x} h={h} exact={exact}");
        }
    }

    #[test]
    fn factorisation_is_reused() {
        let m = annulus(1.0, 10.0, 20, 32, RingPlacement::VerticesOnCircle).unwrap();
        let bcs = [
            ("tunnel", BoundaryCondition::FixedHead(0.0)),
            ("outer", BoundaryCondition::FixedHead(25.0)),
        ];
        let mut s = DarcySolver::new(m, &bcs, DarcyOptions::default()).unwrap();
        s.solve_steady().unwrap();
        assert_eq!(s.factorisation_counts(), (1, 1, 1));
        let h1 = s.head().to_vec();
        let q1 = s.patch_outflow("tunnel").unwrap();
        // doubling K: new numeric factorisation, same symbolic; same head, double flow
        s.set_uniform_conductivity(2.0).unwrap();
        s.solve_steady().unwrap();
        assert_eq!(s.factorisation_counts(), (1, 2, 2));
        for (a, b) in h1.iter().zip(s.head()) {
            assert!((a - b).abs() < 1e-12);
        }
        let q2 = s.patch_outflow("tunnel").unwrap();
        assert!((q2 / q1 - 2.0).abs() < 1e-12);
        // boundary value change: right-hand side only
        s.set_boundary("outer", BoundaryCondition::FixedHead(50.0)).unwrap();
        s.solve_steady().unwrap();
        assert_eq!(s.factorisation_counts(), (1, 2, 3));
        assert!((s.patch_outflow("tunnel").unwrap() / q1 - 4.0).abs() < 1e-12);
        // transient steps with one dt: one numeric factorisation for all of them
        for _ in 0..3 {
            s.step(0.1).unwrap();
        }
        assert_eq!(s.factorisation_counts(), (1, 3, 6));
        s.step(0.2).unwrap();
        assert_eq!(s.factorisation_counts(), (1, 4, 7));
        // the fill of the RCM-ordered factor stays near the band: ≤ n × (n_θ + 2)
        assert!(s.factor_nnz().unwrap() <= 640 * 34);
    }

    #[test]
    fn errors_are_reported() {
        let m = annulus(1.0, 10.0, 4, 8, RingPlacement::VerticesOnCircle).unwrap();
        let r = DarcySolver::new(
            m.clone(),
            &[("tunnel", BoundaryCondition::FixedHead(0.0))],
            DarcyOptions::default(),
        );
        assert!(matches!(r, Err(CouplingError::MissingBoundaryCondition(p)) if p == "outer"));
        let r = DarcySolver::new(
            m.clone(),
            &[("wall", BoundaryCondition::NoFlux)],
            DarcyOptions::default(),
        );
        assert!(matches!(r, Err(CouplingError::UnknownPatch(_))));
        let mut s = DarcySolver::new(
            m,
            &[
                ("tunnel", BoundaryCondition::NoFlux),
                ("outer", BoundaryCondition::FixedFlux(1.0)),
            ],
            DarcyOptions::default(),
        )
        .unwrap();
        assert!(matches!(s.solve_steady(), Err(CouplingError::NoFixedHead)));
        assert!(s.set_uniform_conductivity(-1.0).is_err());
        assert!(s.set_conductivity(&[1.0; 3]).is_err());
        // transient with only flux boundaries is well posed: storage fills up
        // inflow 1 m/s over the outer perimeter; after 1 s the stored volume equals the inflow
        s.step(1.0).unwrap();
        let perim: f64 = s.mesh().patches[1].faces().map(|f| s.mesh().faces[f].area).sum();
        let stored: f64 = s.head().iter().zip(&s.mesh().cell_volumes).map(|(h, v)| h * v).sum();
        assert!((stored - perim).abs() / perim < 1e-12);
    }

    #[test]
    fn non_orthogonal_mesh_linear_field_recovered() {
        // h = 3 + 0.5 x − 0.2 y is reproduced on the skewed square O-grid when the corrector
        // (with least-squares gradients, exact for linear fields) runs on every face.
        let m = square_with_tunnel(10.0, 1.0, 16, 32, RingPlacement::VerticesOnCircle).unwrap();
        let exact = |p: Vec2| 3.0 + 0.5 * p.x - 0.2 * p.y;
        let opts = DarcyOptions {
            gradient: GradientScheme::LeastSquares,
            correct_boundary: true,
            ..DarcyOptions::default()
        };
        let h: Vec<f64> = m.cell_centres.iter().map(|c| exact(*c)).collect();
        let bcs: Vec<(&str, BoundaryCondition)> = m
            .patches
            .iter()
            .map(|p| (p.name.as_str(), BoundaryCondition::NoFlux))
            .collect();
        let mut s = DarcySolver::new(m.clone(), &bcs, opts).unwrap();
        s.set_head(&h).unwrap();
        // cells that touch the boundary see the no-flux condition in their gradient: skip them
        let mut interior = vec![true; m.n_cells()];
        for f in &m.faces[m.n_internal_faces..] {
            interior[f.owner] = false;
        }
        let mut checked = 0;
        for (c, g) in s.gradient().iter().enumerate() {
            if interior[c] {
                // least squares is exact for a linear field (tolerance 1e-9)
                assert!((g.x - 0.5).abs() < 1e-9 && (g.y + 0.2).abs() < 1e-9, "cell {c}: {g:?}");
                checked += 1;
            }
        }
        assert!(checked > m.n_cells() / 2);
        let q = s.face_discharge();
        // face discharge equals −∇h·n A exactly for a linear field once corrected
        for (fi, f) in m.faces[..m.n_internal_faces].iter().enumerate() {
            if !(interior[f.owner] && interior[f.neighbour.unwrap()]) {
                continue;
            }
            let want = -(0.5 * f.normal.x - 0.2 * f.normal.y) * f.area;
            assert!((q[fi] - want).abs() < 1e-9 * f.area, "face {fi}");
        }
        // without the correction the two-point flux alone is wrong on this mesh
        let two_point: f64 = m.faces[..m.n_internal_faces]
            .iter()
            .map(|f| {
                let d = m.cell_centres[f.neighbour.unwrap()] - m.cell_centres[f.owner];
                let tp =
                    (exact(m.cell_centres[f.neighbour.unwrap()]) - exact(m.cell_centres[f.owner])) / f.normal.dot(&d);
                (tp - (0.5 * f.normal.x - 0.2 * f.normal.y)).abs()
            })
            .fold(0.0, f64::max);
        assert!(two_point > 1e-2, "{two_point}");
    }

    #[test]
    fn transient_conserves_mass_and_reaches_steady_on_skewed_mesh() {
        let m = square_with_tunnel(10.0, 1.0, 12, 32, RingPlacement::FaceCentresOnCircle).unwrap();
        let n = m.n_cells();
        let vol = m.cell_volumes.clone();
        let bcs = [
            ("tunnel", BoundaryCondition::FixedHead(0.0)),
            ("left", BoundaryCondition::FixedHead(25.0)),
            ("right", BoundaryCondition::FixedHead(25.0)),
            ("top", BoundaryCondition::FixedHead(25.0)),
            ("bottom", BoundaryCondition::NoFlux),
        ];
        let mut steady = DarcySolver::new(m.clone(), &bcs, DarcyOptions::default()).unwrap();
        steady.solve_steady().unwrap();
        let mut s = DarcySolver::new(m, &bcs, DarcyOptions::default()).unwrap();
        let ss = 1e-2;
        s.set_storage(&vec![ss; n]).unwrap();
        let dt = 0.5;
        for step in 0..400 {
            let h0 = s.head().to_vec();
            s.step(dt).unwrap();
            if step < 5 {
                // storage change = net inflow over the step (the corrector tolerance, 1e-9 m,
                // bounds the imbalance)
                let stored: f64 = s
                    .head()
                    .iter()
                    .zip(&h0)
                    .zip(&vol)
                    .map(|((h1, h0), v)| ss * v * (h1 - h0) / dt)
                    .sum();
                let out: f64 = s.patch_outflows().iter().map(|(_, q)| q).sum();
                assert!((stored + out).abs() < 1e-7 * out.abs().max(1.0), "{stored} {out}");
            }
        }
        let err = s
            .head()
            .iter()
            .zip(steady.head())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // after 200 s (many diffusion times, D = 100 m²/s over 10 m) the transient is steady
        assert!(err < 1e-8, "{err}");
    }
}
