//! The seepage backends besides the embedded solver: OpenFOAM behind the coupler's
//! [`SeepageBackend`](crate::coupler::SeepageBackend) trait.
//!
//! * [`openfoam_restart`]: stock `laplacianFoam`, started once per coupling interval on a case it writes;
//! * [`openfoam_persistent`] (Unix): the project's `seepdemFoam`, started once and driven through files or a
//!   Unix domain socket.
//!
//! The embedded solver's backend, [`Embedded`](crate::coupler::Embedded), stays in `coupler.rs` beside the trait:
//! the coupler builds it, and `coupler` naming `backends` while these name `coupler` would be an import circle
//! (the workspace's `tests/architecture.rs` forbids one).

#[cfg(unix)]
pub mod openfoam_persistent;
pub mod openfoam_restart;
