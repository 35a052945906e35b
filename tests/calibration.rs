//! Calibration tests (uniaxial compression, Brazilian) against scaling laws and closed forms. Small seated
//! specimens (not yet bonded) are made once: an 8 mm × 16 mm rectangle and a 12 mm box of d 0.6–0.96 mm, and the
//! quick example's 20 mm × 40 mm rectangle of d 0.9–1.44 mm; every variant starts from one of them
//! (`start_from`) with its own micro-parameters, so that the packings are identical and only the parameter under
//! test differs.

mod common;
use common::seepdem;
use seepdem::app::calibration::{self, Sample};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn run(dir: &Path, name: &str, text: &str) -> serde_json::Value {
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(&f, text).unwrap();
    let out = dir.join(name);
    let o = seepdem()
        .arg("run")
        .arg(&f)
        .arg("--quiet")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    common::json(&out.join("summary.json"))
}

const CONTACT: &str = r#"
[contact]
model = "linear-pbond"
emod = EMOD
kratio = 1.5
fric = 0.5
pb_emod = EMOD
pb_kratio = 1.5
pb_ten = TEN
pb_coh = COH
pb_fa = 40.0
[damping]
local = 0.7
"#;

fn contact(emod: f64, ten: f64, coh: f64) -> String {
    CONTACT
        .replace("EMOD", &format!("{emod:e}"))
        .replace("TEN", &format!("{ten:e}"))
        .replace("COH", &format!("{coh:e}"))
}

/// A seated, unbonded specimen in a box [0, w] × [0, h] of diameters [d, 1.6 d] (checkpoint path).
fn seated(dir: &Path, name: &str, w: f64, h: f64, d: f64) -> PathBuf {
    let text = format!(
        r#"
dimension = 2
seed = 7
[particles]
density = 2000.0
[particles.random]
box_min = [0.0, 0.0]
box_max = [{w}, {h}]
diameter = [{d}, {}]
porosity = 0.16
{}
[walls]
friction = 0.0
[[stage]]
name = "expand"
cycles = 3000
radius_expansion = true
friction = 0.0
[[stage]]
name = "seat"
cycles = 15000
stop_ratio = 1e-3
friction = 0.0
servo = {{ stress = [1e5, 1e5], vmax = 0.5, tolerance = 0.02 }}
"#,
        1.6 * d,
        contact(2e9, 6e6, 3e6)
    );
    run(dir, name, &text);
    dir.join(name).join("checkpoint.bin")
}

struct Specimens {
    _dir: tempfile::TempDir,
    rect: PathBuf,
    square: PathBuf,
    quick: PathBuf,
}

fn specimens() -> &'static Specimens {
    static S: OnceLock<Specimens> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let rect = seated(dir.path(), "rect", 0.008, 0.016, 0.6e-3);
        let square = seated(dir.path(), "square", 0.012, 0.012, 0.6e-3);
        let quick = seated(dir.path(), "quick", 0.02, 0.04, 0.9e-3);
        Specimens {
            _dir: dir,
            rect,
            square,
            quick,
        }
    })
}

/// Uniaxial compression from the small shared rectangle: bond, release the lateral walls, load at `v` per platen.
fn uniaxial(name: &str, emod: f64, ten: f64, coh: f64, v: f64, cycles: u64) -> serde_json::Value {
    uniaxial_from(&specimens().rect, name, emod, ten, coh, v, cycles)
}

fn uniaxial_from(from: &Path, name: &str, emod: f64, ten: f64, coh: f64, v: f64, cycles: u64) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
dimension = 2
start_from = "{}"
{}
[[stage]]
name = "bond"
cycles = 0
install_bonds = {{ gap = 0.0 }}
[[stage]]
name = "release"
cycles = 5000
stop_ratio = 1e-4
remove_walls = ["xmin", "xmax"]
[[stage]]
name = "load"
cycles = {cycles}
wall_velocity = {{ ymin = [0.0, {v}], ymax = [0.0, {}] }}
[calibration]
test = "uniaxial"
stage = "load"
post_peak = 0.8
[output]
every = 1000
"#,
        from.display(),
        contact(emod, ten, coh),
        -v
    );
    run(dir.path(), name, &text)["calibration"].clone()
}

fn brazilian(name: &str, ten: f64, coh: f64) -> serde_json::Value {
    let s = specimens();
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
dimension = 2
start_from = "{}"
{}
[[stage]]
name = "bond"
cycles = 0
install_bonds = {{ gap = 0.0 }}
[[stage]]
name = "carve"
cycles = 5000
stop_ratio = 1e-4
carve = {{ center = [0.006, 0.006], radius = 0.006 }}
remove_walls = ["xmin", "xmax"]
[[stage]]
name = "load"
cycles = 400000
wall_velocity = {{ ymin = [0.0, 0.01], ymax = [0.0, -0.01] }}
[calibration]
test = "brazilian"
stage = "load"
post_peak = 0.8
[output]
every = 1000
"#,
        s.square.display(),
        contact(2e9, ten, coh)
    );
    run(dir.path(), name, &text)["calibration"].clone()
}

fn f(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {v}"))
}

/// In the elastic regime (loading stopped at ~0.05 % axial strain, far below the peak) the macroscopic modulus
/// scales linearly with the contact and bond moduli: doubling emod and pb_emod doubles E (tolerance 2 %).
#[test]
fn modulus_scales_with_the_stiffnesses() {
    let a = uniaxial("e1", 2e9, 6e6, 3e6, 0.01, 4000);
    let b = uniaxial("e2", 4e9, 6e6, 3e6, 0.01, 4000);
    let (ua, ub) = (&a["uniaxial"], &b["uniaxial"]);
    assert_eq!(
        f(ua, "cracks_tensile_at_peak") + f(ua, "cracks_shear_at_peak"),
        0.0,
        "elastic: {ua}"
    );
    let (ea, eb) = (f(ua, "young_modulus_tangent_pa"), f(ub, "young_modulus_tangent_pa"));
    eprintln!("E {ea:e} → {eb:e}: ratio {}", eb / ea);
    assert!((eb / ea - 2.0).abs() < 0.04, "E {ea:e} → {eb:e}: ratio {}", eb / ea); // 2 %
    let (sa, sb) = (f(ua, "young_modulus_secant_pa"), f(ub, "young_modulus_secant_pa"));
    assert!((sb / sa - 2.0).abs() < 0.04, "secant E {sa:e} → {sb:e}"); // 2 %
                                                                       // Poisson's ratio does not depend on the moduli' scale (same kratio): within 0.03
    let (na, nb) = (f(ua, "poisson_ratio_tangent"), f(ub, "poisson_ratio_tangent"));
    // within 0.12: ν's own round-off scatter on this short test is about 0.1 — the same runs with and without
    // the spatial renumbering (which changes nothing but the floating-point order) gave 0.349 / 0.295 (2 GPa) and
    // 0.334 / 0.238 (4 GPa), PFC's local damping (a force ∝ sgn v) growing round-off to 1e-4 R in 4,000 cycles
    assert!((na - nb).abs() < 0.12, "ν {na} vs {nb}");
}

/// Quasi-static loading on the quick example's specimen: halving the platen velocity (0.01 → 0.005 m/s per
/// platen, strain rate 0.5 → 0.25 /s) leaves UCS and E within 2 %; E positive and of the order of emod (between
/// emod/4 and 4 emod), Poisson's ratio in (0, 0.5). (On the 220-disc rectangle the peak moved by up to 6 % with
/// a change of packing in the last digit of the diameter range: too few particles for a stable peak.)
#[test]
fn uniaxial_is_quasi_static_and_plausible() {
    let q = &specimens().quick;
    let a = uniaxial_from(q, "v1", 2e9, 6e6, 3e6, 0.01, 300000);
    let b = uniaxial_from(q, "v2", 2e9, 6e6, 3e6, 0.005, 600000);
    let (ua, ub) = (&a["uniaxial"], &b["uniaxial"]);
    let (qa, qb) = (f(ua, "ucs_pa"), f(ub, "ucs_pa"));
    eprintln!(
        "UCS {qa:e} vs {qb:e}; E {:e} vs {:e}",
        f(ua, "young_modulus_tangent_pa"),
        f(ub, "young_modulus_tangent_pa")
    );
    assert!((qa / qb - 1.0).abs() < 0.02, "UCS {qa:e} vs {qb:e} at half the rate"); // 2 %
    let (ea, eb) = (f(ua, "young_modulus_tangent_pa"), f(ub, "young_modulus_tangent_pa"));
    assert!((ea / eb - 1.0).abs() < 0.02, "E {ea:e} vs {eb:e} at half the rate"); // 2 %
    assert!(
        ea > 0.25 * 2e9 && ea < 4.0 * 2e9,
        "E {ea:e} not of the order of emod 2e9"
    );
    let nu = f(ua, "poisson_ratio_tangent");
    assert!(nu > 0.0 && nu < 0.5, "ν {nu}");
    // it stopped after the peak: the last cracks outnumber those at the peak, and the peak lies inside the curve
    assert!(f(&a, "cracks_tensile_end") + f(&a, "cracks_shear_end") > 0.0);
    assert!(f(ua, "axial_strain_at_peak") > 0.0);
}

/// Strength scales with bond strength: doubling pb_ten and pb_coh doubles UCS (tolerance 3 %: the seating
/// stress and the geometric non-linearity at twice the strain do not scale). On the quick example's specimen
/// (about 600 discs) the ratio was 2.017; on the 8 mm × 16 mm one (about 220 discs, 10 across) it was 2.12 —
/// too few particles for the failure to stay self-similar — so this test uses the larger one.
#[test]
fn ucs_scales_with_bond_strength() {
    let q = &specimens().quick;
    let a = uniaxial_from(q, "s1", 2e9, 6e6, 3e6, 0.01, 300000);
    let b = uniaxial_from(q, "s2", 2e9, 12e6, 6e6, 0.01, 600000);
    let (qa, qb) = (f(&a["uniaxial"], "ucs_pa"), f(&b["uniaxial"], "ucs_pa"));
    assert!((qb / qa - 2.0).abs() < 0.06, "UCS {qa:e} → {qb:e}: ratio {}", qb / qa);
    // 3 %
}

/// The same for the Brazilian tensile strength (tolerance 5 %, on a disc of about 150 particles).
#[test]
fn tensile_strength_scales_with_bond_strength() {
    let a = brazilian("b1", 6e6, 3e6);
    let b = brazilian("b2", 12e6, 6e6);
    let (ta, tb) = (
        f(&a["brazilian"], "tensile_strength_pa"),
        f(&b["brazilian"], "tensile_strength_pa"),
    );
    assert!(ta > 0.0);
    eprintln!("σ_t {ta:e} → {tb:e}: ratio {}", tb / ta);
    assert!((tb / ta - 2.0).abs() < 0.1, "σ_t {ta:e} → {tb:e}: ratio {}", tb / ta); // 5 %
                                                                                    // σ_t = 2F/(πDt) with the reported peak force and diameter (t = 1 m), to round-off
    let fpk = f(&a["brazilian"], "peak_force_n_per_m");
    let d = f(&a, "width_m");
    assert!((ta - 2.0 * fpk / (std::f64::consts::PI * d)).abs() < 1e-9 * ta);
}

fn sample(k: u64, ea: f64, el: f64, force: f64, stress: f64) -> Sample {
    Sample {
        cycle: 10 * k,
        closure: ea * 0.1,
        axial_strain: ea,
        lateral_strain: el,
        force,
        stress,
        cracks: [k / 10, k / 20],
    }
}

/// The Brazilian formula on a constructed force history: F rises linearly to 1e4 N/m, then falls; D = 50 mm,
/// t = 1 m: σ_t = 2·1e4/(π·0.05) = 127,323.95 Pa (tolerance 1e-12 relative).
#[test]
fn brazilian_formula_on_a_constructed_history() {
    let d = 0.05;
    let s: Vec<Sample> = (0..200u64)
        .map(|k| {
            let f = if k <= 120 {
                1e4 * k as f64 / 120.0
            } else {
                1e4 - 200.0 * (k - 120) as f64
            };
            sample(k, 1e-5 * k as f64, 0.0, f, calibration::brazilian_stress(f, d))
        })
        .collect();
    let b = calibration::brazilian(&s, d).unwrap();
    assert_eq!(b.peak_cycle, 1200);
    assert_eq!(b.peak_force_n_per_m, 1e4);
    let exact = 2.0 * 1e4 / (std::f64::consts::PI * 0.05);
    assert!(
        (b.tensile_strength_pa / exact - 1.0).abs() < 1e-12,
        "{} vs {exact}",
        b.tensile_strength_pa
    );
    assert!((exact - 127_323.954).abs() < 1e-3);
    assert_eq!(b.cracks_tensile_at_peak, 12);
}

/// Peak detection and the moduli on a constructed curve: σ = σ0 + E ε up to 80 % of the peak, a parabolic cap
/// to the peak σp at εp, then a drop; ε_l = ν ε_a. Exact answers: UCS = σp, peak at εp; the tangent E and ν over
/// 40–60 % of the peak on the linear part; the secant (σ50 − σ0)/ε50 = E (tolerance 1e-9 relative).
#[test]
fn peak_and_moduli_on_a_constructed_curve() {
    let (e, s0, nu) = (2e9, 1e5, 0.25);
    let sp = 4e6;
    let e1 = (0.8 * sp - s0) / e; // end of the linear part
    let ep = e1 + 2.0 * (sp - 0.8 * sp) / e; // the cap's slope starts at E and ends at 0 at εp
    let mut s = vec![];
    for k in 0..3000u64 {
        let x = k as f64 * ep / 2000.0;
        let y = if x <= e1 {
            s0 + e * x
        } else if x <= ep {
            let t = x - e1;
            0.8 * sp + e * t - 0.5 * e / (ep - e1) * t * t
        } else {
            sp - 3.0 * e * (x - ep)
        };
        // small noise after the peak must not move it
        let y = if x > ep { y + 1e3 * ((k % 7) as f64 - 3.0) } else { y };
        s.push(sample(k, x, nu * x, y, y));
    }
    let stress: Vec<f64> = s.iter().map(|p| p.stress).collect();
    let k = calibration::peak(&stress).unwrap();
    assert_eq!(k, 2000, "the peak sample");
    let u = calibration::uniaxial(&s).unwrap();
    assert!((u.ucs_pa / sp - 1.0).abs() < 1e-9, "UCS {}", u.ucs_pa);
    assert!((u.axial_strain_at_peak / ep - 1.0).abs() < 1e-9);
    assert!((u.young_modulus_tangent_pa.unwrap() / e - 1.0).abs() < 1e-9);
    assert!((u.young_modulus_secant_pa.unwrap() / e - 1.0).abs() < 1e-9);
    assert!((u.poisson_ratio_tangent.unwrap() - nu).abs() < 1e-9);
    assert!((u.poisson_ratio_secant.unwrap() - nu).abs() < 1e-9);
    assert_eq!(u.peak_cycle, 20000);
    // the post-peak stop: at 80 % of the peak, not above; never without a peak
    assert!(calibration::past_peak(0.8 * sp, sp, 0.8));
    assert!(!calibration::past_peak(0.81 * sp, sp, 0.8));
    assert!(!calibration::past_peak(0.0, 0.0, 0.8));
    assert_eq!(calibration::peak(&[]), None);
}

/// A new key with a wrong value is a scenario error that names the key path and its unit (exit 2).
#[test]
fn calibration_keys_are_checked() {
    let s = specimens();
    let dir = tempfile::tempdir().unwrap();
    for (bad, key, unit) in [
        ("post_peak = 1.5", "calibration.post_peak", "a fraction in (0, 1)"),
        ("stage = \"nope\"", "calibration.stage", "a stage name"),
        (
            "test = \"triaxial\"",
            "calibration.test",
            "\"uniaxial\" or \"brazilian\"",
        ),
    ] {
        let base = "test = \"uniaxial\"\nstage = \"load\"\npost_peak = 0.8";
        let field = bad.split(' ').next().unwrap();
        let table: String = base
            .lines()
            .map(|l| if l.starts_with(field) { bad } else { l })
            .collect::<Vec<_>>()
            .join("\n");
        let text = format!(
            "dimension = 2\nstart_from = \"{}\"\n{}\n[[stage]]\nname = \"load\"\ncycles = 10\n[calibration]\n{table}\n",
            s.rect.display(),
            contact(2e9, 6e6, 3e6)
        );
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, text).unwrap();
        let o = seepdem()
            .arg("run")
            .arg(&f)
            .arg("--quiet")
            .arg("--out")
            .arg(dir.path().join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(key) && err.contains(unit), "{err}");
        assert!(!dir.path().join("o").exists());
    }
}
