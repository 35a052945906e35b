//! Contact models, each a "style" in its own file and chosen by name in the scenario, as LIGGGHTS' pair styles:
//!
//! | name | file | what |
//! |---|---|---|
//! | `linear` | `linear.rs` | PFC linear model (emod/kratio, fric, dashpots) |
//! | `linear-pbond` | `linear.rs` + `pbond.rs` | PFC linear parallel bond |
//! | `hertz` | `hertz.rs` + `granular.rs` | LIGGGHTS `model hertz tangential history` (+ `rolling_friction cdt`) |
//! | `hooke` | `hooke.rs` + `granular.rs` | LIGGGHTS `model hooke tangential history` (+ `rolling_friction cdt`) |
//!
//! `hertz4.rs` (hertz) and `linear4.rs` (linear, linear-pbond) compute the same styles four pairs at a time for
//! the pair kernel's blocks, with the scalar path's bits (`lanes.rs`: what the two share).
//!
//! Sign conventions: the normal n points from particle i to particle j (or from the wall into the particle);
//! the overlap is r_i + r_j − d (> 0 in contact); v_n and v_t are the velocity of j relative to i at the contact
//! point (v_n > 0 opening). A style reports the force on j as a normal part (compression positive, along +n) and
//! a shear vector, and a moment on j; i receives the opposite.

pub mod granular;
pub mod hertz;
pub mod hertz4;
pub mod hooke;
pub mod lanes;
pub mod linear;
pub mod linear4;
pub mod pbond;
pub mod spec;

use crate::dem::math::{Dim, VecN};
use granular::GranularParams;
use linear::LinearParams;
use pbond::{BondState, PbondParams};
use serde::{Deserialize, Serialize};

/// The contact model of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ContactModel {
    Linear(LinearParams),
    LinearPbond(LinearParams, PbondParams),
    Hertz(GranularParams),
    Hooke(GranularParams),
}

/// Contact geometry and kinematics of one cycle.
#[derive(Copy, Clone, Debug)]
pub struct Geom<D: Dim> {
    pub n: D::V,
    pub overlap: f64,
    /// R* = r_i r_j/(r_i + r_j) (wall: r_i).
    pub r_eff: f64,
    /// m* = m_i m_j/(m_i + m_j) (wall: m_i).
    pub m_eff: f64,
    /// min(r_i, r_j).
    pub r_min: f64,
    /// L = r_i + r_j (wall: r_i).
    pub l: f64,
    pub vn: f64,
    pub vt: D::V,
    /// ω_j − ω_i.
    pub wrel: D::A,
    pub dt: f64,
}

/// Persistent state of one pair (survives neighbour-list rebuilds). The bond lives on the heap so that
/// unbonded pairs (most pairs of a granular run) stay small.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct PairState<D: Dim> {
    /// Linear: shear force F_s on j; hertz/hooke: the shear displacement ξ of j relative to i.
    pub fs: D::V,
    /// Linear incremental normal force (lin_mode 1).
    pub fn_lin: f64,
    /// The frictional (unbonded) part was in contact last cycle.
    pub active: bool,
    pub bond: Option<Box<BondState<D>>>,
}

impl<D: Dim> Default for PairState<D> {
    fn default() -> Self {
        Self {
            fs: D::V::zero(),
            fn_lin: 0.0,
            active: false,
            bond: None,
        }
    }
}

impl<D: Dim> PairState<D> {
    /// The heap this state holds beyond its own bytes: its bond's allocation (`heap::boxed`).
    pub fn heap_bytes(&self) -> usize {
        self.bond
            .as_ref()
            .map_or(0, |_| crate::dem::heap::boxed(std::mem::size_of::<BondState<D>>()))
    }

    /// Whether this state carries anything a rebuild must keep.
    pub fn is_live(&self) -> bool {
        self.active || self.bond.is_some()
    }

    /// The same state seen from the other particle (the pair's i and j swapped, as a renumbering of the particles
    /// may do): what acts on j or is measured on j relative to i changes sign — the shear force or displacement,
    /// the bond's shear force and bending moment; the normal force and the twisting moment, a scalar about the
    /// normal (which turns with the swap), stay.
    pub fn reverse(&mut self) {
        self.fs = -self.fs;
        if let Some(b) = self.bond.as_deref_mut() {
            b.f_s = -b.f_s;
            b.m_b = -b.m_b;
        }
    }
}

/// What a style adds for one pair in one cycle.
#[derive(Copy, Clone, Debug)]
pub struct StyleOut<D: Dim> {
    pub f_n: f64,
    pub f_s: D::V,
    pub m_j: D::A,
    /// Translational and rotational stiffness, for the critical timestep and the servo gain.
    pub k_n: f64,
    pub k_s: f64,
    pub k_rot: f64,
}

impl<D: Dim> Default for StyleOut<D> {
    fn default() -> Self {
        Self {
            f_n: 0.0,
            f_s: D::V::zero(),
            m_j: D::A::zero(),
            k_n: 0.0,
            k_s: 0.0,
            k_rot: 0.0,
        }
    }
}

impl ContactModel {
    pub fn name(&self) -> &'static str {
        match self {
            ContactModel::Linear(_) => "linear",
            ContactModel::LinearPbond(..) => "linear-pbond",
            ContactModel::Hertz(_) => "hertz",
            ContactModel::Hooke(_) => "hooke",
        }
    }

    pub fn friction(&self) -> f64 {
        match self {
            ContactModel::Linear(l) | ContactModel::LinearPbond(l, _) => l.fric,
            ContactModel::Hertz(g) | ContactModel::Hooke(g) => g.coefficientFriction,
        }
    }

    /// Precompute what the kernels need (call after construction or loading).
    pub fn prepare(&mut self) {
        if let ContactModel::Hertz(g) | ContactModel::Hooke(g) = self {
            g.prepare();
        }
    }

    pub fn set_friction(&mut self, mu: f64) {
        match self {
            ContactModel::Linear(l) | ContactModel::LinearPbond(l, _) => l.fric = mu,
            ContactModel::Hertz(g) | ContactModel::Hooke(g) => g.coefficientFriction = mu,
        }
    }

    pub fn pbond(&self) -> Option<&PbondParams> {
        match self {
            ContactModel::LinearPbond(_, b) => Some(b),
            _ => None,
        }
    }

    pub fn granular(&self) -> Option<&GranularParams> {
        match self {
            ContactModel::Hertz(g) | ContactModel::Hooke(g) => Some(g),
            _ => None,
        }
    }

    /// One pair, one cycle. Returns the force parts and, if a bond broke this cycle, the break. Always inlined into
    /// the pair loop (a dispatch on the style: LLVM's own choice moved with the code around it and cost up to 9 %
    /// on the quick tunnel; the styles' kernels stay calls of their own).
    #[inline(always)]
    pub fn force<D: Dim>(&self, g: &Geom<D>, st: &mut PairState<D>) -> (StyleOut<D>, Option<pbond::Break>) {
        let mut out = StyleOut::default();
        let mut broke = None;
        match self {
            ContactModel::Linear(p) => linear::force(p, g, st, &mut out),
            ContactModel::LinearPbond(p, b) => {
                linear::force(p, g, st, &mut out);
                broke = pbond::force(b, g, st, &mut out);
            }
            ContactModel::Hertz(p) => hertz::force(p, g, st, &mut out),
            ContactModel::Hooke(p) => hooke::force(p, g, st, &mut out),
        }
        (out, broke)
    }

    /// Elastic energy stored in a contact and its bond (J; 2D: per metre of thickness), from its current state.
    pub fn energy<D: Dim>(&self, g: &Geom<D>, st: &PairState<D>) -> f64 {
        let mut e = 0.0;
        match self {
            ContactModel::Linear(p) | ContactModel::LinearPbond(p, _) => {
                if st.active {
                    let (kn, ks) = p.stiffness(D::N, g.r_min, g.l);
                    e += 0.5 * st.fn_lin * st.fn_lin / kn + 0.5 * st.fs.norm_sq() / ks;
                }
                if let (ContactModel::LinearPbond(_, b), Some(bond)) = (self, &st.bond) {
                    e += b.energy(bond, g.r_min, g.l);
                }
            }
            ContactModel::Hertz(p) => {
                if g.overlap > 0.0 {
                    let [kn, kt, _, _] = hertz::coefficients(p, g.r_eff, g.m_eff, g.overlap);
                    // ∫ 4/3 Y*√R* δ^(3/2) dδ = 2/5 k_n δ²
                    e += 0.4 * kn * g.overlap * g.overlap + 0.5 * kt * st.fs.norm_sq();
                }
            }
            ContactModel::Hooke(p) => {
                if g.overlap > 0.0 {
                    let [kn, kt, _, _] = hooke::coefficients(p, g.r_eff, g.m_eff);
                    e += 0.5 * kn * g.overlap * g.overlap + 0.5 * kt * st.fs.norm_sq();
                }
            }
        }
        e
    }

    /// Stiffness of a single contact between two particles (m*, R*, r_min, L), used to bound the timestep
    /// before contacts exist. Hertz: the stiffness at an overlap of 1 % of R*.
    pub fn single_stiffness(&self, n: usize, r_eff: f64, m_eff: f64, r_min: f64, l: f64) -> f64 {
        match self {
            ContactModel::Linear(p) => p.stiffness(n, r_min, l).0,
            ContactModel::LinearPbond(p, b) => {
                let (_, a, _, _) = pbond::section(n, b.pb_rmul, r_min);
                p.stiffness(n, r_min, l).0 + b.stiffness(l).0 * a
            }
            ContactModel::Hertz(p) => hertz::coefficients(p, r_eff, m_eff, 0.01 * r_eff)[0],
            ContactModel::Hooke(p) => hooke::coefficients(p, r_eff, m_eff)[0],
        }
    }
}
