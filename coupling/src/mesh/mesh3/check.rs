//! The checks [`Mesh3::new`] makes, each naming the part, the entry and what is wrong.

use super::{Mesh3, Mesh3Error, Part, Patch3, Vec3};

type R = Result<(), Mesh3Error>;

fn err(part: Part, index: usize, message: String) -> R {
    Err(Mesh3Error::new(part, Some(index), message))
}

/// Sizes, ranges and orders: finite points; faces of at least 3 distinct points in range; one owner
/// per face and one neighbour per internal face, in range, owner < neighbour; patches that follow
/// each other from the first boundary face to the last face; every cell with at least 4 faces.
pub(super) fn topology(
    points: &[Vec3],
    faces: &[Vec<usize>],
    owner: &[usize],
    neighbour: &[usize],
    patches: &[Patch3],
    n_cells: usize,
) -> R {
    if let Some(p) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return err(
            Part::Points,
            p,
            format!("point {p} is not finite: {:?}", points[p].as_slice()),
        );
    }
    faces_in_range(faces, points.len())?;
    if owner.len() != faces.len() {
        return Err(Mesh3Error::new(
            Part::Owner,
            None,
            format!("{} owner entries for {} faces", owner.len(), faces.len()),
        ));
    }
    if neighbour.len() > faces.len() {
        return Err(Mesh3Error::new(
            Part::Neighbour,
            None,
            format!("{} neighbour entries but only {} faces", neighbour.len(), faces.len()),
        ));
    }
    if let Some(f) = owner.iter().position(|&c| c >= n_cells) {
        return err(
            Part::Owner,
            f,
            format!("face {f}: owner {} out of range 0..{n_cells}", owner[f]),
        );
    }
    for (f, &nb) in neighbour.iter().enumerate() {
        if nb >= n_cells {
            return err(
                Part::Neighbour,
                f,
                format!("face {f}: neighbour {nb} out of range 0..{n_cells}"),
            );
        }
        if nb <= owner[f] {
            return err(
                Part::Neighbour,
                f,
                format!(
                    "internal face {f} is not ordered: its owner {} is not below its neighbour {nb}",
                    owner[f]
                ),
            );
        }
    }
    patches_in_order(patches, neighbour.len(), faces.len())?;
    let mut count = vec![0usize; n_cells];
    for &c in owner.iter().chain(neighbour) {
        count[c] += 1;
    }
    if let Some(c) = count.iter().position(|&k| k < 4) {
        return err(
            Part::Cells,
            c,
            format!("cell {c} has {} faces (a polyhedron needs at least 4)", count[c]),
        );
    }
    Ok(())
}

/// Every face has at least 3 points, each in range and none repeated.
fn faces_in_range(faces: &[Vec<usize>], n_points: usize) -> R {
    for (f, pts) in faces.iter().enumerate() {
        if pts.len() < 3 {
            return err(
                Part::Faces,
                f,
                format!("face {f} has {} points (at least 3 needed)", pts.len()),
            );
        }
        if let Some(&p) = pts.iter().find(|&&p| p >= n_points) {
            return err(
                Part::Faces,
                f,
                format!("face {f} refers to point {p}, which does not exist (0..{n_points})"),
            );
        }
        let mut sorted = pts.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return err(Part::Faces, f, format!("face {f} repeats point {}", w[0]));
        }
    }
    Ok(())
}

/// The patches follow each other from `n_internal` to `n_faces`.
fn patches_in_order(patches: &[Patch3], n_internal: usize, n_faces: usize) -> R {
    let mut next = n_internal;
    for (i, p) in patches.iter().enumerate() {
        if p.start != next {
            return err(
                Part::Patches,
                i,
                format!(
                    "patch `{}` starts at face {} but face {next} is expected",
                    p.name, p.start
                ),
            );
        }
        next = p.start.saturating_add(p.size);
        if next > n_faces {
            return err(
                Part::Patches,
                i,
                format!("patch `{}` runs past the {n_faces} faces", p.name),
            );
        }
    }
    if next != n_faces {
        return Err(Mesh3Error::new(
            Part::Patches,
            None,
            format!("the patches cover faces {n_internal}..{next}, not all boundary faces up to {n_faces}"),
        ));
    }
    Ok(())
}

/// Every cell is topologically closed: each edge of its faces, with the faces oriented outward
/// (owner: as stored; neighbour: reversed), is used by exactly two of them, once in each
/// direction (OpenFOAM's `checkCellsZipUp`, plus the orientation).
pub(super) fn closed_cells(m: &Mesh3) -> R {
    let mut edges: Vec<(usize, usize, bool)> = Vec::new();
    for c in 0..m.n_cells() {
        edges.clear();
        for &f in m.cell_faces(c) {
            let pts = m.face(f);
            let outward = m.owner[f] == c;
            for i in 0..pts.len() {
                let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                // the direction the edge runs in the outward-oriented face
                let forward = (a < b) == outward;
                edges.push((a.min(b), a.max(b), forward));
            }
        }
        edges.sort_unstable();
        let mut i = 0;
        while i < edges.len() {
            let (a, b, _) = edges[i];
            let j = i + edges[i..].iter().take_while(|e| (e.0, e.1) == (a, b)).count();
            let group = &edges[i..j];
            if group.len() != 2 {
                return err(
                    Part::Cells,
                    c,
                    format!(
                        "cell {c} is not closed: its edge ({a}, {b}) is used by {} of its faces (2 needed)",
                        group.len()
                    ),
                );
            }
            if group[0].2 == group[1].2 {
                return err(
                    Part::Cells,
                    c,
                    format!(
                        "cell {c}: two of its faces run along edge ({a}, {b}) in the same direction (a face \
                         is oriented the wrong way for its owner and neighbour)"
                    ),
                );
            }
            i = j;
        }
    }
    Ok(())
}

/// No face of zero (or non-finite) area, no cell of zero, negative or non-finite volume (zero:
/// below 1e-12 of the cube of its mean face size).
pub(super) fn geometry(m: &Mesh3) -> R {
    for f in 0..m.n_faces() {
        let a = m.face_area(f);
        if !(a > 0.0 && a.is_finite()) {
            return err(
                Part::Faces,
                f,
                format!("face {f} has zero area ({a}): its points are collinear"),
            );
        }
    }
    for c in 0..m.n_cells() {
        let v = m.cell_volumes[c];
        let faces = m.cell_faces(c);
        let size = (faces.iter().map(|&f| m.face_area(f)).sum::<f64>() / faces.len() as f64).sqrt();
        if !v.is_finite() || v <= 1e-12 * size.powi(3) {
            let why = if v < 0.0 { " (its faces point inward)" } else { "" };
            return err(
                Part::Cells,
                c,
                format!("cell {c} has zero or negative volume ({v:e} m³){why}"),
            );
        }
    }
    Ok(())
}
