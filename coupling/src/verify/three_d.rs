//! The embedded Darcy solver in 3D against closed forms (the same solver as the plane problems: it is
//! generic over [`FvMesh`]):
//!
//! * [`thiem_extruded`]: Thiem's radial flow on the 2D O-grid annulus extruded into layers (hexahedra);
//! * [`thiem_tet`]: the same flow on an unstructured tetrahedral mesh of the hollow cylinder (Gmsh);
//! * [`sphere`]: steady flow to a spherical cavity, an octant of the shell with symmetry planes (Gmsh
//!   tetrahedra): `h = h_a + (h_R − h_a)(1/a − 1/r)/(1/a − 1/R)`;
//! * [`diffusion_3d`]: transient 1D diffusion along a bar of tetrahedra (Gmsh) or hexahedra;
//! * [`one_layer`]: the plane study mesh solved as a one-layer 3D mesh, against the 2D solve.
//!
//! Each study refines three times and gives the observed orders from `h = (V/N)^(1/3)`. The unstructured
//! meshes are made by Gmsh ([`gmsh_mesh`], which says so when Gmsh is missing); the scripts are here, so a
//! user can open them.

use super::{special::erfc, thiem_head, H0, HE, K_TEST, R0, RE};
use crate::darcy::{BoundaryCondition, DarcyOptions, DarcySolver};
use crate::mesh::gmsh::read_msh_3d;
use crate::mesh::{annulus, extrude, FvMesh, Mesh3, RingPlacement, Vec3};
use crate::CouplingError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::process::Command;

/// Gmsh script of the hollow cylinder R0 ≤ r ≤ RE, 0 ≤ z ≤ `hz` (3 m), tetrahedra of size `f·r` (graded as the
/// O-grids are; the height exceeds the largest size, f·RE, so that the size field is what Gmsh meshes to
/// everywhere and a smaller `f` refines the whole mesh); patches `tunnel`, `outer`, `bottom`, `top`.
pub const HOLLOW_CYLINDER_GEO: &str = r#"// seepdem verify thiem-tet: the hollow cylinder r0 <= r <= re, 0 <= z <= hz, tetrahedra of size f*r
SetFactory("OpenCASCADE");
If (!Exists(f)) f = 0.2; EndIf
If (!Exists(hz)) hz = 3; EndIf
r0 = 1; re = 10;
Cylinder(1) = {0, 0, 0, 0, 0, hz, re};
Cylinder(2) = {0, 0, 0, 0, 0, hz, r0};
BooleanDifference(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Field[1] = MathEval;
Field[1].F = Sprintf("%g * Sqrt(x*x + y*y)", f);
Background Field = 1;
e = 1e-3;
tun() = Surface In BoundingBox{-r0-e, -r0-e, -e, r0+e, r0+e, hz+e};
bot() = Surface In BoundingBox{-re-e, -re-e, -e, re+e, re+e, e};
top() = Surface In BoundingBox{-re-e, -re-e, hz-e, re+e, re+e, hz+e};
out() = Surface{:};
out() -= tun();
out() -= bot();
out() -= top();
Physical Surface("tunnel") = tun();
Physical Surface("bottom") = bot();
Physical Surface("top") = top();
Physical Surface("outer") = out();
Physical Volume("rock") = {3};
"#;

/// Gmsh script of the octant of the spherical shell a ≤ r ≤ R (a = 1 m, R = 5 m), tetrahedra of size `f·r`;
/// patches `cavity`, `outer` and the symmetry planes `x0`, `y0`, `z0`.
pub const SPHERE_OCTANT_GEO: &str = r#"// seepdem verify sphere: an octant of the shell a <= r <= R, tetrahedra of size f*r
SetFactory("OpenCASCADE");
If (!Exists(f)) f = 0.2; EndIf
a = 1; R = 5;
Sphere(1) = {0, 0, 0, R};
Sphere(2) = {0, 0, 0, a};
Box(3) = {0, 0, 0, R, R, R};
BooleanDifference(4) = { Volume{1}; Delete; }{ Volume{2}; Delete; };
BooleanIntersection(5) = { Volume{4}; Delete; }{ Volume{3}; Delete; };
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;
Field[1] = MathEval;
Field[1].F = Sprintf("%g * Sqrt(x*x + y*y + z*z)", f);
Background Field = 1;
e = 1e-3;
cav() = Surface In BoundingBox{-e, -e, -e, a+e, a+e, a+e};
x0() = Surface In BoundingBox{-e, -e, -e, e, R+e, R+e};
y0() = Surface In BoundingBox{-e, -e, -e, R+e, e, R+e};
z0() = Surface In BoundingBox{-e, -e, -e, R+e, R+e, e};
out() = Surface{:};
out() -= cav();
out() -= x0();
out() -= y0();
out() -= z0();
Physical Surface("cavity") = cav();
Physical Surface("outer") = out();
Physical Surface("x0") = x0();
Physical Surface("y0") = y0();
Physical Surface("z0") = z0();
Physical Volume("rock") = {5};
"#;

/// Gmsh script of the bar 0 ≤ x ≤ 1 m of cross-section `w × w` (w = 0.3 m), tetrahedra of size `f` (m);
/// patches `left` (x = 0), `right` (x = 1) and `sides`.
pub const BAR_GEO: &str = r#"// seepdem verify diffusion-3d: the bar 0 <= x <= 1 of cross-section w x w, tetrahedra of size f
SetFactory("OpenCASCADE");
If (!Exists(f)) f = 0.02; EndIf
If (!Exists(w)) w = 0.3; EndIf
Box(1) = {0, 0, 0, 1, w, w};
Mesh.MeshSizeMin = f;
Mesh.MeshSizeMax = f;
e = 1e-6;
left() = Surface In BoundingBox{-e, -e, -e, e, w+e, w+e};
right() = Surface In BoundingBox{1-e, -e, -e, 1+e, w+e, w+e};
sides() = Surface{:};
sides() -= left();
sides() -= right();
Physical Surface("left") = left();
Physical Surface("right") = right();
Physical Surface("sides") = sides();
Physical Volume("bar") = {1};
"#;

/// Run Gmsh on `script` with the numbers `params` set (`-setnumber`) and read the tetrahedra it writes
/// (format 4.1) as a [`Mesh3`]. A missing Gmsh or a failed run is an error that says so.
pub fn gmsh_mesh(script: &str, params: &[(&str, f64)]) -> Result<Mesh3, CouplingError> {
    let dir = scratch_dir()?;
    let geo = dir.join("mesh.geo");
    let msh = dir.join("mesh.msh");
    let result = (|| {
        std::fs::write(&geo, script).map_err(|e| CouplingError::Mesh(format!("writing {}: {e}", geo.display())))?;
        let mut cmd = Command::new("gmsh");
        cmd.arg("-3").arg("-format").arg("msh41").arg("-o").arg(&msh);
        for (name, v) in params {
            cmd.arg("-setnumber").arg(name).arg(v.to_string());
        }
        cmd.arg(&geo);
        let out = cmd.output().map_err(|e| {
            CouplingError::Mesh(format!(
                "the 3D verification meshes are made by Gmsh, which could not be started ({e}): apt-get install gmsh"
            ))
        })?;
        if !out.status.success() {
            let err = String::from_utf8_lossy(&out.stderr);
            let tail: String = err.lines().rev().take(5).collect::<Vec<_>>().join(" / ");
            return Err(CouplingError::Mesh(format!(
                "gmsh failed ({}) on the verification mesh: {tail}",
                out.status
            )));
        }
        read_msh_3d(&msh).map_err(CouplingError::from)
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn scratch_dir() -> Result<std::path::PathBuf, CouplingError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "seepdem-gmsh-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&d).map_err(|e| CouplingError::Mesh(format!("creating {}: {e}", d.display())))?;
    Ok(d)
}

/// One 3D run against a closed form.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Run3 {
    pub cells: usize,
    /// mean cell size (V/N)^(1/3) \[m\]
    pub h: f64,
    /// max over the cells of |h − h_exact| / range
    pub max_error: f64,
    /// volume-weighted RMS of (h − h_exact) / range
    pub rms_error: f64,
    /// |Q − Q_exact| / Q_exact for the flow through the inner boundary (transient: 0)
    pub flow_error: f64,
    /// values the Cholesky factor stores per cell (the fill of the direct solve; the supernodal factor of 3D meshes stores
    /// its dense blocks whole)
    pub factor_nnz_per_cell: f64,
    /// linear solves of the last solve (1 + deferred-correction sweeps)
    pub linear_solves: usize,
}

/// Three refinements of one problem, their observed orders (of the RMS error, from h) and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study3 {
    pub runs: Vec<Run3>,
    pub orders: Vec<f64>,
    pub pass: bool,
}

fn orders_of(runs: &[Run3], err: impl Fn(&Run3) -> f64) -> Vec<f64> {
    runs.windows(2)
        .map(|w| (err(&w[0]) / err(&w[1])).ln() / (w[0].h / w[1].h).ln())
        .collect()
}

/// Compare a solved head with `exact` over the cells.
fn errors<M: FvMesh<V = Vec3>>(s: &DarcySolver<M>, exact: impl Fn(Vec3) -> f64, range: f64) -> (f64, f64) {
    let m = s.mesh();
    let vol = m.cell_volumes();
    let (mut max, mut sq, mut v) = (0.0f64, 0.0, 0.0);
    for (c, h) in s.head().iter().enumerate() {
        let e = (h - exact(m.cell_centre(c))) / range;
        max = max.max(e.abs());
        sq += vol[c] * e * e;
        v += vol[c];
    }
    (max, (sq / v).sqrt())
}

fn run3<M: FvMesh<V = Vec3>>(
    s: &DarcySolver<M>,
    exact: impl Fn(Vec3) -> f64,
    range: f64,
    flow: Option<(&str, f64)>,
    linear_solves: usize,
) -> Result<Run3, CouplingError> {
    let m = s.mesh();
    let (max_error, rms_error) = errors(s, exact, range);
    let flow_error = match flow {
        Some((patch, q_exact)) => (s.patch_outflow(patch)? - q_exact).abs() / q_exact.abs(),
        None => 0.0,
    };
    let n = m.n_cells();
    Ok(Run3 {
        cells: n,
        h: (m.cell_volumes().iter().sum::<f64>() / n as f64).cbrt(),
        max_error,
        rms_error,
        flow_error,
        factor_nnz_per_cell: s.factor_nnz().unwrap_or(0) as f64 / n as f64,
        linear_solves,
    })
}

/// One condition per patch of `mesh` that takes one (every patch but the `empty` ones), by its name.
fn conditions<M: FvMesh>(mesh: &M, by_name: impl Fn(&str) -> BoundaryCondition) -> Vec<(String, BoundaryCondition)> {
    (0..mesh.n_patches())
        .filter(|&p| !mesh.patch_is_empty(p))
        .map(|p| (mesh.patch_name(p).to_string(), by_name(mesh.patch_name(p))))
        .collect()
}

/// Thiem's problem (R0 = 1 m, RE = 10 m, H0 = 0, HE = 25 m, K = 1e-6 m/s) on a 3D mesh of the hollow
/// cylinder with patches `tunnel` and `outer`; every other patch is impermeable. The inflow is per
/// metre of height × the height `hz`.
pub fn thiem_on<M: FvMesh<V = Vec3>>(mesh: M, hz: f64) -> Result<Run3, CouplingError> {
    let bcs = conditions(&mesh, |name| match name {
        "tunnel" => BoundaryCondition::FixedHead(H0),
        "outer" => BoundaryCondition::FixedHead(HE),
        _ => BoundaryCondition::NoFlux,
    });
    let mut s = DarcySolver::new(mesh, &bcs, DarcyOptions::default())?;
    s.set_uniform_conductivity(K_TEST)?;
    let rep = s.solve_steady()?;
    let exact = |p: Vec3| thiem_head(p.xy().norm(), R0, RE, H0, HE);
    // the inflow to the tunnel is the domain's outflow through its wall
    let q_exact = 2.0 * PI * K_TEST * (HE - H0) / (RE / R0).ln() * hz;
    run3(&s, exact, HE - H0, Some(("tunnel", q_exact)), rep.linear_solves)
}

/// [`thiem_on`] the 2D annulus (`n_r × n_θ`, face centres on the circles) extruded into `nz` layers of 1/nz m.
pub fn thiem_extruded(n_r: usize, n_theta: usize, nz: usize) -> Result<Run3, CouplingError> {
    let m2 = annulus(R0, RE, n_r, n_theta, RingPlacement::FaceCentresOnCircle)?;
    thiem_on(extrude(&m2, 0.0, 1.0, nz, "back", "front")?, 1.0)
}

/// Thiem on the extruded annulus, 16 × 16 × 2, 32 × 32 × 4 and 64 × 64 × 8: max error ≤ 2e-4 on the finest,
/// orders ≥ 1.9, inflow within 0.1 %.
pub fn thiem_extruded_study() -> Result<Study3, CouplingError> {
    let runs: Vec<Run3> = [(16, 2), (32, 4), (64, 8)]
        .iter()
        .map(|&(n, nz)| thiem_extruded(n, n, nz))
        .collect::<Result<_, _>>()?;
    let orders = orders_of(&runs, |r| r.rms_error);
    let f = runs.last().unwrap();
    let pass = f.max_error <= 2e-4 && f.flow_error <= 1e-3 && orders.iter().all(|&p| p >= 1.9);
    Ok(Study3 { runs, orders, pass })
}

/// Thiem on Gmsh's tetrahedra of the hollow cylinder ([`HOLLOW_CYLINDER_GEO`], 3 m high) with size factor `f`.
pub fn thiem_tet(f: f64) -> Result<Run3, CouplingError> {
    thiem_on(gmsh_mesh(HOLLOW_CYLINDER_GEO, &[("f", f), ("hz", 3.0)])?, 3.0)
}

/// Thiem on tetrahedra, f = 0.2, 0.14, 0.1 (about 12k, 32k and 83k cells): second order (each observed order
/// of the RMS error ≥ 1.7: an unstructured mesh's orders scatter about 2 by its irregularity), the finest
/// RMS error ≤ 2e-3 of the range and its inflow within 1 %.
pub fn thiem_tet_study() -> Result<Study3, CouplingError> {
    let runs: Vec<Run3> = [0.2, 0.14, 0.1]
        .iter()
        .map(|&f| thiem_tet(f))
        .collect::<Result<_, _>>()?;
    let orders = orders_of(&runs, |r| r.rms_error);
    let f = runs.last().unwrap();
    let pass = f.rms_error <= 2e-3 && f.flow_error <= 1e-2 && orders.iter().all(|&p| p >= 1.7);
    Ok(Study3 { runs, orders, pass })
}

/// The spherical cavity's exact head, `h = h_a + (h_R − h_a)(1/a − 1/r)/(1/a − 1/R)`.
pub fn sphere_head(r: f64, a: f64, big_r: f64, ha: f64, hr: f64) -> f64 {
    ha + (hr - ha) * (1.0 / a - 1.0 / r) / (1.0 / a - 1.0 / big_r)
}

/// Flow to a spherical cavity (a = 1 m at h = 0, R = 5 m at h = 25 m, K = 1e-6 m/s) on Gmsh's tetrahedra of
/// the shell's octant ([`SPHERE_OCTANT_GEO`], size factor `f`); the symmetry planes are impermeable. The
/// inflow to the cavity is an eighth of 4πK(h_R − h_a)/(1/a − 1/R).
pub fn sphere(f: f64) -> Result<Run3, CouplingError> {
    let (a, big_r) = (1.0, 5.0);
    let mesh = gmsh_mesh(SPHERE_OCTANT_GEO, &[("f", f)])?;
    let bcs = [
        ("cavity", BoundaryCondition::FixedHead(H0)),
        ("outer", BoundaryCondition::FixedHead(HE)),
        ("x0", BoundaryCondition::NoFlux),
        ("y0", BoundaryCondition::NoFlux),
        ("z0", BoundaryCondition::NoFlux),
    ];
    let mut s = DarcySolver::new(mesh, &bcs, DarcyOptions::default())?;
    s.set_uniform_conductivity(K_TEST)?;
    let rep = s.solve_steady()?;
    let q_exact = 4.0 * PI * K_TEST * (HE - H0) / (1.0 / a - 1.0 / big_r) / 8.0;
    run3(
        &s,
        |p| sphere_head(p.norm(), a, big_r, H0, HE),
        HE - H0,
        Some(("cavity", q_exact)),
        rep.linear_solves,
    )
}

/// The spherical cavity at f = 0.2, 0.14, 0.1 (about 2k, 5k and 13k cells): orders ≥ 1.7, the finest RMS error
/// ≤ 2e-3 of the range, its inflow within 1 %.
pub fn sphere_study() -> Result<Study3, CouplingError> {
    let runs: Vec<Run3> = [0.2, 0.14, 0.1].iter().map(|&f| sphere(f)).collect::<Result<_, _>>()?;
    let orders = orders_of(&runs, |r| r.rms_error);
    let f = runs.last().unwrap();
    let pass = f.rms_error <= 2e-3 && f.flow_error <= 1e-2 && orders.iter().all(|&p| p >= 1.7);
    Ok(Study3 { runs, orders, pass })
}

/// 1D diffusion along a 3D bar from a suddenly raised head, as [`super::diffusion`] in 2D: 0 ≤ x ≤ 1 m,
/// h = 0 at t = 0, h = 1 m on `left` from t = 0 on, no flux elsewhere, D = K/S_s = 1e-2 m²/s, compared with
/// erfc(x / 2√(Dt)) at t = 2 s after `steps` implicit-Euler steps.
pub fn diffusion_on<M: FvMesh<V = Vec3>>(mesh: M, steps: usize) -> Result<Run3, CouplingError> {
    let (k, ss, t_end) = (1e-3, 0.1, 2.0);
    let bcs = conditions(&mesh, |name| match name {
        "left" => BoundaryCondition::FixedHead(1.0),
        _ => BoundaryCondition::NoFlux,
    });
    let n = mesh.n_cells();
    let mut s = DarcySolver::new(mesh, &bcs, DarcyOptions::default())?;
    s.set_uniform_conductivity(k)?;
    s.set_storage(&vec![ss; n])?;
    s.set_head(&vec![0.0; n])?;
    let dt = t_end / steps as f64;
    let mut solves = 0;
    for _ in 0..steps {
        solves = s.step(dt)?.linear_solves;
    }
    let scale = 2.0 * (k / ss * t_end).sqrt();
    run3(&s, |p| erfc(p.x / scale), 1.0, None, solves)
}

/// [`diffusion_on`] Gmsh's tetrahedra of the bar ([`BAR_GEO`], size `f`).
pub fn diffusion_tet(f: f64, steps: usize) -> Result<Run3, CouplingError> {
    diffusion_on(gmsh_mesh(BAR_GEO, &[("f", f)])?, steps)
}

/// Diffusion on the bar's tetrahedra, f = 0.06, 0.042, 0.03 m (about 2k, 6k and 16k cells) with Δt ∝ h² (800,
/// 1600, 3200 steps: implicit Euler is first order in time, so its error falls as h² with them): orders ≥ 1.7,
/// the finest RMS error ≤ 1e-3.
///
/// The bar is 0.3 m wide, 5 to 10 cells across: on a 0.1 m bar (2 to 5 cells across, every cell beside a wall)
/// the same refinements gave orders of 1.5, still short of the asymptotic range.
pub fn diffusion_3d_study() -> Result<Study3, CouplingError> {
    let runs: Vec<Run3> = [(0.06, 800), (0.042, 1600), (0.03, 3200)]
        .iter()
        .map(|&(f, n)| diffusion_tet(f, n))
        .collect::<Result<_, _>>()?;
    let orders = orders_of(&runs, |r| r.rms_error);
    let f = runs.last().unwrap();
    let pass = f.rms_error <= 1e-3 && orders.iter().all(|&p| p >= 1.7);
    Ok(Study3 { runs, orders, pass })
}

/// The plane study mesh solved by the 2D solver and, extruded into one layer of its thickness with `empty`
/// front and back, by the same solver in 3D: the largest head difference over the range and the largest
/// relative difference of the patch outflows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OneLayer {
    pub cells: usize,
    pub head_difference: f64,
    pub outflow_difference: f64,
    /// 2D and 3D linear solves (the deferred correction's sweeps)
    pub linear_solves: [usize; 2],
}

/// [`OneLayer`] on the study's square with its tunnel (`n_r × n_θ` cells), drained tunnel at 0, 25 m on
/// the outer sides, K varying across the cells.
pub fn one_layer(n_r: usize, n_theta: usize) -> Result<OneLayer, CouplingError> {
    let m2 = crate::mesh::square_with_tunnel(10.0, R0, n_r, n_theta, RingPlacement::FaceCentresOnCircle)?;
    let mut m3 = extrude(&m2, 0.0, m2.thickness, 1, "back", "front")?;
    for p in m3.patches.iter_mut().filter(|p| p.name == "back" || p.name == "front") {
        p.kind = "empty".into();
    }
    let bcs = super::square_heads();
    // K varies over two decades across the block (a damaged ring's contrast)
    let k: Vec<f64> = m2
        .cell_centres
        .iter()
        .map(|c| K_TEST * (1.0 + 99.0 * (-(c.norm() - 1.0).powi(2)).exp()))
        .collect();
    let mut s2 = DarcySolver::new(m2, &bcs, DarcyOptions::default())?;
    let mut s3 = DarcySolver::new(m3, &bcs, DarcyOptions::default())?;
    s2.set_conductivity(&k)?;
    s3.set_conductivity(&k)?;
    let r2 = s2.solve_steady()?;
    let r3 = s3.solve_steady()?;
    let head_difference = s2
        .head()
        .iter()
        .zip(s3.head())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / (HE - H0);
    let q3 = s3.patch_outflows();
    let outflow_difference = s2
        .patch_outflows()
        .iter()
        .map(|(name, q)| {
            let q3 = q3.iter().find(|(n, _)| n == name).map(|x| x.1).unwrap_or(f64::NAN);
            (q - q3).abs() / q.abs().max(f64::MIN_POSITIVE)
        })
        .fold(0.0, f64::max);
    Ok(OneLayer {
        cells: s2.mesh().n_cells(),
        head_difference,
        outflow_difference,
        linear_solves: [r2.linear_solves, r3.linear_solves],
    })
}

/// Whether `gmsh` can be started (the unstructured studies need it).
pub fn gmsh_available() -> bool {
    Command::new("gmsh")
        .arg("-version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}
