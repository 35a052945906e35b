//! What LIGGGHTS' `hertz` and `hooke` share (dem-models.md §2.2–2.3, §2.6–2.7): material properties under
//! LIGGGHTS' names, the effective moduli, the restitution's β, `tangential history` and `rolling_friction cdt`.

use super::spec::{Check, ContactSpec, Key, KeyError};
use super::{Geom, PairState, StyleOut};
use crate::dem::math::{Dim, VecN};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct GranularParams {
    pub youngsModulus: f64,
    pub poissonsRatio: f64,
    pub coefficientRestitution: f64,
    pub coefficientFriction: f64,
    /// hooke only (m/s).
    pub characteristicVelocity: f64,
    /// `rolling_friction cdt` coefficient μ_r (0: off).
    pub coefficientRollingFriction: f64,
    /// `tangential_damping` (LIGGGHTS default on).
    pub tangential_damping: bool,
    /// `limitForce`: clamp an attractive normal force to zero (LIGGGHTS default off).
    pub limit_force: bool,
    /// hooke `ktToKnUser`: k_t = 2/7 k_n instead of k_t = k_n.
    pub kt_to_kn_user: bool,
    /// Derived constants (Y*, G*, −2√(5/6)β), filled by `prepare`; not part of the scenario.
    #[serde(skip)]
    pub derived: [f64; 3],
}

/// The `[contact]` keys of LIGGGHTS' hertz and hooke (its property/global names).
pub const KEYS: &[Key] = &[
    Key {
        name: "youngsModulus",
        unit: "Pa",
    },
    Key {
        name: "poissonsRatio",
        unit: "a ratio in [0, 0.5]",
    },
    Key {
        name: "coefficientRestitution",
        unit: "a coefficient in (0.05, 1]",
    },
    Key {
        name: "coefficientFriction",
        unit: "a coefficient ≥ 0",
    },
    Key {
        name: "characteristicVelocity",
        unit: "m/s",
    },
    Key {
        name: "coefficientRollingFriction",
        unit: "a coefficient ≥ 0",
    },
    Key {
        name: "rolling_friction",
        unit: "\"off\" or \"cdt\"",
    },
    Key {
        name: "tangential_damping",
        unit: "true or false",
    },
    Key {
        name: "limitForce",
        unit: "true or false",
    },
    Key {
        name: "ktToKnUser",
        unit: "true or false",
    },
];

/// The hertz (`hooke` false) or hooke parameters of a `[contact]` table, with LIGGGHTS' defaults:
/// `rolling_friction` off, `tangential_damping` on, `limitForce` and `ktToKnUser` off; `characteristicVelocity`
/// and `ktToKnUser` are hooke's only.
pub fn params(c: &ContactSpec, check: &Check, hooke: bool) -> Result<GranularParams, KeyError> {
    let nu = check.need("poissonsRatio", c.poissonsRatio)?;
    if nu > 0.5 {
        return check.fail("poissonsRatio", format!("got {nu}"));
    }
    let e = check.positive("coefficientRestitution", c.coefficientRestitution)?;
    if !(e > 0.05 && e <= 1.0) {
        return check.fail("coefficientRestitution", format!("got {e}"));
    }
    let mu_r = match c.rolling_friction.as_deref().unwrap_or("off") {
        "off" => {
            if c.coefficientRollingFriction.is_some() {
                return check.fail(
                    "coefficientRollingFriction",
                    "is given but rolling_friction is \"off\" (set rolling_friction = \"cdt\")",
                );
            }
            0.0
        }
        "cdt" => check.need("coefficientRollingFriction", c.coefficientRollingFriction)?,
        r => return check.fail("rolling_friction", format!("got \"{r}\"")),
    };
    let vc = if hooke {
        check.positive("characteristicVelocity", c.characteristicVelocity)?
    } else {
        if c.characteristicVelocity.is_some() {
            return check.fail("characteristicVelocity", "is a key of model \"hooke\" only");
        }
        0.0
    };
    if !hooke && c.ktToKnUser.is_some() {
        return check.fail("ktToKnUser", "is a key of model \"hooke\" only");
    }
    Ok(GranularParams {
        youngsModulus: check.positive("youngsModulus", c.youngsModulus)?,
        poissonsRatio: nu,
        coefficientRestitution: e,
        coefficientFriction: check.need("coefficientFriction", c.coefficientFriction)?,
        characteristicVelocity: vc,
        coefficientRollingFriction: mu_r,
        tangential_damping: c.tangential_damping.unwrap_or(true),
        limit_force: c.limitForce.unwrap_or(false),
        kt_to_kn_user: c.ktToKnUser.unwrap_or(false),
        derived: [0.0; 3],
    })
}

impl GranularParams {
    /// Fill the derived constants once, so the contact kernel does no logarithms or divisions.
    pub fn prepare(&mut self) {
        self.derived = [self.y_star(), self.g_star(), -2.0 * (5.0f64 / 6.0).sqrt() * self.beta()];
    }

    /// Y* for two particles of the same material: 1/Y* = 2(1−ν²)/Y.
    pub fn y_star(&self) -> f64 {
        let nu = self.poissonsRatio;
        self.youngsModulus / (2.0 * (1.0 - nu * nu))
    }
    /// G*: 1/G* = 2·2(2−ν)(1+ν)/Y.
    pub fn g_star(&self) -> f64 {
        let nu = self.poissonsRatio;
        self.youngsModulus / (4.0 * (2.0 - nu) * (1.0 + nu))
    }
    /// β = ln e / √(ln²e + π²) (≤ 0).
    pub fn beta(&self) -> f64 {
        let le = self.coefficientRestitution.ln();
        le / (le * le + std::f64::consts::PI.powi(2)).sqrt()
    }
    /// Rayleigh time π r √(ρ/G) / (0.1631ν + 0.8766) (LIGGGHTS `check/timestep/gran`).
    pub fn rayleigh_time(&self, r: f64, rho: f64) -> f64 {
        let nu = self.poissonsRatio;
        let g = self.youngsModulus / (2.0 * (1.0 + nu));
        std::f64::consts::PI * r * (rho / g).sqrt() / (0.1631 * nu + 0.8766)
    }
}

/// Normal force of a spring–dashpot pair given k_n and γ_n; the optional clamp is LIGGGHTS' `limitForce`.
#[inline(always)]
pub fn normal(p: &GranularParams, kn: f64, gn: f64, g: &Geom<impl Dim>) -> f64 {
    let f = kn * g.overlap - gn * g.vn;
    if p.limit_force {
        f.max(0.0)
    } else {
        f
    }
}

/// `tangential history`: ξ += v_t Δt, projected on the tangent plane; F_t = −k_t ξ, Coulomb-capped with ξ
/// rescaled (no damping while sliding), else damped by −γ_t v_t. Returns the shear force on j.
#[inline(always)]
pub fn tangential_history<D: Dim>(
    p: &GranularParams,
    kt: f64,
    gt: f64,
    f_n: f64,
    g: &Geom<D>,
    st: &mut PairState<D>,
) -> D::V {
    let mut xi = st.fs + g.vt * g.dt;
    xi -= g.n * xi.dot(&g.n);
    let mut ft = xi * (-kt);
    let ft_shear = kt * xi.norm();
    let ft_friction = p.coefficientFriction * f_n.abs();
    if ft_shear > ft_friction {
        if ft_shear > 0.0 {
            ft = ft * (ft_friction / ft_shear);
            xi = ft * (-1.0 / kt);
        } else {
            ft = D::V::zero();
        }
    } else if p.tangential_damping {
        ft -= g.vt * gt;
    }
    st.fs = xi;
    ft
}

/// `rolling_friction cdt`: M_r = μ_r k_n δ R* ω̂_r on j, ω_r = ω_i − ω_j without its torsion part.
#[inline(always)]
pub fn rolling_cdt<D: Dim>(p: &GranularParams, kn: f64, g: &Geom<D>, out: &mut StyleOut<D>) {
    if p.coefficientRollingFriction <= 0.0 {
        return;
    }
    let (_, wr) = D::split_twist(&(-g.wrel), &g.n);
    let m = wr.norm();
    if m > 0.0 {
        out.m_j += wr * (p.coefficientRollingFriction * kn * g.overlap * g.r_eff / m);
    }
}

/// Contact with given (k_n, k_t, γ_n, γ_t): the shared body of `hertz` and `hooke`.
/// `k` = (k_n, k_t, γ_n, γ_t).
#[inline(always)]
pub fn spring_dashpot<D: Dim>(
    p: &GranularParams,
    [kn, kt, gn, gt]: [f64; 4],
    g: &Geom<D>,
    st: &mut PairState<D>,
    out: &mut StyleOut<D>,
) {
    let f_n = normal(p, kn, gn, g);
    let ft = tangential_history(p, kt, gt, f_n, g, st);
    st.active = true;
    out.f_n += f_n;
    out.f_s += ft;
    out.k_n += kn;
    out.k_s += kt;
    rolling_cdt(p, kn, g, out);
}

/// A granular style's whole contact: open contacts lose their history; touching ones get the spring–dashpot
/// with the style's coefficients `k()` = (k_n, k_t, γ_n, γ_t).
#[inline(always)]
pub fn contact<D: Dim>(
    p: &GranularParams,
    g: &Geom<D>,
    st: &mut PairState<D>,
    out: &mut StyleOut<D>,
    k: impl FnOnce() -> [f64; 4],
) {
    if g.overlap <= 0.0 {
        st.fs = D::V::zero();
        st.active = false;
        return;
    }
    spring_dashpot(p, k(), g, st, out);
}
