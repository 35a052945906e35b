//! PFC's `linear` contact model (dem-models.md §1.1, §1.3–1.4): an infinitesimal, no-tension, frictional
//! interface with constant stiffness from the `deformability` method (k_n = A·emod/L, k_s = k_n/kratio)
//! and optional dashpots (`dp_nratio`, `dp_sratio`, `dp_mode`).

use super::spec::{Check, ContactSpec, Key, KeyError};
use super::{Geom, PairState, StyleOut};
use crate::dem::math::{project_keep_norm, Dim, VecN};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "LinearWire", into = "LinearWire")]
pub struct LinearParams {
    /// Effective modulus E* (Pa) of the deformability method (unused when `kn_ks` is given).
    pub emod: f64,
    /// k_n/k_s of the deformability method (unused when `kn_ks` is given).
    pub kratio: f64,
    /// PFC's `kn`, `ks` given directly (N/m; per metre of thickness in 2D): the same stiffness for every
    /// contact, whatever its size, instead of the deformability method's A·emod/L.
    pub kn_ks: Option<[f64; 2]>,
    /// Friction coefficient μ.
    pub fric: f64,
    /// Normal and shear critical damping ratios of the dashpots.
    pub dp_nratio: f64,
    pub dp_sratio: f64,
    /// 0: full dashpots; 1: normal only, total normal force not tensile; 2: shear only, off while sliding;
    /// 3: both limits.
    pub dp_mode: u8,
    /// 0: absolute normal force k_n·overlap; 1: incremental.
    pub lin_mode: u8,
}

/// The linear model's `[contact]` keys (PFC's `linear` properties).
pub const KEYS: &[Key] = &[
    Key {
        name: "emod",
        unit: "Pa",
    },
    Key {
        name: "kratio",
        unit: "a ratio > 0",
    },
    Key {
        name: "kn",
        unit: "N/m (per metre of thickness in 2D)",
    },
    Key {
        name: "ks",
        unit: "N/m (per metre of thickness in 2D)",
    },
    Key {
        name: "fric",
        unit: "a coefficient ≥ 0",
    },
    Key {
        name: "dp_nratio",
        unit: "a critical-damping ratio ≥ 0",
    },
    Key {
        name: "dp_sratio",
        unit: "a critical-damping ratio ≥ 0",
    },
    Key {
        name: "dp_mode",
        unit: "0, 1, 2 or 3",
    },
    Key {
        name: "lin_mode",
        unit: "0 or 1",
    },
];

/// The linear model of a `[contact]` table: `kn` and `ks`, or the deformability method's `emod` and `kratio`
/// (PFC's two ways), `fric`, the dashpots (default off) and the modes (default 0).
pub fn params(c: &ContactSpec, check: &Check) -> Result<LinearParams, KeyError> {
    let dp_mode = c.dp_mode.unwrap_or(0);
    if dp_mode > 3 {
        return check.fail("dp_mode", format!("got {dp_mode}"));
    }
    let lin_mode = c.lin_mode.unwrap_or(0);
    if lin_mode > 1 {
        return check.fail("lin_mode", format!("got {lin_mode}"));
    }
    let kn_ks = match (c.kn, c.ks) {
        (None, None) => None,
        (Some(_), None) => return check.fail("ks", "is required with contact.kn"),
        (None, Some(_)) => return check.fail("kn", "is required with contact.ks"),
        (kn, ks) => {
            if let Some(k) = ["emod", "kratio"].iter().find(|k| check.gives(k)) {
                return check.fail(k, "give either kn and ks or emod and kratio, not both");
            }
            Some([check.positive("kn", kn)?, check.positive("ks", ks)?])
        }
    };
    let (emod, kratio) = match kn_ks {
        Some(_) => (0.0, 0.0),
        None => (check.positive("emod", c.emod)?, check.positive("kratio", c.kratio)?),
    };
    Ok(LinearParams {
        emod,
        kratio,
        kn_ks,
        fric: check.need("fric", c.fric)?,
        dp_nratio: check.need("dp_nratio", Some(c.dp_nratio.unwrap_or(0.0)))?,
        dp_sratio: check.need("dp_sratio", Some(c.dp_sratio.unwrap_or(0.0)))?,
        dp_mode,
        lin_mode,
    })
}

/// How [`LinearParams`] is stored in a checkpoint: the layout of the parameters before `kn`/`ks` existed, so
/// that saved specimens still load. Bit 7 of `lin_mode` marks a `kn`/`ks` model, whose `kn` and `ks` are then
/// in `emod` and `kratio`.
#[derive(Serialize, Deserialize)]
struct LinearWire {
    emod: f64,
    kratio: f64,
    fric: f64,
    dp_nratio: f64,
    dp_sratio: f64,
    dp_mode: u8,
    lin_mode: u8,
}

const KN_KS_FLAG: u8 = 0x80;

impl From<LinearParams> for LinearWire {
    fn from(p: LinearParams) -> Self {
        let (emod, kratio, flag) = match p.kn_ks {
            Some([kn, ks]) => (kn, ks, KN_KS_FLAG),
            None => (p.emod, p.kratio, 0),
        };
        LinearWire {
            emod,
            kratio,
            fric: p.fric,
            dp_nratio: p.dp_nratio,
            dp_sratio: p.dp_sratio,
            dp_mode: p.dp_mode,
            lin_mode: p.lin_mode | flag,
        }
    }
}

impl From<LinearWire> for LinearParams {
    fn from(w: LinearWire) -> Self {
        let fixed = w.lin_mode & KN_KS_FLAG != 0;
        LinearParams {
            emod: if fixed { 0.0 } else { w.emod },
            kratio: if fixed { 0.0 } else { w.kratio },
            kn_ks: fixed.then_some([w.emod, w.kratio]),
            fric: w.fric,
            dp_nratio: w.dp_nratio,
            dp_sratio: w.dp_sratio,
            dp_mode: w.dp_mode,
            lin_mode: w.lin_mode & !KN_KS_FLAG,
        }
    }
}

impl LinearParams {
    /// Contact area of the linear part: A = 2r·1 (2D, unit thickness) or πr² (3D), r = min radius.
    pub fn area(n: usize, r: f64) -> f64 {
        if n == 2 {
            2.0 * r
        } else {
            std::f64::consts::PI * r * r
        }
    }
    /// (k_n, k_s) for a contact of minimum radius `r_min` and length L: PFC's `kn`, `ks` where given, else the
    /// deformability method.
    pub fn stiffness(&self, n: usize, r_min: f64, l: f64) -> (f64, f64) {
        if let Some([kn, ks]) = self.kn_ks {
            return (kn, ks);
        }
        let kn = Self::area(n, r_min) * self.emod / l;
        (kn, kn / self.kratio)
    }
}

/// Apply the linear part; returns the normal force (compression positive) and the shear force on j.
// A call of its own (as before the blocks' kernel, which LLVM otherwise inlines whole into both of its
// monomorphisations: the bonded case 29 % slower, perf on bonded2d at a quarter of its size, one thread).
#[inline(never)]
pub fn force<D: Dim>(p: &LinearParams, g: &Geom<D>, st: &mut PairState<D>, out: &mut StyleOut<D>) {
    let (kn, ks) = p.stiffness(D::N, g.r_min, g.l);
    if g.overlap <= 0.0 {
        // Inactive: no tension, no memory.
        st.fn_lin = 0.0;
        st.fs = D::V::zero();
        st.active = false;
        return;
    }
    let dun = g.vn * g.dt;
    let dus = g.vt * g.dt;
    let mut fnl = if p.lin_mode == 0 || !st.active {
        kn * g.overlap
    } else {
        (st.fn_lin - kn * dun).max(0.0)
    };
    fnl = fnl.max(0.0);
    let mut fs = project_keep_norm(st.fs, &g.n) - dus * ks;
    let fs_mag = fs.norm();
    let limit = p.fric * fnl;
    let slipping = fs_mag > limit;
    if slipping {
        fs = if fs_mag > 0.0 {
            fs * (limit / fs_mag)
        } else {
            D::V::zero()
        };
    }
    st.fn_lin = fnl;
    st.fs = fs;
    st.active = true;
    let mut fn_tot = fnl;
    let mut fs_tot = fs;
    // Dashpots, c = 2β√(m_c k).
    if p.dp_nratio > 0.0 && p.dp_mode != 2 {
        let cn = 2.0 * p.dp_nratio * (g.m_eff * kn).sqrt();
        let fd = -cn * g.vn;
        fn_tot += fd;
        if p.dp_mode == 1 || p.dp_mode == 3 {
            fn_tot = fn_tot.max(0.0);
        }
    }
    if p.dp_sratio > 0.0 && p.dp_mode != 1 && !(slipping && p.dp_mode >= 2) {
        let cs = 2.0 * p.dp_sratio * (g.m_eff * ks).sqrt();
        fs_tot -= g.vt * cs;
    }
    out.f_n += fn_tot;
    out.f_s += fs_tot;
    out.k_n += kn;
    out.k_s += ks;
}
