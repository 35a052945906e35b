//! What the discretisation needs of the mesh alone, computed once per solver: per face the two-point
//! coefficient δ, the non-orthogonal correction vector k = n − δd, the linear interpolation weight and the
//! normal distances, and the weights of the cell-gradient scheme (Gauss linear or least squares).

use super::GradientScheme;
use crate::mesh::{FvMesh, FvVector};

pub(super) struct Geometry<V: FvVector> {
    /// 1/max(n·d, 0.05|d|) per face (boundary: centre to face centre)
    pub(super) delta: Vec<f64>,
    /// non-orthogonal correction vector per face
    pub(super) corr: Vec<V>,
    /// linear weight of the owner per internal face
    pub(super) w: Vec<f64>,
    /// normal distances owner→face and face→neighbour (internal faces)
    pub(super) dp: Vec<f64>,
    pub(super) dn: Vec<f64>,
    pub(super) non_orthogonal: bool,
    pub(super) boundary_non_orthogonal: bool,
    /// owner and neighbour of each internal face (compact, for the per-sweep face loops)
    pub(super) pn: Vec<[u32; 2]>,
    /// gradient weights: the cell gradient is Σ over faces of `grad_p[f]·s_f` on the owner and
    /// `grad_n[f]·s_f` on the neighbour, with `s_f` the face's scalar (least squares: the head
    /// difference N − P, or boundary − P; Gauss: the interpolated face head); `grad_p` per face,
    /// `grad_n` per internal face
    pub(super) grad_p: Vec<V>,
    pub(super) grad_n: Vec<V>,
    /// owner and area of every face (the plane mesh's are copies; a 3D mesh's areas are its area vectors' lengths)
    pub(super) owner: Vec<usize>,
    pub(super) area: Vec<f64>,
    /// the patches the solution sees, in patch order: every patch but OpenFOAM's `empty` ones
    pub(super) patches: Vec<usize>,
    /// per face: not on an `empty` patch
    seen: Vec<bool>,
}

impl<V: FvVector> Geometry<V> {
    /// The geometry of `mesh` and the weights of `gradient`, with `flux_faces` the boundary faces whose condition is
    /// a flux (see [`Geometry::set_gradient_weights`]).
    pub(super) fn new<M: FvMesh<V = V>>(mesh: &M, gradient: GradientScheme, flux_faces: &[bool]) -> Geometry<V> {
        let nf = mesh.n_faces();
        let nif = mesh.n_internal_faces();
        let patches: Vec<usize> = (0..mesh.n_patches()).filter(|&p| !mesh.patch_is_empty(p)).collect();
        // the faces the solution sees: the internal ones and those of the patches above
        let mut seen = vec![true; nf];
        for p in (0..mesh.n_patches()).filter(|&p| mesh.patch_is_empty(p)) {
            mesh.patch_faces(p).for_each(|f| seen[f] = false);
        }
        let mut g = Geometry {
            delta: vec![0.0; nf],
            corr: vec![V::zeros(); nf],
            w: vec![0.5; nif],
            dp: vec![0.0; nif],
            dn: vec![0.0; nif],
            non_orthogonal: false,
            boundary_non_orthogonal: false,
            pn: Vec::with_capacity(nif),
            grad_p: Vec::with_capacity(nf),
            grad_n: Vec::with_capacity(nif),
            owner: (0..nf).map(|f| mesh.owner(f)).collect(),
            area: (0..nf).map(|f| mesh.face_area(f)).collect(),
            patches,
            seen: Vec::new(),
        };
        for fi in (0..nf).filter(|&f| seen[f]) {
            let (owner, nbr, normal, centre) = (
                mesh.owner(fi),
                mesh.neighbour(fi),
                mesh.face_normal(fi),
                mesh.face_centre(fi),
            );
            let xp = mesh.cell_centre(owner);
            let d = match nbr {
                Some(nb) => mesh.cell_centre(nb) - xp,
                None => centre - xp,
            };
            let nd = normal.dot(&d);
            let delta = 1.0 / nd.max(0.05 * d.norm());
            g.delta[fi] = delta;
            let k = normal - d * delta;
            if k.norm() > 1e-10 {
                if nbr.is_some() {
                    g.non_orthogonal = true;
                } else {
                    g.boundary_non_orthogonal = true;
                }
            }
            g.corr[fi] = k;
            if let Some(nb) = nbr {
                let dp = normal.dot(&(centre - xp)).abs();
                let dn = normal.dot(&(mesh.cell_centre(nb) - centre)).abs();
                g.dp[fi] = dp;
                g.dn[fi] = dn;
                g.w[fi] = dn / (dp + dn);
                g.pn.push([owner as u32, nb as u32]);
            }
        }
        g.seen = seen;
        g.set_gradient_weights(mesh, gradient, flux_faces);
        g
    }

    /// The cell-gradient weights `grad_p`, `grad_n` for `gradient`, with `flux_faces` the boundary faces whose
    /// condition is a flux (by face index; empty: none).
    ///
    /// Least squares fits the gradient to the head differences along the centre-to-centre vectors `d` (to the
    /// face centre on the boundary). A flux face does not know its face head: what it knows is the normal
    /// derivative, so its row is the normal part of `d`, `(n·d) n`, whose head difference `(n·d) ∂h/∂n` the
    /// flux gives (zero without flux). With `d` itself the fit read a face head equal to the cell's (or the
    /// flux-extrapolated one) where the face centre lies beside the cell centre, which on tetrahedra beside an
    /// impermeable wall put a first-order error in the wall cells' gradients, and through the deferred
    /// correction in their heads. Where `d` is along `n` (orthogonal boundary faces) the two rows are the same
    /// and `d` is kept as it is, bit for bit.
    pub(super) fn set_gradient_weights<M: FvMesh<V = V>>(
        &mut self,
        mesh: &M,
        gradient: GradientScheme,
        flux_faces: &[bool],
    ) {
        let nf = mesh.n_faces();
        let seen = &self.seen;
        self.grad_p.clear();
        self.grad_n.clear();
        let is_flux = |f: usize| flux_faces.get(f).copied().unwrap_or(false);
        // the least-squares row of each face
        let row = |fi: usize| -> V {
            let owner = mesh.owner(fi);
            match mesh.neighbour(fi) {
                Some(nb) => mesh.cell_centre(nb) - mesh.cell_centre(owner),
                None => {
                    let d = mesh.face_centre(fi) - mesh.cell_centre(owner);
                    if is_flux(fi) {
                        let n = mesh.face_normal(fi);
                        let dn = n * n.dot(&d);
                        if (d - dn).norm() > 1e-10 * d.norm() {
                            return dn;
                        }
                    }
                    d
                }
            }
        };
        let mut ls_inverse: Vec<V::Tensor> = Vec::new();
        if gradient == GradientScheme::LeastSquares {
            let mut mats = vec![V::tensor_zeros(); mesh.n_cells()];
            // the directions only `empty` patches bound: their unit tensor keeps the least-squares matrix regular
            // and gives no gradient along them (their faces' centre vectors have no component there)
            let empty = mesh.empty_directions();
            if !empty.is_empty() {
                let mut t = V::tensor_zeros();
                empty.iter().for_each(|e| t += e.outer());
                mats.iter_mut().for_each(|m| *m += t);
            }
            for fi in (0..nf).filter(|&f| seen[f]) {
                let d = row(fi);
                let dd = d.outer() / d.norm_squared();
                mats[mesh.owner(fi)] += dd;
                if let Some(nb) = mesh.neighbour(fi) {
                    mats[nb] += dd;
                }
            }
            // per cell: the inverse of the least-squares normal matrix Σ d dᵀ/|d|² over its faces
            // (zero where it is singular)
            ls_inverse = mats.iter().map(V::inverse_or_zeros).collect();
        }
        let volumes = mesh.cell_volumes();
        for (fi, &seen) in seen.iter().enumerate() {
            let (owner, nbr) = (mesh.owner(fi), mesh.neighbour(fi));
            let (gp, gn) = if !seen {
                (V::zeros(), V::zeros())
            } else {
                match gradient {
                    GradientScheme::LeastSquares => {
                        let d = row(fi);
                        let e = d / d.norm_squared();
                        (
                            ls_inverse[owner] * e,
                            nbr.map(|nb| ls_inverse[nb] * e).unwrap_or(V::zeros()),
                        )
                    }
                    GradientScheme::Gauss => {
                        let s = mesh.face_normal(fi) * mesh.face_area(fi);
                        (s / volumes[owner], nbr.map(|nb| -s / volumes[nb]).unwrap_or(V::zeros()))
                    }
                }
            };
            self.grad_p.push(gp);
            if nbr.is_some() {
                self.grad_n.push(gn);
            }
        }
    }
}
