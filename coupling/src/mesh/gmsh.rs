//! Gmsh `.msh` reader: format 2.2 (ASCII) and 4.1 (ASCII and binary), plane meshes of
//! triangles and quadrilaterals, and one-layer extrusions of them along z, into a [`Mesh`]
//! ([`read_msh`], [`parse_msh`], described here); volume meshes of tetrahedra, hexahedra, prisms and
//! pyramids into a [`Mesh3`](crate::mesh::Mesh3) ([`read_msh_3d`], [`parse_msh_3d`]: [`volume`], on
//! the same section parser).
//!
//! **Plane meshes** (no prisms or hexahedra in the file):
//!
//! * Cells: every 3-node triangle and 4-node quadrilateral (duplicates, as Gmsh writes an element
//!   once per physical surface, are merged). All their nodes must lie in one plane `z = const`;
//!   the mesh uses (x, y). The thickness is the `thickness` argument.
//! * Patches: the physical curves, named by `$PhysicalNames` (`patch<tag>` when unnamed), in
//!   ascending tag order; a boundary edge that no physical line element covers goes to a patch
//!   `defaultFaces` (gmshToFoam's name), listed last. Only patches with faces are created; a line
//!   in several physical curves goes to the first one listed for it.
//!
//! **One-layer extrusions** (as an OpenFOAM user makes a 2D case in Gmsh:
//! `Extrude {0, 0, t} { Surface{…}; Layers{1}; Recombine; }`, physical surfaces for the sides
//! and for front/back, a physical volume; a file with any 6-node prism or 8-node hexahedron):
//!
//! * Every node of the prisms, hexahedra, triangles and quadrilaterals lies on one of exactly
//!   two levels, the lowest and the highest z of the prisms and hexahedra (to 1e-9 of the mesh
//!   size); otherwise an error names the first such node's line (two or more layers, a surface
//!   not normal to z). Each element must have one face on each level, joined by edges parallel
//!   to z (a slanted extrusion is an error at the element's line).
//! * Cells: each prism's or hexahedron's face on the lower level, in (x, y); prisms and
//!   hexahedra may be mixed. Cell `c` is the `c`-th distinct volume element of the file
//!   (duplicates merged; gmshToFoam keeps the same order on the test files). Gmsh's node order
//!   gives either orientation (a downward extrusion reverses it); the loops are stored
//!   counter-clockwise, as [`Mesh::from_polygons`] does for every reader.
//! * Patches: the side faces (quadrilaterals of a physical surface with an edge on each level)
//!   give their lower edge to the patch of the physical surface, named by `$PhysicalNames` of
//!   dimension 2 (`patch<tag>` when unnamed), in ascending tag order; boundary edges with no
//!   physical side face go to `defaultFaces`, listed last. The front and back faces (triangles and
//!   quadrilaterals lying in one level) are the `empty` pair of the 2D case and make no patch;
//!   line elements (physical curves) are not used.
//! * Thickness: as for a one-layer polyMesh ([`crate::mesh::openfoam_format::PolyMesh::to_mesh_2d`]), the
//!   distance between the two levels. **The `thickness` argument of [`read_msh`] / [`parse_msh`]
//!   is not used for an extruded mesh** (it must still be positive and finite); it is the
//!   thickness of plane meshes only. Read [`Mesh::thickness`] for the depth a file gave.
//!
//! Compared with gmshToFoam (v1912) on the same 2.2 files, then [`crate::mesh::openfoam_format`]'s reader: the
//! same cells, centres, volumes and patches (`tests/readers.rs`).
//!
//! Not supported (an error says so): second-order elements, tetrahedra and pyramids in [`read_msh`]
//! (only one-layer extrusions of triangles or quadrilaterals are read as a 2D mesh; [`read_msh_3d`]
//! reads them), binary 2.2, 4.0.
//!
//! No crate is used: `mshio` (the only maintained-looking one, last released 2020) reads 4.1 only,
//! skips `$PhysicalNames`, and would still need a 2.2 parser next to it.
//!
//! Malformed input gives a [`ReadError`] with the file and line (ASCII) or byte offset (binary).

pub mod volume;

pub use crate::mesh::openfoam_format::ReadError;
use crate::mesh::openfoam_format::{read_file, Location};
use crate::mesh::{polygon_area_centroid, Mesh, Vec2};
use std::collections::{BTreeSet, HashMap};
use std::path::Path;
pub use volume::{parse_msh_3d, read_msh_3d};

type R<T> = Result<T, ReadError>;

struct Cur<'a> {
    data: &'a [u8],
    pos: usize,
    file: &'a str,
    /// the file is binary: errors give byte offsets
    binary_file: bool,
    /// inside the binary data of a section
    raw: bool,
    size_bytes: usize,
}

impl<'a> Cur<'a> {
    fn new(data: &'a [u8], file: &'a str) -> Cur<'a> {
        Cur {
            data,
            pos: 0,
            file,
            binary_file: false,
            raw: false,
            size_bytes: 8,
        }
    }

    fn err(&self, at: usize, msg: impl Into<String>) -> ReadError {
        let loc = if self.binary_file {
            Location::Byte(at)
        } else {
            let at = at.min(self.data.len());
            Location::Line(1 + self.data[..at].iter().filter(|&&b| b == b'\n').count())
        };
        ReadError::new(self.file, loc, msg)
    }

    fn skip_ws(&mut self) {
        while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    fn word_opt(&mut self) -> R<Option<(&'a str, usize)>> {
        self.skip_ws();
        if self.pos >= self.data.len() {
            return Ok(None);
        }
        let start = self.pos;
        while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let w = std::str::from_utf8(&self.data[start..self.pos]).map_err(|_| self.err(start, "invalid UTF-8"))?;
        Ok(Some((w, start)))
    }

    fn word(&mut self, what: &str) -> R<(&'a str, usize)> {
        match self.word_opt()? {
            Some(w) => Ok(w),
            None => Err(self.err(self.data.len(), format!("unexpected end of file, expected {what}"))),
        }
    }

    fn take(&mut self, n: usize, what: &str) -> R<&'a [u8]> {
        let start = self.pos;
        match start.checked_add(n) {
            Some(e) if e <= self.data.len() => {
                self.pos = e;
                Ok(&self.data[start..e])
            }
            _ => Err(self.err(start, format!("unexpected end of file in binary {what}"))),
        }
    }

    fn parse_word<T: std::str::FromStr>(&mut self, what: &str) -> R<T> {
        let (w, at) = self.word(what)?;
        w.parse::<T>().map_err(|_| {
            let w: String = w.chars().take(40).collect();
            self.err(at, format!("expected {what}, found `{w}`"))
        })
    }

    /// `size_t` in binary data, an unsigned integer in ASCII.
    fn size(&mut self, what: &str) -> R<usize> {
        if self.raw {
            let at = self.pos;
            let b = self.take(self.size_bytes, what)?;
            let v = if b.len() == 8 {
                let mut a = [0u8; 8];
                a.copy_from_slice(b);
                u64::from_le_bytes(a)
            } else {
                let mut a = [0u8; 4];
                a.copy_from_slice(b);
                u32::from_le_bytes(a) as u64
            };
            usize::try_from(v).map_err(|_| self.err(at, format!("{what} {v} too large")))
        } else {
            self.parse_word::<usize>(what)
        }
    }

    /// `int` in binary data, an integer in ASCII.
    fn int(&mut self, what: &str) -> R<i64> {
        if self.raw {
            let b = self.take(4, what)?;
            let mut a = [0u8; 4];
            a.copy_from_slice(b);
            Ok(i32::from_le_bytes(a) as i64)
        } else {
            self.parse_word::<i64>(what)
        }
    }

    fn real(&mut self, what: &str) -> R<f64> {
        if self.raw {
            let b = self.take(8, what)?;
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            Ok(f64::from_le_bytes(a))
        } else {
            self.parse_word::<f64>(what)
        }
    }

    /// After a section keyword of a binary file: the data starts after the line break.
    fn begin_raw(&mut self) -> R<()> {
        if self.binary_file {
            if self.data[self.pos..].starts_with(b"\r\n") {
                self.pos += 2;
            } else if self.data[self.pos..].starts_with(b"\n") {
                self.pos += 1;
            } else {
                return Err(self.err(self.pos, "expected a line break before the binary data"));
            }
            self.raw = true;
        }
        Ok(())
    }

    fn end(&mut self, section: &str) -> R<()> {
        self.raw = false;
        let want = format!("$End{section}");
        let (w, at) = self.word(&want)?;
        if w == want {
            Ok(())
        } else {
            let w: String = w.chars().take(40).collect();
            Err(self.err(at, format!("expected `{want}`, found `{w}`")))
        }
    }

    fn quoted(&mut self) -> R<String> {
        self.skip_ws();
        let start = self.pos;
        if self.pos >= self.data.len() || self.data[self.pos] != b'"' {
            return Err(self.err(start, "expected a quoted name"));
        }
        let s = start + 1;
        match self.data[s..].iter().position(|&b| b == b'"') {
            Some(i) => {
                self.pos = s + i + 1;
                std::str::from_utf8(&self.data[s..s + i])
                    .map(str::to_string)
                    .map_err(|_| self.err(start, "invalid UTF-8"))
            }
            None => Err(self.err(start, "unterminated name")),
        }
    }
}

/// Number of nodes of a Gmsh element type, and its dimension.
fn element_info(t: i64) -> Option<(usize, u8)> {
    Some(match t {
        1 => (2, 1),
        2 => (3, 2),
        3 => (4, 2),
        4 => (4, 3),
        5 => (8, 3),
        6 => (6, 3),
        7 => (5, 3),
        8 => (3, 1),
        9 => (6, 2),
        10 => (9, 2),
        11 => (10, 3),
        12 => (27, 3),
        13 => (18, 3),
        14 => (14, 3),
        15 => (1, 0),
        16 => (8, 2),
        17 => (20, 3),
        18 => (15, 3),
        19 => (13, 3),
        20 => (9, 2),
        21 => (10, 2),
        26 => (4, 1),
        27 => (5, 1),
        _ => return None,
    })
}

#[derive(Default)]
struct Raw {
    node_index: HashMap<u64, usize>,
    node_tags: Vec<u64>,
    coords: Vec<[f64; 3]>,
    /// where each node's coordinates were read
    node_at: Vec<usize>,
    /// triangles and quadrilaterals: node tags, physical tag, where read
    faces: Vec<(Vec<u64>, Option<i64>, usize)>,
    /// prisms and hexahedra: node tags, where read
    solids: Vec<(Vec<u64>, usize)>,
    /// node tags and physical tag of each line element
    lines: Vec<([u64; 2], Option<i64>)>,
    names: HashMap<(i64, i64), String>,
    entity_phys: HashMap<(i64, i64), Vec<i64>>,
    /// read as a volume mesh ([`read_msh_3d`]): tetrahedra and pyramids are kept with the prisms
    /// and hexahedra instead of refused
    volumes: bool,
}

impl Raw {
    /// `tag_at`: where the tag was read; `at`: where the coordinates were.
    fn add_node(&mut self, cur: &Cur, tag_at: usize, at: usize, tag: u64, xyz: [f64; 3]) -> R<()> {
        if !xyz.iter().all(|c| c.is_finite()) {
            return Err(cur.err(at, format!("node {tag} has a non-finite coordinate")));
        }
        if self.node_index.insert(tag, self.coords.len()).is_some() {
            return Err(cur.err(tag_at, format!("node tag {tag} appears twice")));
        }
        self.node_tags.push(tag);
        self.coords.push(xyz);
        self.node_at.push(at);
        Ok(())
    }

    fn add_element(&mut self, cur: &Cur, at: usize, ty: i64, nodes: Vec<u64>, phys: Option<i64>) -> R<()> {
        match ty {
            1 => self.lines.push(([nodes[0], nodes[1]], phys)),
            2 | 3 => self.faces.push((nodes, phys, at)),
            5 | 6 => self.solids.push((nodes, at)),
            4 | 7 if self.volumes => self.solids.push((nodes, at)),
            15 => {}
            4 | 7 => {
                let what = if ty == 4 { "a tetrahedron" } else { "a pyramid" };
                return Err(cur.err(
                    at,
                    format!(
                        "element type {ty} ({what}): of 3D meshes only one-layer extrusions of triangles or \
                         quadrilaterals (prisms, hexahedra: `Extrude {{…}} {{ Surface{{…}}; Layers{{1}}; \
                         Recombine; }}`) are read"
                    ),
                ));
            }
            _ => {
                return Err(cur.err(
                    at,
                    format!("element type {ty}: second-order elements are not supported (mesh with -order 1)"),
                ));
            }
        }
        Ok(())
    }

    /// The index of node `tag`, for the element read at `at`.
    fn node(&self, cur: &Cur, tag: u64, at: usize) -> R<usize> {
        self.node_index
            .get(&tag)
            .copied()
            .ok_or_else(|| cur.err(at, format!("element refers to unknown node {tag}")))
    }
}

/// Read a `.msh` file (2.2 ASCII, 4.1 ASCII or binary) as a [`Mesh`]: a plane mesh gets the
/// thickness `thickness`; a one-layer extrusion along z gets its depth (the distance between its
/// two z levels) and `thickness` is not used (see the [module docs](self)).
pub fn read_msh(path: &Path, thickness: f64) -> Result<Mesh, ReadError> {
    let data = read_file(path)?;
    parse_msh(&data, &path.display().to_string(), thickness)
}

/// [`read_msh`] from memory; `file` names the data in error messages.
pub fn parse_msh(data: &[u8], file: &str, thickness: f64) -> Result<Mesh, ReadError> {
    if !(thickness > 0.0 && thickness.is_finite()) {
        return Err(Cur::new(data, file).err(0, format!("thickness must be positive and finite, got {thickness}")));
    }
    let (cur, raw) = read_sections(data, file, false)?;
    build(&cur, raw, thickness)
}

/// The sections of a `.msh` file into a [`Raw`] (`volumes`: keep tetrahedra and pyramids), and
/// the cursor at its end (it knows whether the file is binary, for the locations of later errors).
fn read_sections<'a>(data: &'a [u8], file: &'a str, volumes: bool) -> R<(Cur<'a>, Raw)> {
    let mut cur = Cur::new(data, file);
    let mut version: Option<u32> = None;
    let mut raw = Raw {
        volumes,
        ..Raw::default()
    };
    let mut have_nodes = false;
    while let Some((w, at)) = cur.word_opt()? {
        match w {
            "$MeshFormat" => version = Some(mesh_format(&mut cur)?),
            "$PhysicalNames" => physical_names(&mut cur, &mut raw)?,
            "$Entities" => {
                if version != Some(4) {
                    return Err(cur.err(at, "$Entities before a 4.1 $MeshFormat"));
                }
                cur.begin_raw()?;
                entities(&mut cur, &mut raw)?;
                cur.end("Entities")?;
            }
            "$Nodes" => {
                nodes_section(&mut cur, &mut raw, version, at)?;
                have_nodes = true;
            }
            "$Elements" => {
                if !have_nodes {
                    return Err(cur.err(at, "$Elements before $Nodes"));
                }
                elements_section(&mut cur, &mut raw, version)?;
            }
            _ if w.starts_with('$') => skip_section(&mut cur, w, at)?,
            _ => {
                let w: String = w.chars().take(40).collect();
                return Err(cur.err(at, format!("expected a `$Section`, found `{w}`")));
            }
        }
    }
    if version.is_none() {
        return Err(cur.err(0, "no $MeshFormat section: not a Gmsh mesh"));
    }
    Ok((cur, raw))
}

/// The `$MeshFormat` section after its keyword: the version (2 for 2.x, 4 for 4.1), and for a
/// binary file the data size and the endianness check.
fn mesh_format(cur: &mut Cur) -> R<u32> {
    let (v, vat) = cur.word("the format version")?;
    let file_type: i64 = cur.parse_word("the file type")?;
    let size: usize = cur.parse_word("the data size")?;
    let version = match v {
        "2" | "2.0" | "2.1" | "2.2" => 2,
        "4.1" => 4,
        _ => {
            let v: String = v.chars().take(20).collect();
            return Err(cur.err(vat, format!("msh version {v} not supported (2.2 or 4.1)")));
        }
    };
    if file_type == 1 {
        if version == 2 {
            return Err(cur.err(vat, "binary msh 2.2 is not supported (use ASCII, or 4.1)"));
        }
        if size != 8 && size != 4 {
            return Err(cur.err(vat, format!("data size {size} not supported")));
        }
        cur.binary_file = true;
        cur.size_bytes = size;
        cur.begin_raw()?;
        let one = cur.int("the endianness check")?;
        if one != 1 {
            return Err(cur.err(vat, "big-endian binary msh is not supported"));
        }
    } else if file_type != 0 {
        return Err(cur.err(vat, format!("file type {file_type} (0 or 1 expected)")));
    }
    cur.end("MeshFormat")?;
    Ok(version)
}

/// The `$PhysicalNames` section after its keyword, into `raw.names`.
fn physical_names(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let n: usize = cur.parse_word("the number of physical names")?;
    for _ in 0..n {
        let dim: i64 = cur.parse_word("a physical dimension")?;
        let tag: i64 = cur.parse_word("a physical tag")?;
        let name = cur.quoted()?;
        raw.names.insert((dim, tag), name);
    }
    cur.end("PhysicalNames")
}

/// The `$Nodes` section after its keyword (read at `at`), in the format of `version`.
fn nodes_section(cur: &mut Cur, raw: &mut Raw, version: Option<u32>, at: usize) -> R<()> {
    match version {
        Some(2) => nodes2(cur, raw)?,
        Some(_) => {
            cur.begin_raw()?;
            nodes4(cur, raw)?;
        }
        None => return Err(cur.err(at, "$Nodes before $MeshFormat")),
    }
    cur.end("Nodes")
}

/// The `$Elements` section after its keyword, in the format of `version` (known: the nodes came
/// first).
fn elements_section(cur: &mut Cur, raw: &mut Raw, version: Option<u32>) -> R<()> {
    match version {
        Some(2) => elements2(cur, raw)?,
        _ => {
            cur.begin_raw()?;
            elements4(cur, raw)?;
        }
    }
    cur.end("Elements")
}

/// An unknown section `w` (its keyword read at `at`): skipped to its end marker.
fn skip_section(cur: &mut Cur, w: &str, at: usize) -> R<()> {
    let marker = format!("$End{}", &w[1..]);
    let from = cur.pos;
    match cur.data[from..]
        .windows(marker.len())
        .position(|x| x == marker.as_bytes())
    {
        Some(i) => cur.pos = from + i + marker.len(),
        None => return Err(cur.err(at, format!("section {w} has no {marker}"))),
    }
    Ok(())
}

fn nodes2(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let n: usize = cur.parse_word("the number of nodes")?;
    for _ in 0..n {
        cur.skip_ws();
        let at = cur.pos;
        let tag: u64 = cur.parse_word("a node tag")?;
        let xyz = [cur.real("x")?, cur.real("y")?, cur.real("z")?];
        raw.add_node(cur, at, at, tag, xyz)?;
    }
    Ok(())
}

fn elements2(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let n: usize = cur.parse_word("the number of elements")?;
    for _ in 0..n {
        cur.skip_ws();
        let at = cur.pos;
        let _id: u64 = cur.parse_word("an element tag")?;
        let ty: i64 = cur.parse_word("an element type")?;
        let (nn, _) = element_info(ty).ok_or_else(|| cur.err(at, format!("unknown element type {ty}")))?;
        let ntags: usize = cur.parse_word("the number of element tags")?;
        let mut phys = None;
        for i in 0..ntags {
            let t: i64 = cur.parse_word("an element tag")?;
            if i == 0 && t != 0 {
                phys = Some(t);
            }
        }
        let mut nodes = Vec::with_capacity(nn);
        for _ in 0..nn {
            nodes.push(cur.parse_word::<u64>("a node tag")?);
        }
        raw.add_element(cur, at, ty, nodes, phys)?;
    }
    Ok(())
}

fn entities(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let counts = [
        cur.size("the number of points")?,
        cur.size("the number of curves")?,
        cur.size("the number of surfaces")?,
        cur.size("the number of volumes")?,
    ];
    for (dim, &n) in counts.iter().enumerate() {
        for _ in 0..n {
            let tag = cur.int("an entity tag")?;
            let n_coords = if dim == 0 { 3 } else { 6 };
            for _ in 0..n_coords {
                cur.real("an entity coordinate")?;
            }
            let np = cur.size("the number of physical tags")?;
            let mut phys = Vec::new();
            for _ in 0..np {
                phys.push(cur.int("a physical tag")?);
            }
            if dim > 0 {
                let nb = cur.size("the number of bounding entities")?;
                for _ in 0..nb {
                    cur.int("a bounding entity")?;
                }
            }
            raw.entity_phys.insert((dim as i64, tag), phys);
        }
    }
    Ok(())
}

fn nodes4(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let n_blocks = cur.size("the number of node blocks")?;
    let _n = cur.size("the number of nodes")?;
    let _min = cur.size("the minimum node tag")?;
    let _max = cur.size("the maximum node tag")?;
    for _ in 0..n_blocks {
        let dim = cur.int("an entity dimension")?;
        let _tag = cur.int("an entity tag")?;
        let parametric = cur.int("the parametric flag")?;
        let n = cur.size("the number of nodes in the block")?;
        let mut tags = Vec::new();
        for _ in 0..n {
            cur.skip_ws_if_text();
            tags.push((cur.pos, cur.size("a node tag")? as u64));
        }
        let extra = if parametric != 0 { dim.clamp(0, 3) as usize } else { 0 };
        for (tag_at, tag) in tags {
            cur.skip_ws_if_text();
            let at = cur.pos;
            let xyz = [cur.real("x")?, cur.real("y")?, cur.real("z")?];
            for _ in 0..extra {
                cur.real("a parametric coordinate")?;
            }
            raw.add_node(cur, tag_at, at, tag, xyz)?;
        }
    }
    Ok(())
}

fn elements4(cur: &mut Cur, raw: &mut Raw) -> R<()> {
    let n_blocks = cur.size("the number of element blocks")?;
    let _n = cur.size("the number of elements")?;
    let _min = cur.size("the minimum element tag")?;
    let _max = cur.size("the maximum element tag")?;
    for _ in 0..n_blocks {
        cur.skip_ws_if_text();
        let bat = cur.pos;
        let dim = cur.int("an entity dimension")?;
        let tag = cur.int("an entity tag")?;
        let ty = cur.int("an element type")?;
        let n = cur.size("the number of elements in the block")?;
        let (nn, _) = element_info(ty).ok_or_else(|| cur.err(bat, format!("unknown element type {ty}")))?;
        let phys = raw.entity_phys.get(&(dim, tag)).and_then(|p| p.first().copied());
        for _ in 0..n {
            cur.skip_ws_if_text();
            let at = cur.pos;
            let _etag = cur.size("an element tag")?;
            let mut nodes = Vec::with_capacity(nn);
            for _ in 0..nn {
                nodes.push(cur.size("a node tag")? as u64);
            }
            raw.add_element(cur, at, ty, nodes, phys)?;
        }
    }
    Ok(())
}

impl Cur<'_> {
    fn skip_ws_if_text(&mut self) {
        if !self.raw {
            self.skip_ws();
        }
    }
}

fn build(cur: &Cur, raw: Raw, thickness: f64) -> R<Mesh> {
    if raw.solids.is_empty() {
        build_plane(cur, raw, thickness)
    } else {
        build_extruded(cur, raw)
    }
}

/// The cell's vertex loop as node indices, or `None` for a duplicate of an earlier element.
fn element_nodes(
    cur: &Cur,
    raw: &Raw,
    tags: &[u64],
    at: usize,
    seen: &mut std::collections::HashSet<Vec<usize>>,
) -> R<Option<Vec<usize>>> {
    let idx = tags.iter().map(|&t| raw.node(cur, t, at)).collect::<R<Vec<usize>>>()?;
    let mut key = idx.clone();
    key.sort_unstable();
    if key.windows(2).any(|w| w[0] == w[1]) {
        return Err(cur.err(at, "element repeats a node"));
    }
    Ok(seen.insert(key).then_some(idx))
}

fn check_area(cur: &Cur, raw: &Raw, idx: &[usize], at: usize) -> R<()> {
    let pts: Vec<Vec2> = idx
        .iter()
        .map(|&v| Vec2::new(raw.coords[v][0], raw.coords[v][1]))
        .collect();
    let (area, _) = polygon_area_centroid(&pts);
    if !(area.abs() > 0.0 && area.is_finite()) {
        return Err(cur.err(at, format!("element has zero or non-finite area ({area})")));
    }
    Ok(())
}

/// The used nodes (`use_[i]`), renumbered in file order: the map from node index to point index
/// (`usize::MAX` for the others) and the (x, y) points.
fn plane_points(raw: &Raw, use_: &[bool]) -> (Vec<usize>, Vec<Vec2>) {
    let mut map = vec![usize::MAX; raw.coords.len()];
    let mut points = Vec::new();
    for (i, m) in map.iter_mut().enumerate() {
        if use_[i] {
            *m = points.len();
            points.push(Vec2::new(raw.coords[i][0], raw.coords[i][1]));
        }
    }
    (map, points)
}

/// The largest (x, y) extent of some nodes.
fn extent(raw: &Raw, nodes: impl Iterator<Item = usize>) -> f64 {
    let (mut lo, mut hi) = (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY));
    for v in nodes {
        let p = Vec2::new(raw.coords[v][0], raw.coords[v][1]);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    (hi - lo).max()
}

fn build_plane(cur: &Cur, raw: Raw, thickness: f64) -> R<Mesh> {
    if raw.faces.is_empty() {
        return Err(cur.err(
            cur.data.len(),
            "no triangles, quadrilaterals, prisms or hexahedra in the mesh",
        ));
    }
    // cells as node indices, duplicates merged
    let mut seen = std::collections::HashSet::new();
    let mut cells: Vec<Vec<usize>> = Vec::new();
    for (tags, _, at) in &raw.faces {
        if let Some(idx) = element_nodes(cur, &raw, tags, *at, &mut seen)? {
            check_area(cur, &raw, &idx, *at)?;
            cells.push(idx);
        }
    }
    // keep the used nodes, in file order
    let mut used = vec![false; raw.coords.len()];
    for &v in cells.iter().flatten() {
        used[v] = true;
    }
    let (map, points) = plane_points(&raw, &used);
    let extent = extent(&raw, (0..used.len()).filter(|&i| used[i]));
    let first = (0..used.len()).find(|&i| used[i]).unwrap_or(0);
    let z0 = raw.coords[first][2];
    if let Some(i) = (0..used.len()).find(|&i| used[i] && (raw.coords[i][2] - z0).abs() > 1e-9 * extent) {
        return Err(cur.err(
            raw.node_at[i],
            format!(
                "the mesh is not plane: a node at z = {}, the first at z = {z0} (only plane z = const meshes)",
                raw.coords[i][2]
            ),
        ));
    }
    for c in cells.iter_mut() {
        for v in c.iter_mut() {
            *v = map[*v];
        }
    }
    // the physical curves of the edges
    let mut edge_phys: HashMap<(usize, usize), i64> = HashMap::new();
    for (tags, phys) in &raw.lines {
        if let (Some(p), Some(&a), Some(&b)) = (phys, raw.node_index.get(&tags[0]), raw.node_index.get(&tags[1])) {
            let (a, b) = (map[a], map[b]);
            if a != usize::MAX && b != usize::MAX {
                edge_phys.entry((a.min(b), a.max(b))).or_insert(*p);
            }
        }
    }
    finish(cur, &raw, points, cells, &edge_phys, 1, thickness)
}

/// Gmsh's local faces and edges of a prism (6 nodes) and a hexahedron (8 nodes).
const PRISM_FACES: &[&[usize]] = &[&[0, 1, 2], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]];
const PRISM_EDGES: &[[usize; 2]] = &[[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 3], [0, 3], [1, 4], [2, 5]];
const HEX_FACES: &[&[usize]] = &[
    &[0, 1, 2, 3],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[1, 2, 6, 5],
    &[2, 3, 7, 6],
    &[3, 0, 4, 7],
];
const HEX_EDGES: &[[usize; 2]] = &[
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// A one-layer extrusion along z: prisms and hexahedra between two z levels.
fn build_extruded(cur: &Cur, raw: Raw) -> R<Mesh> {
    let mut seen = std::collections::HashSet::new();
    let mut solids: Vec<(Vec<usize>, usize)> = Vec::new();
    for (tags, at) in &raw.solids {
        if let Some(idx) = element_nodes(cur, &raw, tags, *at, &mut seen)? {
            solids.push((idx, *at));
        }
    }
    let levels = Levels::of(cur, &raw, &solids)?;
    // every node of a 3D element or of a boundary face lies on one of the two levels
    let mut faces: Vec<(Vec<usize>, Option<i64>, usize)> = Vec::new();
    for (tags, phys, at) in &raw.faces {
        let idx = tags.iter().map(|&t| raw.node(cur, t, *at)).collect::<R<Vec<usize>>>()?;
        faces.push((idx, *phys, *at));
    }
    levels.check_nodes(cur, &solids, &faces)?;
    // the cells: each element's face on the lower level
    let mut cells: Vec<Vec<usize>> = Vec::with_capacity(solids.len());
    for (s, at) in &solids {
        cells.push(levels.lower_face(cur, s, *at)?);
    }
    let mut on_cells = vec![false; raw.coords.len()];
    for &v in cells.iter().flatten() {
        on_cells[v] = true;
    }
    let (map, points) = plane_points(&raw, &on_cells);
    for c in cells.iter_mut() {
        for v in c.iter_mut() {
            *v = map[*v];
        }
    }
    let edge_phys = levels.side_edges(cur, &faces, &map)?;
    finish(cur, &raw, points, cells, &edge_phys, 2, levels.depth)
}

/// The two z levels of a one-layer extrusion ([`build_extruded`]).
struct Levels<'r> {
    raw: &'r Raw,
    /// the lowest and the highest z of the prisms and hexahedra
    z_lo: f64,
    z_hi: f64,
    /// `z_hi - z_lo`
    depth: f64,
    /// how far from a level a node on it may be (1e-9 of the mesh size)
    tol: f64,
}

impl<'r> Levels<'r> {
    /// The levels of the prisms and hexahedra `solids` (node indices, where read), checked: apart.
    fn of(cur: &Cur, raw: &'r Raw, solids: &[(Vec<usize>, usize)]) -> R<Levels<'r>> {
        let (mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in solids.iter().flat_map(|(s, _)| s) {
            z_lo = z_lo.min(raw.coords[v][2]);
            z_hi = z_hi.max(raw.coords[v][2]);
        }
        let depth = z_hi - z_lo;
        let tol = 1e-9 * extent(raw, solids.iter().flat_map(|(s, _)| s.iter().copied())).max(depth);
        if !(depth > tol && depth.is_finite()) {
            return Err(cur.err(
                solids[0].1,
                format!("the 3D elements are flat (all nodes at z = {z_lo})"),
            ));
        }
        Ok(Levels {
            raw,
            z_lo,
            z_hi,
            depth,
            tol,
        })
    }

    /// The level of node `v`: `Some(false)` the lower, `Some(true)` the upper, `None` neither.
    fn level(&self, v: usize) -> Option<bool> {
        let z = self.raw.coords[v][2];
        if (z - self.z_lo).abs() <= self.tol {
            Some(false)
        } else if (z - self.z_hi).abs() <= self.tol {
            Some(true)
        } else {
            None
        }
    }

    fn upper(&self, v: usize) -> bool {
        self.level(v) == Some(true)
    }

    /// Every node of the `solids` and `faces` lies on one of the two levels.
    fn check_nodes(
        &self,
        cur: &Cur,
        solids: &[(Vec<usize>, usize)],
        faces: &[(Vec<usize>, Option<i64>, usize)],
    ) -> R<()> {
        let raw = self.raw;
        let (z_lo, z_hi) = (self.z_lo, self.z_hi);
        let mut used = vec![false; raw.coords.len()];
        for &v in solids
            .iter()
            .flat_map(|(s, _)| s)
            .chain(faces.iter().flat_map(|(f, _, _)| f))
        {
            used[v] = true;
        }
        if let Some(v) = (0..used.len()).find(|&v| used[v] && self.level(v).is_none()) {
            return Err(cur.err(
                raw.node_at[v],
                format!(
                    "node {} at z = {} lies on neither z level of the extrusion (z = {z_lo}, z = {z_hi}): only \
                     one-layer extrusions along z are read (not several layers, nor a surface tilted out of the \
                     (x, y) plane)",
                    raw.node_tags[v], raw.coords[v][2]
                ),
            ));
        }
        Ok(())
    }

    /// Nodes `a` and `b`, on the two levels and joined by an edge of the element read at `at`,
    /// have the same (x, y).
    fn above(&self, cur: &Cur, a: usize, b: usize, at: usize) -> R<()> {
        let raw = self.raw;
        let xy = |v: usize| Vec2::new(raw.coords[v][0], raw.coords[v][1]);
        if (xy(a) - xy(b)).norm() <= self.tol {
            return Ok(());
        }
        Err(cur.err(
            at,
            format!(
                "not extruded straight along z: node {} at (x, y) = ({}, {}) is joined to node {} at ({}, {}) on \
                 the other z level",
                raw.node_tags[a],
                raw.coords[a][0],
                raw.coords[a][1],
                raw.node_tags[b],
                raw.coords[b][0],
                raw.coords[b][1]
            ),
        ))
    }

    /// The face on the lower level of the prism or hexahedron `s` (node indices) read at `at`,
    /// checked: one face on each level, joined by edges along z, a non-zero area.
    fn lower_face(&self, cur: &Cur, s: &[usize], at: usize) -> R<Vec<usize>> {
        let (z_lo, z_hi) = (self.z_lo, self.z_hi);
        let (table, edges) = if s.len() == 6 {
            (PRISM_FACES, PRISM_EDGES)
        } else {
            (HEX_FACES, HEX_EDGES)
        };
        let half = s.len() / 2;
        let lower = table
            .iter()
            .find(|f| f.len() == half && f.iter().all(|&i| !self.upper(s[i])))
            .filter(|_| s.iter().filter(|&&v| self.upper(v)).count() == half)
            .ok_or_else(|| {
                cur.err(
                    at,
                    format!(
                        "the element does not have one face on each z level (z = {z_lo}, z = {z_hi}): not a \
                         one-layer extrusion along z"
                    ),
                )
            })?;
        for &[i, j] in edges {
            if self.upper(s[i]) != self.upper(s[j]) {
                self.above(cur, s[i], s[j], at)?;
            }
        }
        let loop_: Vec<usize> = lower.iter().map(|&i| s[i]).collect();
        check_area(cur, self.raw, &loop_, at)?;
        Ok(loop_)
    }

    /// The physical surface of each cell edge (`map`: node index → point index) that a side face
    /// of one covers: quadrilaterals with two nodes on each level; the faces lying in one level
    /// (front and back) make no patch.
    fn side_edges(
        &self,
        cur: &Cur,
        faces: &[(Vec<usize>, Option<i64>, usize)],
        map: &[usize],
    ) -> R<HashMap<(usize, usize), i64>> {
        let mut edge_phys: HashMap<(usize, usize), i64> = HashMap::new();
        for (f, phys, at) in faces {
            let Some(p) = phys else { continue };
            let n_up = f.iter().filter(|&&v| self.upper(v)).count();
            if n_up == 0 || n_up == f.len() {
                continue;
            }
            let (a, b) = self.side_edge(cur, f, n_up, *at)?;
            let (a, b) = (map[a], map[b]);
            if a != usize::MAX && b != usize::MAX {
                edge_phys.entry((a.min(b), a.max(b))).or_insert(*p);
            }
        }
        Ok(edge_phys)
    }

    /// The lower edge (node indices) of the face `f` read at `at`, with `n_up` of its nodes on the
    /// upper level and some on the lower, checked: a quadrilateral extruded straight along z.
    fn side_edge(&self, cur: &Cur, f: &[usize], n_up: usize, at: usize) -> R<(usize, usize)> {
        let n = f.len();
        let first = (0..n).find(|&i| !self.upper(f[i]) && !self.upper(f[(i + 1) % n]));
        match first {
            Some(i) if n == 4 && n_up == 2 => {
                let (a, b) = (f[i], f[(i + 1) % 4]);
                self.above(cur, a, f[(i + 3) % 4], at)?;
                self.above(cur, b, f[(i + 2) % 4], at)?;
                Ok((a, b))
            }
            _ => Err(cur.err(
                at,
                format!(
                    "a {} with {n_up} of its {n} nodes on the upper z level: neither a side face (a \
                     quadrilateral with an edge on each level) nor a front or back face",
                    if n == 3 { "triangle" } else { "quadrilateral" }
                ),
            )),
        }
    }
}

/// The patches and the [`Mesh`]: a boundary edge goes to the patch of its physical group
/// (`edge_phys`, named by `$PhysicalNames` of dimension `dim`), the others to `defaultFaces`.
fn finish(
    cur: &Cur,
    raw: &Raw,
    points: Vec<Vec2>,
    cells: Vec<Vec<usize>>,
    edge_phys: &HashMap<(usize, usize), i64>,
    dim: i64,
    thickness: f64,
) -> R<Mesh> {
    let mut count: HashMap<(usize, usize), u32> = HashMap::new();
    for c in &cells {
        for i in 0..c.len() {
            let (a, b) = (c[i], c[(i + 1) % c.len()]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut boundary: Vec<((usize, usize), Option<i64>)> = count
        .iter()
        .filter(|(_, &n)| n == 1)
        .map(|(&e, _)| (e, edge_phys.get(&e).copied()))
        .collect();
    boundary.sort_unstable();
    let tags: BTreeSet<i64> = boundary.iter().filter_map(|(_, p)| *p).collect();
    let mut names: Vec<String> = Vec::new();
    let mut tag_patch: HashMap<i64, usize> = HashMap::new();
    for t in &tags {
        let name = raw
            .names
            .get(&(dim, *t))
            .cloned()
            .unwrap_or_else(|| format!("patch{t}"));
        let i = match names.iter().position(|n| *n == name) {
            Some(i) => i,
            None => {
                names.push(name);
                names.len() - 1
            }
        };
        tag_patch.insert(*t, i);
    }
    let default = if boundary.iter().any(|(_, p)| p.is_none()) {
        names.iter().position(|n| n == "defaultFaces").unwrap_or_else(|| {
            names.push("defaultFaces".into());
            names.len() - 1
        })
    } else {
        usize::MAX
    };
    let key = |p: Vec2, q: Vec2| {
        let a = [p.x.to_bits(), p.y.to_bits()];
        let b = [q.x.to_bits(), q.y.to_bits()];
        if a <= b {
            [a[0], a[1], b[0], b[1]]
        } else {
            [b[0], b[1], a[0], a[1]]
        }
    };
    let mut classes: HashMap<[u64; 4], usize> = HashMap::new();
    for ((a, b), p) in &boundary {
        let patch = p.map(|t| tag_patch[&t]).unwrap_or(default);
        if let Some(old) = classes.insert(key(points[*a], points[*b]), patch) {
            if old != patch {
                return Err(ReadError::new(
                    cur.file,
                    Location::Whole,
                    format!(
                        "two boundary edges at {:?} (duplicate nodes?)",
                        (points[*a] + points[*b]) * 0.5
                    ),
                ));
            }
        }
    }
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    // what can still fail here is topological (an edge shared by three cells): the whole mesh
    Mesh::from_polygons(points, cells, &name_refs, thickness, |p, q| {
        classes.get(&key(p, q)).copied()
    })
    .map_err(|e| ReadError::new(cur.file, Location::Whole, e.to_string()))
}
