//! PFC's linear parallel bond (`linearpbond`, dem-models.md §1.2–1.5; Potyondy & Cundall 2004): a finite bonded
//! interface in parallel with the linear model, carrying force and moment, updated incrementally; it breaks in
//! tension when σ̄ ≥ pb_ten, else in shear when τ̄ ≥ pb_coh − σ tan(pb_fa). After a break the linear part stays.

use super::spec::{Check, ContactSpec, Key, KeyError};
use super::{Geom, PairState, StyleOut};
use crate::dem::math::{project_keep_norm, Dim, VecN};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PbondParams {
    /// Bond effective modulus Ē* (Pa).
    pub pb_emod: f64,
    /// k̄_n/k̄_s.
    pub pb_kratio: f64,
    /// Tensile strength σ̄_c (Pa).
    pub pb_ten: f64,
    /// Cohesion c̄ (Pa).
    pub pb_coh: f64,
    /// Friction angle φ̄ (degrees).
    pub pb_fa: f64,
    /// Radius multiplier λ̄.
    pub pb_rmul: f64,
    /// Moment-contribution factor β̄ ∈ [0, 1].
    pub pb_mcf: f64,
    /// tan φ̄, computed on first use (every intact bond checks its strength every cycle).
    #[serde(skip)]
    pub tan_fa: TanCache,
}

/// The parallel bond's `[contact]` keys (PFC's `pb_` properties), beside the linear model's.
pub const KEYS: &[Key] = &[
    Key {
        name: "pb_emod",
        unit: "Pa",
    },
    Key {
        name: "pb_kratio",
        unit: "a ratio > 0",
    },
    Key {
        name: "pb_ten",
        unit: "Pa",
    },
    Key {
        name: "pb_coh",
        unit: "Pa",
    },
    Key {
        name: "pb_fa",
        unit: "degrees",
    },
    Key {
        name: "pb_rmul",
        unit: "a multiplier > 0",
    },
    Key {
        name: "pb_mcf",
        unit: "a factor in [0, 1]",
    },
];

/// The parallel bond of a `[contact]` table: `pb_fa` defaults to 0°, `pb_rmul` and `pb_mcf` to 1 (PFC's).
pub fn params(c: &ContactSpec, check: &Check) -> Result<PbondParams, KeyError> {
    let mcf = check.need("pb_mcf", Some(c.pb_mcf.unwrap_or(1.0)))?;
    if mcf > 1.0 {
        return check.fail("pb_mcf", format!("got {mcf}"));
    }
    Ok(PbondParams {
        pb_emod: check.positive("pb_emod", c.pb_emod)?,
        pb_kratio: check.positive("pb_kratio", c.pb_kratio)?,
        pb_ten: check.need("pb_ten", c.pb_ten)?,
        pb_coh: check.need("pb_coh", c.pb_coh)?,
        pb_fa: check.need("pb_fa", Some(c.pb_fa.unwrap_or(0.0)))?,
        pb_rmul: check.positive("pb_rmul", Some(c.pb_rmul.unwrap_or(1.0)))?,
        pb_mcf: mcf,
        tan_fa: Default::default(),
    })
}

/// A lazily computed tangent, kept with the angle it was computed from (a changed `pb_fa` is never served a stale
/// value); never part of a comparison or a checkpoint.
#[derive(Clone, Debug, Default)]
pub struct TanCache(std::sync::OnceLock<(f64, f64)>);

impl TanCache {
    /// tan of `degrees`, from the cache when it holds that angle.
    fn tan_of(&self, degrees: f64) -> f64 {
        let &(a, t) = self.0.get_or_init(|| (degrees, degrees.to_radians().tan()));
        if a == degrees {
            t
        } else {
            degrees.to_radians().tan()
        }
    }
}

impl PartialEq for TanCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// An intact bond's force and moment (a pair holds one while bonded; PFC `pb_state` 3). A broken bond is removed
/// from its pair and the crack catalogue records whether it broke in tension (PFC 1) or shear (PFC 2).
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct BondState<D: Dim> {
    /// Normal force, compression positive (N).
    pub f_n: f64,
    /// Shear force on particle j (N).
    pub f_s: D::V,
    /// Bending moment on particle j (N·m).
    pub m_b: D::A,
    /// Twisting moment about the normal, on j (3D only).
    pub m_t: f64,
}

impl<D: Dim> Default for BondState<D> {
    fn default() -> Self {
        Self {
            f_n: 0.0,
            f_s: D::V::zero(),
            m_b: D::A::zero(),
            m_t: 0.0,
        }
    }
}

/// Bond cross-section: (R̄, Ā, Ī, J̄). 2D: unit thickness, no twist.
pub fn section(n: usize, rmul: f64, r_min: f64) -> (f64, f64, f64, f64) {
    let r = rmul * r_min;
    if n == 2 {
        (r, 2.0 * r, 2.0 / 3.0 * r * r * r, 0.0)
    } else {
        let a = std::f64::consts::PI * r * r;
        let i = 0.25 * a * r * r;
        (r, a, i, 2.0 * i)
    }
}

/// What a bond break reports back.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Break {
    pub tensile: bool,
    pub energy: f64,
    /// Peak normal stress σ̄ (tension positive), peak shear stress τ̄ and shear strength τ̄_c at the break (Pa).
    pub sigma: f64,
    pub tau: f64,
    pub tau_c: f64,
}

impl PbondParams {
    /// tan φ̄ (the cached tangent of `pb_fa`).
    pub fn tan(&self) -> f64 {
        self.tan_fa.tan_of(self.pb_fa)
    }

    /// (k̄_n, k̄_s) in stress per length: k̄_n = Ē*/L.
    pub fn stiffness(&self, l: f64) -> (f64, f64) {
        let kn = self.pb_emod / l;
        (kn, kn / self.pb_kratio)
    }

    /// Peak stresses at the periphery (σ̄ tension positive, τ̄) and the shear strength τ̄_c.
    pub fn stresses<D: Dim>(&self, b: &BondState<D>, r_min: f64) -> (f64, f64, f64) {
        let (rb, a, i, j) = section(D::N, self.pb_rmul, r_min);
        let sigma_avg = -b.f_n / a;
        let sigma = sigma_avg + self.pb_mcf * b.m_b.norm() * rb / i;
        let tau = b.f_s.norm() / a
            + if j > 0.0 {
                self.pb_mcf * b.m_t.abs() * rb / j
            } else {
                0.0
            };
        let tan = self.tan();
        let tau_c = if sigma_avg <= self.pb_ten {
            self.pb_coh - sigma_avg * tan
        } else {
            self.pb_coh - self.pb_ten * tan
        };
        (sigma, tau, tau_c)
    }

    /// Strain energy stored in the bond (J).
    pub fn energy<D: Dim>(&self, b: &BondState<D>, r_min: f64, l: f64) -> f64 {
        let (_, a, i, j) = section(D::N, self.pb_rmul, r_min);
        let (kn, ks) = self.stiffness(l);
        let mut e = 0.5 * b.f_n * b.f_n / (kn * a) + 0.5 * b.f_s.norm_sq() / (ks * a);
        e += 0.5 * b.m_b.norm_sq() / (kn * i);
        if j > 0.0 {
            e += 0.5 * b.m_t * b.m_t / (ks * j);
        }
        e
    }
}

/// Update an intact bond by one cycle, test it, and add its force and moment; returns a break if it broke.
pub fn force<D: Dim>(p: &PbondParams, g: &Geom<D>, st: &mut PairState<D>, out: &mut StyleOut<D>) -> Option<Break> {
    let b = st.bond.as_deref_mut()?;
    let (_, a, i, j) = section(D::N, p.pb_rmul, g.r_min);
    let (kn, ks) = p.stiffness(g.l);
    let dun = g.vn * g.dt;
    let dus = g.vt * g.dt;
    let (dth_t, dth_b) = D::split_twist(&(g.wrel * g.dt), &g.n);
    b.f_n -= kn * a * dun;
    b.f_s = project_keep_norm(b.f_s, &g.n) - dus * (ks * a);
    if D::N == 3 {
        // The bending moment lies in the contact plane: turn it with the plane, then add the increment.
        let (_, mb) = D::split_twist(&b.m_b, &g.n);
        let old = b.m_b.norm();
        let now = mb.norm();
        b.m_b = if now > 0.0 { mb * (old / now) } else { mb };
        b.m_t -= ks * j * dth_t;
    }
    b.m_b -= dth_b * (kn * i);
    let (sigma, tau, tau_c) = p.stresses(b, g.r_min);
    let broke = if sigma >= p.pb_ten {
        Some(true)
    } else if tau >= tau_c {
        Some(false)
    } else {
        None
    };
    if let Some(tensile) = broke {
        let energy = p.energy(b, g.r_min, g.l);
        // Bond material, force and moment are removed; the crack catalogue keeps the record.
        st.bond = None;
        return Some(Break {
            tensile,
            energy,
            sigma,
            tau,
            tau_c,
        });
    }
    out.f_n += b.f_n;
    out.f_s += b.f_s;
    out.m_j += b.m_b + D::along_normal(b.m_t, &g.n);
    out.k_n += kn * a;
    out.k_s += ks * a;
    out.k_rot += kn * i + ks * j;
    None
}

#[cfg(test)]
mod tests {
    use super::TanCache;

    #[test]
    fn a_changed_friction_angle_is_not_served_a_stale_tangent() {
        let c = TanCache::default();
        assert_eq!(c.tan_of(40.0), 40f64.to_radians().tan());
        // pb_fa set to 0 after a first use (as the bond-tension verification does on a fresh model)
        assert_eq!(c.tan_of(0.0), 0.0);
        assert_eq!(c.tan_of(40.0), 40f64.to_radians().tan());
    }
}
