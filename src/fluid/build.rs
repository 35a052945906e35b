//! The coupler of a `[fluid]` table: its mesh (built in, or a polyMesh or Gmsh file), one condition per patch,
//! the Kozeny–Carman law and the backend (embedded, or OpenFOAM restarted per interval or kept running).

use super::interval::{FluidRun, FluidState};
use super::mesh::{patch_names, point_of, FluidMesh};
use super::spec::{BackendSpec, FluidSpec, Schemes};
use crate::dem::math::Dim;
use crate::dem::world::World;
use anyhow::Result;
use coupling::coupler::{Coupler, Settings};
use coupling::mesh::FvMesh;
use coupling::permeability::{Fluid, KozenyCarman};

/// The mean diameter of discs of these radii (m).
pub(crate) fn mean_diameter(radii: &[f64]) -> f64 {
    2.0 * radii.iter().sum::<f64>() / radii.len().max(1) as f64
}

/// The scenario's Kozeny–Carman law for particles of mean diameter `d` (`fluid.diameter` where given).
pub(crate) fn kozeny_carman(spec: &FluidSpec, d: f64) -> KozenyCarman {
    let mut kc = KozenyCarman::new(spec.diameter.unwrap_or(d)).with_beta(spec.beta);
    kc.k0 = spec.k0;
    kc.eps_min = spec.porosity_range[0];
    kc.eps_max = spec.porosity_range[1];
    kc
}

/// The scenario's fluid properties.
pub(crate) fn fluid_of(spec: &FluidSpec) -> Fluid {
    Fluid {
        density: spec.density,
        viscosity: spec.viscosity,
        gravity: spec.gravity,
    }
}

/// The coupled run's fluid mesh in its dimension (`[fluid.mesh]`, paths from the working folder); else the key at
/// fault and why.
pub(crate) fn mesh_of<M: FluidMesh>(spec: &FluidSpec) -> Result<M, (String, String)> {
    M::of_spec(&spec.mesh, std::path::Path::new("")).map_err(|(k, m)| {
        (
            if k.is_empty() {
                "fluid.mesh".into()
            } else {
                format!("fluid.mesh.{k}")
            },
            m,
        )
    })
}

/// One condition per mesh patch at fluid time `t`, in the mesh's patch order (an `empty` patch of a 3D mesh takes
/// none: it closes a direction the solution does not resolve); else the key at fault and why (a patch without a
/// condition, a condition for a patch the mesh does not have or for an `empty` one).
pub(crate) fn boundary_conditions<M: FvMesh>(
    spec: &FluidSpec,
    mesh: &M,
    t: f64,
) -> Result<Vec<(String, coupling::darcy::BoundaryCondition)>, (String, String)> {
    let names = patch_names(mesh);
    let mut bcs = vec![];
    for (k, p) in names.iter().enumerate() {
        if mesh.patch_is_empty(k) {
            if spec.boundary.contains_key(*p) {
                return Err((
                    format!("fluid.boundary.{p}"),
                    format!("`{p}` is an `empty` patch (OpenFOAM's: it closes a direction the solution does not resolve) and takes no condition"),
                ));
            }
            continue;
        }
        let b = spec.boundary.get(*p).ok_or_else(|| {
            (
                format!("fluid.boundary.{p}"),
                format!("is missing: the mesh patches are {}", names.join(", ")),
            )
        })?;
        bcs.push((p.to_string(), b.condition_at(t)));
    }
    if let Some(name) = spec.boundary.keys().find(|n| !names.contains(&n.as_str())) {
        return Err((
            format!("fluid.boundary.{name}"),
            format!("the mesh has no patch `{name}` (its patches: {})", names.join(", ")),
        ));
    }
    Ok(bcs)
}

/// Build the coupler for a world (at the start of the coupling, or on resume with the saved head), on the mesh of
/// the run's dimension.
pub fn build<D: Dim, M: FluidMesh>(spec: &FluidSpec, w: &World<D>, state: &FluidState) -> Result<FluidRun<M>> {
    let mesh: M = mesh_of(spec).map_err(|(k, m)| anyhow::anyhow!("{k} {m}"))?;
    // a head that varies in time at the fluid time reached (0 at the start, the saved time on resume)
    let bcs = boundary_conditions(spec, &mesh, state.fluid_time).map_err(|(key, m)| anyhow::anyhow!("{key} {m}"))?;
    let settings = Settings {
        void_fraction: spec.void_fraction.clone(),
        force: spec.force.clone(),
        permeability: kozeny_carman(spec, mean_diameter(&w.particles.radius)),
        fluid: fluid_of(spec),
        mode: spec.mode,
        porosity_source: spec.porosity_source,
    };
    let monitors = spec.monitor.iter().map(|m| point_of(m)).collect();
    let backend = spec.backend_spec().map_err(|(k, m)| anyhow::anyhow!("{k} {m}"))?;
    let limit = |t: f64| std::time::Duration::try_from_secs_f64(t).unwrap_or(std::time::Duration::MAX);
    let mut coupler = match backend {
        BackendSpec::Persistent {
            socket,
            solver,
            timeout,
        } => {
            // the project's persistent seepdemFoam (openfoam-case/), started once and kept for the run
            use coupling::backends::openfoam_persistent::{ExchangeMode, FoamPersistent, PersistentOptions};
            use coupling::coupler::SeepageBackend;
            let n = mesh.n_cells();
            let mut opts = PersistentOptions::new(if socket {
                ExchangeMode::Socket
            } else {
                ExchangeMode::Files
            });
            opts.program = solver;
            opts.foam.timeout = limit(timeout);
            let mut foam = FoamPersistent::new(mesh, &bcs, opts)
                .map_err(|e| anyhow::anyhow!("OpenFOAM {} backend (seepdemFoam): {e}", spec.backend))?;
            foam.set_storage(&vec![spec.storage; n])?;
            foam.set_head(&vec![spec.initial_head; n])?;
            Coupler::new(Box::new(foam), settings, monitors)
        }
        BackendSpec::Restart { timeout, processes } => {
            // Debian's stock laplacianFoam, started for each coupling interval (DT = K/S_s in the time directory)
            let n = mesh.n_cells();
            let opts = coupling::backends::openfoam_restart::FoamOptions {
                timeout: limit(timeout),
                processes,
                ..Default::default()
            };
            let mut foam = coupling::backends::openfoam_restart::FoamRestart::new(mesh, &bcs, opts)
                .map_err(|e| anyhow::anyhow!("OpenFOAM restart backend: {e}"))?;
            foam.set_storage(&vec![spec.storage; n])?;
            use coupling::coupler::SeepageBackend;
            foam.set_head(&vec![spec.initial_head; n])?;
            Coupler::new(Box::new(foam), settings, monitors)
        }
        BackendSpec::Embedded { schemes } => {
            let options = match schemes {
                // the discretisation laplacianFoam uses (`Gauss linear corrected`, 3 correctors), for comparisons
                Schemes::Openfoam => coupling::backends::openfoam_restart::FoamOptions::default().darcy_options(),
                Schemes::Accurate => Default::default(),
            };
            Coupler::embedded(mesh, &bcs, spec.storage, spec.initial_head, settings, monitors, options)?
        }
    };
    if !state.head.is_empty() {
        coupler.backend.set_head(&state.head)?;
    }
    coupler.prev_porosity.clone_from(&state.prev_porosity);
    Ok(FluidRun {
        coupler,
        last: None,
        particle_force: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(boundary: &str) -> FluidSpec {
        toml::from_str(&format!(
            "start_stage = \"s\"\nmode = \"steady\"\nn_cycle = 10\nvoid_fraction = {{ model = \"divided\" }}\n\
             mesh = {{ kind = \"rectangle\", lx = 1.0, ly = 1.0, nx = 2, ny = 2, depth = 0.1, nz = 1 }}\n\
             boundary = {{ {boundary} }}\n"
        ))
        .unwrap()
    }

    #[test]
    fn an_empty_patch_of_a_3d_mesh_takes_no_condition_and_refuses_one() {
        let sides =
            "left = { head = 1.0 }, right = { head = 0.0 }, top = { no_flux = true }, bottom = { no_flux = true }";
        let s = spec(&format!(
            "{sides}, back = {{ no_flux = true }}, front = {{ no_flux = true }}"
        ));
        let mut mesh: coupling::mesh::Mesh3 = mesh_of(&s).unwrap();
        assert_eq!(boundary_conditions(&s, &mesh, 0.0).unwrap().len(), 6);
        // a one-layer 3D case's front and back are OpenFOAM's `empty`: no condition, and one given is named
        for p in mesh
            .patches
            .iter_mut()
            .filter(|p| p.name == "back" || p.name == "front")
        {
            p.kind = "empty".into();
        }
        let (key, why) = boundary_conditions(&s, &mesh, 0.0).unwrap_err();
        assert_eq!(key, "fluid.boundary.back");
        assert!(why.contains("`empty` patch"), "{why}");
        let bcs = boundary_conditions(&spec(sides), &mesh, 0.0).unwrap();
        assert_eq!(
            bcs.iter().map(|b| b.0.as_str()).collect::<Vec<_>>(),
            ["left", "right", "bottom", "top"]
        );
    }
}
