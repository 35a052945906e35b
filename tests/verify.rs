//! Every verification problem passes (closed forms and tolerances live in src/verify/).

/// The OpenFOAM comparisons run Debian's laplacianFoam: skipped, saying so, with SEEPDEM_SKIP_OPENFOAM=1 (as the
/// README's test instructions promise); otherwise a missing OpenFOAM fails them with the reason.
fn check_openfoam(name: &str) {
    if std::env::var("SEEPDEM_SKIP_OPENFOAM").is_ok_and(|v| v == "1") {
        eprintln!("{name}: skipped (SEEPDEM_SKIP_OPENFOAM=1)");
        return;
    }
    check(name);
}

/// The unstructured 3D studies mesh with Gmsh: skipped, saying so, with SEEPDEM_SKIP_GMSH=1; otherwise a missing
/// Gmsh fails them with the reason.
fn check_gmsh(name: &str) {
    if std::env::var("SEEPDEM_SKIP_GMSH").is_ok_and(|v| v == "1") {
        eprintln!("{name}: skipped (SEEPDEM_SKIP_GMSH=1)");
        return;
    }
    check(name);
}

/// The 3D OpenFOAM comparisons need both: skipped with either skip variable.
fn check_openfoam_gmsh(name: &str) {
    if std::env::var("SEEPDEM_SKIP_GMSH").is_ok_and(|v| v == "1") {
        eprintln!("{name}: skipped (SEEPDEM_SKIP_GMSH=1)");
        return;
    }
    check_openfoam(name);
}

fn check(name: &str) {
    let r = seepdem::app::verify::run(name).unwrap();
    r.print();
    assert!(r.pass, "{name} failed: {:#?}", r.checks);
    assert!(!r.checks.is_empty());
}

#[test]
fn collision_hooke() {
    check("collision-hooke");
}
#[test]
fn collision_hertz() {
    check("collision-hertz");
}
#[test]
fn bond_tension() {
    check("bond-tension");
}
#[test]
fn bond_shear() {
    check("bond-shear");
}
#[test]
fn bond_bending() {
    check("bond-bending");
}
#[test]
fn energy() {
    check("energy");
}
#[test]
fn servo() {
    check("servo");
}
#[test]
fn determinism() {
    check("determinism");
}
#[test]
fn thiem() {
    check("thiem");
}
#[test]
fn thiem_square() {
    check("thiem-square");
}
#[test]
fn diffusion() {
    check("diffusion");
}
#[test]
fn thiem_3d() {
    check("thiem-3d");
}
#[test]
fn thiem_tet() {
    check_gmsh("thiem-tet");
}
#[test]
fn sphere() {
    check_gmsh("sphere");
}
#[test]
fn diffusion_3d() {
    check_gmsh("diffusion-3d");
}
#[test]
fn one_layer() {
    check("one-layer");
}
#[test]
fn mapping() {
    check("mapping");
}
#[test]
fn ergun() {
    check("ergun");
}
#[test]
fn tunnel_3d() {
    check("tunnel-3d");
}
#[test]
fn subcycling() {
    check("subcycling");
}
#[test]
fn openfoam_thiem() {
    check_openfoam("openfoam-thiem");
}
#[test]
fn openfoam_transient() {
    check_openfoam("openfoam-transient");
}
#[test]
fn openfoam_thiem_3d() {
    check_openfoam_gmsh("openfoam-thiem-3d");
}
#[test]
fn openfoam_transient_3d() {
    check_openfoam_gmsh("openfoam-transient-3d");
}
#[test]
fn openfoam_damage() {
    check_openfoam("openfoam-damage");
}
