//! The `[contact]` table: `model` names the style, the other keys are the style's own, as LIGGGHTS takes a pair
//! style's coefficients by name (`youngsModulus`, `coefficientRestitution`) and PFC a contact model's properties
//! (`emod`, `pb_ten`). Each style declares its keys with their units beside its parameters (`linear::KEYS`,
//! `pbond::KEYS`, `granular::KEYS`) and builds its parameters from the table (`linear::params`, …); a key of
//! another style, a missing key or a value out of range is refused naming the key.

use super::{granular, linear, pbond, ContactModel};
use serde::{Deserialize, Serialize};

named_choice! {
    /// The contact style (`contact.model`): each a file in `src/dem/contact/`.
    ContactName {
        /// PFC's linear model.
        Linear = "linear",
        /// PFC's linear parallel bond beside the linear model.
        LinearPbond = "linear-pbond",
        /// LIGGGHTS' `model hertz tangential history`.
        Hertz = "hertz",
        /// LIGGGHTS' `model hooke`.
        Hooke = "hooke",
    } default Linear
}

/// A key of a style's table: its name and its unit (or the values it takes).
#[derive(Clone, Copy, Debug)]
pub struct Key {
    pub name: &'static str,
    pub unit: &'static str,
}

/// A refusal: the key path (`contact.pb_ten`) and why.
pub type KeyError = (String, String);

/// The moduli are checked against this bound (Pa): ten times diamond's, a units slip (GPa given as Pa × 1e9 twice).
pub const MAX_MODULUS: f64 = 1.0e13;
const MODULI: [&str; 3] = ["emod", "pb_emod", "youngsModulus"];

/// The `[contact]` table as a scenario writes it: the style and every style's keys (each style reads its own; the
/// others must be absent).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct ContactSpec {
    pub model: ContactName,
    pub emod: Option<f64>,
    pub kratio: Option<f64>,
    /// PFC's `kn`, `ks` of the linear model (N/m), instead of `emod`/`kratio`.
    pub kn: Option<f64>,
    pub ks: Option<f64>,
    pub fric: Option<f64>,
    pub dp_nratio: Option<f64>,
    pub dp_sratio: Option<f64>,
    pub dp_mode: Option<u8>,
    pub lin_mode: Option<u8>,
    pub pb_emod: Option<f64>,
    pub pb_kratio: Option<f64>,
    pub pb_ten: Option<f64>,
    pub pb_coh: Option<f64>,
    pub pb_fa: Option<f64>,
    pub pb_rmul: Option<f64>,
    pub pb_mcf: Option<f64>,
    pub youngsModulus: Option<f64>,
    pub poissonsRatio: Option<f64>,
    pub coefficientRestitution: Option<f64>,
    pub coefficientFriction: Option<f64>,
    pub characteristicVelocity: Option<f64>,
    pub coefficientRollingFriction: Option<f64>,
    pub rolling_friction: Option<String>,
    pub tangential_damping: Option<bool>,
    pub limitForce: Option<bool>,
    pub ktToKnUser: Option<bool>,
}

/// Every style's keys, for the units of error messages and the README's key table.
pub fn all_keys() -> impl Iterator<Item = &'static Key> {
    linear::KEYS.iter().chain(pbond::KEYS).chain(granular::KEYS)
}

/// The unit of a `[contact]` key (`pb_fa` → degrees).
pub fn unit_of(key: &str) -> Option<&'static str> {
    all_keys().find(|k| k.name == key).map(|k| k.unit)
}

/// The value checks the styles share, each refusal naming `contact.<key>`.
pub struct Check<'a> {
    pub model: ContactName,
    /// The keys the table gives (besides `model`).
    pub given: &'a [String],
}

impl Check<'_> {
    pub fn fail<T>(&self, key: &str, message: impl Into<String>) -> Result<T, KeyError> {
        Err((format!("contact.{key}"), message.into()))
    }

    /// A value the style requires, finite and ≥ 0 (a modulus also below [`MAX_MODULUS`]).
    pub fn need(&self, key: &str, v: Option<f64>) -> Result<f64, KeyError> {
        match v {
            None => self.fail(key, format!("is required by model \"{}\"", self.model)),
            Some(x) if !x.is_finite() || x < 0.0 => self.fail(key, format!("must be ≥ 0, got {x}")),
            Some(x) if MODULI.contains(&key) && x > MAX_MODULUS => self.fail(
                key,
                format!("{x:e} Pa exceeds {MAX_MODULUS:.0e} Pa, ten times diamond's modulus: check the units"),
            ),
            Some(x) => Ok(x),
        }
    }

    /// A required value > 0.
    pub fn positive(&self, key: &str, v: Option<f64>) -> Result<f64, KeyError> {
        let x = self.need(key, v)?;
        if x == 0.0 {
            return self.fail(key, "must be positive");
        }
        Ok(x)
    }

    /// Whether the table gives `key`.
    pub fn gives(&self, key: &str) -> bool {
        self.given.iter().any(|g| g == key)
    }
}

impl ContactSpec {
    /// The style's keys.
    pub fn keys(&self) -> Vec<&'static Key> {
        match self.model {
            ContactName::Linear => linear::KEYS.iter().collect(),
            ContactName::LinearPbond => linear::KEYS.iter().chain(pbond::KEYS).collect(),
            ContactName::Hertz | ContactName::Hooke => granular::KEYS.iter().collect(),
        }
    }

    /// The keys the table gives (besides `model`).
    fn given(&self) -> Vec<String> {
        let v = serde_json::to_value(self).expect("contact table serialises");
        v.as_object()
            .expect("a table")
            .iter()
            .filter(|(k, val)| !val.is_null() && k.as_str() != "model")
            .map(|(k, _)| k.clone())
            .collect()
    }

    /// The contact model of the table: the style's own keys only, each checked.
    pub fn build(&self) -> Result<ContactModel, KeyError> {
        let given = self.given();
        let keys = self.keys();
        if let Some(k) = given.iter().find(|g| !keys.iter().any(|k| k.name == g.as_str())) {
            let names: Vec<&str> = keys.iter().map(|k| k.name).collect();
            return Err((
                format!("contact.{k}"),
                format!(
                    "is not a key of model \"{}\" (its keys: {})",
                    self.model,
                    names.join(", ")
                ),
            ));
        }
        let check = Check {
            model: self.model,
            given: &given,
        };
        Ok(match self.model {
            ContactName::Linear => ContactModel::Linear(linear::params(self, &check)?),
            ContactName::LinearPbond => {
                ContactModel::LinearPbond(linear::params(self, &check)?, pbond::params(self, &check)?)
            }
            ContactName::Hertz => ContactModel::Hertz(granular::params(self, &check, false)?),
            ContactName::Hooke => ContactModel::Hooke(granular::params(self, &check, true)?),
        })
    }
}
