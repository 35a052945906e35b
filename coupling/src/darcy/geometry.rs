//! What the discretisation needs of the mesh alone, computed once per solver: per face the two-point
//! coefficient δ, the non-orthogonal correction vector k = n − δd, the linear interpolation weight and the
//! normal distances, and the weights of the cell-gradient scheme (Gauss linear or least squares).

use super::GradientScheme;
use crate::mesh::{Mesh, Vec2};

pub(super) struct Geometry {
    /// 1/max(n·d, 0.05|d|) per face (boundary: centre to face centre)
    pub(super) delta: Vec<f64>,
    /// non-orthogonal correction vector per face
    pub(super) corr: Vec<Vec2>,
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
    pub(super) grad_p: Vec<Vec2>,
    pub(super) grad_n: Vec<Vec2>,
}

impl Geometry {
    pub(super) fn new(mesh: &Mesh, gradient: GradientScheme) -> Geometry {
        let nf = mesh.n_faces();
        let mut g = Geometry {
            delta: vec![0.0; nf],
            corr: vec![Vec2::zeros(); nf],
            w: vec![0.5; mesh.n_internal_faces],
            dp: vec![0.0; mesh.n_internal_faces],
            dn: vec![0.0; mesh.n_internal_faces],
            non_orthogonal: false,
            boundary_non_orthogonal: false,
            pn: Vec::with_capacity(mesh.n_internal_faces),
            grad_p: Vec::with_capacity(nf),
            grad_n: Vec::with_capacity(mesh.n_internal_faces),
        };
        let mut mats = vec![nalgebra::Matrix2::<f64>::zeros(); mesh.n_cells()];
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
            let dd = d * d.transpose() / d.norm_squared();
            mats[f.owner] += dd;
            if let Some(nb) = f.neighbour {
                mats[nb] += dd;
                let dp = f.normal.dot(&(f.centre - xp)).abs();
                let dn = f.normal.dot(&(mesh.cell_centres[nb] - f.centre)).abs();
                g.dp[fi] = dp;
                g.dn[fi] = dn;
                g.w[fi] = dn / (dp + dn);
                g.pn.push([f.owner as u32, nb as u32]);
            }
        }
        // per cell: the inverse of the least-squares normal matrix Σ d dᵀ/|d|² over its faces
        // (zero where it is singular)
        let ls_inverse: Vec<nalgebra::Matrix2<f64>> = mats
            .iter()
            .map(|m| m.try_inverse().unwrap_or_else(nalgebra::Matrix2::zeros))
            .collect();
        for f in &mesh.faces {
            let (gp, gn) = match gradient {
                GradientScheme::LeastSquares => {
                    let d = match f.neighbour {
                        Some(nb) => mesh.cell_centres[nb] - mesh.cell_centres[f.owner],
                        None => f.centre - mesh.cell_centres[f.owner],
                    };
                    let e = d / d.norm_squared();
                    (
                        ls_inverse[f.owner] * e,
                        f.neighbour.map(|nb| ls_inverse[nb] * e).unwrap_or_default(),
                    )
                }
                GradientScheme::Gauss => {
                    let s = f.normal * f.area;
                    (
                        s / mesh.cell_volumes[f.owner],
                        f.neighbour.map(|nb| -s / mesh.cell_volumes[nb]).unwrap_or_default(),
                    )
                }
            };
            g.grad_p.push(gp);
            if f.neighbour.is_some() {
                g.grad_n.push(gn);
            }
        }
        g
    }
}
