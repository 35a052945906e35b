//! Built-in 3D meshes: the extrusion of any 2D [`Mesh`] into layers, and the box and the
//! square-with-tunnel block made that way.

use super::{Mesh3, Patch3, Vec3};
use crate::mesh::{rectangle, square_with_tunnel, Mesh, RingPlacement};
use crate::CouplingError;

/// One face as it is collected: its points, owner and (internal faces) neighbour.
struct RawFace {
    points: Vec<usize>,
    owner: usize,
    neighbour: Option<usize>,
}

/// `mesh` extruded along z into `nz` equal layers from `z0` to `z0 + depth` (the 2D mesh's own
/// thickness is not used).
///
/// * Point `i` of the 2D mesh at level `k` (`z0 + k·depth/nz`) is point `k·n_points + i`; cell `c`
///   of layer `k` is cell `k·n_cells + c`, so with one layer cell `c` stays cell `c`.
/// * Internal faces in upper-triangular order (sorted by owner, then neighbour): the side faces of
///   the 2D internal faces in every layer and the faces between layers.
/// * Patches: the 2D mesh's patches in order (each one's side faces, layer by layer), then `back`
///   (the faces at `z0`) and `front` (at `z0 + depth`), all of type `patch`.
pub fn extrude(mesh: &Mesh, z0: f64, depth: f64, nz: usize, back: &str, front: &str) -> Result<Mesh3, CouplingError> {
    if !(depth > 0.0 && depth.is_finite() && z0.is_finite() && nz >= 1) {
        return Err(CouplingError::Mesh(format!(
            "extrude needs a finite z0, a positive finite depth and nz >= 1 (got z0={z0}, depth={depth}, nz={nz})"
        )));
    }
    if back == front || mesh.patches.iter().any(|p| p.name == back || p.name == front) {
        return Err(CouplingError::Mesh(format!(
            "extrude: the patch names `{back}` and `{front}` must differ from each other and from the 2D patches"
        )));
    }
    let (np, nc) = (mesh.points.len(), mesh.n_cells());
    let mut points = Vec::with_capacity(np * (nz + 1));
    for k in 0..=nz {
        let z = z0 + depth * k as f64 / nz as f64;
        points.extend(mesh.points.iter().map(|p| Vec3::new(p.x, p.y, z)));
    }
    // the side face of 2D face `f` in layer `k`: (a, b) in the owner's counter-clockwise order,
    // so this quad's normal is the 2D normal
    let side = |f: usize, k: usize| {
        let [a, b] = mesh.faces[f].vertices;
        vec![k * np + a, k * np + b, (k + 1) * np + b, (k + 1) * np + a]
    };
    let mut internal = Vec::new();
    for k in 0..nz {
        for (f, face) in mesh.faces[..mesh.n_internal_faces].iter().enumerate() {
            internal.push(RawFace {
                points: side(f, k),
                owner: k * nc + face.owner,
                neighbour: face.neighbour.map(|n| k * nc + n),
            });
        }
        if k + 1 < nz {
            for (c, l) in mesh.cell_vertices.iter().enumerate() {
                // counter-clockwise seen from +z: from layer k up to layer k + 1
                internal.push(RawFace {
                    points: l.iter().map(|&v| (k + 1) * np + v).collect(),
                    owner: k * nc + c,
                    neighbour: Some((k + 1) * nc + c),
                });
            }
        }
    }
    internal.sort_by_key(|r| (r.owner, r.neighbour));
    let mut faces: Vec<Vec<usize>> = Vec::new();
    let mut owner = Vec::new();
    let mut neighbour = Vec::new();
    for r in internal {
        faces.push(r.points);
        owner.push(r.owner);
        neighbour.extend(r.neighbour);
    }
    let mut patches = Vec::new();
    for p in &mesh.patches {
        let start = faces.len();
        for k in 0..nz {
            for f in p.faces() {
                faces.push(side(f, k));
                owner.push(k * nc + mesh.faces[f].owner);
            }
        }
        patches.push(Patch3::new(&p.name, start, faces.len() - start));
    }
    patches.push(Patch3::new(back, faces.len(), nc));
    for (c, l) in mesh.cell_vertices.iter().enumerate() {
        faces.push(l.iter().rev().copied().collect());
        owner.push(c);
    }
    patches.push(Patch3::new(front, faces.len(), nc));
    for (c, l) in mesh.cell_vertices.iter().enumerate() {
        faces.push(l.iter().map(|&v| nz * np + v).collect());
        owner.push((nz - 1) * nc + c);
    }
    Ok(Mesh3::new(points, &faces, owner, neighbour, patches, nz * nc)?)
}

/// The box `[0, lx] × [0, ly] × [0, lz]` of `nx × ny × nz` hexahedra, with the patches named as
/// the 2D [`rectangle`]'s and the project's blockMesh cases name them: `left` (x = 0), `right`
/// (x = lx), `bottom` (y = 0), `top` (y = ly), then `back` (z = 0) and `front` (z = lz).
pub fn box_mesh(lx: f64, ly: f64, lz: f64, nx: usize, ny: usize, nz: usize) -> Result<Mesh3, CouplingError> {
    if !(lz > 0.0 && lz.is_finite()) {
        return Err(CouplingError::Mesh(format!(
            "box_mesh needs a positive finite lz (got {lz})"
        )));
    }
    extrude(&rectangle(lx, ly, nx, ny)?, 0.0, lz, nz, "back", "front")
}

/// The study's square block (half-width `a`, centred on the z axis) with a cylindrical tunnel of
/// radius `r0` along z: the 2D [`square_with_tunnel`] extruded from z = 0 to `depth` in `nz`
/// layers. Patches `tunnel`, `left`, `right`, `top`, `bottom` (as the 2D mesh), `back` (z = 0),
/// `front` (z = depth).
pub fn square_with_tunnel_3d(
    a: f64,
    r0: f64,
    n_r: usize,
    n_theta: usize,
    placement: RingPlacement,
    depth: f64,
    nz: usize,
) -> Result<Mesh3, CouplingError> {
    extrude(
        &square_with_tunnel(a, r0, n_r, n_theta, placement)?,
        0.0,
        depth,
        nz,
        "back",
        "front",
    )
}
