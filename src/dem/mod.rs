//! The engine: particles, contact styles (one file each in `contact/`, chosen by name), the neighbour search,
//! walls and servos, the cycle (`world.rs`), and the fixes' interface (`fix.rs`) with their force buffers
//! (`external.rs`). It imports nothing of the fluid or the application and knows no tunnel (`tests/architecture.rs`).

pub mod contact;
pub mod external;
pub mod fix;
pub mod heap;
pub mod math;
pub mod neighbor;
pub mod particles;
pub mod walls;
pub mod world;

pub use external::ExternalForces;
pub use fix::{Fix, FixCtx, StageClock};
pub use math::{Dim, D2, D3};
pub use world::World;
