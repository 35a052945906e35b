//! Gmsh volume meshes (tetrahedra, hexahedra, prisms, pyramids; first order) into a [`Mesh3`]:
//! [`read_msh_3d`], [`parse_msh_3d`].
//!
//! * Cells: every distinct 4-node tetrahedron, 8-node hexahedron, 6-node prism and 5-node pyramid,
//!   in file order (an element listed again, as Gmsh writes one per physical volume, is merged).
//!   Their faces come from Gmsh's node ordering; an element numbered in mirror image (negative
//!   volume) has its faces turned, as its volume is what it is whatever the numbering.
//! * Points: the nodes the cells use, in file order.
//! * Faces: a face of two elements (the same nodes) is one internal face, owned by the lower cell
//!   and pointing to the higher; the two must see it in opposite directions (otherwise the elements
//!   overlap), and a face of three elements is an error. Internal faces are in upper-triangular
//!   order (by owner, then neighbour).
//! * Patches: a boundary face that a triangle or quadrilateral of a physical surface covers goes to
//!   that surface's patch, named by `$PhysicalNames` of dimension 2 (`patch<tag>` when unnamed), in
//!   ascending tag order; the other boundary faces go to `defaultFaces` (gmshToFoam's name), listed
//!   last. Physical surfaces on internal faces make no patch. All patches have type `patch`.
//! * Errors name the file and the element's line (ASCII) or byte offset (binary): an unknown node,
//!   an element repeating a node, a zero-volume element, second-order or other unsupported element
//!   types (named), faces of three elements, and what [`Mesh3::new`] finds.

use super::{element_nodes, read_sections, Cur, Raw, ReadError, R};
use crate::mesh::mesh3::geometry::face_centre_and_area;
use crate::mesh::mesh3::{Mesh3, Part, Patch3, Vec3};
use crate::mesh::openfoam_format::{read_file, Location};
use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::Path;

/// The faces of each element type (by its node count), ordered so that their normals point out of
/// an element numbered as Gmsh's reference element.
fn element_faces(n_nodes: usize) -> &'static [&'static [usize]] {
    match n_nodes {
        4 => &[&[0, 2, 1], &[0, 1, 3], &[0, 3, 2], &[1, 2, 3]],
        5 => &[&[0, 3, 2, 1], &[0, 1, 4], &[1, 2, 4], &[2, 3, 4], &[3, 0, 4]],
        6 => &[&[0, 2, 1], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]],
        _ => &[
            &[0, 3, 2, 1],
            &[4, 5, 6, 7],
            &[0, 1, 5, 4],
            &[1, 2, 6, 5],
            &[2, 3, 7, 6],
            &[3, 0, 4, 7],
        ],
    }
}

/// Read a `.msh` file (2.2 ASCII, 4.1 ASCII or binary) of tetrahedra, hexahedra, prisms and
/// pyramids as a [`Mesh3`] (see the [module docs](crate::mesh::gmsh::volume)).
pub fn read_msh_3d(path: &Path) -> Result<Mesh3, ReadError> {
    let data = read_file(path)?;
    parse_msh_3d(&data, &path.display().to_string())
}

/// [`read_msh_3d`] from memory; `file` names the data in error messages.
pub fn parse_msh_3d(data: &[u8], file: &str) -> Result<Mesh3, ReadError> {
    let (cur, raw) = read_sections(data, file, true)?;
    build_volume(&cur, &raw)
}

/// A face of an element: its points (outward), its cell.
struct ElementFace {
    points: Vec<usize>,
    cell: usize,
}

/// The sorted points of a face of 3 or 4 points, padded: the same key for the same face.
fn face_key(points: &[usize]) -> [usize; 4] {
    let mut k = [usize::MAX; 4];
    k[..points.len()].copy_from_slice(points);
    k.sort_unstable();
    k
}

/// Where `at` is, in words: `line N` or `byte N`.
fn place(cur: &Cur, at: usize) -> String {
    match cur.err(at, "").location {
        Location::Line(l) => format!("line {l}"),
        Location::Byte(b) => format!("byte {b}"),
        Location::Whole => "the file".into(),
    }
}

/// `b` runs through the same points as `a` in the opposite direction.
fn reversed(a: &[usize], b: &[usize]) -> bool {
    let n = a.len();
    match b.iter().position(|&p| p == a[0]) {
        Some(j) if b.len() == n => (0..n).all(|i| a[i] == b[(j + n - i) % n]),
        _ => false,
    }
}

fn build_volume(cur: &Cur, raw: &Raw) -> R<Mesh3> {
    let mut seen = HashSet::new();
    let mut elements: Vec<(Vec<usize>, usize)> = Vec::new();
    for (tags, at) in &raw.solids {
        if let Some(idx) = element_nodes(cur, raw, tags, *at, &mut seen)? {
            elements.push((idx, *at));
        }
    }
    if elements.is_empty() {
        return Err(cur.err(
            cur.data.len(),
            "no tetrahedra, hexahedra, prisms or pyramids in the mesh (a plane mesh is read by `read_msh`)",
        ));
    }
    // the used nodes, in file order
    let mut map = vec![usize::MAX; raw.coords.len()];
    for (e, _) in &elements {
        for &v in e {
            map[v] = 0;
        }
    }
    let mut points = Vec::new();
    for (v, m) in map.iter_mut().enumerate() {
        if *m == 0 {
            *m = points.len();
            points.push(Vec3::from(raw.coords[v]));
        }
    }
    let mut faces = Vec::new();
    for (c, (e, at)) in elements.iter().enumerate() {
        let nodes: Vec<usize> = e.iter().map(|&v| map[v]).collect();
        oriented_faces(cur, &points, &nodes, c, *at, &mut faces)?;
    }
    let cell_at: Vec<usize> = elements.iter().map(|(_, at)| *at).collect();
    let (internal, boundary) = pair_faces(cur, faces, &cell_at)?;
    assemble(cur, raw, &map, points, internal, boundary, &cell_at)
}

/// The faces of element `cell` (its `nodes` as point indices, read at `at`), turned outward: an
/// element numbered in mirror image has all of them reversed; a zero-volume element is an error.
fn oriented_faces(
    cur: &Cur,
    points: &[Vec3],
    nodes: &[usize],
    cell: usize,
    at: usize,
    out: &mut Vec<ElementFace>,
) -> R<()> {
    let local: Vec<Vec<usize>> = element_faces(nodes.len())
        .iter()
        .map(|f| f.iter().map(|&i| nodes[i]).collect())
        .collect();
    // the volume by the divergence theorem over the faces (any reference point: the faces close)
    let mut vol3 = 0.0;
    for f in &local {
        let (c, s) = face_centre_and_area(points, f);
        vol3 += s.dot(&(c - points[nodes[0]]));
    }
    let (mut lo, mut hi) = (points[nodes[0]], points[nodes[0]]);
    for &v in nodes {
        lo = lo.inf(&points[v]);
        hi = hi.sup(&points[v]);
    }
    let size = (hi - lo).max();
    if !vol3.is_finite() || vol3.abs() <= 3e-12 * size.powi(3) {
        return Err(cur.err(at, format!("element has zero or non-finite volume ({:e})", vol3 / 3.0)));
    }
    for mut f in local {
        if vol3 < 0.0 {
            f.reverse();
        }
        out.push(ElementFace { points: f, cell });
    }
    Ok(())
}

/// The element faces paired: internal faces (points as the owner sees them, owner, neighbour) in
/// upper-triangular order, and the unpaired (boundary) faces in element order.
#[allow(clippy::type_complexity)]
fn pair_faces(
    cur: &Cur,
    faces: Vec<ElementFace>,
    cell_at: &[usize],
) -> R<(Vec<(Vec<usize>, usize, usize)>, Vec<ElementFace>)> {
    let mut by_key: HashMap<[usize; 4], usize> = HashMap::with_capacity(faces.len());
    let mut partner = vec![usize::MAX; faces.len()];
    for (i, f) in faces.iter().enumerate() {
        let Some(&j) = by_key.get(&face_key(&f.points)) else {
            by_key.insert(face_key(&f.points), i);
            continue;
        };
        if partner[j] != usize::MAX {
            return Err(cur.err(
                cell_at[f.cell],
                format!(
                    "a face of this element is also a face of two other elements (points {:?})",
                    f.points
                ),
            ));
        }
        if !reversed(&faces[j].points, &f.points) {
            return Err(cur.err(
                cell_at[f.cell],
                format!(
                    "this element and the one at {} overlap: their shared face (points {:?}) points the same way \
                     out of both",
                    place(cur, cell_at[faces[j].cell]),
                    f.points
                ),
            ));
        }
        partner[j] = i;
        partner[i] = j;
    }
    let mut internal = Vec::new();
    let mut boundary = Vec::new();
    for (i, f) in faces.iter().enumerate() {
        match partner[i] {
            usize::MAX => {}
            j if j > i => {
                let g = &faces[j];
                let (o, n) = (f.cell.min(g.cell), f.cell.max(g.cell));
                let pts = if f.cell == o {
                    f.points.clone()
                } else {
                    g.points.clone()
                };
                internal.push((pts, o, n));
            }
            _ => continue,
        }
    }
    for (i, f) in faces.into_iter().enumerate() {
        if partner[i] == usize::MAX {
            boundary.push(f);
        }
    }
    internal.sort_by_key(|(_, o, n)| (*o, *n));
    Ok((internal, boundary))
}

/// The patches (by physical surface, then `defaultFaces`) and the [`Mesh3`].
fn assemble(
    cur: &Cur,
    raw: &Raw,
    map: &[usize],
    points: Vec<Vec3>,
    internal: Vec<(Vec<usize>, usize, usize)>,
    mut boundary: Vec<ElementFace>,
    cell_at: &[usize],
) -> R<Mesh3> {
    // the physical surface of each face of the surface elements, by its (point) key
    let mut face_phys: HashMap<[usize; 4], i64> = HashMap::new();
    for (tags, phys, _) in &raw.faces {
        let Some(p) = phys else { continue };
        let idx: Option<Vec<usize>> = tags
            .iter()
            .map(|t| raw.node_index.get(t).map(|&v| map[v]).filter(|&v| v != usize::MAX))
            .collect();
        if let Some(idx) = idx {
            face_phys.entry(face_key(&idx)).or_insert(*p);
        }
    }
    let phys: Vec<Option<i64>> = boundary
        .iter()
        .map(|f| face_phys.get(&face_key(&f.points)).copied())
        .collect();
    let (names, patch_of) = patch_names(raw, &phys);
    let mut order: Vec<usize> = (0..boundary.len()).collect();
    order.sort_by_key(|&i| (patch_of[i], boundary[i].cell));
    let n_internal = internal.len();
    let mut faces = Vec::with_capacity(n_internal + boundary.len());
    let mut owner = Vec::with_capacity(faces.capacity());
    let mut neighbour = Vec::with_capacity(n_internal);
    for (pts, o, n) in internal {
        faces.push(pts);
        owner.push(o);
        neighbour.push(n);
    }
    let mut patches: Vec<Patch3> = names.iter().map(|n| Patch3::new(n, 0, 0)).collect();
    for &i in &order {
        let p = &mut patches[patch_of[i]];
        if p.size == 0 {
            p.start = faces.len();
        }
        p.size += 1;
        faces.push(std::mem::take(&mut boundary[i].points));
        owner.push(boundary[i].cell);
    }
    Mesh3::new(points, &faces, owner, neighbour, patches, cell_at.len()).map_err(|e| match (e.part, e.index) {
        (Part::Cells, Some(c)) => cur.err(cell_at[c], e.message),
        _ => ReadError::new(cur.file, Location::Whole, e.message),
    })
}

/// The patch names (physical surfaces in ascending tag order, then `defaultFaces` if a face has no
/// physical surface) and each boundary face's patch.
fn patch_names(raw: &Raw, phys: &[Option<i64>]) -> (Vec<String>, Vec<usize>) {
    let tags: BTreeSet<i64> = phys.iter().flatten().copied().collect();
    let mut names: Vec<String> = Vec::new();
    let mut tag_patch: HashMap<i64, usize> = HashMap::new();
    for t in &tags {
        let name = raw.names.get(&(2, *t)).cloned().unwrap_or_else(|| format!("patch{t}"));
        let i = names.iter().position(|n| *n == name).unwrap_or_else(|| {
            names.push(name);
            names.len() - 1
        });
        tag_patch.insert(*t, i);
    }
    let default = if phys.iter().any(Option::is_none) {
        names.iter().position(|n| n == "defaultFaces").unwrap_or_else(|| {
            names.push("defaultFaces".into());
            names.len() - 1
        })
    } else {
        usize::MAX
    };
    let patch_of = phys
        .iter()
        .map(|p| p.map(|t| tag_patch[&t]).unwrap_or(default))
        .collect();
    (names, patch_of)
}
