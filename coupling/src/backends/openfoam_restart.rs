//! OpenFOAM as a seepage backend. This file holds the `restart` mode of issue 5: stock
//! `laplacianFoam` (Debian's OpenFOAM v1912) is started once per coupling interval
//! (`shared/reference/openfoam-v1912.md` §3, §5).
//!
//! [`FoamRestart`] owns a case directory (a fresh temporary directory, or a path you give). At
//! construction it writes
//!
//! * `constant/polyMesh`: the 2D [`Mesh`] extruded to one cell layer ([`PolyMesh::extrude`]); the
//!   mesh's patches have type `patch`, the front and back faces form the `empty` patch
//!   `frontAndBack`;
//! * `system/fvSchemes`: `Gauss linear corrected` (or `Gauss harmonic corrected`), `Gauss linear`
//!   gradients, `Euler` in time;
//! * `system/fvSolution`: PCG/DIC to an absolute tolerance of 1e-13 (`relTol 0`), and
//!   `nNonOrthogonalCorrectors 3`.
//!
//! Each [`SeepageBackend::solve`] call
//!
//! 1. writes `system/controlDict` (`startFrom latestTime`, one step of Δt, `writeFormat binary`,
//!    `timePrecision 17` so that time names read back to the exact time);
//! 2. writes into the latest time directory the head `T` (the current head; `fixedValue` with the
//!    boundary head, `zeroGradient` for no-flux, `fixedGradient` with q/K_P per face for a flux
//!    q into the domain) and `DT` = K/S_s (`zeroGradient` patches, so the boundary value is the
//!    owner cell's, as the embedded solver uses). laplacianFoam reads `DT` only from the *start*
//!    time directory (reference §3), which is why both go there;
//! 3. runs `laplacianFoam -case <dir>` with its output in `<dir>/log.laplacianFoam`, under a
//!    timeout;
//! 4. reads `T` from the new time directory (foam reader: a malformed file gives its file and
//!    line), and removes the previous time directory (unless `keep_history`).
//!
//! Gradient, Darcy velocity and patch outflows are computed from the head read back by a
//! [`DarcySolver`] on the same mesh with the same boundary conditions and
//! [`DarcyOptions::openfoam`]-style options, so they are the embedded solver's formulas
//! (Gauss-linear gradient, two-point flux plus the deferred correction) applied to
//! OpenFOAM's head. The shadow solver never solves.
//!
//! **Steady solves** (`solve(None)`): the problem is linear, so one `steadyState` iteration of
//! laplacianFoam (1 + `nNonOrthogonalCorrectors` linear solves, exactly what
//! [`DarcySolver::solve_steady`] does) is the steady solution. The case's time then advances by
//! one pseudo-second; [`FoamRestart::time`] tracks the case's clock, not physical time.
//!
//! **Limits** of stock laplacianFoam: `ddt(T) = ∇·(DT ∇T)` has no storage coefficient, so the
//! Darcy equation `S_s ∂h/∂t = ∇·(K∇h)` is reproduced exactly only for a uniform `S_s` (with a
//! varying `S_s` the backend solves `∂h/∂t = ∇·(K/S_s ∇h)`); sources are not supported (coded
//! fvOptions are refused for root, reference §3). The project's own solver (issue 5, `files` /
//! `socket` modes) lifts both.
//!
//! Faults, as [`FoamError`] (and, through the [`SeepageBackend`] trait, as
//! [`CouplingError::Parameter`] with the same message): the solver missing (how to install it),
//! a non-zero exit or a timeout (the last 20 lines of the solver's log), a malformed field (the
//! reader's file and line).

use crate::coupler::SeepageBackend;
use crate::darcy::{BoundaryCondition, DarcyOptions, DarcySolver, FaceConductivity, GradientScheme};
use crate::mesh::openfoam_format::{Format, PatchField, PolyMesh, ReadError, Values, VolScalarField};
use crate::mesh::{FvMesh, Mesh, Mesh3};
use crate::CouplingError;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Name of the `empty` front-and-back patch of the extruded mesh.
pub const EMPTY_PATCH: &str = "frontAndBack";

/// Lines of the solver log quoted in an error.
pub const LOG_TAIL_LINES: usize = 20;

/// Settings of the restart backend.
#[derive(Debug, Clone)]
pub struct FoamOptions {
    /// The case directory; `None`: a fresh directory under the system's temporary directory,
    /// removed when the backend is dropped. A given directory is created if needed, its time
    /// directories are replaced, and it is kept.
    pub case_dir: Option<PathBuf>,
    /// The solver: a name looked up on `PATH`, or a path.
    pub program: PathBuf,
    /// Wall-clock limit of one solver run.
    pub timeout: Duration,
    /// `writeFormat` of every field (binary reads back bit-exactly and is faster).
    pub format: Format,
    /// `Linear`: `Gauss linear corrected`; `Harmonic`: `Gauss harmonic corrected`.
    pub face_conductivity: FaceConductivity,
    /// `nNonOrthogonalCorrectors`.
    pub n_non_orth_correctors: usize,
    /// The linear solver of `system/fvSolution`.
    pub linear_solver: LinearSolver,
    /// Absolute tolerance of the linear solver (`relTol 0`).
    pub tolerance: f64,
    /// `maxIter` of PCG.
    pub max_iter: usize,
    /// Keep every time directory (default: only the latest).
    pub keep_history: bool,
    /// Keep a temporary case directory when the backend is dropped (for debugging).
    pub keep_case: bool,
    /// MPI processes per solve: 1 runs the solver alone; N > 1 decomposes the case into N
    /// subdomains (`decomposePar`, method `hierarchical`, N × 1 × 1 — scotch and metis are stubs
    /// in Debian's package), runs `mpirun -np N <solver> -parallel` and `reconstructPar
    /// -latestTime`. The same case runs on a cluster's MPI.
    pub processes: usize,
}

impl Default for FoamOptions {
    fn default() -> Self {
        FoamOptions {
            case_dir: None,
            program: PathBuf::from("laplacianFoam"),
            timeout: Duration::from_secs(600),
            format: Format::Binary,
            face_conductivity: FaceConductivity::Linear,
            n_non_orth_correctors: 3,
            linear_solver: LinearSolver::Pcg,
            tolerance: 1e-13,
            max_iter: 10_000,
            keep_history: false,
            keep_case: false,
            processes: 1,
        }
    }
}

impl FoamOptions {
    /// The embedded solver's options that match these OpenFOAM settings (`Gauss linear`
    /// gradients, the same correctors, no correction on fixed-value patches).
    pub fn darcy_options(&self) -> DarcyOptions {
        DarcyOptions {
            face_conductivity: self.face_conductivity,
            gradient: GradientScheme::Gauss,
            n_non_orth_correctors: self.n_non_orth_correctors,
            non_orth_tolerance: 0.0,
            correct_boundary: false,
            anderson_depth: 0,
            step_tolerance: 0.0,
            refactor_tolerance: 0.0,
            linear_solver: crate::darcy::LinearSolver::Auto,
        }
    }
}

/// OpenFOAM's linear solver for the head.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolver {
    /// `PCG` with `DIC` (laplacianFoam tutorials' choice).
    Pcg,
    /// `GAMG` with the `DIC` smoother and cached agglomeration: a kept-running solver builds the
    /// coarse levels once, a restarted one at every launch.
    Gamg,
}

/// What can go wrong with an OpenFOAM run.
#[derive(Debug, thiserror::Error)]
pub enum FoamError {
    #[error(
        "`{program}` not found on PATH: OpenFOAM is not installed (Debian/Ubuntu: `apt-get install openfoam`, \
         which provides stock laplacianFoam v1912 in /usr/bin)"
    )]
    NotInstalled { program: String },
    #[error(
        "the persistent solver `seepdemFoam` is not built (looked for {looked}): build it with \
         `openfoam-case/build.sh` (it needs Debian's OpenFOAM v1912: `apt-get install openfoam`), or give its path \
         (fluid.foam_solver, or the directory in SEEPDEM_FOAM_BIN)"
    )]
    NotBuilt { looked: String },
    #[error("{file}: {message}")]
    Reply { file: String, message: String },
    #[error("cannot start `{program}`: {source}")]
    Launch {
        program: String,
        #[source]
        source: std::io::Error,
    },
    #[error("`{program}` failed ({status}); last lines of {log}:\n{tail}")]
    Failed {
        program: String,
        status: String,
        log: String,
        tail: String,
    },
    #[error("`{program}` timed out after {seconds:.1} s and was killed; last lines of {log}:\n{tail}")]
    Timeout {
        program: String,
        seconds: f64,
        log: String,
        tail: String,
    },
    #[error("`{program}` exited normally but wrote no new time directory in {case}; last lines of {log}:\n{tail}")]
    NoOutput {
        program: String,
        case: String,
        log: String,
        tail: String,
    },
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Coupling(#[from] CouplingError),
}

impl From<FoamError> for CouplingError {
    fn from(e: FoamError) -> Self {
        match e {
            FoamError::Coupling(c) => c,
            other => CouplingError::Parameter(other.to_string()),
        }
    }
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> FoamError + '_ {
    move |source| FoamError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// `program` resolved: a path is used as it is, a bare name is looked up on `PATH`.
pub fn find_program(program: &Path) -> Option<PathBuf> {
    if program.components().count() > 1 {
        return program.is_file().then(|| program.to_path_buf());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        p.metadata()
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        p.is_file()
    }
}

/// The last `n` lines of a file ("(no log)" if it cannot be read).
pub fn log_tail(path: &Path, n: usize) -> String {
    match std::fs::read(path) {
        Ok(b) => {
            let s = String::from_utf8_lossy(&b);
            let lines: Vec<&str> = s.lines().collect();
            lines[lines.len().saturating_sub(n)..].join("\n")
        }
        Err(e) => format!("(no log: {e})"),
    }
}

static CASE_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// The `restart` backend: stock laplacianFoam started for every solve (module docs).
pub struct FoamRestart<M: FoamMesh = Mesh> {
    opts: FoamOptions,
    case: CaseDir,
    /// Same mesh and boundary conditions; computes gradients and fluxes from the head read back.
    shadow: DarcySolver<M>,
    k: Vec<f64>,
    ss: Vec<f64>,
    head: Vec<f64>,
    /// Name and value of the latest time directory.
    time_name: String,
    time: f64,
    runs: usize,
    run_seconds: f64,
}

/// A mesh an OpenFOAM case can be written from: the plane [`Mesh`] (extruded to one cell layer, its front and back
/// the `empty` patch [`EMPTY_PATCH`]) and the 3D [`Mesh3`] (as it is; its `empty` patches stay `empty`).
pub trait FoamMesh: FvMesh + Clone {
    /// The case's `constant/polyMesh`.
    fn foam_polymesh(&self) -> PolyMesh;
    /// The case's patches beyond the mesh's own (all `empty`).
    fn extra_empty_patches(&self) -> &'static [&'static str];
    /// Whether the mesh can be written as a case (the plane mesh must leave the name [`EMPTY_PATCH`] free).
    fn check_foam(&self) -> Result<(), CouplingError> {
        match self
            .extra_empty_patches()
            .iter()
            .find(|n| self.patch_by_name(n).is_some())
        {
            Some(n) => Err(CouplingError::Mesh(format!(
                "the mesh has a patch named `{n}`, which the extruded case needs"
            ))),
            None => Ok(()),
        }
    }
    /// The patches of the case's fields in order, with whether each is `empty`.
    fn foam_patches(&self) -> Vec<(String, bool)> {
        let mut v: Vec<(String, bool)> = (0..self.n_patches())
            .map(|p| (self.patch_name(p).to_string(), self.patch_is_empty(p)))
            .collect();
        v.extend(self.extra_empty_patches().iter().map(|n| (n.to_string(), true)));
        v
    }
    /// Name and size of the patches whose field values OpenFOAM writes (every one that is not `empty`).
    fn valued_patches(&self) -> Vec<(&str, usize)> {
        (0..self.n_patches())
            .filter(|&p| !self.patch_is_empty(p))
            .map(|p| (self.patch_name(p), self.patch_faces(p).len()))
            .collect()
    }
}

impl FoamMesh for Mesh {
    fn foam_polymesh(&self) -> PolyMesh {
        PolyMesh::extrude(self, 0.0, EMPTY_PATCH)
    }
    fn extra_empty_patches(&self) -> &'static [&'static str] {
        &[EMPTY_PATCH]
    }
}

impl FoamMesh for Mesh3 {
    fn foam_polymesh(&self) -> PolyMesh {
        self.to_polymesh()
    }
    fn extra_empty_patches(&self) -> &'static [&'static str] {
        &[]
    }
}

impl<M: FoamMesh> FoamRestart<M> {
    /// A backend on `mesh` (a plane [`Mesh`] or a 3D [`Mesh3`]) with one condition per patch (as
    /// [`DarcySolver::new`]). K and S_s start at 1, the head at 0. Writes the mesh and the `system` files; starts
    /// nothing.
    pub fn new<S: AsRef<str>>(
        mesh: M,
        bcs: &[(S, BoundaryCondition)],
        opts: FoamOptions,
    ) -> Result<FoamRestart<M>, FoamError> {
        mesh.check_foam()?;
        let n = mesh.n_cells();
        let shadow = DarcySolver::new(mesh, bcs, opts.darcy_options())?;
        let case = CaseDir::new(opts.case_dir.as_deref(), opts.keep_case, "seepdem-foam");
        let mut me = FoamRestart {
            opts,
            case,
            shadow,
            k: vec![1.0; n],
            ss: vec![1.0; n],
            head: vec![0.0; n],
            time_name: "0".into(),
            time: 0.0,
            runs: 0,
            run_seconds: 0.0,
        };
        me.write_case()?;
        Ok(me)
    }

    fn write_case(&mut self) -> Result<(), FoamError> {
        write_mesh_case(&self.case.path, self.shadow.mesh(), self.opts.format)?;
        write_system_dict(&self.case.path, "fvSolution", &fv_solution("T", &self.opts))?;
        Ok(())
    }

    fn write_dict(&self, name: &str, body: &str) -> Result<(), FoamError> {
        write_system_dict(&self.case.path, name, body)
    }

    fn fv_schemes(&self, steady: bool) -> String {
        fv_schemes(self.opts.face_conductivity, steady)
    }

    fn control_dict(&self, end: f64, dt: f64) -> String {
        format!(
            "application     laplacianFoam;\nstartFrom       latestTime;\nstartTime       0;\nstopAt          endTime;\n\
             endTime         {end:e};\ndeltaT          {dt:e};\nwriteControl    timeStep;\nwriteInterval   1;\n\
             purgeWrite      0;\nwriteFormat     {};\nwritePrecision  17;\nwriteCompression off;\n\
             timeFormat      general;\ntimePrecision   17;\nrunTimeModifiable false;\n",
            match self.opts.format {
                Format::Ascii => "ascii",
                Format::Binary => "binary",
            }
        )
    }

    /// The case directory.
    pub fn case_dir(&self) -> &Path {
        &self.case.path
    }

    /// The case's clock (s): the sum of the transient steps plus one per steady solve.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Solver runs so far and their total wall time (s), launch included.
    pub fn run_stats(&self) -> (usize, f64) {
        (self.runs, self.run_seconds)
    }

    /// The embedded solver that evaluates gradients and fluxes (it never solves).
    pub fn shadow(&self) -> &DarcySolver<M> {
        &self.shadow
    }

    /// Specific storage per cell \[1/m\]; DT = K/S_s (exact Darcy only for a uniform S_s).
    pub fn set_storage(&mut self, ss: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_storage(ss)?;
        self.ss.copy_from_slice(ss);
        Ok(())
    }

    /// Change one patch's condition (written at the next solve).
    pub fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        self.shadow.set_boundary(patch, bc)
    }

    /// The head field `T` for the current head and boundary conditions.
    fn head_field(&self) -> VolScalarField {
        let mesh = self.shadow.mesh();
        let mut f = VolScalarField::new(
            "T",
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            Values::NonUniform(self.head.clone()),
        );
        f.location = Some(self.time_name.clone());
        for (name, empty) in mesh.foam_patches() {
            let pf = match self.shadow.boundary(&name) {
                _ if empty => PatchField::Empty,
                Some(BoundaryCondition::FixedHead(h)) => PatchField::FixedValue(Values::Uniform(h)),
                Some(BoundaryCondition::NoFlux) | None => PatchField::ZeroGradient,
                Some(BoundaryCondition::FixedFlux(q)) => {
                    let p = mesh.patch_by_name(&name).expect("patch of the mesh");
                    PatchField::FixedGradient {
                        // inflow q = K ∂h/∂n (outward normal), with the owner's K as the embedded solver
                        gradient: Values::NonUniform(
                            mesh.patch_faces(p).map(|fi| q / self.k[mesh.owner(fi)]).collect(),
                        ),
                        value: None,
                    }
                }
            };
            f.boundary.push((name, pf));
        }
        f
    }

    fn diffusivity_field(&self) -> VolScalarField {
        let dt: Vec<f64> = self.k.iter().zip(&self.ss).map(|(k, s)| k / s).collect();
        let mut f = cell_field(self.shadow.mesh(), "DT", [0.0, 2.0, -1.0, 0.0, 0.0, 0.0, 0.0], dt);
        f.location = Some(self.time_name.clone());
        f
    }

    /// One laplacianFoam run: a transient step of `dt`, or the steady solution (`None`).
    pub fn try_solve(&mut self, dt: Option<f64>) -> Result<(), FoamError> {
        check_solve(&self.shadow, dt)?;
        let program = find_program(&self.opts.program).ok_or_else(|| FoamError::NotInstalled {
            program: self.opts.program.display().to_string(),
        })?;
        let step = dt.unwrap_or(1.0);
        let end = self.time + step;
        self.write_dict("controlDict", &self.control_dict(end, step))?;
        self.write_dict("fvSchemes", &self.fv_schemes(dt.is_none()))?;
        let start_dir = self.case.path.join(&self.time_name);
        std::fs::create_dir_all(&start_dir).map_err(io_err(&start_dir))?;
        let tp = start_dir.join("T");
        self.head_field().write(&tp, self.opts.format).map_err(io_err(&tp))?;
        let dp = start_dir.join("DT");
        self.diffusivity_field()
            .write(&dp, self.opts.format)
            .map_err(io_err(&dp))?;

        let log = self.case.path.join("log.laplacianFoam");
        if self.opts.processes > 1 {
            self.run_parallel(&program, &log)?;
        } else {
            let cmd = foam_command(&program, &self.case.path);
            self.run(cmd, &program, &log)?;
        }

        // the new latest time directory
        let newest = time_dirs(&self.case.path)?
            .into_iter()
            .filter(|(_, t)| *t > self.time)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let prog = program.display().to_string();
        let (name, t) = newest.ok_or_else(|| FoamError::NoOutput {
            program: prog.clone(),
            case: self.case.path.display().to_string(),
            log: log.display().to_string(),
            tail: log_tail(&log, LOG_TAIL_LINES),
        })?;
        let tpath = self.case.path.join(&name).join("T");
        let n = self.shadow.mesh().n_cells();
        let sizes = self.shadow.mesh().valued_patches();
        let field = VolScalarField::read_checked(&tpath, n, &sizes)?;
        let h = field.internal.expand(n);
        if h.len() != n {
            return Err(ReadError::new(
                tpath.display().to_string(),
                crate::mesh::openfoam_format::Location::Whole,
                format!("internalField has {} values for {n} cells", h.len()),
            )
            .into());
        }
        if let Some(c) = h.iter().position(|v| !v.is_finite()) {
            return Err(ReadError::new(
                tpath.display().to_string(),
                crate::mesh::openfoam_format::Location::Whole,
                format!("head of cell {c} is not finite ({})", h[c]),
            )
            .into());
        }
        self.shadow.set_head(&h)?;
        self.head = h;
        if !self.opts.keep_history {
            std::fs::remove_dir_all(&start_dir).map_err(io_err(&start_dir))?;
        }
        self.time_name = name;
        self.time = t;
        Ok(())
    }

    /// decomposePar, the solver under `mpirun -np N … -parallel`, reconstructPar: each a run with
    /// its own log, each fault reported with its log's tail.
    fn run_parallel(&mut self, program: &Path, log: &Path) -> Result<(), FoamError> {
        let n = self.opts.processes;
        write_system_dict(
            &self.case.path,
            "decomposeParDict",
            &format!(
                "numberOfSubdomains {n};\nmethod hierarchical;\ncoeffs\n{{\n    n ({n} 1 1);\n    order xyz;\n}}\n"
            ),
        )?;
        let tool = |name: &str| -> Result<PathBuf, FoamError> {
            find_program(Path::new(name)).ok_or_else(|| FoamError::NotInstalled {
                program: name.to_string(),
            })
        };
        let decompose = tool("decomposePar")?;
        let mut cmd = foam_command(&decompose, &self.case.path);
        cmd.arg("-force");
        self.run(cmd, &decompose, &self.case.path.join("log.decomposePar"))?;
        let mpirun = tool("mpirun")?;
        let mut cmd = Command::new(&mpirun);
        cmd.arg("-np")
            .arg(n.to_string())
            .arg(program)
            .arg("-parallel")
            .arg("-case")
            .arg(&self.case.path)
            .current_dir(&self.case.path)
            .stdin(Stdio::null())
            // pitfall 3: Open MPI refuses root without these (CI runs as root)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        if std::env::var_os("WM_PROJECT_DIR").is_none() {
            cmd.env("WM_PROJECT_DIR", "/usr/share/openfoam");
        }
        if std::env::var_os("USER").is_none() {
            cmd.env("USER", "seepdem");
        }
        self.run(cmd, program, log)?;
        let reconstruct = tool("reconstructPar")?;
        let mut cmd = foam_command(&reconstruct, &self.case.path);
        cmd.arg("-latestTime");
        self.run(cmd, &reconstruct, &self.case.path.join("log.reconstructPar"))?;
        Ok(())
    }

    fn run(&mut self, mut cmd: Command, program: &Path, log: &Path) -> Result<(), FoamError> {
        let prog = program.display().to_string();
        let out = std::fs::File::create(log).map_err(io_err(log))?;
        let err = out.try_clone().map_err(io_err(log))?;
        cmd.stdout(out).stderr(err);
        let t0 = Instant::now();
        let mut child = cmd.spawn().map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                FoamError::NotInstalled { program: prog.clone() }
            } else {
                FoamError::Launch {
                    program: prog.clone(),
                    source,
                }
            }
        })?;
        let mut pause = Duration::from_millis(1);
        let status = loop {
            match child.try_wait().map_err(io_err(program))? {
                Some(s) => break s,
                None => {
                    if t0.elapsed() > self.opts.timeout {
                        kill_tree(child.id());
                        let _ = child.wait();
                        self.case.keep();
                        return Err(FoamError::Timeout {
                            program: prog,
                            seconds: t0.elapsed().as_secs_f64(),
                            log: log.display().to_string(),
                            tail: log_tail(log, LOG_TAIL_LINES),
                        });
                    }
                    std::thread::sleep(pause);
                    pause = (pause * 2).min(Duration::from_millis(20));
                }
            }
        };
        self.runs += 1;
        self.run_seconds += t0.elapsed().as_secs_f64();
        if !status.success() {
            self.case.keep();
            return Err(FoamError::Failed {
                program: prog,
                status: status.to_string(),
                log: log.display().to_string(),
                tail: log_tail(log, LOG_TAIL_LINES),
            });
        }
        Ok(())
    }
}

// ------------------------------------------------------------------------------------------------
// pieces shared with the persistent backend (`openfoam_persistent.rs`)
// ------------------------------------------------------------------------------------------------

/// A case directory: a given path (kept), or a fresh one under the temporary directory that is
/// removed on drop unless `keep`.
pub(crate) struct CaseDir {
    pub(crate) path: PathBuf,
    remove: bool,
}

impl CaseDir {
    pub(crate) fn new(given: Option<&Path>, keep: bool, prefix: &str) -> CaseDir {
        match given {
            Some(d) => CaseDir {
                path: d.to_path_buf(),
                remove: false,
            },
            None => {
                let nanos = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.subsec_nanos())
                    .unwrap_or(0);
                let name = format!(
                    "{prefix}-{}-{}-{nanos}",
                    std::process::id(),
                    CASE_COUNTER.fetch_add(1, Ordering::Relaxed)
                );
                CaseDir {
                    path: std::env::temp_dir().join(name),
                    remove: !keep,
                }
            }
        }
    }
}

impl CaseDir {
    /// Keep the case (and its logs) after this run: a failed interval's log must outlive the error that names it.
    pub(crate) fn keep(&mut self) {
        self.remove = false;
    }
}

/// Kill a solver process and every process it started (a solver script's own children, `mpirun`'s ranks), so
/// that nothing is left running when a solver times out. On Linux the tree is read from `/proc`; elsewhere only
/// the process itself is killed.
pub(crate) fn kill_tree(pid: u32) {
    let mut tree = vec![pid];
    #[cfg(target_os = "linux")]
    {
        let mut parent_of = Vec::new();
        if let Ok(entries) = std::fs::read_dir("/proc") {
            for e in entries.flatten() {
                let Some(p) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
                    continue;
                };
                let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
                    continue;
                };
                // "pid (comm) state ppid …": the command may hold spaces and parentheses, so split after the last ')'
                let ppid = stat
                    .rfind(')')
                    .and_then(|k| stat[k + 1..].split_whitespace().nth(1))
                    .and_then(|s| s.parse::<u32>().ok());
                if let Some(pp) = ppid {
                    parent_of.push((p, pp));
                }
            }
        }
        let mut k = 0;
        while k < tree.len() {
            let here = tree[k];
            tree.extend(parent_of.iter().filter(|(_, pp)| *pp == here).map(|(p, _)| *p));
            k += 1;
        }
    }
    // stop them all first so that none forks a new child between the reading and the killing
    for &p in &tree {
        // SAFETY: kill(2) on processes descended from our own child, which we have not yet reaped
        unsafe {
            libc::kill(p as libc::pid_t, libc::SIGSTOP);
        }
    }
    for &p in tree.iter().rev() {
        // SAFETY: as above
        unsafe {
            libc::kill(p as libc::pid_t, libc::SIGKILL);
        }
    }
}

impl Drop for CaseDir {
    fn drop(&mut self) {
        if self.remove {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// Creates `case/system`, removes old time directories (so that `latestTime` is ours), writes
/// `constant/polyMesh` (the mesh extruded to one layer, [`EMPTY_PATCH`] front and back) and `0/`.
pub(crate) fn write_mesh_case<M: FoamMesh>(c: &Path, mesh: &M, format: Format) -> Result<(), FoamError> {
    std::fs::create_dir_all(c.join("system")).map_err(io_err(c))?;
    for (name, _) in time_dirs(c)? {
        let p = c.join(&name);
        std::fs::remove_dir_all(&p).map_err(io_err(&p))?;
    }
    let poly = c.join("constant").join("polyMesh");
    mesh.foam_polymesh().write(&poly, format).map_err(io_err(&poly))?;
    let zero = c.join("0");
    std::fs::create_dir_all(&zero).map_err(io_err(&zero))?;
    Ok(())
}

/// Writes `case/system/<name>` with a FoamFile header.
pub(crate) fn write_system_dict(case: &Path, name: &str, body: &str) -> Result<(), FoamError> {
    let p = case.join("system").join(name);
    let text = format!(
        "FoamFile\n{{\n    version     2.0;\n    format      ascii;\n    class       dictionary;\n    \
         location    \"system\";\n    object      {name};\n}}\n\
         // written by seepdem (coupling::backends::openfoam_restart)\n\n{body}"
    );
    std::fs::write(&p, text).map_err(io_err(&p))
}

/// `system/fvSolution`: PCG/DIC or GAMG for `field` to the absolute tolerance (`relTol 0`), and
/// the non-orthogonal correctors.
pub(crate) fn fv_solution(field: &str, opts: &FoamOptions) -> String {
    let solver = match opts.linear_solver {
        LinearSolver::Pcg => "solver          PCG;\n        preconditioner  DIC;".to_string(),
        LinearSolver::Gamg => "solver          GAMG;\n        smoother        DIC;\n        \
                               cacheAgglomeration true;\n        nCellsInCoarsestLevel 10;\n        \
                               agglomerator    faceAreaPair;\n        mergeLevels     1;"
            .to_string(),
    };
    format!(
        "solvers\n{{\n    {field}\n    {{\n        {solver}\n        \
         tolerance       {:e};\n        relTol          0;\n        maxIter         {};\n    }}\n}}\n\n\
         SIMPLE\n{{\n    nNonOrthogonalCorrectors {};\n}}\n",
        opts.tolerance, opts.max_iter, opts.n_non_orth_correctors
    )
}

/// `system/fvSchemes`: `Gauss linear|harmonic corrected`, `Gauss linear` gradients, `Euler` or
/// `steadyState` in time.
pub(crate) fn fv_schemes(face_conductivity: FaceConductivity, steady: bool) -> String {
    let lap = match face_conductivity {
        FaceConductivity::Linear => "linear",
        FaceConductivity::Harmonic => "harmonic",
    };
    format!(
        "ddtSchemes\n{{\n    default         {};\n}}\n\ngradSchemes\n{{\n    default         Gauss linear;\n}}\n\n\
         divSchemes\n{{\n    default         none;\n}}\n\nlaplacianSchemes\n{{\n    default         Gauss {lap} corrected;\n}}\n\n\
         interpolationSchemes\n{{\n    default         linear;\n}}\n\nsnGradSchemes\n{{\n    default         corrected;\n}}\n",
        if steady { "steadyState" } else { "Euler" }
    )
}

/// An OpenFOAM application run on `case`: `-case <case>`, in that directory, stdin closed,
/// with `WM_PROJECT_DIR` and `USER` set when missing (reference §1 and pitfall 7).
pub(crate) fn foam_command(program: &Path, case: &Path) -> Command {
    let mut cmd = Command::new(program);
    cmd.arg("-case").arg(case).current_dir(case).stdin(Stdio::null());
    if std::env::var_os("WM_PROJECT_DIR").is_none() {
        cmd.env("WM_PROJECT_DIR", "/usr/share/openfoam");
    }
    if std::env::var_os("USER").is_none() {
        cmd.env("USER", "seepdem");
    }
    cmd
}

/// A solve request is sound: a transient `dt` is positive and finite; a steady one (`None`) has a
/// fixed-head patch in `bcs` (otherwise the head is defined only up to a constant).
pub(crate) fn check_solve<M: FvMesh>(bcs: &DarcySolver<M>, dt: Option<f64>) -> Result<(), CouplingError> {
    let m = bcs.mesh();
    match dt {
        Some(dt) if !(dt.is_finite() && dt > 0.0) => Err(CouplingError::NonPositive { what: "dt", cell: 0 }),
        Some(_) => Ok(()),
        None if (0..m.n_patches())
            .any(|p| matches!(bcs.boundary(m.patch_name(p)), Some(BoundaryCondition::FixedHead(_)))) =>
        {
            Ok(())
        }
        None => Err(CouplingError::NoFixedHead),
    }
}

/// A cell field with `zeroGradient` on the mesh's patches (the boundary value is the owner
/// cell's, as the embedded solver uses) and `empty` on the `empty` ones ([`EMPTY_PATCH`] of a plane mesh).
pub(crate) fn cell_field<M: FoamMesh>(mesh: &M, name: &str, dimensions: [f64; 7], values: Vec<f64>) -> VolScalarField {
    let mut f = VolScalarField::new(name, dimensions, Values::NonUniform(values));
    for (p, empty) in mesh.foam_patches() {
        f.boundary.push((
            p,
            if empty {
                PatchField::Empty
            } else {
                PatchField::ZeroGradient
            },
        ));
    }
    f
}

/// The numeric (time) subdirectories of a case, with their values.
fn time_dirs(case: &Path) -> Result<Vec<(String, f64)>, FoamError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(case).map_err(io_err(case))? {
        let e = e.map_err(io_err(case))?;
        if !e.path().is_dir() {
            continue;
        }
        if let Some(name) = e.file_name().to_str() {
            if let Ok(t) = name.parse::<f64>() {
                if t.is_finite() {
                    out.push((name.to_string(), t));
                }
            }
        }
    }
    Ok(out)
}

impl<M: FoamMesh> SeepageBackend<M> for FoamRestart<M> {
    fn name(&self) -> &'static str {
        "restart"
    }
    fn mesh(&self) -> &M {
        self.shadow.mesh()
    }
    fn set_conductivity(&mut self, k: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_conductivity(k)?;
        self.k.copy_from_slice(k);
        Ok(())
    }
    fn set_source(&mut self, q: &[f64]) -> Result<(), CouplingError> {
        if q.iter().any(|v| *v != 0.0) {
            return Err(CouplingError::Parameter(
                "the restart backend runs stock laplacianFoam, which takes no source term: switch off \
                 fluid.porosity_source or use the embedded backend"
                    .into(),
            ));
        }
        Ok(())
    }
    fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        FoamRestart::set_boundary(self, patch, bc)
    }
    fn set_head(&mut self, h: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_head(h)?;
        self.head.copy_from_slice(h);
        Ok(())
    }
    fn solve(&mut self, dt: Option<f64>) -> Result<(), CouplingError> {
        self.try_solve(dt).map_err(CouplingError::from)
    }
    fn head(&self) -> Vec<f64> {
        self.head.clone()
    }
    fn gradient(&self) -> Vec<M::V> {
        self.shadow.gradient().to_vec()
    }
    fn darcy_velocity(&self) -> Vec<M::V> {
        self.shadow.darcy_velocity()
    }
    fn patch_outflow(&self, patch: &str) -> Result<f64, CouplingError> {
        self.shadow.patch_outflow(patch)
    }
    fn patch_outflows(&self) -> Result<Vec<(String, f64)>, CouplingError> {
        Ok(self.shadow.patch_outflows())
    }
}
