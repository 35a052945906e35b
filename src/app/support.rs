//! Support of the tunnel wall: a constant radial force on the particles that form the tunnel surface, switched on
//! when the crack count since excavation first reaches a trigger (the study's §3.4: support at 0, 50, 100, 150
//! cracks, or never), and the monitor-head drop the study reads off its Fig. 13.
//!
//! What is implemented (the README repeats it):
//!
//! - **The surface set.** At excavation it is the tunnel's geometric surface set (`Tunnel::surface_ids`: the
//!   particles the excavation circle cuts). Every `support.update_every` cycles after excavation (whether or not the
//!   support is on yet) a member *leaves* when it is detached — no intact bond and no overlapping neighbour — or when
//!   it has moved inward (towards the tunnel centre) by more than its own radius since it joined. A particle that
//!   left never returns. For each particle that left, the particles behind it that are now exposed *join*: the
//!   attached particles (not members, never left) whose angular interval seen from the centre overlaps the leaver's,
//!   lying no deeper than the leaver's outer edge plus two largest diameters, and that keep some exposed arc
//!   once the remaining members shadow them.
//! - **Exposed arc.** Seen from the tunnel centre a disc at distance d with radius r covers the angles
//!   θ ± asin(r/d). Members are taken nearest first (by d − r, ties by id); each one's exposed arc is the part of its
//!   interval not covered by the nearer ones. Members whose interval is wholly covered carry no support.
//! - **Force.** `pressure = p` (Pa): the lining's force per metre of wall, 2πR0·p, is shared among the members in
//!   proportion to their exposed arcs, normalised so that the magnitudes sum to 2πR0·p exactly (arcs that no member
//!   claims, gaps between surface discs, are not lost). `force = F` (N per metre per particle): every member with
//!   an exposed arc gets F. The force points radially outward (from the tunnel centre through the particle centre,
//!   towards the rock, as a lining pushes), is fixed between set updates, and is added to the fluid force.
//! - **Trigger.** Checked at the start of every cycle after excavation with the cracks since excavation: the support
//!   switches on at the first cycle c whose count (after cycle c) is ≥ the trigger, and acts from cycle c + 1 on.
//!   A trigger of 0 switches it on at the excavation cycle itself (before the first cycle of the opening);
//!   `"never"` never does.

use crate::app::excavation::{Excavation, Tunnel};
use crate::dem::fix::{Fix, FixCtx};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// When the support switches on: at a crack count since excavation, or never.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "TriggerRepr", into = "TriggerRepr")]
pub enum Trigger {
    At(u64),
    Never,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
enum TriggerRepr {
    N(u64),
    S(String),
}

impl TryFrom<TriggerRepr> for Trigger {
    type Error = String;
    fn try_from(r: TriggerRepr) -> Result<Self, String> {
        match r {
            TriggerRepr::N(n) => Ok(Trigger::At(n)),
            TriggerRepr::S(s) if s == "never" => Ok(Trigger::Never),
            TriggerRepr::S(s) => s
                .parse::<u64>()
                .map(Trigger::At)
                .map_err(|_| format!("expected a crack count ≥ 0 or \"never\", got \"{s}\"")),
        }
    }
}

impl From<Trigger> for TriggerRepr {
    fn from(t: Trigger) -> Self {
        match t {
            Trigger::At(n) => TriggerRepr::N(n),
            Trigger::Never => TriggerRepr::S("never".into()),
        }
    }
}

impl std::fmt::Display for Trigger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trigger::At(n) => write!(f, "{n}"),
            Trigger::Never => write!(f, "never"),
        }
    }
}

impl std::str::FromStr for Trigger {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Trigger::try_from(TriggerRepr::S(s.trim().to_string()))
    }
}

impl Trigger {
    /// The trigger state machine: whether support that is `on` or not switches on now, with `cracks` since
    /// excavation.
    pub fn fires(&self, on: bool, cracks: u64) -> bool {
        match self {
            _ if on => false,
            Trigger::At(n) => cracks >= *n,
            Trigger::Never => false,
        }
    }
}

/// `[support]`: the lining's radial force on the tunnel-surface particles.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// Crack count since excavation at which the support switches on, or "never".
    pub trigger_cracks: Trigger,
    /// Lining pressure (Pa): 2πR0·p per metre of wall, shared by exposed arc.
    #[serde(default)]
    pub pressure: Option<f64>,
    /// Force per supported particle (N per metre of thickness).
    #[serde(default)]
    pub force: Option<f64>,
    /// Cycles between updates of the surface set (and of the force directions).
    #[serde(default = "default_update")]
    pub update_every: u64,
}

fn default_update() -> u64 {
    100
}

/// `[monitor]`: how the monitor-head drop is read.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorSpec {
    /// The head has dropped at the first exchange after its maximum where it is below this fraction of it.
    #[serde(default = "default_drop")]
    pub drop_fraction: f64,
}

impl Default for MonitorSpec {
    fn default() -> Self {
        Self {
            drop_fraction: default_drop(),
        }
    }
}

fn default_drop() -> f64 {
    0.9
}

/// The support's state (kept in checkpoints).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SupportState {
    /// The surface set has been taken from the excavation.
    pub initialised: bool,
    /// Cracks before the excavation (the trigger counts those since).
    pub cracks_before: u64,
    pub on: bool,
    pub on_cycle: Option<u64>,
    /// Cracks since excavation, and in all, when it switched on.
    pub cracks_at_on: Option<u64>,
    pub cracks_total_at_on: Option<u64>,
    pub supported_at_on: Option<usize>,
    /// Members: particle ids (ascending) and their distance from the centre when they joined.
    pub members: Vec<u32>,
    pub join_d: Vec<f64>,
    /// Ids that left the set (never to return).
    pub departed: Vec<u32>,
    pub joined: u64,
    /// Forces now applied on top of the fluid's: (id, [fx, fy]).
    pub applied: Vec<(u32, [f64; 2])>,
    /// Σ |F| of the applied forces (N per metre).
    pub total_force: f64,
}

impl SupportState {
    /// Particles now carrying support.
    pub fn supported(&self) -> usize {
        self.applied.len()
    }
}

/// A disc seen from the tunnel centre: its centre angle, half-angle, and the distance of its nearest point.
fn view(c: [f64; 2], x: [f64; 2], r: f64) -> (f64, f64, f64) {
    let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
    let d = (dx * dx + dy * dy).sqrt();
    let half = if d > r { (r / d).asin() } else { PI };
    (dy.atan2(dx), half, d - r)
}

/// Exposed arcs (radians, seen from `c`) of the discs `(x, r)`, each shadowed by the nearer ones (by d − r, ties
/// by index): the part of its angular interval θ ± asin(r/d) that no nearer disc covers.
pub fn exposed_arcs(c: [f64; 2], discs: &[([f64; 2], f64)]) -> Vec<f64> {
    let views: Vec<(f64, f64, f64)> = discs.iter().map(|&(x, r)| view(c, x, r)).collect();
    let mut order: Vec<usize> = (0..discs.len()).collect();
    order.sort_by(|&a, &b| views[a].2.total_cmp(&views[b].2).then(a.cmp(&b)));
    // covered angles as disjoint sorted intervals in [0, 2π)
    let mut covered: Vec<(f64, f64)> = vec![];
    let mut arcs = vec![0.0; discs.len()];
    for &k in &order {
        let (th, half, _) = views[k];
        let pieces = split(th - half, th + half);
        let mut exposed = 0.0;
        for &(a, b) in &pieces {
            exposed += (b - a) - overlap(&covered, a, b);
        }
        arcs[k] = exposed.max(0.0);
        for (a, b) in pieces {
            covered = insert(covered, a, b);
        }
    }
    arcs
}

/// An angular interval [a, b] (b − a ≤ 2π) as pieces inside [0, 2π).
fn split(a: f64, b: f64) -> Vec<(f64, f64)> {
    let tau = 2.0 * PI;
    if b - a >= tau {
        return vec![(0.0, tau)];
    }
    let a0 = a.rem_euclid(tau);
    let b0 = a0 + (b - a);
    if b0 <= tau {
        vec![(a0, b0)]
    } else {
        vec![(a0, tau), (0.0, b0 - tau)]
    }
}

fn overlap(cov: &[(f64, f64)], a: f64, b: f64) -> f64 {
    cov.iter().map(|&(c, d)| (b.min(d) - a.max(c)).max(0.0)).sum()
}

fn insert(cov: Vec<(f64, f64)>, a: f64, b: f64) -> Vec<(f64, f64)> {
    let (mut a, mut b) = (a, b);
    let mut out = Vec::with_capacity(cov.len() + 1);
    for (c, d) in cov {
        if d < a || c > b {
            out.push((c, d));
        } else {
            a = a.min(c);
            b = b.max(d);
        }
    }
    out.push((a, b));
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

/// Radial force magnitudes per disc from their exposed arcs: `pressure` shares 2πR0·p in proportion to the
/// arcs (Σ = 2πR0·p exactly up to round-off); `force` gives every disc with an arc that force.
pub fn magnitudes(arcs: &[f64], r0: f64, pressure: Option<f64>, force: Option<f64>) -> Vec<f64> {
    let eps = 1e-9;
    match (pressure, force) {
        (Some(p), _) => {
            let sum: f64 = arcs.iter().filter(|&&a| a > eps).sum();
            if sum <= 0.0 {
                return vec![0.0; arcs.len()];
            }
            let total = 2.0 * PI * r0 * p;
            arcs.iter()
                .map(|&a| if a > eps { total * a / sum } else { 0.0 })
                .collect()
        }
        (None, Some(f)) => arcs.iter().map(|&a| if a > eps { f } else { 0.0 }).collect(),
        (None, None) => vec![0.0; arcs.len()],
    }
}

/// Outward radial forces on discs: magnitude along (x − c)/|x − c|.
pub fn radial_forces(c: [f64; 2], pos: &[[f64; 2]], mags: &[f64]) -> Vec<[f64; 2]> {
    pos.iter()
        .zip(mags)
        .map(|(x, &m)| {
            let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
            let d = (dx * dx + dy * dy).sqrt();
            if d > 0.0 {
                [m * dx / d, m * dy / d]
            } else {
                [0.0, 0.0]
            }
        })
        .collect()
}

fn xy<D: Dim>(w: &World<D>, a: usize) -> [f64; 2] {
    let x = &w.particles.pos[a];
    [x.get(0), x.get(1)]
}

fn index_of<D: Dim>(w: &World<D>, id: u32) -> Option<usize> {
    w.particles.index_of(id)
}

/// Per particle: intact bonds or an overlapping neighbour (from positions, so a resumed run sees the same).
fn attached<D: Dim>(w: &World<D>) -> Vec<bool> {
    let p = &w.particles;
    let mut a = vec![false; p.len()];
    for pair in &w.nlist.pairs {
        let (i, j) = (pair.i as usize, pair.j as usize);
        let touching = (p.pos[j] - p.pos[i]).norm() < p.radius[i] + p.radius[j];
        if touching || pair.state.bond.is_some() {
            a[i] = true;
            a[j] = true;
        }
    }
    a
}

/// One support step at the start of a cycle: take the surface set at excavation, update it when due, switch on
/// at the trigger, and recompute the forces when the set changed. Whether the applied forces changed.
pub fn step<D: Dim>(spec: &SupportSpec, st: &mut SupportState, w: &World<D>, t: &Tunnel) -> bool {
    let mut changed = false;
    if !st.initialised {
        st.initialised = true;
        st.cracks_before = w.cracks.iter().filter(|c| c.cycle < t.cycle).count() as u64;
        let mut m: Vec<(u32, f64)> = t
            .surface_ids
            .iter()
            .copied()
            .zip(t.surface_d0.iter().copied())
            .collect();
        m.sort_by_key(|e| e.0);
        st.members = m.iter().map(|e| e.0).collect();
        st.join_d = m.iter().map(|e| e.1).collect();
        changed = true;
    }
    let since = w.cycle - t.cycle;
    if since > 0 && since.is_multiple_of(spec.update_every.max(1)) {
        changed |= update_set(st, w, t.center);
    }
    let cracks_total = w.broken[0] + w.broken[1];
    let cracks = cracks_total.saturating_sub(st.cracks_before);
    if spec.trigger_cracks.fires(st.on, cracks) {
        st.on = true;
        st.on_cycle = Some(w.cycle);
        st.cracks_at_on = Some(cracks);
        st.cracks_total_at_on = Some(cracks_total);
        changed = true;
    }
    if st.on && changed {
        apply(spec, st, w, t.center, t.r0);
        if st.supported_at_on.is_none() {
            st.supported_at_on = Some(st.supported());
        }
        return true;
    }
    false
}

/// The applied support by particle index (the support fix's force buffer).
fn forces_now<D: Dim>(st: &SupportState, w: &World<D>) -> Vec<(u32, D::V)> {
    st.applied
        .iter()
        .filter_map(|(id, f)| Some((index_of(w, *id)? as u32, D::V::from_slice(&[f[0], f[1], 0.0][..D::N]))))
        .collect()
}

/// Members leave (detached, or moved inward by more than their radius); exposed particles behind them join.
fn update_set<D: Dim>(st: &mut SupportState, w: &World<D>, c: [f64; 2]) -> bool {
    let att = attached(w);
    let p = &w.particles;
    let mut left: Vec<usize> = vec![];
    let mut keep_ids = vec![];
    let mut keep_d = vec![];
    for (&id, &d0) in st.members.iter().zip(&st.join_d) {
        let Some(a) = index_of(w, id) else { continue };
        let x = xy(w, a);
        let d = ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2)).sqrt();
        if !att[a] || d0 - d > p.radius[a] {
            left.push(a);
            st.departed.push(id);
        } else {
            keep_ids.push(id);
            keep_d.push(d0);
        }
    }
    if left.is_empty() {
        return false;
    }
    st.departed.sort_unstable();
    let rmax = p.max_radius();
    let mut cands: Vec<usize> = vec![];
    for &l in &left {
        let (th, half, _) = view(c, xy(w, l), p.radius[l]);
        let xl = xy(w, l);
        let depth = ((xl[0] - c[0]).powi(2) + (xl[1] - c[1]).powi(2)).sqrt() + p.radius[l] + 4.0 * rmax;
        for (a, &att_a) in att.iter().enumerate() {
            let id = p.id[a];
            if !att_a
                || keep_ids.binary_search(&id).is_ok()
                || st.departed.binary_search(&id).is_ok()
                || cands.contains(&a)
            {
                continue;
            }
            let (tha, ha, s) = view(c, xy(w, a), p.radius[a]);
            if s > depth {
                continue;
            }
            let mut dth = (tha - th).rem_euclid(2.0 * PI);
            if dth > PI {
                dth = 2.0 * PI - dth;
            }
            if dth < half + ha {
                cands.push(a);
            }
        }
    }
    cands.sort_unstable();
    let mut all: Vec<usize> = keep_ids.iter().filter_map(|&id| index_of(w, id)).collect();
    let n_keep = all.len();
    all.extend(&cands);
    let discs: Vec<([f64; 2], f64)> = all.iter().map(|&a| (xy(w, a), p.radius[a])).collect();
    let arcs = exposed_arcs(c, &discs);
    let mut m: Vec<(u32, f64)> = keep_ids.into_iter().zip(keep_d).collect();
    for (k, &a) in cands.iter().enumerate() {
        if arcs[n_keep + k] > 1e-9 {
            let x = xy(w, a);
            m.push((p.id[a], ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2)).sqrt()));
            st.joined += 1;
        }
    }
    m.sort_by_key(|e| e.0);
    st.members = m.iter().map(|e| e.0).collect();
    st.join_d = m.iter().map(|e| e.1).collect();
    true
}

/// Replace the applied support by the forces of the current set.
fn apply<D: Dim>(spec: &SupportSpec, st: &mut SupportState, w: &World<D>, c: [f64; 2], r0: f64) {
    let idx: Vec<usize> = st.members.iter().filter_map(|&id| index_of(w, id)).collect();
    let discs: Vec<([f64; 2], f64)> = idx.iter().map(|&a| (xy(w, a), w.particles.radius[a])).collect();
    let arcs = exposed_arcs(c, &discs);
    let mags = magnitudes(&arcs, r0, spec.pressure, spec.force);
    let pos: Vec<[f64; 2]> = discs.iter().map(|d| d.0).collect();
    let forces = radial_forces(c, &pos, &mags);
    st.applied.clear();
    st.total_force = 0.0;
    for ((&a, f), &m) in idx.iter().zip(&forces).zip(&mags) {
        if m > 0.0 {
            st.applied.push((w.particles.id[a], *f));
            st.total_force += m;
        }
    }
}

/// The support fix: the `[support]` table and its state.
pub struct Support {
    spec: SupportSpec,
    pub state: SupportState,
}

impl Support {
    pub const NAME: &'static str = "support";

    pub fn new(spec: SupportSpec) -> Self {
        Self {
            spec,
            state: SupportState::default(),
        }
    }

    pub fn spec(&self) -> &SupportSpec {
        &self.spec
    }
}

impl<D: Dim> Fix<D> for Support {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn pre_cycle(&mut self, ctx: &mut FixCtx<D>) -> Result<()> {
        let Some(t) = ctx.earlier::<Excavation>().and_then(|x| x.tunnel()) else {
            return Ok(());
        };
        let was_on = self.state.on;
        if step(&self.spec, &mut self.state, ctx.world, t) {
            let f = forces_now(&self.state, ctx.world);
            ctx.world.external.set(Self::NAME, f);
        }
        if self.state.on && !was_on {
            (ctx.log)(format!(
                "support on at cycle {} ({} cracks since excavation, trigger {}): {} particles, Σ|F| = {:.4e} N/m",
                ctx.world.cycle,
                self.state.cracks_at_on.unwrap_or(0),
                self.spec.trigger_cracks,
                self.state.supported(),
                self.state.total_force
            ));
        }
        Ok(())
    }

    fn columns(&self) -> Vec<String> {
        ["support_on", "supported_particles", "support_force_N"]
            .map(String::from)
            .to_vec()
    }

    fn row(&self, _w: &World<D>) -> Vec<String> {
        let s = &self.state;
        vec![
            (s.on as u8).to_string(),
            s.supported().to_string(),
            format!("{:.9e}", s.total_force),
        ]
    }

    fn write_restart(&self) -> Result<Vec<u8>> {
        Ok(bincode::serialize(&self.state)?)
    }

    fn read_restart(&mut self, bytes: &[u8], w: &mut World<D>) -> Result<()> {
        self.state = bincode::deserialize(bytes)?;
        let f = forces_now(&self.state, w);
        w.external.set(Self::NAME, f);
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trigger_parses() {
        assert_eq!("never".parse::<Trigger>().unwrap(), Trigger::Never);
        assert_eq!("50".parse::<Trigger>().unwrap(), Trigger::At(50));
        assert!("soon".parse::<Trigger>().is_err());
    }

    #[test]
    fn split_wraps() {
        let p = split(-0.1, 0.1);
        assert_eq!(p.len(), 2);
        let total: f64 = p.iter().map(|(a, b)| b - a).sum();
        assert!((total - 0.2).abs() < 1e-15);
    }
}
