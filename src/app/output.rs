//! Run outputs: `timeseries.csv`, `cracks.csv`, `summary.json`, VTK (particles, bonds, cracks) with `.pvd`
//! series for ParaView. Files are written to a temporary name and renamed, so a reader never sees half a file.

use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::*;

/// The pvpython script written into every run folder: it opens the run's VTK series in ParaView
/// (`pvpython OUT/view-in-paraview.py`, `paraview --script=OUT/view-in-paraview.py`, `--check` to list them).
pub const PARAVIEW_SCRIPT: &str = "view-in-paraview.py";
const PARAVIEW_SCRIPT_TEXT: &str = include_str!("../../assets/view-in-paraview.py");

/// Write the ParaView script into a run folder.
pub fn write_paraview_script(dir: &Path) -> Result<()> {
    write_atomic(&dir.join(PARAVIEW_SCRIPT), PARAVIEW_SCRIPT_TEXT.as_bytes())
}

use coupling::{TMP_PREFIX, TMP_SUFFIX};

/// Write `bytes` to `path` atomically (coupling's writer: a temporary in the same folder, synced, renamed), the
/// error naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    coupling::write_atomic_durable(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Remove the temporary files a killed run left in `dir` (and its `vtk` folder). Call only while holding the
/// folder's lock ([`lock_folder`]), so that no other run is writing them.
pub fn remove_stale_temporaries(dir: &Path) {
    for d in [dir.to_path_buf(), dir.join("vtk")] {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            if name.starts_with(TMP_PREFIX) && name.ends_with(TMP_SUFFIX) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// A run's hold on its output folder: an advisory lock on `OUT/.lock`, released when dropped (or when the
/// process ends, however it ends).
pub struct FolderLock {
    _file: std::fs::File,
}

/// Take the output folder for one run: a second run (or resume) into the same folder while the first is alive is
/// refused with the holder's process id, instead of interleaving their files.
pub fn lock_folder(dir: &Path) -> Result<FolderLock> {
    use std::io::{Read, Seek};
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(".lock");
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    match f.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = f.read_to_string(&mut holder);
            anyhow::bail!(
                "{} is in use by another seepdem run (pid {}): give this run another --out, or wait for that one",
                dir.display(),
                holder.trim()
            );
        }
        Err(std::fs::TryLockError::Error(e)) => {
            return Err(e).with_context(|| format!("locking {}", path.display()));
        }
    }
    f.set_len(0)?;
    f.seek(std::io::SeekFrom::Start(0))?;
    write!(f, "{}", std::process::id())?;
    f.flush()?;
    remove_stale_temporaries(dir);
    Ok(FolderLock { _file: f })
}

/// A number from a summary's JSON: a number, or a number written as a string (`fluid.last` before 2026-12-17).
pub fn json_number(v: &serde_json::Value) -> Option<f64> {
    v.as_f64().or_else(|| v.as_str()?.parse().ok())
}

/// Write `value` as pretty-printed JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, serde_json::to_string_pretty(value)?.as_bytes())
}

/// Time-series columns for a world, with `extra` columns (the seepage coupling's) before the stage name.
pub fn timeseries_header<D: Dim>(w: &World<D>, extra: &[String]) -> String {
    let mut h = vec![
        "cycle",
        "time_s",
        "dt_s",
        "kinetic_energy_J",
        "strain_energy_J",
        "damping_work_J",
        "crack_energy_J",
        "contacts",
        "bonds",
        "cracks_tensile",
        "cracks_shear",
        "unbalanced_ratio",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for wall in &w.walls {
        h.push(format!("{}_stress_Pa", wall.name));
        h.push(format!("{}_position_m", wall.name));
    }
    h.extend(extra.iter().cloned());
    h.push("stage".into());
    h.join(",")
}

/// One time-series row; `walls` are the walls of the header (a removed wall's cells are left empty).
pub fn timeseries_row<D: Dim>(w: &World<D>, walls: &[String], stage: &str, extra: &[String]) -> String {
    let mut r = vec![
        w.cycle.to_string(),
        format!("{:.9e}", w.time),
        format!("{:.6e}", w.dt),
        format!("{:.9e}", w.particles.kinetic_energy()),
        format!("{:.9e}", w.strain_energy()),
        format!("{:.9e}", w.energy.damping),
        format!("{:.9e}", w.energy.cracks),
        w.contact_count().to_string(),
        w.bond_count().to_string(),
        w.broken[0].to_string(),
        w.broken[1].to_string(),
        format!("{:.6e}", w.unbalanced_ratio()),
    ];
    for name in walls {
        let Some(wall) = w.walls.iter().find(|x| &x.name == name) else {
            r.push(String::new());
            r.push(String::new());
            continue;
        };
        r.push(format!("{:.9e}", wall.stress()));
        let a = wall.box_side.map(|(a, _)| a).unwrap_or(0);
        r.push(format!(
            "{:.9e}",
            if wall.box_side.is_some() {
                wall.point.get(a)
            } else {
                wall.point.dot(&wall.normal)
            }
        ));
    }
    r.extend(extra.iter().cloned());
    r.push(stage.to_string());
    r.join(",")
}

pub fn cracks_csv<D: Dim>(w: &World<D>) -> String {
    let mut s = String::from("cycle,time_s,x_m,y_m,z_m,nx,ny,nz,type,energy_J,sigma_Pa,tau_Pa,tau_c_Pa,id_i,id_j\n");
    for c in &w.cracks {
        let p = c.pos.to_vec();
        let n = c.normal.to_vec();
        let z = |v: &Vec<f64>| v.get(2).cloned().unwrap_or(0.0);
        s += &format!(
            "{},{:.9e},{:.9e},{:.9e},{:.9e},{:.6},{:.6},{:.6},{},{:.6e},{:.6e},{:.6e},{:.6e},{},{}\n",
            c.cycle,
            c.time,
            p[0],
            p[1],
            z(&p),
            n[0],
            n[1],
            z(&n),
            if c.tensile { "tensile" } else { "shear" },
            c.energy,
            c.sigma,
            c.tau,
            c.tau_c,
            c.id_i,
            c.id_j
        );
    }
    s
}

/// Energy magnitude of a released energy E (J): M_e = (2/3)·log10(E) − 2.9 (Choy & Boatwright 1995, the radiated
/// energy magnitude), None for E ≤ 0. A crack's energy is the bond's released strain energy; in 2D it is per metre
/// of thickness and is taken over 1 m. This is an upper bound on the radiated energy (all of the bond's stored
/// energy), so the magnitudes rank the events rather than predict field magnitudes.
pub fn energy_magnitude(e: f64) -> Option<f64> {
    (e > 0.0).then(|| 2.0 / 3.0 * e.log10() - 2.9)
}

/// The crack catalogue as a microseismic-style event list: one event per broken bond.
pub fn events_csv<D: Dim>(w: &World<D>) -> String {
    let mut s = String::from("time_s,cycle,x_m,y_m,z_m,energy_J,magnitude_Me,type\n");
    for c in &w.cracks {
        let p = c.pos.to_vec();
        s += &format!(
            "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.6e},{},{}\n",
            c.time,
            c.cycle,
            p[0],
            p[1],
            p.get(2).cloned().unwrap_or(0.0),
            c.energy,
            energy_magnitude(c.energy)
                .map(|m| format!("{m:.4}"))
                .unwrap_or_default(),
            if c.tensile { "tensile" } else { "shear" },
        );
    }
    s
}

fn point3<V: VecN>(v: &V, out: &mut Vec<f64>) {
    for k in 0..3 {
        out.push(if k < V::LEN { v.get(k) } else { 0.0 });
    }
}

fn scalars(name: &str, data: Vec<f64>) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.into(),
        elem: ElementType::Scalars {
            num_comp: 1,
            lookup_table: None,
        },
        data: IOBuffer::F64(data),
    })
}
fn vectors(name: &str, data: Vec<f64>) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.into(),
        elem: ElementType::Vectors,
        data: IOBuffer::F64(data),
    })
}

fn grid(
    points: Vec<f64>,
    conn: Vec<u64>,
    offsets: Vec<u64>,
    kind: CellType,
    point: Vec<Attribute>,
    cell: Vec<Attribute>,
) -> Vtk {
    let n = offsets.len();
    Vtk {
        version: Version::new((1, 0)),
        byte_order: ByteOrder::LittleEndian,
        title: "seepdem".into(),
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: IOBuffer::F64(points),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: conn,
                    offsets,
                },
                types: vec![kind; n],
            },
            data: Attributes { point, cell },
        }),
    }
}

/// One VTK frame: particles, bonds (lines between centres) and cracks (points), named by cycle.
/// `extra` adds per-particle vectors to `particles_*.vtu` (name, x y z per particle), such as the fluid force.
pub fn write_vtk<D: Dim>(w: &World<D>, dir: &Path, extra: &[(&str, Vec<f64>)]) -> Result<Vec<(String, PathBuf)>> {
    std::fs::create_dir_all(dir)?;
    let n = w.particles.len();
    if let Some((name, v)) = extra.iter().find(|(_, v)| v.len() != 3 * n) {
        anyhow::bail!(
            "the particle field {name} has {} values for {n} particles (3 each)",
            v.len()
        );
    }
    let order = id_order(w);
    let (pts, particles) = particles_vtk(w, &order, extra);
    let bonds = bonds_vtk(w, &order, pts);
    let cracks = cracks_vtk(w);
    let mut written = vec![];
    for (name, vtk) in [("particles", particles), ("bonds", bonds), ("cracks", cracks)] {
        let path = dir.join(format!("{name}_{:09}.vtu", w.cycle));
        crate::fluid::export_vtu(vtk, &path)?;
        written.push((name.to_string(), path));
    }
    Ok(written)
}

/// The particles' frame (a vertex per particle with its fields and the `extra` vectors), and their centres
/// (x y z each) for the bonds' frame. The particles are written in id order, whatever their order in memory
/// (`World::sort` renumbers them; LAMMPS' `dump_modify sort id`), so a point's index in ParaView is the same in
/// every frame.
fn particles_vtk<D: Dim>(w: &World<D>, order: &[usize], extra: &[(&str, Vec<f64>)]) -> (Vec<f64>, Vtk) {
    let p = &w.particles;
    let n = p.len();
    let mut pts = Vec::with_capacity(3 * n);
    let (mut vel, mut force, mut disp) = (vec![], vec![], vec![]);
    for &a in order {
        point3(&p.pos[a], &mut pts);
        point3(&p.vel[a], &mut vel);
        point3(&p.force[a], &mut force);
        point3(&(p.pos[a] - p.pos0[a]), &mut disp);
    }
    let spin = |a: usize| {
        if D::N == 2 {
            p.omega[a].get(0)
        } else {
            p.omega[a].norm()
        }
    };
    let bonds = w.bonds_per_particle();
    let damage = w.damage_per_particle();
    let each = |f: &dyn Fn(usize) -> f64| order.iter().map(|&a| f(a)).collect::<Vec<f64>>();
    let each3 = |v: &[f64]| {
        order
            .iter()
            .flat_map(|&a| v[3 * a..3 * a + 3].iter().copied())
            .collect::<Vec<f64>>()
    };
    let particles = grid(
        pts.clone(),
        (0..n as u64).collect(),
        (1..=n as u64).collect(),
        CellType::Vertex,
        vec![
            scalars("radius", each(&|a| p.radius[a])),
            scalars("id", each(&|a| p.id[a] as f64)),
            vectors("velocity", vel),
            vectors("force", force),
            vectors("displacement", disp),
            scalars("spin", each(&spin)),
            scalars("bonded_neighbours", each(&|a| bonds[a] as f64)),
            scalars("damage", each(&|a| damage[a])),
        ]
        .into_iter()
        .chain(w.orientation.then(|| orientation_field(p, order)))
        .chain(extra.iter().map(|(name, v)| vectors(name, each3(v))))
        .collect(),
        vec![],
    );
    (pts, particles)
}

/// The tracked orientations (`World::orientation`) in id order: the angle about z in 2D (a scalar), the rotation
/// vector (axis × angle) in 3D, rad.
fn orientation_field<D: Dim>(p: &crate::dem::particles::Particles<D>, order: &[usize]) -> Attribute {
    let v: Vec<f64> = order.iter().flat_map(|&a| D::q_to_vec(&p.orient[a])).collect();
    if D::N == 2 {
        scalars("orientation", v)
    } else {
        vectors("orientation", v)
    }
}

/// The particles' indices in id order.
fn id_order<D: Dim>(w: &World<D>) -> Vec<usize> {
    let id = &w.particles.id;
    let mut order: Vec<usize> = (0..id.len()).collect();
    if !id.windows(2).all(|p| p[0] < p[1]) {
        order.sort_unstable_by_key(|&a| id[a]);
    }
    order
}

/// The bonds' frame: a line between the centres `pts` (in the id order `order`) of each bonded pair, with its
/// normal and shear force; the lines in the order of their particles' ids.
fn bonds_vtk<D: Dim>(w: &World<D>, order: &[usize], pts: Vec<f64>) -> Vtk {
    let mut slot = vec![0u64; order.len()];
    for (k, &a) in order.iter().enumerate() {
        slot[a] = k as u64;
    }
    let mut lines: Vec<(u64, u64, f64, f64)> = w
        .nlist
        .pairs
        .iter()
        .filter_map(|pair| {
            let b = pair.state.bond.as_ref()?;
            let (si, sj) = (slot[pair.i as usize], slot[pair.j as usize]);
            Some((si.min(sj), si.max(sj), b.f_n, b.f_s.norm()))
        })
        .collect();
    lines.sort_unstable_by_key(|l| (l.0, l.1));
    let conn = lines.iter().flat_map(|l| [l.0, l.1]).collect();
    let nb = lines.len() as u64;
    grid(
        pts,
        conn,
        (1..=nb).map(|k| 2 * k).collect(),
        CellType::Line,
        vec![],
        vec![
            scalars("bond_normal_force_N", lines.iter().map(|l| l.2).collect()),
            scalars("bond_shear_force_N", lines.iter().map(|l| l.3).collect()),
        ],
    )
}

/// The cracks' frame: a point per crack with its type, energy, cycle and normal.
fn cracks_vtk<D: Dim>(w: &World<D>) -> Vtk {
    let mut cp = vec![];
    let (mut ctype, mut cen, mut ccyc, mut cnorm) = (vec![], vec![], vec![], vec![]);
    for c in &w.cracks {
        point3(&c.pos, &mut cp);
        point3(&c.normal, &mut cnorm);
        ctype.push(if c.tensile { 1.0 } else { 2.0 });
        cen.push(c.energy);
        ccyc.push(c.cycle as f64);
    }
    let nc = ctype.len() as u64;
    grid(
        cp,
        (0..nc).collect(),
        (1..=nc).collect(),
        CellType::Vertex,
        vec![
            scalars("type_1tensile_2shear", ctype),
            scalars("energy_J", cen),
            scalars("cycle", ccyc),
            vectors("normal", cnorm),
        ],
        vec![],
    )
}

/// `.pvd` collections (ParaView time series) for every `<name>_<cycle>.vtu` in `dir`, with times from `times`.
pub fn write_pvd(dir: &Path, times: &[(u64, f64)]) -> Result<()> {
    for name in ["particles", "bonds", "cracks", "fluid"] {
        if name == "fluid"
            && !times
                .iter()
                .any(|(c, _)| dir.join(format!("fluid_{c:09}.vtu")).exists())
        {
            continue;
        }
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (cycle, t) in times {
            let file = format!("{name}_{cycle:09}.vtu");
            if dir.join(&file).exists() {
                s += &format!("    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n");
            }
        }
        s += "  </Collection>\n</VTKFile>\n";
        write_atomic(&dir.join(format!("{name}.pvd")), s.as_bytes())?;
    }
    Ok(())
}
