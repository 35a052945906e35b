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

/// A table whose `tag` key picks the struct that reads the rest (`fluid.mesh.kind`, `timestep.mode`): the choice
/// (`default` where the key is left out) and the other keys. serde's internally tagged enums would lose the line
/// and the key path of an error inside the table; this keeps both (the error names the table, the choice and the
/// key).
pub(crate) fn tagged_table<'de, D, K>(d: D, tag: &'static str, default: Option<K>) -> Result<(K, toml::Table), D::Error>
where
    D: serde::Deserializer<'de>,
    K: serde::de::DeserializeOwned,
{
    use serde::de::Error;
    use serde::Deserialize;
    let mut table = toml::Table::deserialize(d)?;
    let kind = match table.remove(tag) {
        Some(v) => K::deserialize(v).map_err(|e| D::Error::custom(format!("{tag}: {}", e.message())))?,
        None => default.ok_or_else(|| D::Error::missing_field(tag))?,
    };
    Ok((kind, table))
}

/// The rest of a [`tagged_table`] read as the choice's own struct; an error says which choice (`what`) it is, and
/// the key inside the table with its unit (`unit` of the key, "" where none is known).
pub(crate) fn table_as<'de, D, T>(table: toml::Table, what: &str, unit: fn(&str) -> &'static str) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::de::DeserializeOwned,
{
    use serde::de::Error;
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        let message = e.into_inner().message().to_string();
        // an unknown key's error names it already
        let at = match (key.as_str(), unit(key.split('[').next().unwrap_or(""))) {
            (".", _) => String::new(),
            (k, _) if message.contains(&format!("`{k}`")) => String::new(),
            (k, "") => format!("{k}: "),
            (k, u) => format!("{k} ({u}): "),
        };
        D::Error::custom(format!("{what}: {at}{message}"))
    })
}

pub mod app;
pub mod dem;
pub mod fluid;
