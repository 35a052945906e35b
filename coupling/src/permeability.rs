//! Permeability from porosity and damage.
//!
//! ```text
//!   k = d² ε³ / (k0 (1 − ε)²) · exp(β D)        intrinsic permeability [m²]
//!   K = k ρ_f g / μ_f                           hydraulic conductivity [m/s]
//! ```
//!
//! * `d`: particle diameter \[m\] (the mean of the specimen, or per cell);
//! * `k0 = 180`: Carman's constant for beds of near-uniform spheres. It is Kozeny's constant 5
//!   (Carman 1937, fitted to packed-bed data) times 36, the factor that appears when the
//!   specific surface of spheres, 6(1−ε)/d, is written in terms of d. It is the constant of the
//!   classical Kozeny–Carman law that the study's damage–permeability relation is built on, and
//!   the viscous limit of Ergun's equation (150) lies within the scatter of the same data; a
//!   user who calibrated another value sets [`KozenyCarman::k0`].
//! * `ε` is clamped to `[eps_min, eps_max]` before use (defaults 0.05 and 0.95, see
//!   [`KozenyCarman::default`]); [`KozenyCarman::conductivity_field`] returns the number of
//!   clamped cells so the caller can log it.
//! * `β`: the damage sensitivity of the exponential law (from the scenario), `D` ∈ \[0, 1\].

use crate::CouplingError;
use serde::{Deserialize, Serialize};

/// Fluid properties (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fluid {
    /// density ρ_f \[kg/m³\]
    pub density: f64,
    /// dynamic viscosity μ_f \[Pa·s\]
    pub viscosity: f64,
    /// gravitational acceleration g \[m/s²\]
    pub gravity: f64,
}

impl Default for Fluid {
    /// Water as in the study: ρ = 1000 kg/m³, μ = 1e-3 Pa·s, g = 9.81 m/s².
    fn default() -> Self {
        Fluid {
            density: 1000.0,
            viscosity: 1e-3,
            gravity: 9.81,
        }
    }
}

impl Fluid {
    /// K = k ρ g / μ \[m/s\] from an intrinsic permeability k \[m²\].
    pub fn conductivity(&self, k: f64) -> f64 {
        k * self.density * self.gravity / self.viscosity
    }

    /// k = K μ / (ρ g) \[m²\].
    pub fn permeability(&self, conductivity: f64) -> f64 {
        conductivity * self.viscosity / (self.density * self.gravity)
    }
}

/// Kozeny–Carman with the damage factor exp(βD).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KozenyCarman {
    /// particle diameter d \[m\]
    pub diameter: f64,
    /// Kozeny–Carman constant k0 (dimensionless)
    pub k0: f64,
    /// damage sensitivity β (dimensionless)
    pub beta: f64,
    /// lower porosity clamp
    pub eps_min: f64,
    /// upper porosity clamp
    pub eps_max: f64,
}

impl KozenyCarman {
    /// Defaults: k0 = 180, β = 0, ε ∈ [0.05, 0.95].
    ///
    /// The clamp exists because the law degenerates at both ends: k → 0 as ε → 0 (a cell fully
    /// covered by particles, which the measurement circle can report, would become impermeable
    /// and can disconnect the seepage matrix), and k → ∞ as ε → 1 (an empty cell, e.g. inside
    /// the excavated tunnel). Between the bounds k spans about 6 decades, 8e-7 d² to 1.9 d².
    pub fn new(diameter: f64) -> KozenyCarman {
        KozenyCarman {
            diameter,
            k0: 180.0,
            beta: 0.0,
            eps_min: 0.05,
            eps_max: 0.95,
        }
    }

    pub fn with_beta(mut self, beta: f64) -> Self {
        self.beta = beta;
        self
    }

    /// Check the parameters (positive d and k0, finite β, 0 < eps_min < eps_max < 1).
    pub fn validate(&self) -> Result<(), CouplingError> {
        if !(self.diameter > 0.0 && self.diameter.is_finite()) {
            return Err(CouplingError::Parameter(format!(
                "Kozeny-Carman diameter must be positive [m], got {}",
                self.diameter
            )));
        }
        if !(self.k0 > 0.0 && self.k0.is_finite()) {
            return Err(CouplingError::Parameter(format!(
                "Kozeny-Carman k0 must be positive, got {}",
                self.k0
            )));
        }
        if !self.beta.is_finite() {
            return Err(CouplingError::Parameter("beta must be finite".into()));
        }
        if !(0.0 < self.eps_min && self.eps_min < self.eps_max && self.eps_max < 1.0) {
            return Err(CouplingError::Parameter(format!(
                "porosity clamp must satisfy 0 < eps_min < eps_max < 1, got [{}, {}]",
                self.eps_min, self.eps_max
            )));
        }
        Ok(())
    }

    /// Clamp ε; the flag says whether the clamp bit.
    pub fn clamp(&self, eps: f64) -> (f64, bool) {
        let e = if eps.is_nan() { self.eps_max } else { eps };
        let c = e.clamp(self.eps_min, self.eps_max);
        (c, c != eps)
    }

    /// Intrinsic permeability k \[m²\] for porosity ε and damage D (ε clamped).
    pub fn permeability(&self, eps: f64, damage: f64) -> f64 {
        let (e, _) = self.clamp(eps);
        self.diameter * self.diameter * e.powi(3) / (self.k0 * (1.0 - e).powi(2)) * (self.beta * damage).exp()
    }

    /// Hydraulic conductivity per cell and the number of cells whose ε was clamped.
    pub fn conductivity_field(
        &self,
        porosity: &[f64],
        damage: &[f64],
        fluid: &Fluid,
    ) -> Result<(Vec<f64>, usize), CouplingError> {
        self.validate()?;
        if porosity.len() != damage.len() {
            return Err(CouplingError::LengthMismatch {
                what: "damage",
                expected: porosity.len(),
                got: damage.len(),
            });
        }
        let mut clamped = 0;
        let k = porosity
            .iter()
            .zip(damage)
            .map(|(&e, &d)| {
                if self.clamp(e).1 {
                    clamped += 1;
                }
                fluid.conductivity(self.permeability(e, d))
            })
            .collect();
        Ok((k, clamped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_values() {
        let kc = KozenyCarman::new(0.4e-3);
        // d = 0.4 mm, ε = 0.4: k = 1.6e-7 · 0.064 / (180 · 0.36) = 1.580246913580247e-10 m²
        let k = kc.permeability(0.4, 0.0);
        assert!((k - 1.580_246_913_580_247e-10).abs() < 1e-24, "{k}");
        // K = k · 1000 · 9.81 / 1e-3 = 1.550222222e-3 m/s
        let kk = Fluid::default().conductivity(k);
        assert!((kk - 1.550_222_222_222_222e-3).abs() < 1e-15, "{kk}");
        assert!((Fluid::default().permeability(kk) - k).abs() < 1e-24);
        // ε = 0.25: 1.6e-7 · 0.015625 / (180 · 0.5625) = 2.469135802469136e-11
        assert!((kc.permeability(0.25, 0.0) - 2.469_135_802_469_136e-11).abs() < 1e-25);
    }

    #[test]
    fn damage_factor_is_exact() {
        let kc = KozenyCarman::new(1e-3).with_beta(5.0);
        let k0 = kc.permeability(0.3, 0.0);
        for d in [0.0, 0.1, 0.5, 1.0] {
            let r = kc.permeability(0.3, d) / k0;
            assert!((r - (5.0 * d).exp()).abs() < 1e-13 * r, "D={d}: {r}");
        }
    }

    #[test]
    fn clamping_is_counted() {
        let kc = KozenyCarman::new(1e-3);
        let eps = [0.0, 0.01, 0.05, 0.3, 0.95, 0.99, 1.0, f64::NAN];
        let dmg = [0.0; 8];
        let (k, n) = kc.conductivity_field(&eps, &dmg, &Fluid::default()).unwrap();
        // 0.0, 0.01 -> eps_min; 0.99, 1.0, NaN -> eps_max; 0.05 and 0.95 are on the bounds
        assert_eq!(n, 5);
        assert_eq!(k[0], k[2]);
        assert_eq!(k[1], k[2]);
        assert_eq!(k[5], k[4]);
        assert_eq!(k[6], k[4]);
        assert_eq!(k[7], k[4]);
        assert!(k.iter().all(|v| v.is_finite() && *v > 0.0));
        // the documented range of k: 8e-7 d² .. 1.9 d² (to 2 digits)
        let lo = kc.permeability(0.05, 0.0) / 1e-6;
        let hi = kc.permeability(0.95, 0.0) / 1e-6;
        assert!((lo - 7.69e-7).abs() < 1e-9, "{lo}");
        assert!((hi - 1.905).abs() < 1e-3, "{hi}");
    }

    #[test]
    fn bad_parameters() {
        let mut kc = KozenyCarman::new(1e-3);
        kc.eps_min = 0.9;
        kc.eps_max = 0.5;
        assert!(kc.validate().is_err());
        assert!(KozenyCarman::new(-1.0).validate().is_err());
        assert!(KozenyCarman::new(1e-3)
            .conductivity_field(&[0.3], &[0.0, 0.0], &Fluid::default())
            .is_err());
    }
}
