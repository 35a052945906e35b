//! OpenFOAM as a seepage backend, persistent modes of issue 5: the project's own solver
//! `seepdemFoam` (C++ source and build script in `openfoam-case/`) is started once and kept
//! running for the whole coupled run; each coupling interval is one request to it.
//!
//! [`FoamPersistent`] writes the same case as the `restart` backend ([`crate::backends::openfoam_restart`]: the
//! extruded `constant/polyMesh`, `system/fvSchemes` with `Gauss linear corrected` (or
//! `harmonic`) and `Gauss linear` gradients, `system/fvSolution` with PCG/DIC to 1e-13 and
//! `nNonOrthogonalCorrectors 3`), launches `seepdemFoam -case <dir> -exchange files|socket`, and
//! then, per [`SeepageBackend::solve`], sends K, S_s, the source q, the current head and the
//! condition of every patch, and receives the head, its gradient (`fvc::grad`, Gauss linear),
//! the Darcy velocity U = −K∇h and the outflow through every patch, all computed by OpenFOAM.
//! The solver does one Euler step (`Ss ddt(h) = laplacian(K, h) + q`) or the steady solution
//! (dt = 0) with 1 + `nNonOrthogonalCorrectors` linear solves, exactly laplacianFoam's loop, so
//! it agrees with the embedded solver's [`crate::DarcyOptions::openfoam`] to the PCG tolerance;
//! unlike stock laplacianFoam it takes a varying S_s and a source.
//!
//! Two ways to talk (`openfoam-case/README.md` has the byte-level description):
//!
//! * [`ExchangeMode::Files`]: the coupler writes `exchange/{K,Ss,q,h}` (volScalarFields, binary
//!   by default) and then `exchange/request` (a small dictionary: step, dt, one condition per
//!   patch), each through a temporary name and a rename. The solver waits with inotify, solves,
//!   writes `reply/{h,gradh,U}` (each as `<name>.tmp`, then renamed), then writes
//!   `reply/done` (`step N; status ok; outflow <patch> <value>; …`) the same way. The coupler
//!   waits for `done` with file-change events from the `notify` crate (no polling): a channel
//!   receives both those events and the solver's exit, reported by a thread that waits on the
//!   process.
//! * [`ExchangeMode::Socket`]: the coupler listens on a Unix domain socket `<case>/seepdem.sock`,
//!   the solver connects and says HELLO; then SOLVE and RESULT messages: a 48-byte header
//!   (magic `SDFM`, version, kind, n_patches, step, n_cells, n_arrays, dt), a patch table, and
//!   arrays of little-endian f64 in cell order.
//!
//! Faults, as [`FoamError`] (through the trait as [`CouplingError::Parameter`] with the same
//! text): the solver not built (how to build it, and how to install OpenFOAM); the solver gone
//! (crash, kill, non-zero exit) or past the per-interval timeout (it is killed): the last
//! [`LOG_TAIL_LINES`] lines of `<case>/log.seepdemFoam`; a malformed reply: the file (or
//! `socket`) and what is wrong. On drop the solver is asked to shut down (and killed if it does
//! not within 3 s).

use crate::backends::openfoam_restart::{
    cell_field, check_solve, find_program, foam_command, fv_schemes, fv_solution, io_err, log_tail, write_mesh_case,
    write_system_dict, CaseDir, FoamError, FoamMesh, FoamOptions, LOG_TAIL_LINES,
};
use crate::coupler::SeepageBackend;
use crate::darcy::{BoundaryCondition, DarcySolver};
use crate::mesh::openfoam_format::{Format, Location, ReadError, VolScalarField, VolVectorField};
use crate::mesh::{FvVector, Mesh};
use crate::{write_atomic, CouplingError};
use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// File name of the persistent solver.
pub const SOLVER_NAME: &str = "seepdemFoam";

/// The socket protocol: magic (`SDFM` as bytes), version, message kinds (as `protocol.H`).
pub const MAGIC: u32 = u32::from_le_bytes(*b"SDFM");
/// 2: RESULT carries the three components of ∂h and U (3D cases); 1 carried x and y only.
pub const VERSION: u32 = 2;
pub const KIND_HELLO: u32 = 1;
pub const KIND_SOLVE: u32 = 2;
pub const KIND_RESULT: u32 = 3;
pub const KIND_SHUTDOWN: u32 = 4;
/// Bytes of a message header.
pub const HEADER_BYTES: usize = 48;

/// How long a solver asked to shut down may take before it is killed (an idle seepdemFoam exits
/// within milliseconds).
const SHUTDOWN_GRACE: Duration = Duration::from_secs(3);

/// How the coupler drives the solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExchangeMode {
    Files,
    Socket,
}

impl ExchangeMode {
    /// `files` or `socket` (the scenario's `fluid.backend` and the solver's `-exchange`).
    pub fn name(&self) -> &'static str {
        match self {
            ExchangeMode::Files => "files",
            ExchangeMode::Socket => "socket",
        }
    }
}

/// Settings of the persistent backend.
#[derive(Debug, Clone)]
pub struct PersistentOptions {
    pub mode: ExchangeMode,
    /// The solver binary; `None`: [`default_solver`].
    pub program: Option<PathBuf>,
    /// Case directory, schemes, linear solver, field format, and `timeout`: the wall-clock limit
    /// of one solve (one coupling interval). `program` and `keep_history` are not used.
    pub foam: FoamOptions,
    /// Limit for the solver's start (load libraries, read the mesh, connect).
    pub startup_timeout: Duration,
}

impl PersistentOptions {
    pub fn new(mode: ExchangeMode) -> Self {
        PersistentOptions {
            mode,
            program: None,
            foam: FoamOptions::default(),
            startup_timeout: Duration::from_secs(120),
        }
    }
}

/// Where the solver is looked for, in order: `$SEEPDEM_FOAM_BIN/seepdemFoam` (the directory
/// `openfoam-case/build.sh` installs into when that variable is set), `openfoam-case/bin/` of this
/// source tree (build.sh's default), then `seepdemFoam` on `PATH`.
pub fn solver_candidates() -> Vec<PathBuf> {
    let mut v = vec![];
    if let Some(d) = std::env::var_os("SEEPDEM_FOAM_BIN") {
        v.push(PathBuf::from(d).join(SOLVER_NAME));
    }
    // the coupling crate sits at the top of the source tree, beside openfoam-case/
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let top = crate_dir.parent().unwrap_or(crate_dir);
    v.push(top.join("openfoam-case").join("bin").join(SOLVER_NAME));
    v
}

/// The solver binary (see [`solver_candidates`]), or [`FoamError::NotBuilt`] naming where it
/// looked.
pub fn default_solver() -> Result<PathBuf, FoamError> {
    let cands = solver_candidates();
    for c in &cands {
        if c.is_file() {
            return Ok(c.clone());
        }
    }
    if let Some(p) = find_program(Path::new(SOLVER_NAME)) {
        return Ok(p);
    }
    let mut looked: Vec<String> = cands.iter().map(|c| c.display().to_string()).collect();
    looked.push(format!("{SOLVER_NAME} on PATH"));
    Err(FoamError::NotBuilt {
        looked: looked.join(", "),
    })
}

enum Msg {
    /// Something changed in `reply/`.
    Fs,
    /// The solver process ended (its status).
    Exited(String),
    /// The solver connected (socket mode).
    Accepted(std::io::Result<UnixStream>),
}

/// What `reply/done` says.
struct Done {
    step: u64,
    outflow: Vec<(String, f64)>,
}

/// The persistent backend (module docs), on a plane [`Mesh`] (extruded to one layer, as the restart backend
/// writes it) or a 3D [`Mesh3`](crate::mesh::Mesh3) (as it is).
pub struct FoamPersistent<M: FoamMesh = Mesh> {
    opts: PersistentOptions,
    program: PathBuf,
    /// Validates inputs, and gives gradient/velocity/outflow of a head that OpenFOAM has not
    /// solved for yet (the initial head, before the first solve).
    shadow: DarcySolver<M>,
    k: Vec<f64>,
    ss: Vec<f64>,
    q: Vec<f64>,
    head: Vec<f64>,
    grad: Vec<M::V>,
    vel: Vec<M::V>,
    /// Outflow per valued (non-`empty`) patch, in mesh order.
    outflow: Vec<f64>,
    /// The reply fields belong to the current head, K and boundary conditions.
    fresh: bool,
    step: u64,
    pid: u32,
    events: Receiver<Msg>,
    _watcher: Option<notify::RecommendedWatcher>,
    stream: Option<UnixStream>,
    exited: Option<String>,
    log: PathBuf,
    solves: usize,
    solve_seconds: f64,
    bytes: Vec<u8>,
    // last: dropped after the solver has been shut down (Drop)
    case: CaseDir,
}

/// A vector from its first `DIM` components (the rest of a 3-component OpenFOAM vector dropped: a plane case's
/// z is 0).
fn from_components<V: FvVector>(c: impl Fn(usize) -> f64) -> V {
    (0..V::DIM).fold(V::zeros(), |v, i| v + V::axis(i, c(i)))
}

impl<M: FoamMesh> FoamPersistent<M> {
    /// Writes the case, starts the solver and waits until it is ready. K and S_s start at 1,
    /// q and the head at 0.
    pub fn new<S: AsRef<str>>(
        mesh: M,
        bcs: &[(S, BoundaryCondition)],
        opts: PersistentOptions,
    ) -> Result<FoamPersistent<M>, FoamError> {
        mesh.check_foam()?;
        let program = solver_program(&opts)?;
        let n = mesh.n_cells();
        let np = mesh.valued_patches().len();
        let shadow = DarcySolver::new(mesh, bcs, opts.foam.darcy_options())?;
        let case = CaseDir::new(opts.foam.case_dir.as_deref(), opts.foam.keep_case, "seepdem-foamp");
        let c = case.path.clone();
        write_case(&c, shadow.mesh(), &opts.foam)?;
        let (tx, rx) = mpsc::channel::<Msg>();
        let mut watcher = None;
        let sock_path = c.join("seepdem.sock");
        let mut cmd = foam_command(&program, &c);
        cmd.arg("-exchange").arg(opts.mode.name());
        match opts.mode {
            ExchangeMode::Files => watcher = Some(watch_replies(&c, tx.clone())?),
            ExchangeMode::Socket => {
                accept_in_background(&sock_path, tx.clone())?;
                cmd.arg("-socket").arg(&sock_path);
            }
        }
        let log = c.join("log.seepdemFoam");
        let pid = spawn_solver(&mut cmd, &program, &log, tx)?;
        let mut me = FoamPersistent {
            program,
            shadow,
            k: vec![1.0; n],
            ss: vec![1.0; n],
            q: vec![0.0; n],
            head: vec![0.0; n],
            grad: vec![M::V::zeros(); n],
            vel: vec![M::V::zeros(); n],
            outflow: vec![0.0; np],
            fresh: false,
            step: 0,
            pid,
            events: rx,
            _watcher: watcher,
            stream: None,
            exited: None,
            log,
            solves: 0,
            solve_seconds: 0.0,
            bytes: Vec::new(),
            case,
            opts,
        };
        me.wait_ready(&sock_path)?;
        Ok(me)
    }

    fn wait_ready(&mut self, sock_path: &Path) -> Result<(), FoamError> {
        let t0 = Instant::now();
        let limit = self.opts.startup_timeout;
        match self.opts.mode {
            ExchangeMode::Files => {
                self.wait_done(0, t0, limit)?;
            }
            ExchangeMode::Socket => {
                let stream = loop {
                    let left = limit.saturating_sub(t0.elapsed());
                    match self.events.recv_timeout(left) {
                        Ok(Msg::Accepted(Ok(s))) => break s,
                        Ok(Msg::Accepted(Err(e))) => return Err(io_err(sock_path)(e)),
                        Ok(Msg::Fs) => continue,
                        Ok(Msg::Exited(s)) => {
                            let _ = UnixStream::connect(sock_path); // unblock the accepting thread
                            return Err(self.gone(s));
                        }
                        Err(_) => {
                            // unblock the accepting thread, then stop the solver
                            let _ = UnixStream::connect(sock_path);
                            return Err(self.timed_out(t0));
                        }
                    }
                };
                self.stream = Some(stream);
                let h = self.read_header(t0, limit)?;
                let n = self.shadow.mesh().n_cells() as u64;
                let np = self.shadow.mesh().valued_patches().len() as u32;
                if h.kind != KIND_HELLO || h.n_cells != n || h.n_patches != np {
                    return Err(reply_err(
                        "socket",
                        format!(
                            "expected HELLO with {n} cells and {np} patches, got kind {} with {} cells and {} patches",
                            h.kind, h.n_cells, h.n_patches
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The case directory.
    pub fn case_dir(&self) -> &Path {
        &self.case.path
    }

    /// The solver's log file.
    pub fn log_path(&self) -> &Path {
        &self.log
    }

    /// The solver binary in use.
    pub fn program(&self) -> &Path {
        &self.program
    }

    /// The solver's process id (for tests that kill it).
    pub fn solver_pid(&self) -> u32 {
        self.pid
    }

    /// Solves so far and their total wall time (s), exchange included.
    pub fn run_stats(&self) -> (usize, f64) {
        (self.solves, self.solve_seconds)
    }

    /// Specific storage per cell \[1/m\] (sent with the next solve; may vary per cell).
    pub fn set_storage(&mut self, ss: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_storage(ss)?;
        self.ss.copy_from_slice(ss);
        Ok(())
    }

    /// Change one patch's condition (sent with the next solve).
    pub fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        self.shadow.set_boundary(patch, bc)?;
        self.fresh = false;
        Ok(())
    }

    fn log_string(&self) -> String {
        self.log.display().to_string()
    }

    /// The solver has exited: the error with the log tail.
    fn gone(&mut self, status: String) -> FoamError {
        self.exited = Some(status.clone());
        self.case.keep();
        FoamError::Failed {
            program: self.program.display().to_string(),
            status: format!("exited during the run: {status}"),
            log: self.log_string(),
            tail: log_tail(&self.log, LOG_TAIL_LINES),
        }
    }

    /// Waits up to `limit` for the solver's exit (recorded in `exited`); true if it has exited.
    fn wait_exit(&mut self, limit: Duration) -> bool {
        let t0 = Instant::now();
        while self.exited.is_none() {
            let Some(left) = limit.checked_sub(t0.elapsed()) else {
                break;
            };
            match self.events.recv_timeout(left) {
                Ok(Msg::Exited(s)) => self.exited = Some(s),
                Ok(_) => continue,
                Err(_) => break,
            }
        }
        self.exited.is_some()
    }

    fn kill(&mut self) {
        if self.exited.is_some() {
            return;
        }
        // the child and whatever it started; the waiter thread reaps the child, so its id is not reused before
        // we have seen `Exited`
        crate::backends::openfoam_restart::kill_tree(self.pid);
        self.wait_exit(Duration::from_secs(5));
    }

    fn timed_out(&mut self, t0: Instant) -> FoamError {
        self.kill();
        self.case.keep();
        FoamError::Timeout {
            program: self.program.display().to_string(),
            seconds: t0.elapsed().as_secs_f64(),
            log: self.log_string(),
            tail: log_tail(&self.log, LOG_TAIL_LINES),
        }
    }

    // ---------------------------------------------------------------------------------------
    // files
    // ---------------------------------------------------------------------------------------

    fn read_done(&self) -> Result<Option<Done>, FoamError> {
        let path = self.case.path.join("reply").join("done");
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(&path)(e)),
        };
        let file = path.display().to_string();
        let mut step = None;
        let mut status = None;
        let mut outflow = vec![];
        for (i, line) in text.lines().enumerate() {
            let line = line.trim().trim_end_matches(';');
            let w: Vec<&str> = line.split_whitespace().collect();
            let bad = |what: &str| reply_err(&file, format!("line {}: {what}: `{line}`", i + 1));
            match w.as_slice() {
                [] => {}
                ["step", v] => step = Some(v.parse::<u64>().map_err(|_| bad("step is not a count"))?),
                ["status", v] => status = Some(v.to_string()),
                ["outflow", p, v] => outflow.push((
                    p.to_string(),
                    v.parse::<f64>().map_err(|_| bad("outflow is not a number"))?,
                )),
                [_, _] => {}
                _ => return Err(bad("expected `key value;`")),
            }
        }
        let step = step.ok_or_else(|| reply_err(&file, "no `step` entry"))?;
        match status.as_deref() {
            Some("ok") | Some("ready") => {}
            other => return Err(reply_err(&file, format!("status {other:?} (expected ok or ready)"))),
        }
        Ok(Some(Done { step, outflow }))
    }

    fn wait_done(&mut self, step: u64, t0: Instant, limit: Duration) -> Result<Done, FoamError> {
        loop {
            if let Some(d) = self.read_done()? {
                if d.step == step {
                    return Ok(d);
                }
            }
            let left = limit.saturating_sub(t0.elapsed());
            match self.events.recv_timeout(left) {
                Ok(Msg::Fs) | Ok(Msg::Accepted(_)) => continue,
                Ok(Msg::Exited(s)) => return Err(self.gone(s)),
                Err(RecvTimeoutError::Timeout) => return Err(self.timed_out(t0)),
                Err(RecvTimeoutError::Disconnected) => return Err(self.gone("unknown (no events)".into())),
            }
        }
    }

    fn write_inputs(&self, dt: f64) -> Result<(), FoamError> {
        let mesh = self.shadow.mesh();
        let ex = self.case.path.join("exchange");
        let fields: [(&str, [f64; 7], &Vec<f64>); 4] = [
            ("K", [0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0], &self.k),
            ("Ss", [0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &self.ss),
            ("q", [0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0], &self.q),
            ("h", [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &self.head),
        ];
        for (name, dims, v) in fields {
            let mut f = cell_field(mesh, name, dims, v.clone());
            f.location = Some("exchange".into());
            let p = ex.join(name);
            write_atomic(&p, &f.to_bytes(self.opts.foam.format)).map_err(io_err(&p))?;
        }
        let mut req = format!("step {};\ndt {dt:e};\nboundary\n{{\n", self.step);
        for (name, _) in mesh.valued_patches() {
            let (kind, v) = patch_entry(self.shadow.boundary(name).expect("patch of the mesh"));
            req.push_str(&format!(
                "    {} {{ type {}; value {v:e}; }}\n",
                name,
                if kind == 0 { "fixedHead" } else { "fixedFlux" }
            ));
        }
        req.push_str("}\n");
        let p = ex.join("request");
        write_atomic(&p, req.as_bytes()).map_err(io_err(&p))
    }

    fn solve_files(&mut self, dt: f64, t0: Instant) -> Result<(), FoamError> {
        self.write_inputs(dt)?;
        let done = self.wait_done(self.step, t0, self.opts.foam.timeout)?;
        let mesh = self.shadow.mesh();
        let n = mesh.n_cells();
        let reply = self.case.path.join("reply");
        let sizes: Vec<(&str, usize)> = mesh.valued_patches();
        let hp = reply.join("h");
        let h = VolScalarField::read_checked(&hp, n, &sizes)?.internal.expand(n);
        check_len(&hp, h.len(), n)?;
        let vec_field = |name: &str| -> Result<Vec<M::V>, FoamError> {
            let p = reply.join(name);
            let v = VolVectorField::read(&p)?.internal.expand(n);
            check_len(&p, v.len(), n)?;
            Ok(v.iter().map(|a| from_components(|i| a[i])).collect())
        };
        let grad = vec_field("gradh")?;
        let vel = vec_field("U")?;
        let done_file = reply.join("done").display().to_string();
        let mut outflow = vec![];
        for (p, _) in mesh.valued_patches() {
            let v = done
                .outflow
                .iter()
                .find(|(name, _)| name == p)
                .map(|(_, v)| *v)
                .ok_or_else(|| reply_err(&done_file, format!("no `outflow {p}` entry")))?;
            outflow.push(v);
        }
        self.accept(h, grad, vel, outflow, &hp.display().to_string())
    }

    // ---------------------------------------------------------------------------------------
    // socket
    // ---------------------------------------------------------------------------------------

    /// Reads exactly `buf.len()` bytes from the socket; a timeout kills the solver, an end of
    /// stream means it is gone.
    fn read_exact_timed(&mut self, len: usize, t0: Instant, limit: Duration) -> Result<(), FoamError> {
        self.bytes.resize(len, 0);
        let mut got = 0;
        while got < len {
            let left = limit.saturating_sub(t0.elapsed()).max(Duration::from_millis(1));
            let stream = self.stream.as_mut().expect("connected");
            stream
                .set_read_timeout(Some(left))
                .map_err(io_err(Path::new("socket")))?;
            match stream.read(&mut self.bytes[got..len]) {
                Ok(0) => return Err(self.wait_gone()),
                Ok(k) => got += k,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Err(self.timed_out(t0))
                }
                Err(_) => return Err(self.wait_gone()),
            }
        }
        Ok(())
    }

    /// The socket closed: wait briefly for the exit status, then the error with the log tail.
    fn wait_gone(&mut self) -> FoamError {
        if !self.wait_exit(Duration::from_secs(10)) {
            self.kill();
        }
        let status = self.exited.clone().unwrap_or_else(|| "closed the socket".into());
        self.gone(status)
    }

    fn read_header(&mut self, t0: Instant, limit: Duration) -> Result<Header, FoamError> {
        self.read_exact_timed(HEADER_BYTES, t0, limit)?;
        let h = Header::decode(&self.bytes[..HEADER_BYTES]);
        if h.magic != MAGIC || h.version != VERSION {
            return Err(reply_err(
                "socket",
                format!(
                    "bad header: magic {:#010x}, version {} (expected {MAGIC:#010x}, {VERSION})",
                    h.magic, h.version
                ),
            ));
        }
        Ok(h)
    }

    fn solve_socket(&mut self, dt: f64, t0: Instant) -> Result<(), FoamError> {
        let mesh = self.shadow.mesh();
        let n = mesh.n_cells();
        let np = mesh.valued_patches().len();
        let mut msg = Vec::with_capacity(HEADER_BYTES + 16 * np + 32 * n);
        Header {
            magic: MAGIC,
            version: VERSION,
            kind: KIND_SOLVE,
            n_patches: np as u32,
            step: self.step,
            n_cells: n as u64,
            n_arrays: 4,
            dt,
        }
        .encode(&mut msg);
        for (name, _) in mesh.valued_patches() {
            let (kind, v) = patch_entry(self.shadow.boundary(name).expect("patch of the mesh"));
            msg.extend_from_slice(&kind.to_le_bytes());
            msg.extend_from_slice(&0u32.to_le_bytes());
            msg.extend_from_slice(&v.to_le_bytes());
        }
        for a in [&self.k, &self.ss, &self.q, &self.head] {
            for v in a.iter() {
                msg.extend_from_slice(&v.to_le_bytes());
            }
        }
        let sent = self.stream.as_mut().expect("connected").write_all(&msg);
        if sent.is_err() {
            return Err(self.wait_gone());
        }
        let limit = self.opts.foam.timeout;
        let h = self.read_header(t0, limit)?;
        if h.kind != KIND_RESULT
            || h.step != self.step
            || h.n_cells != n as u64
            || h.n_arrays != 7
            || h.n_patches as usize != np
        {
            return Err(reply_err(
                "socket",
                format!(
                    "expected RESULT of step {} with {n} cells, 7 arrays, {np} patches; got kind {}, step {}, {} cells, {} arrays, {} patches",
                    self.step, h.kind, h.step, h.n_cells, h.n_arrays, h.n_patches
                ),
            ));
        }
        self.read_exact_timed(8 * (7 * n + np), t0, limit)?;
        let f = |i: usize| f64::from_le_bytes(self.bytes[8 * i..8 * i + 8].try_into().unwrap());
        let head: Vec<f64> = (0..n).map(f).collect();
        let grad: Vec<M::V> = (0..n).map(|c| from_components(|i| f((1 + i) * n + c))).collect();
        let vel: Vec<M::V> = (0..n).map(|c| from_components(|i| f((4 + i) * n + c))).collect();
        let outflow: Vec<f64> = (0..np).map(|i| f(7 * n + i)).collect();
        self.accept(head, grad, vel, outflow, "socket")
    }

    fn accept(
        &mut self,
        head: Vec<f64>,
        grad: Vec<M::V>,
        vel: Vec<M::V>,
        outflow: Vec<f64>,
        source: &str,
    ) -> Result<(), FoamError> {
        if let Some(c) = head.iter().position(|v| !v.is_finite()) {
            return Err(reply_err(
                source,
                format!("head of cell {c} is not finite ({})", head[c]),
            ));
        }
        if let Some(c) = grad
            .iter()
            .chain(&vel)
            .position(|v| !(0..M::V::DIM).all(|i| v.get(i).is_finite()))
        {
            return Err(reply_err(
                source,
                format!("gradient or velocity entry {c} is not finite"),
            ));
        }
        self.shadow.set_head(&head)?;
        self.head = head;
        self.grad = grad;
        self.vel = vel;
        self.outflow = outflow;
        self.fresh = true;
        Ok(())
    }

    /// One solve: a transient step of `dt`, or the steady solution (`None`).
    pub fn try_solve(&mut self, dt: Option<f64>) -> Result<(), FoamError> {
        if let Some(s) = self.exited.clone() {
            return Err(self.gone(s));
        }
        check_solve(&self.shadow, dt)?;
        let t0 = Instant::now();
        self.step += 1;
        let dt = dt.unwrap_or(0.0);
        match self.opts.mode {
            ExchangeMode::Files => self.solve_files(dt, t0)?,
            ExchangeMode::Socket => self.solve_socket(dt, t0)?,
        }
        self.solves += 1;
        self.solve_seconds += t0.elapsed().as_secs_f64();
        Ok(())
    }

    fn shutdown(&mut self) {
        if self.exited.is_some() {
            return;
        }
        match self.opts.mode {
            ExchangeMode::Files => {
                let p = self.case.path.join("exchange").join("request");
                let _ = write_atomic(&p, b"command shutdown;\n");
            }
            ExchangeMode::Socket => {
                if let Some(s) = self.stream.as_mut() {
                    let mut msg = Vec::with_capacity(HEADER_BYTES);
                    Header {
                        magic: MAGIC,
                        version: VERSION,
                        kind: KIND_SHUTDOWN,
                        n_patches: 0,
                        step: self.step,
                        n_cells: 0,
                        n_arrays: 0,
                        dt: 0.0,
                    }
                    .encode(&mut msg);
                    let _ = s.write_all(&msg);
                }
            }
        }
        if !self.wait_exit(SHUTDOWN_GRACE) {
            self.kill();
        }
    }
}

impl<M: FoamMesh> Drop for FoamPersistent<M> {
    fn drop(&mut self) {
        self.shutdown();
        self.stream = None;
        // the case directory (a field dropped after this) is removed unless kept
    }
}

/// (kind, value) of a patch condition: 0 = fixed head \[m\], 1 = fixed Darcy flux into the
/// domain \[m/s\] (no flux: 0).
fn patch_entry(bc: BoundaryCondition) -> (u32, f64) {
    match bc {
        BoundaryCondition::FixedHead(h) => (0, h),
        BoundaryCondition::FixedFlux(q) => (1, q),
        BoundaryCondition::NoFlux => (1, 0.0),
    }
}

fn reply_err(file: impl Into<String>, message: impl Into<String>) -> FoamError {
    FoamError::Reply {
        file: file.into(),
        message: message.into(),
    }
}

fn check_len(path: &Path, got: usize, n: usize) -> Result<(), FoamError> {
    if got != n {
        return Err(ReadError::new(
            path.display().to_string(),
            Location::Whole,
            format!("internalField has {got} values for {n} cells"),
        )
        .into());
    }
    Ok(())
}

/// The solver binary of `opts` (a bare name looked up on `PATH`), or [`default_solver`].
fn solver_program(opts: &PersistentOptions) -> Result<PathBuf, FoamError> {
    Ok(match &opts.program {
        Some(p) => find_program(p).ok_or_else(|| FoamError::NotBuilt {
            looked: p.display().to_string(),
        })?,
        None => default_solver()?,
    })
}

/// Writes the case in `c` (mesh, `system/` dictionaries) and empty `exchange/` and `reply/`
/// directories (removing earlier ones).
fn write_case<M: FoamMesh>(c: &Path, mesh: &M, foam: &FoamOptions) -> Result<(), FoamError> {
    write_mesh_case(c, mesh, foam.format)?;
    write_system_dict(c, "fvSolution", &fv_solution("h", foam))?;
    write_system_dict(c, "fvSchemes", &fv_schemes(foam.face_conductivity, false))?;
    write_system_dict(c, "controlDict", &control_dict(foam.format))?;
    for d in ["exchange", "reply"] {
        let p = c.join(d);
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(io_err(&p))?;
        }
    }
    for d in ["exchange", "reply"] {
        let p = c.join(d);
        std::fs::create_dir_all(&p).map_err(io_err(&p))?;
    }
    Ok(())
}

/// `files` mode: a watcher that sends [`Msg::Fs`] on `tx` whenever something changes in
/// `c/reply`.
fn watch_replies(c: &Path, tx: Sender<Msg>) -> Result<notify::RecommendedWatcher, FoamError> {
    use notify::Watcher;
    let mut w = notify::recommended_watcher(move |_res: notify::Result<notify::Event>| {
        let _ = tx.send(Msg::Fs);
    })
    .map_err(|e| FoamError::Reply {
        file: c.join("reply").display().to_string(),
        message: format!("cannot watch for file changes: {e}"),
    })?;
    w.watch(&c.join("reply"), notify::RecursiveMode::NonRecursive)
        .map_err(|e| FoamError::Reply {
            file: c.join("reply").display().to_string(),
            message: format!("cannot watch for file changes: {e}"),
        })?;
    Ok(w)
}

/// `socket` mode: listens on `sock_path` (removing an old socket there); a thread accepts the
/// solver's connection and sends it on `tx` as [`Msg::Accepted`].
fn accept_in_background(sock_path: &Path, tx: Sender<Msg>) -> Result<(), FoamError> {
    if sock_path.exists() {
        std::fs::remove_file(sock_path).map_err(io_err(sock_path))?;
    }
    let listener = UnixListener::bind(sock_path).map_err(io_err(sock_path))?;
    std::thread::spawn(move || {
        let r = listener.accept().map(|(s, _)| s);
        let _ = tx.send(Msg::Accepted(r));
    });
    Ok(())
}

/// Starts `cmd` (the solver `program`) with its output in `log`; a thread waits for it and
/// sends its exit status on `tx` as [`Msg::Exited`]. The process id.
fn spawn_solver(cmd: &mut Command, program: &Path, log: &Path, tx: Sender<Msg>) -> Result<u32, FoamError> {
    let out = std::fs::File::create(log).map_err(io_err(log))?;
    let err = out.try_clone().map_err(io_err(log))?;
    cmd.stdout(out).stderr(err);
    let prog = program.display().to_string();
    let mut child = cmd.spawn().map_err(|source| FoamError::Launch {
        program: prog.clone(),
        source,
    })?;
    let pid = child.id();
    std::thread::spawn(move || {
        let s = match child.wait() {
            Ok(s) => s.to_string(),
            Err(e) => format!("wait failed: {e}"),
        };
        let _ = tx.send(Msg::Exited(s));
    });
    Ok(pid)
}

fn control_dict(format: Format) -> String {
    format!(
        "application     {SOLVER_NAME};\nstartFrom       startTime;\nstartTime       0;\nstopAt          endTime;\n\
         endTime         1e300;\ndeltaT          1;\nwriteControl    timeStep;\nwriteInterval   1;\n\
         purgeWrite      0;\nwriteFormat     {};\nwritePrecision  17;\nwriteCompression off;\n\
         timeFormat      general;\ntimePrecision   17;\nrunTimeModifiable false;\n",
        match format {
            Format::Ascii => "ascii",
            Format::Binary => "binary",
        }
    )
}

/// A message header of the socket protocol (48 bytes, little-endian).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    pub magic: u32,
    pub version: u32,
    pub kind: u32,
    pub n_patches: u32,
    pub step: u64,
    pub n_cells: u64,
    pub n_arrays: u64,
    pub dt: f64,
}

impl Header {
    pub fn encode(&self, out: &mut Vec<u8>) {
        for v in [self.magic, self.version, self.kind, self.n_patches] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in [self.step, self.n_cells, self.n_arrays] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.dt.to_le_bytes());
    }

    /// From the first 48 bytes of `b`.
    pub fn decode(b: &[u8]) -> Header {
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let u64_at = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        Header {
            magic: u32_at(0),
            version: u32_at(4),
            kind: u32_at(8),
            n_patches: u32_at(12),
            step: u64_at(16),
            n_cells: u64_at(24),
            n_arrays: u64_at(32),
            dt: f64::from_le_bytes(b[40..48].try_into().unwrap()),
        }
    }
}

impl<M: FoamMesh> SeepageBackend<M> for FoamPersistent<M> {
    fn name(&self) -> &'static str {
        self.opts.mode.name()
    }
    fn mesh(&self) -> &M {
        self.shadow.mesh()
    }
    fn set_conductivity(&mut self, k: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_conductivity(k)?;
        self.k.copy_from_slice(k);
        self.fresh = false;
        Ok(())
    }
    fn set_source(&mut self, q: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_source(q)?;
        self.q.copy_from_slice(q);
        Ok(())
    }
    fn set_boundary(&mut self, patch: &str, bc: BoundaryCondition) -> Result<(), CouplingError> {
        FoamPersistent::set_boundary(self, patch, bc)
    }
    fn set_head(&mut self, h: &[f64]) -> Result<(), CouplingError> {
        self.shadow.set_head(h)?;
        self.head.copy_from_slice(h);
        self.fresh = false;
        Ok(())
    }
    fn solve(&mut self, dt: Option<f64>) -> Result<(), CouplingError> {
        self.try_solve(dt).map_err(CouplingError::from)
    }
    fn head(&self) -> Vec<f64> {
        self.head.clone()
    }
    fn gradient(&self) -> Vec<M::V> {
        if self.fresh {
            self.grad.clone()
        } else {
            self.shadow.gradient().to_vec()
        }
    }
    fn darcy_velocity(&self) -> Vec<M::V> {
        if self.fresh {
            self.vel.clone()
        } else {
            self.shadow.darcy_velocity()
        }
    }
    fn patch_outflow(&self, patch: &str) -> Result<f64, CouplingError> {
        if !self.fresh {
            return self.shadow.patch_outflow(patch);
        }
        let mesh = self.shadow.mesh();
        if mesh.patch_by_name(patch).is_none() {
            return Err(CouplingError::UnknownPatch(patch.to_string()));
        }
        match mesh.valued_patches().iter().position(|(name, _)| *name == patch) {
            Some(i) => Ok(self.outflow[i]),
            // an `empty` patch has no faces: nothing flows through it
            None => Ok(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trips_and_is_48_bytes() {
        let h = Header {
            magic: MAGIC,
            version: VERSION,
            kind: KIND_SOLVE,
            n_patches: 5,
            step: 7,
            n_cells: 9840,
            n_arrays: 4,
            dt: 0.25,
        };
        let mut b = vec![];
        h.encode(&mut b);
        assert_eq!(b.len(), HEADER_BYTES);
        assert_eq!(&b[..4], b"SDFM");
        assert_eq!(Header::decode(&b), h);
    }
}
