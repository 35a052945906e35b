//! The contact styles against reference cases kept as data, as LAMMPS' force-style tests keep theirs: each file of
//! `tests/data/contact-cases/` gives a pair's geometry and motion and a `[contact]` table as a scenario writes it,
//! and the normal force, the tangential force and the normal stiffness its closed forms give (written beside each
//! value). One test runs them all; a new case is a new file. A zero expectation is compared against the case's
//! normal force as the scale.

use seepdem::app::scenario::Scenario;
use seepdem::dem::contact::{ContactModel, Geom, PairState};
use seepdem::dem::math::{Dim, VecN, D2, D3};
use seepdem::dem::particles::MassConvention;
use std::path::Path;

/// The case's contact model, built by the scenario reader from its `[contact]` table.
fn model(case: &toml::Table, name: &str) -> ContactModel {
    let dim = case["dimension"].as_integer().unwrap();
    let contact = toml::to_string(case["contact"].as_table().unwrap()).unwrap();
    let lattice = if dim == 2 { "[1, 1]" } else { "[1, 1, 1]" };
    let text = format!(
        "dimension = {dim}\n[particles]\ndensity = 1000.0\n[particles.lattice]\ncounts = {lattice}\nspacing = 1.0\n\
         radius = 0.1\n[contact]\n{contact}\n[[stage]]\nname = \"s\"\ncycles = 1\n"
    );
    let sc = Scenario::parse(&text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
    sc.contact_model(name).unwrap()
}

fn num(case: &toml::Table, key: &str) -> f64 {
    case[key]
        .as_float()
        .or_else(|| case[key].as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{key} is not a number"))
}

/// (f_n, |f_s|, k_n) of one cycle of the case's pair from a fresh contact state.
fn forces<D: Dim>(case: &toml::Table, model: &ContactModel) -> (f64, f64, f64) {
    let r: Vec<f64> = case["radius"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    let rho = num(case, "density");
    let conv = match case["mass_convention"].as_str().unwrap() {
        "disc" => MassConvention::Disc,
        _ => MassConvention::Sphere,
    };
    let m: Vec<f64> = r.iter().map(|&ri| conv.mass_inertia(D::N, rho, ri).0).collect();
    let vt: Vec<f64> = case["vt"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(vt.len(), D::N);
    let mut n = D::V::zero();
    n.set(0, 1.0);
    let g = Geom::<D> {
        n,
        overlap: num(case, "overlap"),
        r_eff: r[0] * r[1] / (r[0] + r[1]),
        m_eff: m[0] * m[1] / (m[0] + m[1]),
        r_min: r[0].min(r[1]),
        l: r[0] + r[1],
        vn: num(case, "vn"),
        vt: D::V::from_slice(&vt),
        wrel: D::A::zero(),
        dt: num(case, "dt"),
    };
    let mut st = PairState::<D>::default();
    let (out, broke) = model.force(&g, &mut st);
    assert!(broke.is_none());
    (out.f_n, out.f_s.norm(), out.k_n)
}

#[test]
fn every_contact_style_matches_its_reference_cases() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/contact-cases");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut styles = std::collections::BTreeSet::new();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let case: toml::Table = toml::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
        let model = model(&case, &name);
        styles.insert(model.name());
        let (f_n, f_s, k_n) = match case["dimension"].as_integer().unwrap() {
            2 => forces::<D2>(&case, &model),
            _ => forces::<D3>(&case, &model),
        };
        let tol = num(&case, "tolerance");
        let expect = case["expect"].as_table().unwrap();
        let scale = f_n.abs();
        for (key, got) in [("f_n", f_n), ("f_s", f_s), ("k_n", k_n)] {
            let Some(want) = expect.get(key) else { continue };
            let want = want.as_float().unwrap();
            let bound = tol * if want != 0.0 { want.abs() } else { scale };
            println!("{name}: {key} {got:.15e} against {want:.15e}");
            assert!(
                (got - want).abs() <= bound,
                "{name}: {key} = {got:e}, closed form {want:e} (± {bound:e})"
            );
        }
    }
    // every frictional style has its cases (the bond's are the `verify bond-*` problems)
    for style in ["linear", "hertz", "hooke"] {
        assert!(
            styles.contains(style),
            "no reference case for {style} in {}",
            dir.display()
        );
    }
}
