//! The fluid's VTK frames (`fluid_<cycle>.vtu`: the mesh's cells and their fields) and the per-particle fluid
//! force of the particles' frames; the one VTU writer every frame goes through.

use super::interval::FluidRun;
use super::mesh::{components, FluidMesh};
use crate::dem::math::Dim;
use crate::dem::world::World;
use anyhow::{Context, Result};
use coupling::mesh::{FvVector, Mesh3, Vec2, Vec3};
use std::path::Path;

/// The per-particle fluid force of the last exchange for the particles' VTK frame (`fluid_force_N`, x y z per
/// particle, matched by id: particles removed since have none), or nothing before the first exchange.
pub fn particle_force_field<D: Dim, M: FluidMesh>(run: &FluidRun<M>, w: &World<D>) -> Vec<(&'static str, Vec<f64>)> {
    let Some((ids, forces)) = &run.particle_force else {
        return vec![];
    };
    let mut v = Vec::with_capacity(3 * w.particles.len());
    if ids == &w.particles.id {
        for f in forces {
            v.extend(components(f));
        }
    } else {
        let by_id: std::collections::HashMap<u32, M::V> = ids.iter().copied().zip(forces.iter().copied()).collect();
        for id in &w.particles.id {
            let f = by_id.get(id).copied().unwrap_or_else(M::V::zeros);
            v.extend(components(&f));
        }
    }
    vec![("fluid_force_N", v)]
}

/// CFDEM's momentum-exchange coefficient per cell, Ksl (kg/(m³·s)): the coupler's field of the last exchange
/// (under a drag law the particles' drag coefficients per unit bulk volume, under the seepage force Darcy's
/// μ ε / k); before any exchange of this process (a resumed run), Darcy's ε ρ g / K from the restored porosity and
/// conductivity; 0 where K is not set.
pub fn momentum_exchange<M: FluidMesh>(run: &FluidRun<M>) -> Vec<f64> {
    let n = run.coupler.backend.mesh().n_cells();
    if run.coupler.ksl.len() == n {
        return run.coupler.ksl.clone();
    }
    let (eps, k) = (&run.coupler.fields.porosity, &run.coupler.conductivity);
    if eps.len() != n || k.len() != n {
        return vec![0.0; n];
    }
    let fluid = &run.coupler.settings.fluid;
    coupling::exchange::darcy_momentum_exchange(eps, k, fluid.density * fluid.gravity)
}

/// The fluid mesh and its fields as a VTK frame (`fluid_<cycle>.vtu`): head, hydraulic conductivity, porosity,
/// damage, the momentum-exchange coefficient Ksl, Darcy velocity, head gradient, particle velocity.
pub fn write_vtk<M: FluidMesh + MeshVtu>(run: &FluidRun<M>, cycle: u64, dir: &std::path::Path) -> Result<()> {
    let mesh = run.coupler.backend.mesh();
    let n = mesh.n_cells();
    let f = &run.coupler.fields;
    let or_zero = |v: &Vec<f64>| if v.len() == n { v.clone() } else { vec![0.0; n] };
    let scalars = vec![
        ("head_m", run.coupler.backend.head()),
        ("K_m_per_s", or_zero(&run.coupler.conductivity)),
        ("voidfraction", or_zero(&f.porosity)),
        ("damage", or_zero(&f.damage)),
        ("Ksl_kg_per_m3_s", momentum_exchange(run)),
    ];
    let grad = run.coupler.backend.gradient();
    let fl = &run.coupler.settings.fluid;
    let vectors = vec![
        ("U_darcy_m_per_s", run.coupler.backend.darcy_velocity()),
        // the seepage force on the skeleton per unit bulk volume, −∇p = −ρg∇h (N/m³)
        (
            "seepage_force_N_per_m3",
            grad.iter().map(|g| -*g * (fl.density * fl.gravity)).collect(),
        ),
        ("grad_h", grad.clone()),
        (
            "Us_m_per_s",
            if f.us.len() == n {
                f.us.clone()
            } else {
                vec![M::V::zeros(); n]
            },
        ),
    ];
    std::fs::create_dir_all(dir)?;
    mesh.write_vtu(&scalars, &vectors, &dir.join(format!("fluid_{cycle:09}.vtu")))
}

/// A fluid mesh as a VTK frame (`.vtu`) with cell fields: the plane's polygons, the 3D mesh's polyhedra.
pub trait MeshVtu: coupling::mesh::FvMesh {
    fn write_vtu(&self, scalars: &[(&str, Vec<f64>)], vectors: &[(&str, Vec<Self::V>)], path: &Path) -> Result<()>;
}

impl MeshVtu for coupling::mesh::Mesh {
    fn write_vtu(&self, scalars: &[(&str, Vec<f64>)], vectors: &[(&str, Vec<Vec2>)], path: &Path) -> Result<()> {
        write_mesh_vtk(self, scalars, vectors, path)
    }
}

impl MeshVtu for Mesh3 {
    fn write_vtu(&self, scalars: &[(&str, Vec<f64>)], vectors: &[(&str, Vec<Vec3>)], path: &Path) -> Result<()> {
        write_mesh3_vtk(self, scalars, vectors, path)
    }
}

/// A 2D fluid mesh as VTK polygons with cell fields.
pub fn write_mesh_vtk(
    mesh: &coupling::mesh::Mesh,
    scalars: &[(&str, Vec<f64>)],
    vectors: &[(&str, Vec<Vec2>)],
    path: &std::path::Path,
) -> Result<()> {
    use vtkio::model::*;
    let mut pts = Vec::with_capacity(3 * mesh.points.len());
    for p in &mesh.points {
        pts.extend([p.x, p.y, 0.0]);
    }
    let mut conn = vec![];
    let mut offsets = vec![];
    for c in &mesh.cell_vertices {
        conn.extend(c.iter().map(|&v| v as u64));
        offsets.push(conn.len() as u64);
    }
    // triangles and quadrilaterals by their own types (as OpenFOAM's foamToVTK writes them), other cells as
    // polygons
    let types = mesh
        .cell_vertices
        .iter()
        .map(|c| match c.len() {
            3 => CellType::Triangle,
            4 => CellType::Quad,
            _ => CellType::Polygon,
        })
        .collect();
    export_vtu(
        fluid_grid(pts, conn, offsets, types, cell_attributes(scalars, vectors)),
        path,
    )
}

/// The fluid frame's unstructured grid: points (x y z), each cell's points (connectivity and end offsets), the
/// cell types and the cell fields.
fn fluid_grid(
    pts: Vec<f64>,
    connectivity: Vec<u64>,
    offsets: Vec<u64>,
    types: Vec<vtkio::model::CellType>,
    cell: Vec<vtkio::model::Attribute>,
) -> vtkio::model::Vtk {
    use vtkio::model::*;
    Vtk {
        version: Version::new((1, 0)),
        byte_order: ByteOrder::LittleEndian,
        title: "seepdem fluid".into(),
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: IOBuffer::F64(pts),
            cells: Cells {
                cell_verts: VertexNumbers::XML { connectivity, offsets },
                types,
            },
            data: Attributes { point: vec![], cell },
        }),
    }
}

/// Cell fields as VTK attributes (vectors with three components, the plane's z = 0).
fn cell_attributes<V: FvVector>(
    scalars: &[(&str, Vec<f64>)],
    vectors: &[(&str, Vec<V>)],
) -> Vec<vtkio::model::Attribute> {
    use vtkio::model::*;
    let mut cell = vec![];
    for (name, v) in scalars {
        cell.push(Attribute::DataArray(DataArray {
            name: name.to_string(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data: IOBuffer::F64(v.clone()),
        }));
    }
    for (name, v) in vectors {
        cell.push(Attribute::DataArray(DataArray {
            name: name.to_string(),
            elem: ElementType::Vectors,
            data: IOBuffer::F64(v.iter().flat_map(components).collect()),
        }));
    }
    cell
}

/// A 3D fluid mesh as VTK polyhedra (`VTK_POLYHEDRON`, type 42) with cell fields: each cell its points and its
/// faces, every face's points ordered so that its normal points out of the cell (OpenFOAM's faces point out of
/// their owner; a neighbour's are reversed). vtkio writes no polyhedron faces, so the `faces` and `faceoffsets`
/// arrays VTK's XML reader takes (ParaView's, meshio's) are added to the file's `Cells`, as ASCII arrays.
pub fn write_mesh3_vtk(
    mesh: &Mesh3,
    scalars: &[(&str, Vec<f64>)],
    vectors: &[(&str, Vec<Vec3>)],
    path: &std::path::Path,
) -> Result<()> {
    use std::fmt::Write;
    use vtkio::model::*;
    let pts: Vec<f64> = mesh.points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let (mut conn, mut offsets) = (vec![], vec![]);
    let (mut faces, mut face_offsets) = (String::new(), String::new());
    // the entries of `faces` so far: each cell's face count, then per face its point count and points
    let mut stream = 0usize;
    let mut seen = vec![usize::MAX; mesh.points.len()];
    for c in 0..mesh.n_cells() {
        let cf = mesh.cell_faces(c);
        write!(faces, "{}", cf.len())?;
        stream += 1;
        for &f in cf {
            let fp = mesh.face(f);
            write!(faces, " {}", fp.len())?;
            stream += 1 + fp.len();
            // the owner sees the face's own order (its normal out of the owner); the neighbour, the reverse
            let own = mesh.owner[f] == c;
            for k in 0..fp.len() {
                let v = if own { fp[k] } else { fp[fp.len() - 1 - k] };
                write!(faces, " {v}")?;
                if seen[v] != c {
                    seen[v] = c;
                    conn.push(v as u64);
                }
            }
        }
        offsets.push(conn.len() as u64);
        faces.push('\n');
        writeln!(face_offsets, "{stream}")?;
    }
    let types = vec![CellType::Polyhedron; mesh.n_cells()];
    let vtk = fluid_grid(pts, conn, offsets, types, cell_attributes(scalars, vectors));
    let arrays = format!(
        "<DataArray type=\"Int64\" Name=\"faces\" format=\"ascii\">\n{faces}</DataArray>\
         <DataArray type=\"Int64\" Name=\"faceoffsets\" format=\"ascii\">\n{face_offsets}</DataArray></Cells>"
    );
    write_vtu_with(vtk, path, |xml| {
        if xml.matches("</Cells>").count() != 1 {
            anyhow::bail!(
                "vtkio wrote {} cell sections, expected one",
                xml.matches("</Cells>").count()
            );
        }
        // meshio's polyhedron reader takes the offsets as a flat list (VTK's own writer gives them no component
        // count)
        let flat = "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">";
        let offsets = xml.replace(
            "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\" NumberOfComponents=\"1\">",
            flat,
        );
        if !offsets.contains(flat) {
            anyhow::bail!("vtkio's cell offsets are not in the form expected");
        }
        Ok(offsets.replace("</Cells>", &arrays))
    })
}

/// Write a VTK XML unstructured grid atomically, in the form every reader takes: vtkio's XML is amended where
/// VTK's own writer differs — `NumberOfCells="0"` on a piece without cells (vtkio leaves the attribute out, and
/// VTK's reader, ParaView's, then refuses the file), and the connectivity and offsets declared `Int64` as VTK
/// writes them (vtkio declares `UInt64`, on which meshio's polygon reader fails; the bytes are the same for
/// every index below 2⁶³).
pub fn export_vtu(vtk: vtkio::model::Vtk, path: &Path) -> Result<()> {
    write_vtu_with(vtk, path, Ok)
}

/// [`export_vtu`] with the XML amended by `amend` before it is written.
fn write_vtu_with(vtk: vtkio::model::Vtk, path: &Path, amend: impl FnOnce(String) -> Result<String>) -> Result<()> {
    let mut xml = Vec::new();
    vtk.write_xml(&mut xml)
        .map_err(|e| anyhow::anyhow!("writing {}: {e:?}", path.display()))?;
    let mut text = String::from_utf8(xml).context("vtkio wrote XML that is not UTF-8")?;
    for name in ["connectivity", "offsets"] {
        text = text.replace(
            &format!("<DataArray type=\"UInt64\" Name=\"{name}\""),
            &format!("<DataArray type=\"Int64\" Name=\"{name}\""),
        );
    }
    let mut out = String::with_capacity(text.len() + 64);
    let mut rest = text.as_str();
    while let Some(k) = rest.find("<Piece ") {
        let end = k + rest[k..].find('>').unwrap_or(rest.len() - k);
        out.push_str(&rest[..end]);
        if !rest[k..end].contains("NumberOfCells=") {
            out.push_str(" NumberOfCells=\"0\"");
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    let out = amend(out)?;
    coupling::write_atomic_durable(path, out.as_bytes()).with_context(|| format!("writing {}", path.display()))
}
