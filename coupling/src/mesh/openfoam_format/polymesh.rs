//! The polyMesh: [`PolyMesh`] and [`PolyPatch`] read from (and written to) `constant/polyMesh`,
//! checked for consistency; [`PolyMesh::to_mesh_2d`] turns a one-cell-layer case into a [`Mesh`],
//! [`PolyMesh::extrude`] goes the other way; [`PolyMesh::to_mesh_3d`] turns any polyMesh into a
//! [`Mesh3`] (and [`Mesh3::to_polymesh`] back).

use super::lexer::{read_file, show, Format, Lexer, Location, ReadError, Tok, R};
use super::write::{fmt_f64, footer, write_header, write_labels, write_name};
use crate::mesh::mesh3::{Mesh3, Patch3, Vec3};
use crate::mesh::{Face, Mesh, Vec2};
use crate::write_atomic;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// One entry of `constant/polyMesh/boundary`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolyPatch {
    pub name: String,
    /// `type`: `patch`, `wall`, `empty`, `symmetryPlane`, …
    pub kind: String,
    pub n_faces: usize,
    pub start_face: usize,
    pub in_groups: Vec<String>,
}

/// A 3D OpenFOAM polyMesh as stored in `constant/polyMesh`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyMesh {
    pub points: Vec<[f64; 3]>,
    /// Point labels of each face, ordered so that the normal points from owner to neighbour.
    pub faces: Vec<Vec<usize>>,
    pub owner: Vec<usize>,
    /// One entry per internal face.
    pub neighbour: Vec<usize>,
    pub patches: Vec<PolyPatch>,
    pub n_cells: usize,
    /// The directory (or label) it was read from, for error messages.
    pub source: String,
}

/// The five polyMesh files as bytes (for reading from memory, or writing).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PolyMeshFiles {
    pub points: Vec<u8>,
    pub faces: Vec<u8>,
    pub owner: Vec<u8>,
    pub neighbour: Vec<u8>,
    pub boundary: Vec<u8>,
}

fn parse_points(data: &[u8], file: &str) -> R<Vec<[f64; 3]>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let p = lx.vectors("the point list", |i, v| {
        if v.iter().all(|c| c.is_finite()) {
            Ok(())
        } else {
            Err(format!("point {i} is not finite: {v:?}"))
        }
    })?;
    lx.expect_end()?;
    Ok(p)
}

fn to_index(v: i64, n: usize, what: &str) -> Result<usize, String> {
    if v >= 0 && (v as u64) < n as u64 {
        Ok(v as usize)
    } else {
        Err(format!("{what} {v} out of range 0..{n}"))
    }
}

fn parse_faces(data: &[u8], file: &str, n_points: usize) -> R<Vec<Vec<usize>>> {
    let mut lx = Lexer::new(data, file);
    let h = lx.header()?;
    let point_check = |_: usize, v: &i64| to_index(*v, n_points, "point label").map(|_| ());
    let faces = if h.class == "faceCompactList" {
        let mut prev = 0i64;
        let offsets = lx.labels("the face offsets", |i, &v| {
            if i == 0 && v != 0 {
                return Err(format!("the first face offset must be 0, found {v}"));
            }
            if i > 0 && v.checked_sub(prev).is_none_or(|d| d < 3) {
                return Err(format!("face {} has fewer than 3 points (offset {prev} to {v})", i - 1));
            }
            prev = v;
            Ok(())
        })?;
        let at = lx.here()?;
        let elems = lx.labels("the face point labels", point_check)?;
        let last = offsets.last().copied().unwrap_or(0);
        if offsets.is_empty() || last != elems.len() as i64 {
            return Err(lx.err(
                at,
                format!(
                    "the last face offset ({last}) does not match the {} point labels",
                    elems.len()
                ),
            ));
        }
        offsets
            .windows(2)
            .map(|w| {
                elems[w[0] as usize..w[1] as usize]
                    .iter()
                    .map(|&p| p as usize)
                    .collect()
            })
            .collect()
    } else {
        lx.list(
            "the face list",
            false,
            0,
            |lx| {
                let f = lx.labels("a face", point_check)?;
                Ok(f.into_iter().map(|p| p as usize).collect::<Vec<usize>>())
            },
            |_| Vec::new(),
            |i, f: &Vec<usize>| {
                if f.len() < 3 {
                    Err(format!("face {i} has {} points (at least 3 needed)", f.len()))
                } else {
                    Ok(())
                }
            },
        )?
    };
    lx.expect_end()?;
    Ok(faces)
}

fn parse_owner(data: &[u8], file: &str, n_faces: usize) -> R<Vec<usize>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let at = lx.here()?;
    let o = lx.labels("the owner list", |i, &v| {
        if i >= n_faces {
            return Err(format!("more owner entries than the {n_faces} faces"));
        }
        // a cell label is below the number of faces (every cell owns at least one)
        to_index(v, n_faces, "owner (cell label)").map(|_| ())
    })?;
    if o.len() != n_faces {
        return Err(lx.err(at, format!("{} owner entries for {n_faces} faces", o.len())));
    }
    lx.expect_end()?;
    Ok(o.into_iter().map(|v| v as usize).collect())
}

fn parse_neighbour(data: &[u8], file: &str, owner: &[usize]) -> R<Vec<usize>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let mut ended = false;
    let n = lx.labels("the neighbour list", |i, &v| {
        if i >= owner.len() {
            return Err(format!("more neighbour entries than the {} faces", owner.len()));
        }
        // some writers pad the list with -1 for the boundary faces
        if v == -1 {
            ended = true;
            return Ok(());
        }
        if ended {
            return Err(format!("neighbour {v} after a -1 entry"));
        }
        let c = to_index(v, owner.len(), "neighbour (cell label)")?;
        if c == owner[i] {
            return Err(format!("face {i}: neighbour equals owner ({c})"));
        }
        Ok(())
    })?;
    lx.expect_end()?;
    Ok(n.into_iter().take_while(|&v| v >= 0).map(|v| v as usize).collect())
}

fn parse_boundary(data: &[u8], file: &str, n_faces: usize, n_internal: usize) -> R<Vec<PolyPatch>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let entries = lx.list(
        "the patch list",
        false,
        0,
        parse_patch,
        |_| (PolyPatch::default_empty(), 0),
        |_, _| Ok(()),
    )?;
    lx.expect_end()?;
    check_patch_order(&lx, &entries, n_faces, n_internal, data.len())?;
    Ok(entries.into_iter().map(|(p, _)| p).collect())
}

/// One entry of the boundary list, `name { type …; nFaces …; startFace …; }` (`inGroups` read,
/// other entries skipped), and where it starts.
fn parse_patch(lx: &mut Lexer) -> R<(PolyPatch, usize)> {
    let (name, at) = lx.word("a patch name")?;
    lx.punct(b'{')?;
    let mut p = PolyPatch {
        name: name.to_string(),
        kind: String::new(),
        n_faces: usize::MAX,
        start_face: usize::MAX,
        in_groups: Vec::new(),
    };
    loop {
        let (t, kat) = lx.tok("a patch entry or `}`")?;
        let key = match t {
            Tok::P(b'}') => break,
            Tok::W(k) => k,
            _ => return Err(lx.err(kat, format!("expected a patch entry, found {}", show(t)))),
        };
        if key.starts_with('#') || key.starts_with('$') {
            return Err(lx.err(kat, format!("`{key}`: directives and macros are not supported")));
        }
        match key {
            "type" => {
                p.kind = lx.word("the patch type")?.0.to_string();
                lx.punct(b';')?;
            }
            "nFaces" | "startFace" => {
                let vat = lx.here()?;
                let v = lx.label()?;
                let v = usize::try_from(v).map_err(|_| lx.err(vat, format!("{key} must be >= 0, found {v}")))?;
                if key == "nFaces" {
                    p.n_faces = v;
                } else {
                    p.start_face = v;
                }
                lx.punct(b';')?;
            }
            "inGroups" => {
                p.in_groups = parse_groups(lx)?;
                lx.punct(b';')?;
            }
            _ => lx.skip_value()?,
        }
    }
    if p.kind.is_empty() || p.n_faces == usize::MAX || p.start_face == usize::MAX {
        return Err(lx.err(at, format!("patch `{}` lacks type, nFaces or startFace", p.name)));
    }
    Ok((p, at))
}

/// A patch's `inGroups` list (a `List<word>` prefix allowed).
fn parse_groups(lx: &mut Lexer) -> R<Vec<String>> {
    if let Some((Tok::W(w), _)) = lx.peek()? {
        if w.starts_with("List<") {
            lx.next()?;
        }
    }
    lx.list(
        "the group list",
        false,
        0,
        |lx| lx.word("a group name").map(|(w, _)| w.to_string()),
        |_| String::new(),
        |_, _| Ok(()),
    )
}

/// The patches (each with where it was read) follow each other from the first boundary face
/// `n_internal` to the last face; `end` (the file's length) places the error when they stop short.
fn check_patch_order(
    lx: &Lexer,
    entries: &[(PolyPatch, usize)],
    n_faces: usize,
    n_internal: usize,
    end: usize,
) -> R<()> {
    let mut next = n_internal;
    for (p, at) in entries {
        if p.start_face != next {
            return Err(lx.err(
                *at,
                format!(
                    "patch `{}` starts at face {} but face {next} is expected",
                    p.name, p.start_face
                ),
            ));
        }
        next = p.start_face.saturating_add(p.n_faces);
        if next > n_faces {
            return Err(lx.err(*at, format!("patch `{}` runs past the {n_faces} faces", p.name)));
        }
    }
    if next != n_faces {
        return Err(lx.err(
            end,
            format!("the patches cover faces {n_internal}..{next}, not all boundary faces up to {n_faces}"),
        ));
    }
    Ok(())
}

impl PolyPatch {
    fn default_empty() -> Self {
        PolyPatch {
            name: String::new(),
            kind: String::new(),
            n_faces: 0,
            start_face: 0,
            in_groups: Vec::new(),
        }
    }

    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start_face..self.start_face + self.n_faces
    }
}

/// Newell normal (area vector) of a polygon.
fn newell(pts: &[[f64; 3]], face: &[usize]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for i in 0..face.len() {
        let p = pts[face[i]];
        let q = pts[face[(i + 1) % face.len()]];
        n[0] += (p[1] - q[1]) * (p[2] + q[2]);
        n[1] += (p[2] - q[2]) * (p[0] + q[0]);
        n[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    [n[0] * 0.5, n[1] * 0.5, n[2] * 0.5]
}

impl PolyMesh {
    /// Read `dir` = a `constant/polyMesh` directory.
    pub fn read(dir: &Path) -> Result<PolyMesh, ReadError> {
        let f = |n: &str| read_file(&dir.join(n));
        let files = PolyMeshFiles {
            points: f("points")?,
            faces: f("faces")?,
            owner: f("owner")?,
            neighbour: f("neighbour")?,
            boundary: f("boundary")?,
        };
        PolyMesh::parse(&dir.display().to_string(), &files)
    }

    /// Read `case/constant/polyMesh`.
    pub fn read_case(case: &Path) -> Result<PolyMesh, ReadError> {
        PolyMesh::read(&case.join("constant").join("polyMesh"))
    }

    /// Parse the five files from memory; `dir` labels them in error messages (`dir/points`, …).
    pub fn parse(dir: &str, files: &PolyMeshFiles) -> Result<PolyMesh, ReadError> {
        let name = |n: &str| format!("{dir}/{n}");
        let points = parse_points(&files.points, &name("points"))?;
        let faces = parse_faces(&files.faces, &name("faces"), points.len())?;
        let owner = parse_owner(&files.owner, &name("owner"), faces.len())?;
        let neighbour = parse_neighbour(&files.neighbour, &name("neighbour"), &owner)?;
        let patches = parse_boundary(&files.boundary, &name("boundary"), faces.len(), neighbour.len())?;
        let n_cells = owner.iter().chain(&neighbour).map(|&c| c + 1).max().unwrap_or(0);
        let mut used = vec![false; n_cells];
        for &c in owner.iter().chain(&neighbour) {
            used[c] = true;
        }
        if let Some(c) = used.iter().position(|u| !u) {
            return Err(ReadError::new(
                name("owner"),
                Location::Whole,
                format!("cell {c} has no faces (the cell labels run to {})", n_cells - 1),
            ));
        }
        Ok(PolyMesh {
            points,
            faces,
            owner,
            neighbour,
            patches,
            n_cells,
            source: dir.to_string(),
        })
    }

    pub fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }

    pub fn patch(&self, name: &str) -> Option<&PolyPatch> {
        self.patches.iter().find(|p| p.name == name)
    }

    fn err(&self, msg: impl Into<String>) -> ReadError {
        ReadError::new(self.source.clone(), Location::Whole, msg)
    }

    /// The checks the file readers make, for a `PolyMesh` built or edited in code.
    fn check_consistent(&self) -> Result<(), ReadError> {
        let nf = self.faces.len();
        if self.owner.len() != nf || self.neighbour.len() > nf {
            return Err(self.err(format!(
                "{} faces, {} owners, {} neighbours",
                nf,
                self.owner.len(),
                self.neighbour.len()
            )));
        }
        if let Some(f) = self
            .faces
            .iter()
            .position(|f| f.len() < 3 || f.iter().any(|&p| p >= self.points.len()))
        {
            return Err(self.err(format!("face {f}: fewer than 3 points or a point label out of range")));
        }
        if self.n_cells > nf || self.owner.iter().chain(&self.neighbour).any(|&c| c >= self.n_cells) {
            return Err(self.err(format!("an owner or neighbour is not below n_cells = {}", self.n_cells)));
        }
        let mut next = self.n_internal_faces();
        for p in &self.patches {
            if p.start_face != next || p.n_faces > nf - next {
                return Err(self.err(format!(
                    "patch `{}` does not continue the face order at face {next}",
                    p.name
                )));
            }
            next += p.n_faces;
        }
        if next != nf {
            return Err(self.err(format!("the patches end at face {next}, the mesh has {nf}")));
        }
        Ok(())
    }

    /// The 2D mesh of a one-cell-layer case: see [`PolyMesh::to_mesh_2d_with_map`].
    pub fn to_mesh_2d(&self) -> Result<Mesh, ReadError> {
        self.to_mesh_2d_with_map().map(|(m, _)| m)
    }

    /// Turn a 2D case (one cell layer between two planes normal to a coordinate axis, the front
    /// and back faces in `empty` patches) into a [`Mesh`]:
    ///
    /// * cell `c` of the [`Mesh`] is cell `c` of the polyMesh, its polygon the cell's face on the
    ///   front plane (the one further along the axis), in plane coordinates (x, y) for a z
    ///   normal, (x, z) for a y normal, (y, z) for an x normal;
    /// * the empty patches are dropped, the others kept by name and in order (also when empty);
    /// * the thickness is the distance between the two planes.
    ///
    /// The second result maps each [`Mesh`] face to its polyMesh face. The topology is checked
    /// against the polyMesh (every side face found, internal/boundary status, owner and
    /// neighbour, patch), so a mesh that is not a one-layer extrusion is an error.
    pub fn to_mesh_2d_with_map(&self) -> Result<(Mesh, Vec<usize>), ReadError> {
        self.check_consistent()?;
        if let Some(p) = self.patches.iter().find(|p| p.kind == "wedge") {
            return Err(self.err(format!(
                "patch `{}` is a wedge: axisymmetric cases are not supported",
                p.name
            )));
        }
        let patches = LayerPatches::new(self);
        let empties: Vec<usize> = (0..self.faces.len()).filter(|&f| patches.is_empty(f)).collect();
        if empties.is_empty() {
            return Err(self.err("no `empty` patch: not a 2D (one cell layer) case"));
        }
        let planes = self.empty_planes(&empties)?;
        let front = self.front_faces(&empties, &planes)?;
        let plane = self.front_plane(&front, planes.axis);
        let sides = self.side_faces(&patches, &planes, &plane)?;
        let names: Vec<&str> = patches.kept.iter().map(|&i| self.patches[i].name.as_str()).collect();
        let mesh = Mesh::from_polygons(plane.points, plane.cells, &names, planes.thickness, |p, q| {
            sides.classes.get(&edge_key(p, q)).copied()
        })
        .map_err(|e| self.err(e.to_string()))?;
        let face_map = self.match_faces(&mesh, &patches, &sides.by_edge)?;
        Ok((mesh, face_map))
    }

    /// The axis the empty faces are normal to and the two planes they span, checked: every
    /// empty face normal to that axis, the planes apart.
    fn empty_planes(&self, empties: &[usize]) -> Result<EmptyPlanes, ReadError> {
        let n0 = newell(&self.points, &self.faces[empties[0]]);
        let axis = (0..3).max_by(|&a, &b| n0[a].abs().total_cmp(&n0[b].abs())).unwrap_or(2);
        let mut s_min = f64::INFINITY;
        let mut s_max = f64::NEG_INFINITY;
        for &f in empties {
            let n = newell(&self.points, &self.faces[f]);
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if norm.is_nan() || norm <= 0.0 || (0..3).any(|k| k != axis && n[k].abs() > 1e-6 * norm) {
                return Err(self.err(format!(
                    "empty face {f} is not normal to the {} axis (normal {n:?}); the empty planes must be \
                     normal to a coordinate axis",
                    ["x", "y", "z"][axis]
                )));
            }
            for &p in &self.faces[f] {
                s_min = s_min.min(self.points[p][axis]);
                s_max = s_max.max(self.points[p][axis]);
            }
        }
        let thickness = s_max - s_min;
        if !(thickness > 0.0 && thickness.is_finite()) {
            return Err(self.err("the empty faces all lie in one plane: zero thickness"));
        }
        Ok(EmptyPlanes {
            axis,
            s_min,
            s_max,
            thickness,
            tol: 1e-6 * thickness,
        })
    }

    /// Each cell's empty face on the front plane, checked: every empty face on one of the two
    /// planes, every cell with exactly one on each.
    fn front_faces(&self, empties: &[usize], planes: &EmptyPlanes) -> Result<Vec<usize>, ReadError> {
        let on = |p: usize, s: f64| planes.on(&self.points[p], s);
        let mut front = vec![usize::MAX; self.n_cells];
        let mut back = vec![usize::MAX; self.n_cells];
        for &f in empties {
            let c = self.owner[f];
            let slot = if self.faces[f].iter().all(|&p| on(p, planes.s_max)) {
                &mut front[c]
            } else if self.faces[f].iter().all(|&p| on(p, planes.s_min)) {
                &mut back[c]
            } else {
                return Err(self.err(format!("empty face {f} lies on neither of the two planes")));
            };
            if *slot != usize::MAX {
                return Err(self.err(format!(
                    "cell {c} has two empty faces on the same plane: not one cell layer"
                )));
            }
            *slot = f;
        }
        if let Some(c) = (0..self.n_cells).find(|&c| front[c] == usize::MAX || back[c] == usize::MAX) {
            return Err(self.err(format!("cell {c} lacks a front or back empty face: not one cell layer")));
        }
        Ok(front)
    }

    /// The points of the `front` faces, numbered in the polyMesh's order, in the plane
    /// coordinates of the planes normal to `axis`, and the cells' polygons in them.
    fn front_plane(&self, front: &[usize], axis: usize) -> FrontPlane {
        let (i0, i1) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let mut map = vec![usize::MAX; self.points.len()];
        for &f in front {
            for &p in &self.faces[f] {
                map[p] = 0;
            }
        }
        let mut points = Vec::new();
        for (p, m) in map.iter_mut().enumerate() {
            if *m == 0 {
                *m = points.len();
                points.push(Vec2::new(self.points[p][i0], self.points[p][i1]));
            }
        }
        let cells: Vec<Vec<usize>> = front
            .iter()
            .map(|&f| self.faces[f].iter().map(|&p| map[p]).collect())
            .collect();
        FrontPlane { map, points, cells }
    }

    /// The side (non-empty) faces by their edge on the front plane, and the kept patch of each
    /// boundary edge, checked: two front-plane points per face, one face per edge, one patch per
    /// place.
    fn side_faces(
        &self,
        patches: &LayerPatches,
        planes: &EmptyPlanes,
        plane: &FrontPlane,
    ) -> Result<SideFaces, ReadError> {
        let map = &plane.map;
        let mut side: HashMap<(usize, usize), usize> = HashMap::new();
        let mut classes: HashMap<[u64; 4], usize> = HashMap::new();
        for f in (0..self.faces.len()).filter(|&f| !patches.is_empty(f)) {
            let fp: Vec<usize> = self.faces[f]
                .iter()
                .copied()
                .filter(|&p| planes.on(&self.points[p], planes.s_max))
                .collect();
            if fp.len() != 2 || fp.iter().any(|&p| map[p] == usize::MAX) {
                return Err(self.err(format!(
                    "face {f} has {} points on the front plane (2 expected for a side face of a one-layer mesh)",
                    fp.len()
                )));
            }
            let (a, b) = (map[fp[0]].min(map[fp[1]]), map[fp[0]].max(map[fp[1]]));
            if side.insert((a, b), f).is_some() {
                return Err(self.err(format!("two faces share the front-plane edge of face {f}")));
            }
            if f >= self.n_internal_faces() {
                let k = patches.kept_patch(f);
                let key = edge_key(plane.points[a], plane.points[b]);
                if let Some(old) = classes.insert(key, k) {
                    if old != k {
                        return Err(self.err(format!("face {f}: two boundary faces at the same place")));
                    }
                }
            }
        }
        Ok(SideFaces { by_edge: side, classes })
    }

    /// The polyMesh face of each face of `mesh` (built from the front plane), found by its edge
    /// in `side`, checked: the same owner, neighbour and patch, and every side face used.
    fn match_faces(
        &self,
        mesh: &Mesh,
        patches: &LayerPatches,
        side: &HashMap<(usize, usize), usize>,
    ) -> Result<Vec<usize>, ReadError> {
        let mut face_map = Vec::with_capacity(mesh.n_faces());
        for (i, mf) in mesh.faces.iter().enumerate() {
            let [a, b] = mf.vertices;
            let pf = *side
                .get(&(a.min(b), a.max(b)))
                .ok_or_else(|| self.err(format!("2D face {i} has no polyMesh face")))?;
            if !self.same_face(mf, pf, patches) {
                return Err(self.err(format!(
                    "2D face {i} and polyMesh face {pf} disagree on owner, neighbour or patch"
                )));
            }
            face_map.push(pf);
        }
        if mesh.n_faces() != side.len() {
            return Err(self.err(format!(
                "{} side faces in the polyMesh but {} faces in the 2D mesh",
                side.len(),
                mesh.n_faces()
            )));
        }
        Ok(face_map)
    }

    /// The 2D face `mf` and polyMesh face `pf` are both internal between the same two cells, or
    /// both boundary faces of the same cell in the same (kept) patch.
    fn same_face(&self, mf: &Face, pf: usize, patches: &LayerPatches) -> bool {
        match mf.neighbour {
            Some(n) => {
                pf < self.n_internal_faces() && {
                    let (o2, n2) = (self.owner[pf], self.neighbour[pf]);
                    (o2 == mf.owner && n2 == n) || (o2 == n && n2 == mf.owner)
                }
            }
            None => {
                pf >= self.n_internal_faces() && self.owner[pf] == mf.owner && mf.patch == Some(patches.kept_patch(pf))
            }
        }
    }

    /// One cell layer from a 2D mesh: back plane at `z0`, front plane at `z0 + mesh.thickness`,
    /// the mesh's patches (type `patch`) in order and then an `empty` patch `empty_patch` with the
    /// back faces and then the front faces. Face `f < mesh.n_faces()` of the result is face `f` of
    /// the mesh; cell `c` is cell `c`.
    pub fn extrude(mesh: &Mesh, z0: f64, empty_patch: &str) -> PolyMesh {
        let n = mesh.points.len();
        let z1 = z0 + mesh.thickness;
        let mut points: Vec<[f64; 3]> = mesh.points.iter().map(|p| [p.x, p.y, z0]).collect();
        points.extend(mesh.points.iter().map(|p| [p.x, p.y, z1]));
        let mut faces = Vec::new();
        let mut owner = Vec::new();
        let mut neighbour = Vec::new();
        for f in &mesh.faces {
            let [a, b] = f.vertices;
            // (a, b) is in the owner's counter-clockwise order: this quad's normal is the 2D one
            faces.push(vec![a, b, b + n, a + n]);
            owner.push(f.owner);
            if let Some(nb) = f.neighbour {
                neighbour.push(nb);
            }
        }
        for (c, l) in mesh.cell_vertices.iter().enumerate() {
            faces.push(l.iter().rev().copied().collect());
            owner.push(c);
        }
        for (c, l) in mesh.cell_vertices.iter().enumerate() {
            faces.push(l.iter().map(|&v| v + n).collect());
            owner.push(c);
        }
        let mut patches: Vec<PolyPatch> = mesh
            .patches
            .iter()
            .map(|p| PolyPatch {
                name: p.name.clone(),
                kind: "patch".into(),
                n_faces: p.size,
                start_face: p.start,
                in_groups: Vec::new(),
            })
            .collect();
        patches.push(PolyPatch {
            name: empty_patch.to_string(),
            kind: "empty".into(),
            n_faces: 2 * mesh.n_cells(),
            start_face: mesh.n_faces(),
            in_groups: vec!["empty".into()],
        });
        PolyMesh {
            points,
            faces,
            owner,
            neighbour,
            patches,
            n_cells: mesh.n_cells(),
            source: "(extruded)".into(),
        }
    }

    /// The five files in `format` (binary: `faceCompactList` faces, as v1912 writes them).
    pub fn to_files(&self, format: Format) -> PolyMeshFiles {
        let l64 = self.needs_64bit_labels();
        let note = format!(
            "nPoints:{}  nCells:{}  nFaces:{}  nInternalFaces:{}",
            self.points.len(),
            self.n_cells,
            self.faces.len(),
            self.neighbour.len()
        );
        PolyMeshFiles {
            points: self.points_file(format, l64),
            faces: self.faces_file(format, l64),
            owner: labels_file(format, l64, "owner", &self.owner, &note),
            neighbour: labels_file(format, l64, "neighbour", &self.neighbour, &note),
            boundary: self.boundary_file(format, l64),
        }
    }

    /// Some label of the files (a face's offset in a `faceCompactList`, a point or cell label)
    /// does not fit in 32 bits.
    fn needs_64bit_labels(&self) -> bool {
        let max_label = self
            .faces
            .iter()
            .map(|f| f.len())
            .sum::<usize>()
            .max(self.points.len())
            .max(self.n_cells);
        max_label > i32::MAX as usize
    }

    /// `points`: a `vectorField`.
    fn points_file(&self, format: Format, l64: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        let out = &mut bytes;
        write_header(
            out,
            format,
            l64,
            "vectorField",
            Some("constant/polyMesh"),
            "points",
            None,
        );
        match format {
            Format::Ascii => {
                let mut s = format!("\n{}\n(\n", self.points.len());
                for p in &self.points {
                    let _ = writeln!(s, "({} {} {})", fmt_f64(p[0]), fmt_f64(p[1]), fmt_f64(p[2]));
                }
                s.push_str(")\n");
                out.extend_from_slice(s.as_bytes());
            }
            Format::Binary => {
                out.extend_from_slice(format!("\n{}\n", self.points.len()).as_bytes());
                if !self.points.is_empty() {
                    out.push(b'(');
                    for p in &self.points {
                        for c in p {
                            out.extend_from_slice(&c.to_le_bytes());
                        }
                    }
                    out.push(b')');
                }
            }
        }
        footer(out);
        bytes
    }

    /// `faces`: a `faceList` in ASCII, a `faceCompactList` (offsets, then point labels) in binary.
    fn faces_file(&self, format: Format, l64: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        let out = &mut bytes;
        match format {
            Format::Ascii => {
                write_header(out, format, l64, "faceList", Some("constant/polyMesh"), "faces", None);
                let mut s = format!("\n{}\n(\n", self.faces.len());
                for f in &self.faces {
                    let _ = write!(s, "{}(", f.len());
                    for (i, p) in f.iter().enumerate() {
                        let _ = write!(s, "{}{p}", if i > 0 { " " } else { "" });
                    }
                    s.push_str(")\n");
                }
                s.push_str(")\n");
                out.extend_from_slice(s.as_bytes());
            }
            Format::Binary => {
                write_header(
                    out,
                    format,
                    l64,
                    "faceCompactList",
                    Some("constant/polyMesh"),
                    "faces",
                    None,
                );
                let mut offsets = Vec::with_capacity(self.faces.len() + 1);
                offsets.push(0);
                for f in &self.faces {
                    offsets.push(offsets[offsets.len() - 1] + f.len());
                }
                let elems: Vec<usize> = self.faces.iter().flatten().copied().collect();
                write_labels(out, &offsets, format, l64);
                write_labels(out, &elems, format, l64);
            }
        }
        footer(out);
        bytes
    }

    /// `boundary`: the patch list (always ASCII content).
    fn boundary_file(&self, format: Format, l64: bool) -> Vec<u8> {
        let mut bytes = Vec::new();
        let out = &mut bytes;
        write_header(
            out,
            format,
            l64,
            "polyBoundaryMesh",
            Some("constant/polyMesh"),
            "boundary",
            None,
        );
        let mut s = format!("{}\n(\n", self.patches.len());
        for p in &self.patches {
            s.push_str("    ");
            write_name(&mut s, &p.name);
            let _ = writeln!(s, "\n    {{\n        type            {};", p.kind);
            if !p.in_groups.is_empty() {
                let _ = writeln!(
                    s,
                    "        inGroups        {}({});",
                    p.in_groups.len(),
                    p.in_groups.join(" ")
                );
            }
            let _ = writeln!(
                s,
                "        nFaces          {};\n        startFace       {};\n    }}",
                p.n_faces, p.start_face
            );
        }
        s.push_str(")\n");
        out.extend_from_slice(s.as_bytes());
        footer(out);
        bytes
    }

    /// Write `dir/{points,faces,owner,neighbour,boundary}` (creating `dir`).
    pub fn write(&self, dir: &Path, format: Format) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let f = self.to_files(format);
        for (name, bytes) in [
            ("points", &f.points),
            ("faces", &f.faces),
            ("owner", &f.owner),
            ("neighbour", &f.neighbour),
            ("boundary", &f.boundary),
        ] {
            write_atomic(&dir.join(name), bytes)?;
        }
        Ok(())
    }
}

/// `owner` or `neighbour` (`what`): a `labelList` with the mesh sizes in its `note`.
fn labels_file(format: Format, l64: bool, what: &str, v: &[usize], note: &str) -> Vec<u8> {
    let mut out = Vec::new();
    write_header(
        &mut out,
        format,
        l64,
        "labelList",
        Some("constant/polyMesh"),
        what,
        Some(note),
    );
    if format == Format::Ascii {
        out.push(b'\n');
    }
    write_labels(&mut out, v, format, l64);
    footer(&mut out);
    out
}

/// The patches of a polyMesh read as one cell layer ([`PolyMesh::to_mesh_2d_with_map`]): the
/// patch of each face, and the patches the 2D mesh keeps (all but the `empty` ones, in order).
struct LayerPatches<'a> {
    patches: &'a [PolyPatch],
    /// the patch of each face (`usize::MAX` for an internal face)
    face_patch: Vec<usize>,
    /// the kept patches, as polyMesh patch indices
    kept: Vec<usize>,
    /// each polyMesh patch's index among the kept ones (`usize::MAX` for an empty patch)
    kept_index: Vec<usize>,
}

impl<'a> LayerPatches<'a> {
    fn new(poly: &'a PolyMesh) -> Self {
        let mut face_patch = vec![usize::MAX; poly.faces.len()];
        for (i, p) in poly.patches.iter().enumerate() {
            for f in p.faces() {
                face_patch[f] = i;
            }
        }
        let kept: Vec<usize> = (0..poly.patches.len())
            .filter(|&i| poly.patches[i].kind != "empty")
            .collect();
        let mut kept_index = vec![usize::MAX; poly.patches.len()];
        for (k, &i) in kept.iter().enumerate() {
            kept_index[i] = k;
        }
        LayerPatches {
            patches: &poly.patches,
            face_patch,
            kept,
            kept_index,
        }
    }

    /// Face `f` is in an `empty` patch.
    fn is_empty(&self, f: usize) -> bool {
        self.face_patch[f] != usize::MAX && self.patches[self.face_patch[f]].kind == "empty"
    }

    /// The kept patch (its index in the 2D mesh) of boundary face `f`.
    fn kept_patch(&self, f: usize) -> usize {
        self.kept_index[self.face_patch[f]]
    }
}

/// The two planes of the empty faces of a one-cell-layer case.
struct EmptyPlanes {
    /// the coordinate axis they are normal to
    axis: usize,
    /// their coordinates along it: the back plane, the front plane
    s_min: f64,
    s_max: f64,
    /// `s_max - s_min`
    thickness: f64,
    /// how far from a plane a point on it may be
    tol: f64,
}

impl EmptyPlanes {
    /// `point` lies on the plane at `s` along the axis.
    fn on(&self, point: &[f64; 3], s: f64) -> bool {
        (point[self.axis] - s).abs() <= self.tol
    }
}

/// The front plane of a one-cell-layer case as the points and polygons of a 2D mesh.
struct FrontPlane {
    /// polyMesh point → 2D point (`usize::MAX` for a point on no front face)
    map: Vec<usize>,
    points: Vec<Vec2>,
    /// each cell's front face, in 2D points
    cells: Vec<Vec<usize>>,
}

/// The side faces of a one-cell-layer case ([`PolyMesh::to_mesh_2d_with_map`]).
struct SideFaces {
    /// the polyMesh face of each front-plane edge (2D points, the smaller first)
    by_edge: HashMap<(usize, usize), usize>,
    /// the kept patch of each boundary edge, by [`edge_key`]
    classes: HashMap<[u64; 4], usize>,
}

/// Order-independent key of an edge from the bit patterns of its end points.
fn edge_key(p: Vec2, q: Vec2) -> [u64; 4] {
    let a = [p.x.to_bits(), p.y.to_bits()];
    let b = [q.x.to_bits(), q.y.to_bits()];
    if a <= b {
        [a[0], a[1], b[0], b[1]]
    } else {
        [b[0], b[1], a[0], a[1]]
    }
}

/// Read a one-cell-layer OpenFOAM case's `constant/polyMesh` as a 2D [`Mesh`].
pub fn read_polymesh_2d(case: &Path) -> Result<Mesh, ReadError> {
    PolyMesh::read_case(case)?.to_mesh_2d()
}

impl PolyMesh {
    /// The 3D mesh of any polyMesh (any polyhedra; every patch kept, with its type), with its
    /// geometry computed as OpenFOAM does. What is wrong is named with the file that holds it
    /// (`…/faces: face 7 refers to point 99, which does not exist (0..18)`), or the polyMesh
    /// directory for a cell as a whole (not closed, zero volume): see
    /// [`Mesh3Error`](crate::mesh::mesh3::Mesh3Error).
    pub fn to_mesh_3d(&self) -> Result<Mesh3, ReadError> {
        let points = self.points.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let patches = self
            .patches
            .iter()
            .map(|p| Patch3 {
                name: p.name.clone(),
                kind: p.kind.clone(),
                start: p.start_face,
                size: p.n_faces,
            })
            .collect();
        Mesh3::new(
            points,
            &self.faces,
            self.owner.clone(),
            self.neighbour.clone(),
            patches,
            self.n_cells,
        )
        .map_err(|e| {
            let file = match e.part.polymesh_file() {
                Some(f) => format!("{}/{f}", self.source),
                None => self.source.clone(),
            };
            ReadError::new(file, Location::Whole, e.message)
        })
    }
}

/// Read an OpenFOAM case's `constant/polyMesh` (any polyhedra) as a [`Mesh3`].
pub fn read_polymesh_3d(case: &Path) -> Result<Mesh3, ReadError> {
    PolyMesh::read_case(case)?.to_mesh_3d()
}
