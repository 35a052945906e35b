//! The DEM world and its cycle. One cycle is a pipeline of named stages, in this order:
//!
//! 1. `kick_drift`: v += F/m·Δt/2, x += v·Δt (velocity Verlet, as LIGGGHTS `nve/sphere`); walls move;
//! 2. `update_neighbors`: rebuild the Verlet list when the travel since the last build exceeds skin/2;
//! 3. `pair_forces`: the particles in blocks of consecutive indices (`neighbor::Blocks`), each block walking its
//!    particles' pairs (i < j), updating their states and adding both particles' shares directly: the even blocks
//!    in parallel, each odd one as soon as both its even neighbours are done (a block's pairs reach at most the
//!    next block, so no two running blocks write one particle; the sums' order is fixed by the blocks, not by the
//!    thread count); the wall contacts computed beside them;
//! 4. `far_pairs`: the few pairs that reach beyond the next block add their second particle's share, serially in
//!    pair order;
//! 5. `wall_forces`: the wall contacts' forces added, wall by wall in contact order;
//! 6. `damp_and_kick`: local damping (PFC, per degree of freedom), then v += F/m·Δt/2;
//! 7. `servo`: box walls towards their target stress; then the next critical timestep.

use crate::dem::contact::hertz4::Hertz4;
use crate::dem::contact::lanes;
use crate::dem::contact::linear4::Linear4;
use crate::dem::contact::{pbond, ContactModel, Geom, PairState, StyleOut};
use crate::dem::external::ExternalForces;
use crate::dem::math::{Dim, VecN};
use crate::dem::neighbor::{Blocks, NeighborList};
use crate::dem::particles::{MassConvention, Particles};
use crate::dem::walls::{update_box_areas, Wall};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Timestep {
    /// Δt = safety × min over particles of √(m/k_tran), √(I/k_rot), recomputed every cycle.
    Auto {
        safety: f64,
    },
    Fixed(f64),
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Params<D: Dim> {
    pub gravity: D::V,
    /// PFC local damping α.
    pub local_damping: f64,
    pub mass_convention: MassConvention,
    pub timestep: Timestep,
}

/// One broken bond.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Crack<D: Dim> {
    pub cycle: u64,
    pub time: f64,
    pub pos: D::V,
    pub normal: D::V,
    pub tensile: bool,
    /// Strain energy released by the bond (J; 2D: per metre of thickness).
    pub energy: f64,
    pub id_i: u32,
    pub id_j: u32,
    /// Peak normal stress (tension positive), peak shear stress and shear strength at the break (Pa).
    pub sigma: f64,
    pub tau: f64,
    pub tau_c: f64,
}

/// One wall contact's results (`World::wall_contacts`), added to the particle and the wall in contact order
/// after them (`World::wall_sums`).
#[derive(Copy, Clone, Debug)]
pub struct WallOut<D: Dim> {
    /// The contact touches (or holds a live state): the rest is its force on the particle, the torque, the
    /// particle's two stiffness-sum shares and the normal stiffness for the wall's K_c.
    pub on: bool,
    pub f: D::V,
    pub t: D::A,
    pub k_tran: f64,
    pub k_rot: f64,
    pub k_n: f64,
}

impl<D: Dim> Default for WallOut<D> {
    fn default() -> Self {
        Self {
            on: false,
            f: D::V::zero(),
            t: D::A::zero(),
            k_tran: 0.0,
            k_rot: 0.0,
            k_n: 0.0,
        }
    }
}

/// The second particle's share of a far pair (`neighbor::Blocks::far`), left by the kernel for `far_pairs`.
#[derive(Copy, Clone, Debug)]
pub struct FarOut<D: Dim> {
    pub f: D::V,
    pub t_j: D::A,
    pub k_tran: f64,
    pub k_rot: f64,
}

impl<D: Dim> Default for FarOut<D> {
    fn default() -> Self {
        Self {
            f: D::V::zero(),
            t_j: D::A::zero(),
            k_tran: 0.0,
            k_rot: 0.0,
        }
    }
}

/// What each listed pair did in the last cycle (`World::touching`).
pub const APART: u8 = 0;
/// Within reach, or live, but carrying no force (an open granular contact that kept its state for this cycle).
pub const TOUCHING: u8 = 1;
/// Carrying force (a contact or an intact bond).
pub const CARRYING: u8 = 2;
/// Within reach or live, its result not yet added (`PairCtx::block_lanes`, inside one block's run only).
const PENDING: u8 = 3;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EnergyBook {
    /// Work done by local damping (J, dissipated, positive).
    pub damping: f64,
    /// Work done by walls on the particles (J).
    pub boundary: f64,
    /// Strain energy released by broken bonds (J).
    pub cracks: f64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct World<D: Dim> {
    pub particles: Particles<D>,
    pub model: ContactModel,
    /// Friction of particle–wall contacts (None: the contact model's own).
    pub wall_friction: Option<f64>,
    pub walls: Vec<Wall<D>>,
    pub nlist: NeighborList<D>,
    pub params: Params<D>,
    pub cycle: u64,
    pub time: f64,
    pub dt: f64,
    pub cracks: Vec<Crack<D>>,
    pub rng: ChaCha8Rng,
    pub energy: EnergyBook,
    /// Bonds per particle when bonds were installed (for per-particle damage).
    pub bonds0: Vec<u32>,
    /// Force and moment applied in the last half kick (unbalanced + damping), kept for the next one.
    pub applied_f: Vec<D::V>,
    pub applied_t: Vec<D::A>,
    /// Per-particle translational and rotational stiffness sums of the last cycle that formed them
    /// (`stiffness_due`).
    #[serde(skip)]
    pub k_tran: Vec<f64>,
    #[serde(skip)]
    pub k_rot: Vec<f64>,
    /// Per listed pair, the force on j in the last cycle (valid where `touching` is not `APART`): for the
    /// diagnostics (the unbalanced ratio, the contact count, the force chains), never read by the cycle.
    #[serde(skip)]
    pub pair_force: Vec<D::V>,
    /// Per listed pair: `APART`, `TOUCHING` or `CARRYING` in the last cycle.
    #[serde(skip)]
    pub touching: Vec<u8>,
    /// The far pairs' second-particle shares of this cycle (`neighbor::Blocks::far` order).
    #[serde(skip)]
    pub far_out: Vec<FarOut<D>>,
    /// The wall contacts' results of this cycle (`wall_contacts`), wall after wall, as long as the most contacts
    /// the walls had together.
    #[serde(skip)]
    pub wall_out: Vec<WallOut<D>>,
    /// The stiffness sums are formed on cycles that are multiples of this (and every cycle under the automatic
    /// timestep, which reads them): the run loop's guard reads them every `GUARD_EVERY` cycles. 0 or 1: every
    /// cycle.
    #[serde(skip)]
    pub stiffness_every: u64,
    /// Renumber the particles in spatial order at each neighbour-list build (`neighbor::spatial_order`; LAMMPS'
    /// `atom_modify sort`): the pair kernel's blocks then hold few far pairs and a particle's neighbours lie near
    /// it in memory. A setting of the run (`[neighbor] sort`), not in the checkpoint; off for a world built in
    /// code, whose indices then stay those it was built with.
    #[serde(skip)]
    pub sort: bool,
    /// Integrate each particle's orientation (`Particles::orient`) in the drift, as PFC's `model
    /// orientation-tracking on`: nothing in the cycle reads it (a contact's and a bond's state turn with the
    /// contact plane and the relative rotation increments, not with the orientations), so it is off unless a run
    /// asks for it (`orientation_tracking`), as in PFC and in LIGGGHTS' `nve/sphere`; the orientations then
    /// stay as they are (the identity from creation) and the particles' frames leave the field out. A setting of
    /// the run, not in the checkpoint.
    #[serde(skip)]
    pub orientation: bool,
    /// The pair kernel without its four-lane paths (`contact::lanes`) and with the wall contacts computed after
    /// the far pairs rather than beside the blocks, for tests that compare the two: either gives the other's bits,
    /// so this changes the speed only. Off by default (the lanes run where the
    /// processor and the contact style allow).
    #[serde(skip)]
    pub scalar_kernel: bool,
    #[serde(skip)]
    pub(crate) damp_work: Vec<f64>,
    /// Bonds broken in the current cycle: (pair index, break, contact point); sorted before use.
    #[serde(skip)]
    pub(crate) breaks: std::sync::Mutex<Vec<(usize, pbond::Break, D::V)>>,
    /// Seconds spent per pipeline stage when profiling is on (`STAGES` names them).
    #[serde(skip)]
    pub profile: Option<[f64; 8]>,
    /// Timestep bounds that depend only on radii and masses (refreshed when those change).
    pub dt_floor: f64,
    pub rayleigh: Option<f64>,
    /// Bonds broken so far (tensile, shear).
    pub broken: [u64; 2],
    /// The fixes' force buffers, summed into `particles.ext_force` before each cycle's pair kernel (`external.rs`).
    #[serde(skip)]
    pub external: ExternalForces<D>,
}

impl<D: Dim> World<D> {
    pub fn new(particles: Particles<D>, mut model: ContactModel, params: Params<D>, seed: u64) -> Self {
        model.prepare();
        let skin = 0.2 * particles.min_radius().max(1e-300);
        let n = particles.len();
        let mut w = Self {
            particles,
            model,
            wall_friction: None,
            walls: vec![],
            nlist: NeighborList::new(skin),
            params,
            cycle: 0,
            time: 0.0,
            dt: 0.0,
            cracks: vec![],
            rng: ChaCha8Rng::seed_from_u64(seed),
            energy: EnergyBook::default(),
            bonds0: vec![0; n],
            applied_f: vec![D::V::zero(); n],
            applied_t: vec![D::A::zero(); n],
            k_tran: vec![0.0; n],
            k_rot: vec![0.0; n],
            pair_force: vec![],
            touching: vec![],
            far_out: vec![],
            wall_out: vec![],
            stiffness_every: 1,
            sort: false,
            orientation: false,
            scalar_kernel: false,
            damp_work: vec![0.0; n],
            breaks: Default::default(),
            profile: None,
            dt_floor: 0.0,
            rayleigh: None,
            broken: [0, 0],
            external: ExternalForces::default(),
        };
        w.refresh_bounds();
        w.dt = w.initial_dt();
        w
    }

    /// The bytes the world holds allocated on the heap (`heap`): the particles' arrays, the neighbour list with
    /// the bonds, the walls' contacts, the per-particle and per-pair arrays of the cycle, the crack log and the
    /// fixes' buffers; every field is named so that a new one must be counted. The contact model's parameters and
    /// the other fixed-size fields are left out (no per-particle share).
    pub fn heap_bytes(&self) -> usize {
        use crate::dem::heap::vec;
        let World {
            particles,
            model: _,
            wall_friction: _,
            walls,
            nlist,
            params: _,
            cycle: _,
            time: _,
            dt: _,
            cracks,
            rng: _,
            energy: _,
            bonds0,
            applied_f,
            applied_t,
            k_tran,
            k_rot,
            pair_force,
            touching,
            far_out,
            wall_out,
            stiffness_every: _,
            sort: _,
            orientation: _,
            scalar_kernel: _,
            damp_work,
            breaks,
            profile: _,
            dt_floor: _,
            rayleigh: _,
            broken: _,
            external,
        } = self;
        particles.heap_bytes()
            + nlist.heap_bytes()
            + vec(walls)
            + walls.iter().map(|w| w.heap_bytes()).sum::<usize>()
            + vec(cracks)
            + vec(bonds0)
            + vec(applied_f)
            + vec(applied_t)
            + vec(k_tran)
            + vec(k_rot)
            + vec(pair_force)
            + vec(touching)
            + vec(far_out)
            + vec(wall_out)
            + vec(damp_work)
            + breaks.lock().map_or(0, |b| vec(&b))
            + external.heap_bytes()
    }

    /// Recompute the timestep bounds that depend on radii and masses (after radius changes or deletions).
    pub fn refresh_bounds(&mut self) {
        self.dt_floor = self.single_contact_dt();
        self.rayleigh = self.rayleigh_time();
    }

    pub fn set_skin(&mut self, skin: f64) {
        self.nlist.skin = skin;
        self.nlist.ref_pos.clear();
    }

    /// The timestep bound from one contact of the smallest particle with its twin (before contacts exist).
    pub fn single_contact_dt(&self) -> f64 {
        let p = &self.particles;
        let mut best = f64::INFINITY;
        // The smallest and the lightest particle bound it; checking all would cost nothing but is not needed.
        for i in [argmin(&p.radius), argmin(&p.mass)].into_iter().flatten() {
            let r = p.radius[i];
            let m = p.mass[i];
            let k = self.model.single_stiffness(D::N, 0.5 * r, 0.5 * m, r, 2.0 * r);
            let kw = self.model.single_stiffness(D::N, r, m, r, r);
            best = best.min((m / k.max(kw)).sqrt());
            best = best.min((p.inertia[i] / (k.max(kw) * r * r)).sqrt());
        }
        best
    }

    fn initial_dt(&self) -> f64 {
        match self.params.timestep {
            Timestep::Fixed(dt) => dt,
            Timestep::Auto { safety } => safety * self.single_contact_dt(),
        }
    }

    /// Rayleigh time of the smallest particle (hertz/hooke), LIGGGHTS' reference for the timestep.
    pub fn rayleigh_time(&self) -> Option<f64> {
        let g = self.model.granular()?;
        let p = &self.particles;
        (0..p.len())
            .map(|i| g.rayleigh_time(p.radius[i], p.density[i]))
            .reduce(f64::min)
    }

    fn resize_scratch(&mut self) {
        let n = self.particles.len();
        let pairs = self.nlist.pairs.len();
        fit(&mut self.k_tran, n, 0.0);
        fit(&mut self.k_rot, n, 0.0);
        fit(&mut self.applied_f, n, D::V::zero());
        fit(&mut self.applied_t, n, D::A::zero());
        fit(&mut self.bonds0, n, 0);
        fit(&mut self.damp_work, n, 0.0);
        fit(&mut self.pair_force, pairs, D::V::zero());
        fit(&mut self.touching, pairs, APART);
        fit(&mut self.far_out, self.nlist.blocks.far.len(), FarOut::default());
    }

    /// Whether this cycle forms the stiffness sums (`stiffness_every`; always under the automatic timestep).
    fn stiffness_due(&self) -> bool {
        self.stiffness_due_at(self.cycle)
    }

    fn stiffness_due_at(&self, cycle: u64) -> bool {
        matches!(self.params.timestep, Timestep::Auto { .. })
            || self.stiffness_every <= 1
            || cycle.is_multiple_of(self.stiffness_every)
    }

    /// Restore the scratch arrays that checkpoints leave out (no rebuild: the lists are part of the state).
    /// A diagnosis when the model has become numerically unstable: a particle with a non-finite position or
    /// velocity, or one that moves more than its radius in one step (a stable DEM step moves a particle a small
    /// fraction of its size; LIGGGHTS' and PFC's timestep rules keep it there; a particle that jumps its own
    /// radius passes through its neighbours), or a fixed Δt beyond the stability limit of the contact stiffness. Names the particle, the
    /// cycle and the likely cause. O(N); the run loop calls it every `GUARD_EVERY` cycles.
    pub fn blow_up(&self) -> Option<String> {
        let p = &self.particles;
        // A fixed Δt beyond 2√(m/k) of any particle's summed contact stiffness is unstable for central
        // differences: the Rayleigh quotient of that particle's own displacement gives ω² ≥ k/m, so the
        // assembly's highest mode has ω ≥ √(k/m) and Δt > 2/ω grows it without bound.
        if let Timestep::Fixed(dt) = self.params.timestep {
            let worst = (0..p.len())
                .flat_map(|b| {
                    [
                        (b, self.k_tran[b], p.mass[b], "translational"),
                        (b, self.k_rot[b], p.inertia[b], "rotational"),
                    ]
                })
                .filter(|(_, k, _, _)| *k > 0.0)
                .map(|(b, k, m, what)| (b, (m / k).sqrt(), what))
                .min_by(|x, y| x.1.total_cmp(&y.1));
            if let Some((b, crit, what)) = worst.filter(|w| dt > 2.0 * w.1) {
                return Some(format!(
                    "the fixed Δt = {dt:.3e} s exceeds the stability limit 2√(m/k) = {:.3e} s of particle {}'s \
                     {what} contact stiffness ({:.2}× its critical √(m/k) = {crit:.3e} s); the motion grows without \
                     bound from here. Use timestep.mode = \"auto\", or timestep.dt below {crit:.3e} s",
                    2.0 * crit,
                    p.id[b],
                    dt / crit
                ));
            }
        }
        let finite = |v: &D::V| (0..D::N).all(|a| v.get(a).is_finite());
        let mut worst = (0usize, 0.0f64);
        for a in 0..p.len() {
            let x = if finite(&p.pos[a]) && finite(&p.vel[a]) {
                p.vel[a].norm() * self.dt / p.radius[a]
            } else {
                f64::INFINITY
            };
            if x > worst.1 {
                worst = (a, x);
            }
        }
        let (a, x) = worst;
        if x <= 1.0 {
            return None;
        }
        let what = if x.is_finite() {
            format!(
                "particle {} at {:?} moves {x:.3} of its radius per step (|v| = {:.3e} m/s, Δt = {:.3e} s)",
                p.id[a],
                p.pos[a],
                p.vel[a].norm(),
                self.dt
            )
        } else {
            format!("particle {} has a position or velocity that is not finite", p.id[a])
        };
        let crit = (0..p.len())
            .filter(|&b| self.k_tran[b] > 0.0)
            .map(|b| (p.mass[b] / self.k_tran[b]).sqrt())
            .fold(f64::INFINITY, f64::min);
        let cause = match self.params.timestep {
            Timestep::Fixed(dt) if crit.is_finite() && dt > crit => format!(
                "the fixed Δt = {dt:.3e} s is {:.2}× the critical √(m/k) = {crit:.3e} s of the stiffest-loaded \
                 particle: use timestep.mode = \"auto\" or a smaller timestep.dt",
                dt / crit
            ),
            _ => "the forces are too large for the particles' stiffness and the timestep: check gravity, the servo \
                  stresses and wall velocities, the fixes' forces and the contact stiffness"
                .into(),
        };
        Some(format!("{what}; likely cause: {cause}"))
    }

    /// Whether a loaded state is self-consistent (every per-particle array of one length, every pair and wall
    /// contact naming a particle that exists, the pair index covering the pairs, finite positive sizes): a
    /// damaged checkpoint of the older format, which carries no checksum, is refused here instead of indexing
    /// out of bounds in the first cycle.
    pub fn check_loaded(&self) -> Result<(), String> {
        let p = &self.particles;
        let n = p.len();
        let lens = [
            ("pos", p.pos.len()),
            ("vel", p.vel.len()),
            ("omega", p.omega.len()),
            ("orient", p.orient.len()),
            ("radius", p.radius.len()),
            ("density", p.density.len()),
            ("mass", p.mass.len()),
            ("inertia", p.inertia.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("ext_force", p.ext_force.len()),
            ("fixity", p.fixity.len()),
            ("pos0", p.pos0.len()),
        ];
        if let Some((name, len)) = lens.iter().find(|(_, l)| *l != n) {
            return Err(format!("{n} particles but {len} entries of `{name}`"));
        }
        if let Some(k) = (0..n).find(|&k| !(p.radius[k] > 0.0 && p.mass[k] > 0.0 && p.radius[k].is_finite())) {
            return Err(format!(
                "particle {k} has radius {} and mass {}",
                p.radius[k], p.mass[k]
            ));
        }
        if let Some(k) =
            (0..n).find(|&k| !(0..D::N).all(|a| p.pos[k].get(a).is_finite() && p.vel[k].get(a).is_finite()))
        {
            return Err(format!("particle {k} has a position or velocity that is not finite"));
        }
        let nl = &self.nlist;
        if let Some((k, q)) = nl
            .pairs
            .iter()
            .enumerate()
            .find(|(_, q)| !(q.i < q.j && (q.j as usize) < n))
        {
            return Err(format!("pair {k} joins particles {} and {} of {n}", q.i, q.j));
        }
        // the pair kernel walks each particle's pairs by `i_start` and writes their second particles from its
        // block: a pair listed under another particle would write where another block writes at the same time,
        // one listed twice would add its force twice
        if let Some(k) =
            (1..nl.pairs.len()).find(|&k| (nl.pairs[k - 1].i, nl.pairs[k - 1].j) >= (nl.pairs[k].i, nl.pairs[k].j))
        {
            return Err(format!(
                "the neighbour list is not sorted: pair {k} joins particles {} and {}, after {} and {}",
                nl.pairs[k].i,
                nl.pairs[k].j,
                nl.pairs[k - 1].i,
                nl.pairs[k - 1].j
            ));
        }
        if (!nl.pairs.is_empty() || nl.i_start.len() > 1)
            && nl.i_start != crate::dem::neighbor::first_particle_index(&nl.pairs, n)
        {
            return Err("the neighbour list's pair index does not match its pairs".into());
        }
        for w in &self.walls {
            if let Some(c) = w.contacts.iter().find(|c| c.p as usize >= n) {
                return Err(format!("wall `{}` touches particle {} of {n}", w.name, c.p));
            }
        }
        Ok(())
    }

    pub fn after_load(&mut self) {
        self.model.prepare();
        self.particles.index_ids();
        self.nlist.build_blocks(self.particles.len());
        self.resize_scratch();
    }

    /// Rebuild neighbour and wall lists now (`extra` widens the pair cut-off).
    pub fn rebuild(&mut self, extra: f64) {
        if self.sort {
            let p = &self.particles;
            let order = crate::dem::neighbor::spatial_order::<D>(&p.pos, &p.radius, self.nlist.skin);
            if order.iter().enumerate().any(|(k, &o)| k != o as usize) {
                self.renumber(&order);
            }
        }
        let p = &self.particles;
        self.nlist.build(&p.pos, &p.radius, extra);
        let skin = self.nlist.skin;
        for w in &mut self.walls {
            w.rebuild(&p.pos, &p.radius, skin);
        }
        self.resize_scratch();
    }

    /// Renumber the particles (particle k becomes the old `order[k]`), with everything that names them by index:
    /// the per-particle arrays, the pairs (`NeighborList::renumber`), the walls' contacts and the fixes' force
    /// buffers. Ids do not change.
    pub fn renumber(&mut self, order: &[u32]) {
        let n = self.particles.len();
        assert_eq!(order.len(), n);
        let mut new_of = vec![0u32; n];
        for (k, &o) in order.iter().enumerate() {
            new_of[o as usize] = k as u32;
        }
        self.particles.permute(order);
        fn take<T: Clone>(v: &mut Vec<T>, order: &[u32]) {
            if v.len() == order.len() {
                *v = order.iter().map(|&o| v[o as usize].clone()).collect();
            }
        }
        take(&mut self.bonds0, order);
        take(&mut self.applied_f, order);
        take(&mut self.applied_t, order);
        take(&mut self.k_tran, order);
        take(&mut self.k_rot, order);
        let map: Vec<Option<usize>> = new_of.iter().map(|&k| Some(k as usize)).collect();
        self.external.remap(&map);
        for w in &mut self.walls {
            w.remap(&map);
        }
        self.nlist.renumber(&new_of);
        self.resize_scratch();
    }

    fn update_neighbors(&mut self) {
        self.update_neighbors_after(self.nlist.max_displacement(&self.particles.pos));
    }

    /// Rebuild the lists if the largest displacement since the last build (`disp`) and the walls' travel exceed
    /// half the skin.
    fn update_neighbors_after(&mut self, disp: f64) {
        let wall = self
            .walls
            .iter()
            .map(|w| (w.point - w.ref_point).norm())
            .fold(0.0, f64::max);
        if disp + wall > 0.5 * self.nlist.skin {
            self.rebuild(0.0);
        }
    }

    /// Install parallel bonds between particles whose gap is at most `gap` (PFC `contact method bond gap`).
    /// Returns the number of new bonds.
    pub fn install_bonds(&mut self, gap: f64) -> usize {
        if self.model.pbond().is_none() {
            return 0;
        }
        self.rebuild(gap);
        let p = &self.particles;
        let mut count = 0;
        for pair in &mut self.nlist.pairs {
            let (i, j) = (pair.i as usize, pair.j as usize);
            let g = (p.pos[j] - p.pos[i]).norm() - p.radius[i] - p.radius[j];
            if g <= gap && pair.state.bond.is_none() {
                pair.state.bond = Some(Box::default());
                self.bonds0[i] += 1;
                self.bonds0[j] += 1;
                count += 1;
            }
        }
        count
    }

    /// Number of intact bonds.
    pub fn bond_count(&self) -> usize {
        self.nlist.pairs.iter().filter(|p| p.state.bond.is_some()).count()
    }

    /// Intact bonds per particle.
    pub fn bonds_per_particle(&self) -> Vec<u32> {
        let mut c = vec![0u32; self.particles.len()];
        for p in &self.nlist.pairs {
            if p.state.bond.is_some() {
                c[p.i as usize] += 1;
                c[p.j as usize] += 1;
            }
        }
        c
    }

    /// Damage per particle: broken over installed bonds (0 where none were installed).
    pub fn damage_per_particle(&self) -> Vec<f64> {
        let now = self.bonds_per_particle();
        now.iter()
            .zip(&self.bonds0)
            .map(|(&b, &b0)| if b0 > 0 { 1.0 - b as f64 / b0 as f64 } else { 0.0 })
            .collect()
    }

    /// Geometry of pair (i, j) from particle state.
    #[inline(always)]
    fn pair_geom(p: &Kin<'_, D>, i: usize, j: usize, dt: f64) -> (Geom<D>, D::V, D::V, D::V) {
        let d = p.pos[j] - p.pos[i];
        let dist = d.norm();
        let n = if dist > 0.0 { d * (1.0 / dist) } else { D::V::zero() };
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let overlap = ri + rj - dist;
        let xc = p.pos[i] + n * (ri - 0.5 * overlap);
        let arm_i = xc - p.pos[i];
        let arm_j = xc - p.pos[j];
        let vci = p.vel[i] + D::cross_av(&p.omega[i], &arm_i);
        let vcj = p.vel[j] + D::cross_av(&p.omega[j], &arm_j);
        let vrel = vcj - vci;
        let vn = vrel.dot(&n);
        let (mi, mj) = (p.mass[i], p.mass[j]);
        let g = Geom {
            n,
            overlap,
            r_eff: ri * rj / (ri + rj),
            m_eff: mi * mj / (mi + mj),
            r_min: ri.min(rj),
            l: ri + rj,
            vn,
            vt: vrel - n * vn,
            wrel: p.omega[j] - p.omega[i],
            dt,
        };
        (g, xc, arm_i, arm_j)
    }

    /// Pair forces: both particles' shares added directly, block by block (the even blocks in parallel, each odd
    /// one after both its even neighbours), the far pairs' second shares after them in pair order (`far_pairs`).
    /// With `walls`, the wall contacts are computed beside the blocks (`wall_contacts`: they read the particles'
    /// state and write only their own), for `wall_sums` to add after the far pairs — in the blocks' parallel
    /// region rather than a pass of their own (on this 2-core VM each region's start wakes a sleeping worker).
    fn pair_forces(&mut self, walls: bool) {
        // the fixes' forces (summed afresh when one changed) start each particle's sum
        self.external.sum_into(&mut self.particles.ext_force);
        // the sums start from zero (`kick_drift` zeroes the forces, and the stiffness sums where this cycle forms
        // them, in its pass; `prime` by `zero_sums`)
        let stiff = self.stiffness_due();
        let n = self.particles.len();
        let Particles {
            pos,
            vel,
            omega,
            radius,
            mass,
            force,
            torque,
            ext_force,
            ..
        } = &mut self.particles;
        let nl = &mut self.nlist;
        assert_eq!(self.pair_force.len(), nl.pairs.len());
        assert_eq!(self.touching.len(), nl.pairs.len());
        assert_eq!(self.far_out.len(), nl.blocks.far.len());
        assert_eq!(nl.i_start.len(), n + 1);
        assert_eq!(*nl.blocks.start.last().unwrap_or(&0) as usize, n);
        assert!(force.len() == n && torque.len() == n && self.k_tran.len() == n && self.k_rot.len() == n);
        let ctx = PairCtx {
            kin: Kin {
                pos,
                vel,
                omega,
                radius,
                mass,
            },
            model: &self.model,
            lanes: match &self.model {
                _ if self.scalar_kernel => None,
                ContactModel::Hertz(p) => Hertz4::new(p, self.dt).map(Lanes::Hertz),
                ContactModel::Linear(p) => Linear4::new(p, None, self.dt).map(Lanes::Linear),
                ContactModel::LinearPbond(p, b) => Linear4::new(p, Some(b), self.dt).map(Lanes::Linear),
                ContactModel::Hooke(_) => None,
            },
            dt: self.dt,
            g: self.params.gravity,
            // no fix applies a force: every particle's sum starts from +0 without a read (the array's +0s)
            ext_force: (!self.external.none()).then_some(&ext_force[..]),
            i_start: &nl.i_start,
            blocks: &nl.blocks,
            breaks: &self.breaks,
            pairs: Shared(nl.pairs.as_mut_ptr()),
            pair_force: Shared(self.pair_force.as_mut_ptr()),
            touch: Shared(self.touching.as_mut_ptr()),
            far_out: Shared(self.far_out.as_mut_ptr()),
            force: Shared(force.as_mut_ptr()),
            torque: Shared(torque.as_mut_ptr()),
            k_tran: Shared(self.k_tran.as_mut_ptr()),
            k_rot: Shared(self.k_rot.as_mut_ptr()),
        };
        let m = nl.blocks.len();
        let block = |b: usize| {
            // SAFETY: see `PairCtx::block`: a block runs while no block that writes its particles does (below).
            unsafe {
                match (&ctx.lanes, stiff) {
                    (Some(h), true) => ctx.block_lanes::<true>(b, h),
                    (Some(h), false) => ctx.block_lanes::<false>(b, h),
                    (None, true) => ctx.block::<true>(b),
                    (None, false) => ctx.block::<false>(b),
                }
            }
        };
        // The even blocks, and each odd block once both even neighbours are done: block b writes the particles of
        // b and b + 1, so odd b waits for even b − 1 and b + 1 (the only others that write its particles), and each
        // particle's sum takes the even block's share before the odd one's — the order of two phases with a
        // barrier between them, in one parallel region and without the barrier's wait. The wall contacts beside.
        let waits: Vec<std::sync::atomic::AtomicU8> = (0..m)
            .map(|b| std::sync::atomic::AtomicU8::new(if b % 2 == 1 { 1 + (b + 1 < m) as u8 } else { 0 }))
            .collect();
        let (block, waits) = (&block, &waits);
        let model = wall_model(&self.model, self.wall_friction);
        let (wl, out, kin, dt) = (&mut self.walls, &mut self.wall_out, &ctx.kin, self.dt);
        let model = &model;
        rayon::scope(|s| {
            if walls && !wl.is_empty() {
                s.spawn(move |_| Self::wall_contacts(wl, out, kin, model, dt));
            }
            for b in (0..m).step_by(2) {
                s.spawn(move |s| {
                    block(b);
                    for o in [b.wrapping_sub(1), b + 1] {
                        if o < m && waits[o].fetch_sub(1, std::sync::atomic::Ordering::AcqRel) == 1 {
                            s.spawn(move |_| block(o));
                        }
                    }
                });
            }
        });
        self.record_cracks();
    }

    /// The bonds that broke in this cycle's kernel become crack events, in pair order whatever the thread count.
    fn record_cracks(&mut self) {
        let mut found = std::mem::take(&mut *self.breaks.lock().unwrap());
        if found.is_empty() {
            *self.breaks.lock().unwrap() = found;
            return;
        }
        found.sort_unstable_by_key(|b| b.0);
        let p = &self.particles;
        for &(k, b, xc) in &found {
            let pair = &self.nlist.pairs[k];
            let (i, j) = (pair.i as usize, pair.j as usize);
            let d = p.pos[j] - p.pos[i];
            self.cracks.push(Crack {
                cycle: self.cycle,
                time: self.time,
                pos: xc,
                normal: d * (1.0 / d.norm()),
                tensile: b.tensile,
                energy: b.energy,
                id_i: p.id[i],
                id_j: p.id[j],
                sigma: b.sigma,
                tau: b.tau,
                tau_c: b.tau_c,
            });
            self.broken[if b.tensile { 0 } else { 1 }] += 1;
            self.energy.cracks += b.energy;
        }
        found.clear();
        *self.breaks.lock().unwrap() = found;
    }

    /// The far pairs' second-particle shares, serially in pair order.
    /// Zero the force and torque sums (what `kick_drift` does in its pass), before a kernel outside a cycle.
    fn zero_sums(&mut self) {
        let p = &mut self.particles;
        p.force.iter_mut().for_each(|f| *f = D::V::zero());
        p.torque.iter_mut().for_each(|t| *t = D::A::zero());
        if self.stiffness_due() {
            self.k_tran.iter_mut().chain(&mut self.k_rot).for_each(|k| *k = 0.0);
        }
    }

    fn far_pairs(&mut self) {
        let stiff = self.stiffness_due();
        let p = &mut self.particles;
        for (&k, o) in self.nlist.blocks.far.iter().zip(&self.far_out) {
            let j = self.nlist.pairs[k as usize].j as usize;
            p.force[j] += o.f;
            p.torque[j] += o.t_j;
            if stiff {
                self.k_tran[j] += o.k_tran;
                self.k_rot[j] += o.k_rot;
            }
        }
    }

    /// Geometry of particle `a` against a wall (the wall is body i, with infinite mass and radius).
    #[inline]
    fn wall_geom(p: &Kin<'_, D>, w: (&D::V, &D::V, &D::V), a: usize, dt: f64) -> (Geom<D>, D::V) {
        let (wp, wn, wv) = w;
        let r = p.radius[a];
        let overlap = r - (p.pos[a] - *wp).dot(wn);
        let arm = *wn * (-(r - 0.5 * overlap));
        let vrel = p.vel[a] + D::cross_av(&p.omega[a], &arm) - *wv;
        let vn = vrel.dot(wn);
        let g = Geom {
            n: *wn,
            overlap,
            r_eff: r,
            m_eff: p.mass[a],
            r_min: r,
            l: r,
            vn,
            vt: vrel - *wn * vn,
            wrel: p.omega[a],
            dt,
        };
        (g, arm)
    }

    /// The walls' stage of a cycle: the sums where `pair_forces` computed the contacts beside its blocks, the
    /// whole `wall_forces` otherwise (the scalar kernel's cycle: the same bits, the order of the stages).
    fn walls_after(&mut self, beside: bool) {
        if beside {
            self.wall_sums();
        } else {
            self.wall_forces();
        }
    }

    /// The walls' forces: the contacts (`wall_contacts`), then their sums (`wall_sums`) — `prime`'s and the
    /// scalar kernel's; a cycle on the lanes computes the contacts inside `pair_forces`, beside the first blocks.
    fn wall_forces(&mut self) {
        let model = wall_model(&self.model, self.wall_friction);
        Self::wall_contacts(
            &mut self.walls,
            &mut self.wall_out,
            &Kin::of(&self.particles),
            &model,
            self.dt,
        );
        self.wall_sums();
    }

    /// Each wall contact's force, torque and stiffness shares into `out`, wall after wall, the contacts' states
    /// updated, nothing added yet: in parallel (a wall's contacts are distinct particles, the particles' state
    /// is only read).
    fn wall_contacts(
        walls: &mut [Wall<D>],
        out: &mut Vec<WallOut<D>>,
        kin: &Kin<'_, D>,
        model: &ContactModel,
        dt: f64,
    ) {
        let total: usize = walls.iter().map(|w| w.contacts.len()).sum();
        if out.len() < total {
            out.resize(total, WallOut::default());
        }
        let mut parts = Vec::with_capacity(walls.len());
        let mut rest = &mut out[..total];
        for w in walls.iter() {
            let (mine, after) = rest.split_at_mut(w.contacts.len());
            parts.push(mine);
            rest = after;
        }
        walls.par_iter_mut().zip(parts).for_each(|(w, o)| {
            let (wp, wn, wv) = (w.point, w.normal, w.vel);
            w.contacts
                .par_iter_mut()
                .zip(o.par_iter_mut())
                .with_min_len(256)
                .for_each(|(c, o)| {
                    let a = c.p as usize;
                    let (g, arm) = Self::wall_geom(kin, (&wp, &wn, &wv), a, dt);
                    if g.overlap <= 0.0 && !c.state.is_live() {
                        o.on = false;
                        return;
                    }
                    let r = kin.radius[a];
                    // Walls carry no bonds.
                    let (s, _) = model.force(&g, &mut c.state);
                    let f = wn * s.f_n + s.f_s;
                    *o = WallOut {
                        on: true,
                        f,
                        t: D::cross_vv(&arm, &f) + s.m_j,
                        k_tran: s.k_n.max(s.k_s),
                        k_rot: s.k_s * r * r + s.k_rot,
                        k_n: s.k_n,
                    };
                });
        });
    }

    /// The wall contacts' results (`wall_contacts`) added to their particles and walls, wall by wall in contact
    /// order: the sums of one serial loop over the contacts.
    fn wall_sums(&mut self) {
        let stiff = self.stiffness_due();
        let p = &mut self.particles;
        let mut at = 0;
        for w in &mut self.walls {
            let n = w.contacts.len();
            let mut total = D::V::zero();
            let mut ksum = 0.0;
            for (c, o) in w.contacts.iter().zip(&self.wall_out[at..at + n]) {
                if !o.on {
                    continue;
                }
                let a = c.p as usize;
                p.force[a] += o.f;
                p.torque[a] += o.t;
                if stiff {
                    self.k_tran[a] += o.k_tran;
                    self.k_rot[a] += o.k_rot;
                }
                total -= o.f;
                ksum += o.k_n;
            }
            at += n;
            w.force = total;
            w.k_sum = ksum;
        }
    }

    /// The first half kick and the drift; the force and torque sums zeroed for this cycle's kernel in the same
    /// pass, and the stiffness sums where this cycle forms them (`stiffness_due`). Returns the largest displacement
    /// since the last neighbour build, measured in the same pass (`NeighborList::max_displacement`'s value: the
    /// root of the largest squared distance, ∞ before a first build).
    fn kick_drift(&mut self) -> f64 {
        let dt = self.dt;
        let zero_k = self.stiffness_due_at(self.cycle + 1);
        let n = self.particles.len();
        // every array the pass zips has the particles' length (a shorter one would end the pass early)
        fit(&mut self.k_tran, n, 0.0);
        fit(&mut self.k_rot, n, 0.0);
        assert!(self.applied_f.len() == n && self.applied_t.len() == n);
        let p = &mut self.particles;
        let (af, at) = (&self.applied_f, &self.applied_t);
        let (mass, inertia, fix) = (&p.mass, &p.inertia, &p.fixity);
        let ref_pos = &self.nlist.ref_pos;
        let built = ref_pos.len() == n;
        let track = self.orientation;
        // in chunks of consecutive particles, each a plain loop over its slices (the largest displacement is the
        // same whatever the order: a maximum is exact)
        let d2 = p
            .pos
            .par_chunks_mut(CHUNK)
            .zip(p.vel.par_chunks_mut(CHUNK))
            .zip(p.omega.par_chunks_mut(CHUNK).zip(p.orient.par_chunks_mut(CHUNK)))
            .zip(p.force.par_chunks_mut(CHUNK).zip(p.torque.par_chunks_mut(CHUNK)))
            .zip(self.k_tran.par_chunks_mut(CHUNK).zip(self.k_rot.par_chunks_mut(CHUNK)))
            .enumerate()
            .map(|(c, ((((x, v), (w, q)), (f, t)), (k1, k2)))| {
                let r = c * CHUNK..c * CHUNK + x.len();
                let m = x.len();
                let (v, w, q, f, t, k1, k2) = (
                    &mut v[..m],
                    &mut w[..m],
                    &mut q[..m],
                    &mut f[..m],
                    &mut t[..m],
                    &mut k1[..m],
                    &mut k2[..m],
                );
                let (af, at, mass, inertia, fix) = (
                    &af[r.clone()],
                    &at[r.clone()],
                    &mass[r.clone()],
                    &inertia[r.clone()],
                    &fix[r.clone()],
                );
                let x0 = if built { &ref_pos[r] } else { &ref_pos[..0] };
                let mut d2 = 0.0f64;
                for a in 0..m {
                    f[a] = D::V::zero();
                    t[a] = D::A::zero();
                    if zero_k {
                        k1[a] = 0.0;
                        k2[a] = 0.0;
                    }
                    if !fix[a].translation {
                        v[a] += af[a] * (0.5 * dt / mass[a]);
                    }
                    x[a] += v[a] * dt;
                    if !fix[a].rotation {
                        w[a] += at[a] * (0.5 * dt / inertia[a]);
                    }
                    if track {
                        q[a] = D::integrate_q(&q[a], &w[a], dt);
                    }
                    if built {
                        d2 = d2.max((x[a] - x0[a]).norm_sq());
                    }
                }
                d2
            })
            .reduce(|| 0.0, f64::max);
        for w in &mut self.walls {
            w.point += w.vel * dt;
        }
        update_box_areas(&mut self.walls);
        if built {
            d2.sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// PFC's local damping and the second half kick; under the automatic timestep it returns the smallest m/k_t or
    /// I/k_r of the particles, measured in the same pass, for `next_dt_from` (∞ otherwise).
    fn damp_and_kick(&mut self) -> f64 {
        let dt = self.dt;
        let alpha = self.params.local_damping;
        let auto = matches!(self.params.timestep, Timestep::Auto { .. });
        let (kt, kr) = (&self.k_tran, &self.k_rot);
        let p = &mut self.particles;
        let (mass, inertia, fix, force, torque) = (&p.mass, &p.inertia, &p.fixity, &p.force, &p.torque);
        // in chunks of consecutive particles, each a plain loop over its slices (the smallest ratio is the same
        // whatever the order: a minimum is exact)
        let ratio = p
            .vel
            .par_chunks_mut(CHUNK)
            .zip(p.omega.par_chunks_mut(CHUNK))
            .zip(
                self.applied_f
                    .par_chunks_mut(CHUNK)
                    .zip(self.applied_t.par_chunks_mut(CHUNK)),
            )
            .zip(self.damp_work.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (((v, w), (af, at)), dw))| {
                let m = v.len();
                let r = c * CHUNK..c * CHUNK + m;
                let (w, af, at, dw) = (&mut w[..m], &mut af[..m], &mut at[..m], &mut dw[..m]);
                let (mass, inertia, fix, force, torque) = (
                    &mass[r.clone()],
                    &inertia[r.clone()],
                    &fix[r.clone()],
                    &force[r.clone()],
                    &torque[r.clone()],
                );
                let (kt, kr) = if auto {
                    (&kt[r.clone()], &kr[r])
                } else {
                    (&kt[..0], &kr[..0])
                };
                let mut least = f64::INFINITY;
                for a in 0..m {
                    if auto {
                        least = least.min(Self::stiffness_ratio(mass[a], inertia[a], kt[a], kr[a]));
                    }
                    let (v, w, af, at, dw) = (&mut v[a], &mut w[a], &mut af[a], &mut at[a], &mut dw[a]);
                    let f = force[a];
                    let t = torque[a];
                    if alpha == 0.0 {
                        // Undamped (LIGGGHTS' runs, the settling benchmarks): the plain half kick, the same bits as
                        // the damped arithmetic with α = 0 (f − 0·|f|·sgn v is f, but for the sign of a zero
                        // component when v < 0 — which leaves v, and through the next kick the state, unchanged).
                        if !fix[a].translation {
                            *af = f;
                            *v += f * (0.5 * dt / mass[a]);
                        } else {
                            *af = D::V::zero();
                        }
                        if !fix[a].rotation {
                            *at = t;
                            *w += t * (0.5 * dt / inertia[a]);
                        } else {
                            *at = D::A::zero();
                        }
                        // no damping work: `damp_work` is summed only where α > 0
                        continue;
                    }
                    let mut work = 0.0;
                    if !fix[a].translation {
                        let fd = f.map_c(|k, fk| fk - alpha * fk.abs() * sgn(v.get(k)));
                        work += alpha * (0..D::N).map(|k| (f.get(k) * v.get(k)).abs()).sum::<f64>();
                        *af = fd;
                        *v += fd * (0.5 * dt / mass[a]);
                    } else {
                        *af = D::V::zero();
                    }
                    if !fix[a].rotation {
                        let td = t.map_c(|k, tk| tk - alpha * tk.abs() * sgn(w.get(k)));
                        work += alpha * (0..D::A::LEN).map(|k| (t.get(k) * w.get(k)).abs()).sum::<f64>();
                        *at = td;
                        *w += td * (0.5 * dt / inertia[a]);
                    } else {
                        *at = D::A::zero();
                    }
                    *dw = work * dt;
                }
                least
            })
            .reduce(|| f64::INFINITY, f64::min);
        // A serial sum: the same bits for any thread count; none where α = 0 (every term 0: the total as it was)
        if alpha != 0.0 {
            self.energy.damping += self.damp_work.iter().sum::<f64>();
        }
        ratio
    }

    fn servo(&mut self) {
        let dt = self.dt;
        for w in &mut self.walls {
            if let Some(v) = w.servo_velocity(dt) {
                w.vel = w.normal * v;
            }
            self.energy.boundary += -(w.force.dot(&w.vel)) * dt;
        }
    }

    /// min(m/k_t, I/k_r) of one particle (∞ for a zero sum): the square of its critical timestep's bound.
    #[inline(always)]
    fn stiffness_ratio(m: f64, i: f64, kt: f64, kr: f64) -> f64 {
        let t1 = if kt > 0.0 { m / kt } else { f64::INFINITY };
        let t2 = if kr > 0.0 { i / kr } else { f64::INFINITY };
        t1.min(t2)
    }

    /// The next Δt (automatic timestep) from the stiffness sums, in a pass of its own (`prime`).
    fn next_dt(&mut self) {
        if let Timestep::Auto { .. } = self.params.timestep {
            let p = &self.particles;
            let (kt, kr) = (&self.k_tran, &self.k_rot);
            let ratio = (0..p.len())
                .into_par_iter()
                .with_min_len(4096)
                .map(|a| Self::stiffness_ratio(p.mass[a], p.inertia[a], kt[a], kr[a]))
                .reduce(|| f64::INFINITY, f64::min);
            self.next_dt_from(ratio);
        }
    }

    /// The next Δt under the automatic timestep from the particles' smallest m/k_t or I/k_r: min over the
    /// particles of √(m/k_t) and √(I/k_r), formed as the root of the smallest ratio — a correctly rounded square
    /// root never decreases, so the root of the minimum is the minimum of the roots, bit for bit.
    fn next_dt_from(&mut self, ratio: f64) {
        if let Timestep::Auto { safety } = self.params.timestep {
            let mut dt = safety * ratio.sqrt().min(self.dt_floor);
            if let Some(tr) = self.rayleigh {
                dt = dt.min(0.2 * tr);
            }
            self.dt = dt;
        }
    }

    /// One DEM cycle.
    pub fn cycle(&mut self) {
        if self.profile.is_some() {
            return self.cycle_profiled();
        }
        let disp = self.kick_drift();
        self.time += self.dt;
        self.cycle += 1;
        self.update_neighbors_after(disp);
        let beside = !self.scalar_kernel;
        self.pair_forces(beside);
        self.far_pairs();
        self.walls_after(beside);
        let ratio = self.damp_and_kick();
        self.servo();
        self.next_dt_from(ratio);
    }

    fn cycle_profiled(&mut self) {
        let mut t = std::time::Instant::now();
        let mut lap = |w: &mut Self, k: usize| {
            let now = std::time::Instant::now();
            w.profile.as_mut().unwrap()[k] += (now - t).as_secs_f64();
            t = now;
        };
        let disp = self.kick_drift();
        self.time += self.dt;
        self.cycle += 1;
        lap(self, 0);
        self.update_neighbors_after(disp);
        lap(self, 1);
        let beside = !self.scalar_kernel;
        self.pair_forces(beside);
        lap(self, 2);
        self.far_pairs();
        lap(self, 3);
        self.walls_after(beside);
        lap(self, 4);
        let ratio = self.damp_and_kick();
        lap(self, 5);
        self.servo();
        self.next_dt_from(ratio);
        lap(self, 6);
    }

    /// Compute forces at the current state without moving (used once before the first cycle so the first
    /// half kick has the right force).
    pub fn prime(&mut self) {
        self.update_neighbors();
        let saved: Vec<PairState<D>> = self.nlist.pairs.iter().map(|p| p.state.clone()).collect();
        let dt = self.dt;
        let ncracks = self.cracks.len();
        let broken = self.broken;
        self.dt = 0.0;
        self.zero_sums();
        self.pair_forces(false);
        self.dt = dt;
        self.cracks.truncate(ncracks);
        self.broken = broken;
        for (p, s) in self.nlist.pairs.iter_mut().zip(saved) {
            p.state = s;
        }
        self.far_pairs();
        let wall_states: Vec<Vec<PairState<D>>> = self
            .walls
            .iter()
            .map(|w| w.contacts.iter().map(|c| c.state.clone()).collect())
            .collect();
        self.wall_forces();
        for (w, s) in self.walls.iter_mut().zip(wall_states) {
            for (c, st) in w.contacts.iter_mut().zip(s) {
                c.state = st;
            }
        }
        self.applied_f.clone_from(&self.particles.force);
        self.applied_t.clone_from(&self.particles.torque);
        self.next_dt();
    }

    /// Elastic energy in contacts, bonds and wall contacts, from the current states, summed serially.
    pub fn strain_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for pair in &self.nlist.pairs {
            let (g, ..) = Self::pair_geom(&Kin::of(p), pair.i as usize, pair.j as usize, 0.0);
            if g.overlap > 0.0 || pair.state.is_live() {
                e += self.model.energy(&g, &pair.state);
            }
        }
        for w in &self.walls {
            for c in &w.contacts {
                let (g, _) = Self::wall_geom(&Kin::of(p), (&w.point, &w.normal, &w.vel), c.p as usize, 0.0);
                if g.overlap > 0.0 || c.state.is_live() {
                    e += self.model.energy(&g, &c.state);
                }
            }
        }
        e
    }

    /// PFC's mechanical ratio: mean unbalanced force over mean contact force.
    pub fn unbalanced_ratio(&self) -> f64 {
        let p = &self.particles;
        let n = p.len().max(1) as f64;
        let mean_unbal = p
            .force
            .iter()
            .zip(&p.fixity)
            .filter(|(_, f)| !f.translation)
            .map(|(f, _)| f.norm())
            .sum::<f64>()
            / n;
        let (sum, cnt) = self
            .pair_force
            .iter()
            .zip(&self.touching)
            .filter(|(_, &t)| t == CARRYING)
            .fold((0.0, 0usize), |(s, c), (f, _)| (s + f.norm(), c + 1));
        if cnt == 0 || sum == 0.0 {
            return if mean_unbal == 0.0 { 0.0 } else { f64::INFINITY };
        }
        mean_unbal / (sum / cnt as f64)
    }

    /// Contacts currently carrying force (touching or bonded).
    pub fn contact_count(&self) -> usize {
        self.touching.iter().filter(|&&t| t == CARRYING).count()
    }

    /// A hash of the full mechanical state (positions, velocities, spins, contact states), bit-exact.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv::new();
        let p = &self.particles;
        for a in 0..p.len() {
            for k in 0..D::N {
                h.f(p.pos[a].get(k));
                h.f(p.vel[a].get(k));
            }
            for k in 0..D::A::LEN {
                h.f(p.omega[a].get(k));
            }
        }
        for pair in &self.nlist.pairs {
            h.u(pair.i as u64);
            h.u(pair.j as u64);
            let s = &pair.state;
            for k in 0..D::N {
                h.f(s.fs.get(k));
            }
            h.f(s.fn_lin);
            if let Some(b) = &s.bond {
                for k in 0..D::N {
                    h.f(b.f_s.get(k));
                }
                for k in 0..D::A::LEN {
                    h.f(b.m_b.get(k));
                }
                h.f(b.f_n);
                h.f(b.m_t);
            }
        }
        for w in &self.walls {
            for k in 0..D::N {
                h.f(w.point.get(k));
            }
        }
        h.f(self.time);
        h.u(self.cycle);
        h.0
    }

    /// A particle's distance from a point in the x–y plane (from an axis along z in 3D).
    pub fn plane_distance(&self, a: usize, c: [f64; 2]) -> f64 {
        let x = &self.particles.pos[a];
        ((x.get(0) - c[0]).powi(2) + (x.get(1) - c[1]).powi(2)).sqrt()
    }

    /// Which particles have their centres inside the circle (in the x–y plane).
    pub fn inside(&self, center: [f64; 2], r0: f64) -> Vec<bool> {
        (0..self.particles.len())
            .map(|a| self.plane_distance(a, center) < r0)
            .collect()
    }

    /// Carve: keep only the particles whose centres lie inside the circle (in the x–y plane), as a Brazilian disc
    /// is cut from a compacted box. Returns the number removed.
    pub fn carve(&mut self, center: [f64; 2], radius: f64) -> usize {
        let remove: Vec<bool> = (0..self.particles.len())
            .map(|a| self.plane_distance(a, center) > radius)
            .collect();
        self.delete(&remove).particles
    }

    /// Touching contacts of the last cycle as (contact point, force on j, branch vector i→j), in the x–y plane.
    pub fn contacts_xy(&self) -> Vec<([f64; 2], [f64; 2], [f64; 2])> {
        let p = &self.particles;
        let kin = Kin::of(p);
        self.nlist
            .pairs
            .iter()
            .enumerate()
            .filter(|(k, _)| self.touching[*k] != APART)
            .map(|(k, pair)| {
                let (i, j) = (pair.i as usize, pair.j as usize);
                let (_, xc, _, _) = Self::pair_geom(&kin, i, j, 0.0);
                let f = self.pair_force[k];
                let l = p.pos[j] - p.pos[i];
                ([xc.get(0), xc.get(1)], [f.get(0), f.get(1)], [l.get(0), l.get(1)])
            })
            .collect()
    }

    /// Delete particles (excavation); their pairs and wall contacts go with them. An intact bond between a
    /// deleted and a kept particle is cut, not broken: it leaves the kept particle's installed count (`bonds0`),
    /// so the damage D = 1 − b/b0 of the rock that remains counts only cracks (the design's "bonds removed with
    /// excavated particles are neither broken nor counted").
    pub fn delete(&mut self, remove: &[bool]) -> Deleted {
        let mut bonds_cut = 0;
        for pair in &self.nlist.pairs {
            let (i, j) = (pair.i as usize, pair.j as usize);
            if pair.state.bond.is_some() && remove[i] != remove[j] {
                let kept = if remove[i] { j } else { i };
                self.bonds0[kept] = self.bonds0[kept].saturating_sub(1);
                bonds_cut += 1;
            }
        }
        let map = self.particles.retain(remove);
        self.external.remap(&map);
        self.nlist.remap(&map);
        for w in &mut self.walls {
            w.remap(&map);
        }
        let keep = |v: &mut Vec<_>| {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                !remove[k - 1]
            })
        };
        keep(&mut self.bonds0);
        let mut k = 0;
        self.applied_f.retain(|_| {
            k += 1;
            !remove[k - 1]
        });
        let mut k = 0;
        self.applied_t.retain(|_| {
            k += 1;
            !remove[k - 1]
        });
        // the last cycle's pair diagnostics name pairs that are gone: none carries force until the next cycle
        self.touching.clear();
        self.resize_scratch();
        self.refresh_bounds();
        Deleted {
            particles: remove.iter().filter(|&&r| r).count(),
            bonds_cut,
        }
    }

    /// The contact and bond forces that the particles marked in `remove` exert on the others, from the current
    /// state (each pair evaluated with a copy of its state and Δt = 0, so nothing changes): (id of the kept
    /// particle, summed force), in index order. Moments about the kept particles' centres are left out.
    pub fn forces_of_removed(&self, remove: &[bool]) -> Vec<(u32, D::V)> {
        let p = &self.particles;
        let kin = Kin::of(p);
        let mut acc: std::collections::BTreeMap<usize, D::V> = Default::default();
        for pair in &self.nlist.pairs {
            let (i, j) = (pair.i as usize, pair.j as usize);
            if remove[i] == remove[j] {
                continue;
            }
            let reach = p.radius[i] + p.radius[j];
            if !pair.state.is_live() && (p.pos[j] - p.pos[i]).norm_sq() >= reach * reach {
                continue;
            }
            let (geo, _, _, _) = Self::pair_geom(&kin, i, j, 0.0);
            let mut state = pair.state.clone();
            let (s, _) = self.model.force(&geo, &mut state);
            let f = geo.n * s.f_n + s.f_s; // the force on j
            let (kept, on_kept) = if remove[i] { (j, f) } else { (i, -f) };
            let e = acc.entry(kept).or_insert(D::V::zero());
            *e += on_kept;
        }
        acc.into_iter().map(|(a, f)| (p.id[a], f)).collect()
    }
}

/// What a deletion removed: particles, and the intact bonds it cut between a removed and a kept particle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Deleted {
    pub particles: usize,
    pub bonds_cut: usize,
}

/// The particle arrays the pair kernel reads.
struct Kin<'a, D: Dim> {
    pos: &'a [D::V],
    vel: &'a [D::V],
    omega: &'a [D::A],
    radius: &'a [f64],
    mass: &'a [f64],
}

impl<'a, D: Dim> Kin<'a, D> {
    fn of(p: &'a Particles<D>) -> Self {
        Kin {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            radius: &p.radius,
            mass: &p.mass,
        }
    }
}

/// `v` resized to `len` (new entries `fill`, as `Vec::resize`), its buffer grown to the length only and given back
/// once more than an eighth of it is spare: the per-pair arrays follow the list's length, which the radius
/// expansion and the bond installation's wider cut-off raise for a while (quarter-size bonded2d: 66,204 pairs at
/// most, 37,943 at the end), instead of keeping the most it ever had.
fn fit<T: Clone>(v: &mut Vec<T>, len: usize, fill: T) {
    if len > v.capacity() {
        v.reserve_exact(len - v.len());
    }
    v.resize(len, fill);
    if v.capacity() > len + len / 8 {
        v.shrink_to_fit();
    }
}

/// What the pair kernel reads, and the arrays it writes through raw pointers: the pair arrays by pair (each
/// particle's pairs are its own), the particles' sums by block (`neighbor::Blocks`).
struct PairCtx<'a, D: Dim> {
    kin: Kin<'a, D>,
    model: &'a ContactModel,
    /// The style's four-lane path (`Hertz4::new`'s, `Linear4::new`'s settings), where it runs.
    lanes: Option<Lanes>,
    dt: f64,
    g: D::V,
    /// The fixes' forces summed, `None` where no fix applies one (`ExternalForces::none`).
    ext_force: Option<&'a [D::V]>,
    i_start: &'a [u32],
    blocks: &'a Blocks,
    breaks: &'a std::sync::Mutex<Vec<(usize, pbond::Break, D::V)>>,
    pairs: Shared<crate::dem::neighbor::Pair<D>>,
    pair_force: Shared<D::V>,
    touch: Shared<u8>,
    far_out: Shared<FarOut<D>>,
    force: Shared<D::V>,
    torque: Shared<D::A>,
    k_tran: Shared<f64>,
    k_rot: Shared<f64>,
}

impl<D: Dim> PairCtx<'_, D> {
    /// Where particle i's force sum starts: the fixes' force on it (+0 where no fix applies one).
    #[inline(always)]
    fn ext_start(&self, i: usize) -> D::V {
        match self.ext_force {
            Some(e) => e[i],
            None => D::V::zero(),
        }
    }

    /// Block b's pairs: each particle's own share summed and added once its pairs are done, the second
    /// particle's share added directly when it lies in this block or the next, else left in the far pair's slot;
    /// with the stiffness sums when `K`; bonds that break recorded.
    ///
    /// # Safety
    /// The caller runs each block once, an odd block only after both its even neighbours (`pair_forces`). A
    /// block's pairs are its particles' own (the list is sorted by i; the pair arrays have the list's length, the
    /// particle arrays n entries and `far_out` one slot per far pair, checked by the caller); a block writes only
    /// its own particles and those of the next block (a pair reaching further is a far pair), so two blocks run
    /// at the same time — of one parity, or an odd block and an even one that is not its neighbour — never write
    /// the same particle, pair or far slot.
    #[inline(always)]
    unsafe fn block<const K: bool>(&self, b: usize) {
        let bl = self.blocks;
        let (lo, hi) = (bl.start[b] as usize, bl.start[b + 1] as usize);
        let limit = bl.start.get(b + 2).map_or(usize::MAX, |&s| s as usize);
        let mut far = bl.far_start[b] as usize;
        for i in lo..hi {
            unsafe { self.particle::<K>(i, limit, &mut far) };
        }
    }

    /// Particle i's pairs (`block`'s loop body): `limit` is the first particle beyond the next block, `far` the
    /// block's next far slot.
    ///
    /// # Safety
    /// As `block`, for the block holding i.
    #[inline(always)]
    unsafe fn particle<const K: bool>(&self, i: usize, limit: usize, far: &mut usize) {
        let kin = &self.kin;
        {
            let mut fa = self.ext_start(i) + self.g * kin.mass[i];
            let mut ta = D::A::zero();
            let (mut k1, mut k2) = (0.0f64, 0.0f64);
            let ri = kin.radius[i];
            for k in self.i_start[i] as usize..self.i_start[i + 1] as usize {
                let (pair, touching) = unsafe { (&mut *self.pairs.0.add(k), &mut *self.touch.0.add(k)) };
                let j = pair.j as usize;
                let slot = (j >= limit).then(|| {
                    *far += 1;
                    *far - 1
                });
                let rj = kin.radius[j];
                let d: D::V = kin.pos[j] - kin.pos[i];
                if !pair.state.is_live() && d.norm_sq() >= (ri + rj) * (ri + rj) {
                    *touching = APART;
                    if let Some(q) = slot {
                        unsafe { *self.far_out.0.add(q) = FarOut::default() };
                    }
                    continue;
                }
                let (geo, xc, arm_i, arm_j) = World::<D>::pair_geom(kin, i, j, self.dt);
                let (s, broke): (StyleOut<D>, _) = self.model.force(&geo, &mut pair.state);
                let f = geo.n * s.f_n + s.f_s;
                let kt = s.k_n.max(s.k_s);
                let t_j = D::cross_vv(&arm_j, &f) + s.m_j;
                fa -= f;
                ta += D::cross_vv(&arm_i, &(-f)) - s.m_j;
                *touching = if kt > 0.0 { CARRYING } else { TOUCHING };
                unsafe { *self.pair_force.0.add(k) = f };
                let kr_j = if K { s.k_s * rj * rj + s.k_rot } else { 0.0 };
                if K {
                    k1 += kt;
                    k2 += s.k_s * ri * ri + s.k_rot;
                }
                match slot {
                    None => unsafe {
                        *self.force.0.add(j) += f;
                        *self.torque.0.add(j) += t_j;
                        if K {
                            *self.k_tran.0.add(j) += kt;
                            *self.k_rot.0.add(j) += kr_j;
                        }
                    },
                    Some(q) => unsafe {
                        *self.far_out.0.add(q) = FarOut {
                            f,
                            t_j,
                            k_tran: kt,
                            k_rot: kr_j,
                        }
                    },
                }
                if let Some(b) = broke {
                    self.breaks.lock().unwrap().push((k, b, xc));
                }
            }
            unsafe {
                *self.force.0.add(i) += fa;
                *self.torque.0.add(i) += ta;
                if K {
                    *self.k_tran.0.add(i) += k1;
                    *self.k_rot.0.add(i) += k2;
                }
            }
        }
    }
}

impl<D: Dim> PairCtx<'_, D> {
    /// Block b's pairs as `block` does them, four at a time in the style's lanes (`contact::lanes`): the
    /// block's particles in runs whose listed pairs fill a batch at most; each run's pairs within reach (or live)
    /// gathered, computed by the lanes, and their results added in the scalar kernel's order — the same values
    /// to the same sums in the same sequence, the bits of `block`. A particle with more listed pairs than a batch
    /// holds takes the scalar path alone.
    ///
    /// # Safety
    /// As `block`.
    #[inline(always)]
    unsafe fn block_lanes<const K: bool>(&self, b: usize, h: &Lanes) {
        let bl = self.blocks;
        let (lo, hi) = (bl.start[b] as usize, bl.start[b + 1] as usize);
        let limit = bl.start.get(b + 2).map_or(usize::MAX, |&s| s as usize);
        let mut far = bl.far_start[b] as usize;
        let kin = &self.kin;
        // every array as a local pointer, so that the stores through the others do not reload it (the compiler
        // cannot tell that they leave this context alone); read without bounds checks: a pair's particles are
        // below n and `i_start` has n + 1 entries (`World::check`, the caller's asserts)
        let (pos, radius, mass) = (kin.pos.as_ptr(), kin.radius.as_ptr(), kin.mass.as_ptr());
        let i_start = self.i_start.as_ptr();
        let (pairs, touch, pair_force, far_out) = (self.pairs.0, self.touch.0, self.pair_force.0, self.far_out.0);
        let (force, torque, k_tran, k_rot) = (self.force.0, self.torque.0, self.k_tran.0, self.k_rot.0);
        let g = self.g;
        let arrays = lanes::Arrays {
            pos: pos as *const f64,
            vel: kin.vel.as_ptr() as *const f64,
            omega: kin.omega.as_ptr() as *const f64,
            radius,
            mass,
        };
        let states = lanes::States {
            base: (pairs as *mut u8).wrapping_add(std::mem::offset_of!(crate::dem::neighbor::Pair<D>, state)),
            stride: std::mem::size_of::<crate::dem::neighbor::Pair<D>>(),
        };
        let mut batch = lanes::Batch::default();
        let mut i = lo;
        while i < hi {
            let (s0, s1) = unsafe { (*i_start.add(i) as usize, *i_start.add(i + 1) as usize) };
            if s1 - s0 > lanes::BATCH {
                unsafe { self.particle::<K>(i, limit, &mut far) };
                i += 1;
                continue;
            }
            // a run of particles whose pairs fit one batch: the pairs within reach (or live) marked and gathered
            // without a branch (half the listed pairs of a bed touch: a branch on it is a coin toss); each far
            // pair's slot taken in pair order, an apart one's emptied here
            let run = i;
            batch.n = 0;
            while i < hi && i - run < lanes::BATCH {
                let (s0, s1) = unsafe { (*i_start.add(i) as usize, *i_start.add(i + 1) as usize) };
                if batch.n + (s1 - s0) > lanes::BATCH {
                    break;
                }
                let n0 = batch.n;
                let (ri, pi) = unsafe { (*radius.add(i), *pos.add(i)) };
                for k in s0..s1 {
                    let pair = unsafe { &*pairs.add(k) };
                    let j = pair.j as usize;
                    let (rj, pj) = unsafe { (*radius.add(j), *pos.add(j)) };
                    let d: D::V = pj - pi;
                    let near = pair.state.is_live() | (d.norm_sq() < (ri + rj) * (ri + rj));
                    let slot = if j >= limit {
                        far += 1;
                        if !near {
                            unsafe { *far_out.add(far - 1) = FarOut::default() };
                        }
                        (far - 1) as u32
                    } else {
                        u32::MAX
                    };
                    unsafe { *touch.add(k) = if near { PENDING } else { APART } };
                    batch.put(k, i, j, slot);
                    batch.n += near as usize;
                }
                batch.count[i - run] = (batch.n - n0) as u8;
                i += 1;
            }
            unsafe {
                match h {
                    Lanes::Hertz(h) => h.run::<D>(&arrays, states, &mut batch),
                    Lanes::Linear(h) => h.run::<D>(&arrays, states, &mut batch),
                }
            };
            // the scatter, in the scalar kernel's order
            let mut c = 0;
            for a in run..i {
                let ma = unsafe { *mass.add(a) };
                let mut fa = self.ext_start(a) + g * ma;
                let mut ta = D::A::zero();
                let (mut k1, mut k2) = (0.0f64, 0.0f64);
                let ra = unsafe { *radius.add(a) };
                let end = c + batch.count[a - run] as usize;
                debug_assert!(end <= batch.n && batch.n <= lanes::BATCH);
                while c < end {
                    // SAFETY: c < end ≤ batch.n ≤ BATCH
                    let (k, j, slot) = unsafe {
                        (
                            *batch.k.get_unchecked(c) as usize,
                            *batch.j.get_unchecked(c) as usize,
                            *batch.slot.get_unchecked(c),
                        )
                    };
                    let f = D::V::from_fn(|d| unsafe { *batch.f[d].get_unchecked(c) });
                    let t_j = D::A::from_fn(|d| unsafe { *batch.tj[d].get_unchecked(c) });
                    let t_i = D::A::from_fn(|d| unsafe { *batch.ti[d].get_unchecked(c) });
                    let (kn, ks, kr) = unsafe {
                        (
                            *batch.kn.get_unchecked(c),
                            *batch.ks.get_unchecked(c),
                            *batch.kr.get_unchecked(c),
                        )
                    };
                    if unsafe { *batch.broke.get_unchecked(c) } != 0 {
                        // the bond broke: reported and removed as `pbond::force` does, from the bond as the lanes
                        // updated it (the results left it out)
                        unsafe { self.bond_broke(k, a, j) };
                    }
                    c += 1;
                    let kt = kn.max(ks);
                    fa -= f;
                    ta += t_i;
                    unsafe {
                        *touch.add(k) = if kt > 0.0 { CARRYING } else { TOUCHING };
                        *pair_force.add(k) = f;
                    }
                    let kr_j = if K {
                        let rj = unsafe { *radius.add(j) };
                        ks * rj * rj + kr
                    } else {
                        0.0
                    };
                    if K {
                        k1 += kt;
                        k2 += ks * ra * ra + kr;
                    }
                    if slot == u32::MAX {
                        unsafe {
                            *force.add(j) += f;
                            *torque.add(j) += t_j;
                            if K {
                                *k_tran.add(j) += kt;
                                *k_rot.add(j) += kr_j;
                            }
                        }
                    } else {
                        unsafe {
                            *far_out.add(slot as usize) = FarOut {
                                f,
                                t_j,
                                k_tran: kt,
                                k_rot: kr_j,
                            }
                        }
                    }
                }
                unsafe {
                    *force.add(a) += fa;
                    *torque.add(a) += ta;
                    if K {
                        *k_tran.add(a) += k1;
                        *k_rot.add(a) += k2;
                    }
                }
            }
            debug_assert_eq!(c, batch.n);
        }
    }
}

impl<D: Dim> PairCtx<'_, D> {
    /// Pair k's bond (of particles i < j) broke in the lanes: the break `pbond::force` reports — its stresses and
    /// energy from the bond as updated, the contact point of `pair_geom` — recorded and the bond removed.
    ///
    /// # Safety
    /// As `block`, for the block holding i.
    #[cold]
    unsafe fn bond_broke(&self, k: usize, i: usize, j: usize) {
        let p = self.model.pbond().expect("a bond breaks only under linear-pbond");
        let pair = unsafe { &mut *self.pairs.0.add(k) };
        let (geo, xc, _, _) = World::<D>::pair_geom(&self.kin, i, j, self.dt);
        let bond = pair
            .state
            .bond
            .take()
            .expect("the lanes report a break only for a bonded pair");
        let (sigma, tau, tau_c) = p.stresses(&bond, geo.r_min);
        let energy = p.energy(&bond, geo.r_min, geo.l);
        let b = pbond::Break {
            tensile: sigma >= p.pb_ten,
            energy,
            sigma,
            tau,
            tau_c,
        };
        self.breaks.lock().unwrap().push((k, b, xc));
    }
}

/// A style's four-lane path (`contact::lanes`).
enum Lanes {
    Hertz(Hertz4),
    Linear(Linear4),
}

/// The walls' contact model: the particles' with the walls' own friction where one is set (`walls.friction`).
fn wall_model(model: &ContactModel, friction: Option<f64>) -> std::borrow::Cow<'_, ContactModel> {
    match friction {
        Some(mu) if mu != model.friction() => {
            let mut m = model.clone();
            m.set_friction(mu);
            std::borrow::Cow::Owned(m)
        }
        _ => std::borrow::Cow::Borrowed(model),
    }
}

/// A raw pointer shared across the pair kernel's threads, each touching a disjoint range.
struct Shared<T>(*mut T);
impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Shared<T> {}
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

/// Particles per task of the per-particle passes (`kick_drift`, `damp_and_kick`): each task a plain loop over
/// its slices of the arrays.
const CHUNK: usize = 4096;

/// Names of the profiled pipeline stages.
pub const STAGES: [&str; 8] = [
    "kick_drift",
    "update_neighbors",
    "pair_forces",
    "far_pairs",
    "wall_forces",
    "damp_and_kick",
    "servo_and_timestep",
    "other",
];

#[inline]
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn argmin(v: &[f64]) -> Option<usize> {
    (0..v.len()).min_by(|&a, &b| v[a].total_cmp(&v[b]))
}

/// FNV-1a, 64 bit, over the bits of f64s and integers.
pub struct Fnv(pub u64);
impl Fnv {
    pub fn new() -> Self {
        Fnv(0xcbf29ce484222325)
    }
    pub fn u(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
    pub fn f(&mut self, x: f64) {
        self.u(x.to_bits())
    }
}
impl Default for Fnv {
    fn default() -> Self {
        Self::new()
    }
}
