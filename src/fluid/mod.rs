//! The seepage coupling inside a run, as a fix of the engine: the `[fluid]` table (`spec.rs`), what is checked
//! of it before a run (`checks.rs`), the fluid mesh in the run's dimension (`mesh.rs`), the coupler built from it (`build.rs`: mesh, conditions, backend), one
//! coupling interval (`interval.rs`), the fix (`fix.rs`), the monitor heads' drop (`monitor.rs`) and the fluid's
//! VTK frames (`vtk.rs`). It imports the engine and the `coupling` crate, nothing of the application.

mod build;
mod checks;
mod fix;
mod interval;
mod mesh;
mod monitor;
pub mod spec;
mod vtk;

pub use build::build;
pub use checks::{check_spec, check_void_fraction, describe, KeyError};
pub use fix::{FluidCoupling, FluidSection, Runs};
pub use interval::{exchange_now, header, row, FluidRun, FluidState};
pub use mesh::FluidMesh;
pub use monitor::{head_drop_cycle, DropTracker};
pub use spec::{Backend, BackendSpec, BoundarySpec, FluidSpec, MeshKind, MeshSpec, Schemes};
pub use vtk::{export_vtu, momentum_exchange, particle_force_field, write_mesh3_vtk, write_mesh_vtk, write_vtk};
