//! Measurements around an opening: the damage zone from the crack catalogue, stresses in measurement circles
//! (PFC's measurement logic), and tunnel-wall convergence. Pure functions of positions and forces, so they are
//! tested on constructed cases with known answers.

use serde::Serialize;
use std::f64::consts::PI;

/// The damage zone of a set of cracks around a circular opening of radius r0 centred at `c`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DamageZone {
    pub cracks: usize,
    /// R_d/R0 with R_d the radius (from the tunnel centre) holding 95 % of the cracks.
    pub damage_radius_ratio: f64,
    /// Per 10° sector counted counter-clockwise from +x: the largest crack radius over R0 (0 where none).
    pub sector_extent_ratio: Vec<f64>,
    /// Crack counts per 10° sector, counter-clockwise from +x (36 values).
    pub crack_sector_counts: Vec<usize>,
    /// The dominant localisation angle (degrees in [0, 90], from the +x axis), from the crack angles folded
    /// into one quadrant (the four lobes of a symmetric pattern coincide there); the centre of the fullest
    /// 10° bin, refined by the mean angle of the cracks in it. None without cracks.
    pub localisation_angle_deg: Option<f64>,
    /// Mean radius over R0 of tensile and of shear cracks (the study: shallow tensile, deep shear).
    pub tensile_mean_radius_ratio: Option<f64>,
    pub shear_mean_radius_ratio: Option<f64>,
}

/// `cracks`: (x, y, tensile) in the plane of the opening.
pub fn damage_zone(cracks: &[(f64, f64, bool)], c: (f64, f64), r0: f64) -> DamageZone {
    let mut radii: Vec<f64> = Vec::with_capacity(cracks.len());
    let mut counts = vec![0usize; 36];
    let mut extent = vec![0.0f64; 36];
    let mut folded = [0usize; 9];
    let mut folded_sum = [0.0f64; 9];
    let (mut rt, mut nt, mut rs, mut ns) = (0.0, 0usize, 0.0, 0usize);
    for &(x, y, tensile) in cracks {
        let (dx, dy) = (x - c.0, y - c.1);
        let r = (dx * dx + dy * dy).sqrt();
        radii.push(r);
        let mut ang = dy.atan2(dx).to_degrees();
        if ang < 0.0 {
            ang += 360.0;
        }
        let s = ((ang / 10.0).floor() as usize).min(35);
        counts[s] += 1;
        extent[s] = extent[s].max(r / r0);
        // fold into [0, 90]: mirror about both axes
        let mut q = ang % 180.0;
        if q > 90.0 {
            q = 180.0 - q;
        }
        let b = ((q / 10.0).floor() as usize).min(8);
        folded[b] += 1;
        folded_sum[b] += q;
        if tensile {
            rt += r / r0;
            nt += 1;
        } else {
            rs += r / r0;
            ns += 1;
        }
    }
    radii.sort_by(f64::total_cmp);
    let rd = if radii.is_empty() {
        0.0
    } else {
        let k = ((0.95 * radii.len() as f64).ceil() as usize).clamp(1, radii.len()) - 1;
        radii[k] / r0
    };
    let best = (0..9)
        .max_by_key(|&b| (folded[b], std::cmp::Reverse(b)))
        .filter(|&b| folded[b] > 0);
    DamageZone {
        cracks: cracks.len(),
        damage_radius_ratio: rd,
        sector_extent_ratio: extent,
        crack_sector_counts: counts,
        localisation_angle_deg: best.map(|b| folded_sum[b] / folded[b] as f64),
        tensile_mean_radius_ratio: (nt > 0).then(|| rt / nt as f64),
        shear_mean_radius_ratio: (ns > 0).then(|| rs / ns as f64),
    }
}

/// A 2D stress tensor, compression positive, with its principal values and direction.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stress2 {
    pub x: f64,
    pub y: f64,
    pub sxx: f64,
    pub syy: f64,
    pub sxy: f64,
    /// Major and minor principal stresses (Pa, compression positive) and the major's angle from +x (degrees).
    pub s1: f64,
    pub s2: f64,
    pub angle1_deg: f64,
    pub contacts: usize,
}

impl Stress2 {
    pub fn from_tensor(x: f64, y: f64, sxx: f64, syy: f64, sxy: f64, contacts: usize) -> Self {
        let m = 0.5 * (sxx + syy);
        let r = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        Self {
            x,
            y,
            sxx,
            syy,
            sxy,
            s1: m + r,
            s2: m - r,
            angle1_deg: angle.to_degrees(),
            contacts,
        }
    }
}

/// PFC's measurement-circle stress: σ = (1/A) Σ f ⊗ l over the contacts whose contact point lies in the circle,
/// f the force on the second body, l the branch vector from the first to the second (compression positive;
/// A = πρ²·1 m in 2D). `contacts`: (contact point, force on j, branch vector i→j).
pub fn circle_stress(contacts: &[([f64; 2], [f64; 2], [f64; 2])], centre: [f64; 2], radius: f64) -> Stress2 {
    let (mut sxx, mut syy, mut sxy, mut n) = (0.0, 0.0, 0.0, 0);
    for (p, f, l) in contacts {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        if dx * dx + dy * dy <= radius * radius {
            sxx += f[0] * l[0];
            syy += f[1] * l[1];
            sxy += 0.5 * (f[0] * l[1] + f[1] * l[0]);
            n += 1;
        }
    }
    let a = PI * radius * radius;
    Stress2::from_tensor(centre[0], centre[1], sxx / a, syy / a, sxy / a, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize, r_in: f64, r_out: f64, a0: f64, a1: f64, tensile: bool) -> Vec<(f64, f64, bool)> {
        (0..n)
            .map(|k| {
                let f = (k as f64 + 0.5) / n as f64;
                let r = r_in + (r_out - r_in) * f;
                let a = (a0 + (a1 - a0) * (((k * 7919) % n) as f64 + 0.5) / n as f64).to_radians();
                (r * a.cos(), r * a.sin(), tensile)
            })
            .collect()
    }

    #[test]
    fn uniform_ring_has_the_95_percent_radius_and_even_sectors() {
        // 3600 cracks with radii evenly spread in [1, 1.2]·R0 and angles evenly over the circle:
        // the 95 % radius is 1 + 0.95·0.2 = 1.19 R0 (to the spacing 0.2/3600).
        let cracks = ring(3600, 1.0, 1.2, 0.0, 360.0, true);
        let z = damage_zone(&cracks, (0.0, 0.0), 1.0);
        assert!((z.damage_radius_ratio - 1.19).abs() < 1e-3, "{}", z.damage_radius_ratio);
        assert_eq!(z.crack_sector_counts.iter().sum::<usize>(), 3600);
        assert!(
            z.crack_sector_counts.iter().all(|&c| c == 100),
            "{:?}",
            z.crack_sector_counts
        );
        assert!(z.sector_extent_ratio.iter().all(|&e| e > 1.15 && e <= 1.2));
        assert_eq!(z.tensile_mean_radius_ratio.map(|r| (r * 1e3).round() / 1e3), Some(1.1));
        assert_eq!(z.shear_mean_radius_ratio, None);
    }

    #[test]
    fn x_shaped_bands_give_their_angle_and_sectors() {
        // Four bands along ±65° and 180° ± 65°, from R0 to 2 R0, offset from the centre by `c`.
        let c = (0.05, 0.05);
        let mut cracks = vec![];
        for deg in [65.0f64, 115.0, 245.0, 295.0] {
            for k in 0..50 {
                let r = 1.0 + k as f64 / 50.0;
                let a = deg.to_radians();
                cracks.push((c.0 + r * a.cos(), c.1 + r * a.sin(), k < 10));
            }
        }
        let z = damage_zone(&cracks, c, 1.0);
        assert!((z.localisation_angle_deg.unwrap() - 65.0).abs() < 1e-9);
        // sectors 6 (60–70°), 11 (110–120°), 24, 29 hold 50 each
        for s in [6, 11, 24, 29] {
            assert_eq!(z.crack_sector_counts[s], 50, "sector {s}");
        }
        assert_eq!(z.crack_sector_counts.iter().sum::<usize>(), 200);
        assert!((z.sector_extent_ratio[6] - 1.98).abs() < 1e-9);
        // shallow cracks are the tensile ones
        assert!(z.tensile_mean_radius_ratio.unwrap() < z.shear_mean_radius_ratio.unwrap());
    }

    #[test]
    fn sidewall_cracks_localise_at_zero_degrees() {
        let mut cracks = ring(100, 1.0, 1.5, -5.0, 5.0, false);
        cracks.extend(ring(100, 1.0, 1.5, 175.0, 185.0, false));
        let z = damage_zone(&cracks, (0.0, 0.0), 1.0);
        assert!(z.localisation_angle_deg.unwrap() < 5.0);
    }

    #[test]
    fn circle_stress_of_a_uniform_contact_set() {
        // A square lattice of spacing s, each contact carrying force F along its branch: σxx = σyy = F s / s²
        // per unit thickness = F/s, no shear.
        let s = 1e-3;
        let force = 10.0;
        let mut contacts = vec![];
        for i in -30i32..30 {
            for j in -30i32..30 {
                let (x, y) = (i as f64 * s, j as f64 * s);
                contacts.push(([x + 0.5 * s, y], [force, 0.0], [s, 0.0]));
                contacts.push(([x, y + 0.5 * s], [0.0, 2.0 * force], [0.0, s]));
            }
        }
        let st = circle_stress(&contacts, [0.0, 0.0], 20.0 * s);
        // counting error of a lattice in a circle ~ perimeter/area; 20 spacings → a few per mille
        assert!((st.sxx - force / s).abs() / (force / s) < 0.02, "{}", st.sxx);
        assert!(
            (st.syy - 2.0 * force / s).abs() / (2.0 * force / s) < 0.02,
            "{}",
            st.syy
        );
        assert!(st.sxy.abs() < 1e-9);
        assert!((st.angle1_deg.abs() - 90.0).abs() < 1e-9);
        assert!(st.s1 > st.s2);
    }

    #[test]
    fn principal_values_of_a_rotated_tensor() {
        // σ1 = 3, σ2 = 1 at 30°: sxx = 2 + cos60, syy = 2 − cos60, sxy = sin60
        let a = 60f64.to_radians();
        let st = Stress2::from_tensor(0.0, 0.0, 2.0 + a.cos(), 2.0 - a.cos(), a.sin(), 1);
        assert!((st.s1 - 3.0).abs() < 1e-12 && (st.s2 - 1.0).abs() < 1e-12);
        assert!((st.angle1_deg - 30.0).abs() < 1e-9);
    }
}
