//! seepdem: a bonded-particle DEM (PFC-style linear parallel bonds; LIGGGHTS hertz/hooke) for rock around
//! tunnels, built to exchange porosity, damage-based permeability and pressure/drag fields with seepage solvers.
//!
//! Three layers, each importing only those below it (ARCHITECTURE.md; `tests/architecture.rs` checks it):
//!
//! * [`dem`] — the engine: particles, contact styles, neighbour search, walls, the cycle, the fixes' interface
//!   and their force buffers. It knows no tunnel, no scenario file and no fluid.
//! * [`fluid`] — the seepage coupling as a fix of the engine: the `[fluid]` table, the `coupling` crate's
//!   coupler built from it, the exchange every `n_cycle` cycles, the fluid's VTK frames and monitor heads.
//! * [`app`] — the application: the scenario grammar, the run driver and its checkpoints, the other fixes
//!   (radius expansion, excavation, support, calibration), measurements, outputs and figures, the studies,
//!   verification and benchmarks. The CLI (`main.rs`) sits on top.

/// A name chosen from a fixed list in a scenario: parsed by serde (an unknown name is an error that lists the
/// names, at its key path), written back as the same name.
macro_rules! named_choice {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident = $text:literal),+ $(,)? } default $default:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
        pub enum $name {
            $($(#[$vdoc])* #[serde(rename = $text)] $variant,)+
        }
        impl $name {
            /// The name a scenario gives it.
            pub fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }
        }
        impl Default for $name {
            fn default() -> Self {
                $name::$default
            }
        }
        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

pub mod app;
pub mod dem;
pub mod fluid;
