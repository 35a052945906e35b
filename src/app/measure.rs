//! Measurements around an opening: the damage zone from the crack catalogue, stresses in measurement circles
//! (PFC's measurement logic), and tunnel-wall convergence. Pure functions of positions and forces, so they are
//! tested on constructed cases with known answers.

use serde::Serialize;
use std::f64::consts::PI;

/// How the damage zone of the rock around an opening is delimited.
#[derive(Clone, Debug, PartialEq)]
pub struct ZoneSpec {
    /// Cracks farther than this from the centre, in R0, are not part of the damage zone (the study's damage
    /// figures span about 3 R0; `excavate.zone_radius`, default 3).
    pub radius_ratio: f64,
    /// Two cracks belong to one connected zone when they lie within this distance (m). seepdem takes twice the
    /// largest particle diameter: cracks on one particle, or on two touching particles, are linked.
    pub link: f64,
    /// The model's box (min, max corners, m) and the width of its boundary layer (m): cracks within that width
    /// of a box side are counted apart, as boundary effects.
    pub bounds: Option<([f64; 2], [f64; 2], f64)>,
}

impl ZoneSpec {
    /// No radial bound, no link, no box: every crack counts (the measure of the raw catalogue).
    pub fn unbounded() -> Self {
        Self {
            radius_ratio: f64::INFINITY,
            link: 0.0,
            bounds: None,
        }
    }
}

/// The damage zone of a set of cracks around a circular opening of radius r0 centred at `c`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DamageZone {
    /// Every crack since the excavation, wherever it lies.
    pub cracks: usize,
    /// The zone's radial bound (R/R0) and the cracks inside it, with their types: the rock around the tunnel.
    /// Every measure below except `damage_radius_ratio_all`, the connected zone and the boundary layer is taken
    /// over these.
    pub zone_radius_ratio: f64,
    pub cracks_in_zone: usize,
    pub tensile_in_zone: usize,
    pub shear_in_zone: usize,
    /// R_d/R0 with R_d the radius (from the tunnel centre) holding 95 % of the cracks in the zone (0 without).
    pub damage_radius_ratio: f64,
    /// The same over every crack, the box's included: the raw value.
    pub damage_radius_ratio_all: f64,
    /// The connected zone from the wall: the cracks linked to the wall (a crack within `link` of r = R0 starts
    /// it, a crack within `link` of one in it joins), their count and the largest radius among them (R/R0).
    pub connected_cracks: usize,
    pub connected_radius_ratio: f64,
    pub link_m: f64,
    /// Cracks within the boundary layer of the model's box (its width in m), and of these the ones in its
    /// corners (within the width of two sides).
    pub boundary_layer_cracks: usize,
    pub boundary_corner_cracks: usize,
    pub boundary_layer_m: f64,
    /// Per 10° sector counted counter-clockwise from +x: the largest crack radius over R0 (0 where none).
    pub sector_extent_ratio: Vec<f64>,
    /// Crack counts per 10° sector, counter-clockwise from +x (36 values).
    pub crack_sector_counts: Vec<usize>,
    /// The dominant localisation angle (degrees in [0, 90], from the +x axis), from the crack angles folded
    /// into one quadrant (the four lobes of a symmetric pattern coincide there); the centre of the fullest
    /// 10° bin, refined by the mean angle of the cracks in it. None without cracks.
    pub localisation_angle_deg: Option<f64>,
    /// The pattern, from the folded angles (see `shape_of`): "ring", "sidewalls", "crown-invert", "X",
    /// "patches", or "sparse" (fewer than 10 cracks).
    pub shape: String,
    /// Shares of the zone's cracks by folded angle from +x: [0°, 30°) sidewalls (±x), [30°, 60°] inclined,
    /// (60°, 90°] crown and invert (±y).
    pub angle_shares: [f64; 3],
    /// Mean radius over R0 of tensile and of shear cracks (the study: shallow tensile, deep shear).
    pub tensile_mean_radius_ratio: Option<f64>,
    pub shear_mean_radius_ratio: Option<f64>,
}

fn r95(radii: &mut [f64], r0: f64) -> f64 {
    if radii.is_empty() {
        return 0.0;
    }
    radii.sort_by(f64::total_cmp);
    let k = ((0.95 * radii.len() as f64).ceil() as usize).clamp(1, radii.len()) - 1;
    radii[k] / r0
}

/// An angle in [0°, 360°) folded into [0°, 90°] (mirrored about both axes).
fn folded(ang: f64) -> f64 {
    let q = ang % 180.0;
    if q > 90.0 {
        180.0 - q
    } else {
        q
    }
}

/// The angle of (dx, dy) from +x in [0°, 360°) and folded into [0°, 90°].
fn angles(dx: f64, dy: f64) -> (f64, f64) {
    let mut ang = dy.atan2(dx).to_degrees();
    if ang < 0.0 {
        ang += 360.0;
    }
    (ang, folded(ang))
}

/// The pattern of a set of cracks from their angles around the centre (degrees from +x, in [0°, 360°)):
/// fewer than 10 → "sparse"; cracks in at least 7 of the 8 octants with at least half an even share each →
/// "ring"; else by folded angle, ≥ 60 % within 30° of ±x → "sidewalls", ≥ 60 % within 30° of ±y →
/// "crown-invert", ≥ 50 % between 30° and 60° → "X" (inclined lobes); otherwise "patches". The thresholds are
/// seepdem's reading of the study's words (a uniform ring, V-shaped sidewall zones, X-shaped bands), stated
/// here so that a reader can redo them from `cracks.csv`.
pub fn shape_of(angles_deg: &[f64]) -> (&'static str, [f64; 3]) {
    let n = angles_deg.len();
    let mut shares = [0.0; 3];
    let mut octants = [0usize; 8];
    for &a in angles_deg {
        let q = folded(a);
        shares[if q < 30.0 {
            0
        } else if q <= 60.0 {
            1
        } else {
            2
        }] += 1.0;
        octants[((a / 45.0).floor() as usize).min(7)] += 1;
    }
    if n == 0 {
        return ("sparse", shares);
    }
    for s in &mut shares {
        *s /= n as f64;
    }
    if n < 10 {
        return ("sparse", shares);
    }
    let even = n as f64 / 8.0;
    let covered = octants.iter().filter(|&&c| c as f64 >= 0.5 * even).count();
    let shape = if covered >= 7 {
        "ring"
    } else if shares[0] >= 0.6 {
        "sidewalls"
    } else if shares[2] >= 0.6 {
        "crown-invert"
    } else if shares[1] >= 0.5 {
        "X"
    } else {
        "patches"
    };
    (shape, shares)
}

/// The cracks connected to the wall: indices of `pts` (x, y) reachable from a crack within `link` of the circle
/// r = r0 by steps of at most `link` (a grid of cells of side `link`, so the cost grows with the count).
fn connected_to_wall(pts: &[(f64, f64)], c: (f64, f64), r0: f64, link: f64) -> Vec<usize> {
    if link <= 0.0 || pts.is_empty() {
        return vec![];
    }
    let cell = |p: &(f64, f64)| ((p.0 / link).floor() as i64, (p.1 / link).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (k, p) in pts.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(k);
    }
    let mut seen = vec![false; pts.len()];
    let mut stack: Vec<usize> = vec![];
    for (k, p) in pts.iter().enumerate() {
        let r = ((p.0 - c.0).powi(2) + (p.1 - c.1).powi(2)).sqrt();
        if r <= r0 + link {
            seen[k] = true;
            stack.push(k);
        }
    }
    let mut out = vec![];
    while let Some(k) = stack.pop() {
        out.push(k);
        let (cx, cy) = cell(&pts[k]);
        for gx in cx - 1..=cx + 1 {
            for gy in cy - 1..=cy + 1 {
                for &m in grid.get(&(gx, gy)).map(|v| v.as_slice()).unwrap_or(&[]) {
                    let d2 = (pts[m].0 - pts[k].0).powi(2) + (pts[m].1 - pts[k].1).powi(2);
                    if !seen[m] && d2 <= link * link {
                        seen[m] = true;
                        stack.push(m);
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// `cracks`: (x, y, tensile) in the plane of the opening.
pub fn damage_zone(cracks: &[(f64, f64, bool)], c: (f64, f64), r0: f64, spec: &ZoneSpec) -> DamageZone {
    let mut all_radii: Vec<f64> = Vec::with_capacity(cracks.len());
    let mut radii: Vec<f64> = Vec::with_capacity(cracks.len());
    let mut zone_angles: Vec<f64> = vec![];
    let mut counts = vec![0usize; 36];
    let mut extent = vec![0.0f64; 36];
    let mut folded = [0usize; 9];
    let mut folded_sum = [0.0f64; 9];
    let (mut rt, mut nt, mut rs, mut ns) = (0.0, 0usize, 0.0, 0usize);
    let (mut layer, mut corner) = (0usize, 0usize);
    for &(x, y, tensile) in cracks {
        let (dx, dy) = (x - c.0, y - c.1);
        let r = (dx * dx + dy * dy).sqrt();
        all_radii.push(r);
        if let Some((lo, hi, w)) = spec.bounds {
            let near_x = x - lo[0] < w || hi[0] - x < w;
            let near_y = y - lo[1] < w || hi[1] - y < w;
            layer += (near_x || near_y) as usize;
            corner += (near_x && near_y) as usize;
        }
        if r > spec.radius_ratio * r0 {
            continue;
        }
        radii.push(r);
        let (ang, q) = angles(dx, dy);
        zone_angles.push(ang);
        let s = ((ang / 10.0).floor() as usize).min(35);
        counts[s] += 1;
        extent[s] = extent[s].max(r / r0);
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
    let pts: Vec<(f64, f64)> = cracks.iter().map(|&(x, y, _)| (x, y)).collect();
    let connected = connected_to_wall(&pts, c, r0, spec.link);
    let connected_radius = connected.iter().map(|&k| all_radii[k] / r0).fold(0.0f64, f64::max);
    let best = (0..9)
        .max_by_key(|&b| (folded[b], std::cmp::Reverse(b)))
        .filter(|&b| folded[b] > 0);
    let (shape, angle_shares) = shape_of(&zone_angles);
    DamageZone {
        cracks: cracks.len(),
        zone_radius_ratio: spec.radius_ratio,
        cracks_in_zone: radii.len(),
        tensile_in_zone: nt,
        shear_in_zone: ns,
        damage_radius_ratio: r95(&mut radii, r0),
        damage_radius_ratio_all: r95(&mut all_radii, r0),
        connected_cracks: connected.len(),
        connected_radius_ratio: connected_radius,
        link_m: spec.link,
        boundary_layer_cracks: layer,
        boundary_corner_cracks: corner,
        boundary_layer_m: spec.bounds.map(|b| b.2).unwrap_or(0.0),
        sector_extent_ratio: extent,
        crack_sector_counts: counts,
        localisation_angle_deg: best.map(|b| folded_sum[b] / folded[b] as f64),
        shape: shape.to_string(),
        angle_shares,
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

/// The wall convergence as a distribution: the inward radial displacement of each surface particle since the
/// excavation. The mean alone is hostage to one detached disc drifting into the opening; the median and the
/// 10–90 % range describe the wall, and the outliers are named.
#[derive(Clone, Debug, Serialize)]
pub struct Convergence {
    pub particles: usize,
    pub mean_m: f64,
    pub median_m: f64,
    pub p10_m: f64,
    pub p90_m: f64,
    /// Particles whose displacement is more than `OUTLIER_MADS` median absolute deviations from the median (and
    /// more than 1 µm from it), largest first, at most 10: (id, displacement m).
    pub outliers: Vec<(u32, f64)>,
    /// Their share of the summed displacement (0–1).
    pub outlier_share: f64,
}

/// How many median absolute deviations from the median make a surface particle an outlier.
pub const OUTLIER_MADS: f64 = 10.0;

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (k, f) = (x.floor() as usize, x - x.floor());
    if k + 1 < sorted.len() {
        sorted[k] * (1.0 - f) + sorted[k + 1] * f
    } else {
        sorted[k]
    }
}

/// [`Convergence`] of (id, displacement) pairs; None without any.
pub fn convergence(d: &[(u32, f64)]) -> Option<Convergence> {
    if d.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = d.iter().map(|x| x.1).collect();
    v.sort_by(f64::total_cmp);
    let median = quantile(&v, 0.5);
    let mut dev: Vec<f64> = v.iter().map(|x| (x - median).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let mad = quantile(&dev, 0.5);
    let limit = (OUTLIER_MADS * mad).max(1e-6);
    let mut out: Vec<(u32, f64)> = d.iter().copied().filter(|x| (x.1 - median).abs() > limit).collect();
    out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let total: f64 = v.iter().map(|x| x.abs()).sum();
    let share = if total > 0.0 {
        out.iter().map(|x| x.1.abs()).sum::<f64>() / total
    } else {
        0.0
    };
    out.truncate(10);
    Some(Convergence {
        particles: v.len(),
        mean_m: v.iter().sum::<f64>() / v.len() as f64,
        median_m: median,
        p10_m: quantile(&v, 0.1),
        p90_m: quantile(&v, 0.9),
        outliers: out,
        outlier_share: share,
    })
}

#[cfg(test)]
mod tests {

    /// `convergence_m` was 92 % one detached disc that drifted 3.9 mm into the tunnel while the median surface
    /// disc moved 17 µm: the median and the range describe the wall, the drifter is named.
    #[test]
    fn one_detached_disc_does_not_make_the_convergence() {
        let mut d: Vec<(u32, f64)> = (0..84).map(|k| (k, 17e-6 + 1e-6 * ((k % 7) as f64 - 3.0))).collect();
        d.push((999, 3.9e-3));
        let c = convergence(&d).unwrap();
        assert!((c.median_m - 17e-6).abs() < 1e-9, "{c:?}");
        assert!(c.mean_m > 60e-6, "the mean is the drifter's: {c:?}");
        assert_eq!(c.outliers, vec![(999, 3.9e-3)]);
        assert!(c.outlier_share > 0.7, "{c:?}");
        assert!(c.p10_m >= 14e-6 - 1e-12 && c.p90_m <= 20e-6 + 1e-12, "{c:?}");
        assert!(convergence(&[]).is_none());
    }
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
        let z = damage_zone(&cracks, (0.0, 0.0), 1.0, &ZoneSpec::unbounded());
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
        let z = damage_zone(&cracks, c, 1.0, &ZoneSpec::unbounded());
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
        let z = damage_zone(&cracks, (0.0, 0.0), 1.0, &ZoneSpec::unbounded());
        assert!(z.localisation_angle_deg.unwrap() < 5.0);
    }

    /// Regression (R_d counts the box): cracks in the corners of the servo box, 4–7 R0 from the centre, set the
    /// 95 % radius of the whole catalogue; the damage zone of the rock around the tunnel is bounded at 3 R0 and
    /// its connected part starts at the wall, so neither sees the corners, and the boundary layer counts them.
    #[test]
    fn r_d_does_not_count_the_box() {
        let (c, r0) = ((0.05, 0.05), 0.01);
        // 200 cracks in a ring from R0 to 1.2 R0, 1 mm apart along the ring at most (linked at 2 mm)
        let mut cracks: Vec<(f64, f64, bool)> = ring(200, r0, 1.2 * r0, 0.0, 360.0, true)
            .into_iter()
            .map(|(x, y, t)| (x + c.0, y + c.1, t))
            .collect();
        // 30 cracks in each of the four corners of the 100 mm box, within 2 mm of two sides
        for (cx, cy) in [(0.001, 0.001), (0.099, 0.001), (0.001, 0.099), (0.099, 0.099)] {
            for k in 0..30 {
                let f = k as f64 / 30.0;
                cracks.push((cx + 0.0005 * (f - 0.5), cy + 0.0005 * (0.5 - f), false));
            }
        }
        let spec = ZoneSpec {
            radius_ratio: 3.0,
            link: 0.002,
            bounds: Some(([0.0, 0.0], [0.1, 0.1], 0.0024)),
        };
        let z = damage_zone(&cracks, c, r0, &spec);
        assert_eq!(z.cracks, 320);
        assert_eq!(z.cracks_in_zone, 200);
        assert!((z.damage_radius_ratio - 1.19).abs() < 0.01, "{}", z.damage_radius_ratio);
        assert!(z.damage_radius_ratio_all > 4.0, "{}", z.damage_radius_ratio_all);
        assert_eq!(z.connected_cracks, 200);
        assert!(z.connected_radius_ratio <= 1.2 + 1e-12, "{}", z.connected_radius_ratio);
        assert_eq!((z.boundary_layer_cracks, z.boundary_corner_cracks), (120, 120));
        assert_eq!(z.shape, "ring");
        // the sector counts are the zone's: the corners (45°, 135°, …) add nothing
        assert_eq!(z.crack_sector_counts.iter().sum::<usize>(), 200);
    }

    #[test]
    fn the_connected_zone_stops_at_a_gap_wider_than_the_link() {
        // a radial line of cracks from the wall, 1 mm apart to 1.5 R0, then a 5 mm gap, then more
        let r0 = 0.01;
        let mut cracks: Vec<(f64, f64, bool)> = (0..=5).map(|k| (r0 + 0.001 * k as f64, 0.0, false)).collect();
        cracks.extend((0..5).map(|k| (0.02 + 0.001 * k as f64, 0.0, false)));
        let spec = ZoneSpec {
            radius_ratio: 3.0,
            link: 0.0015,
            bounds: None,
        };
        let z = damage_zone(&cracks, (0.0, 0.0), r0, &spec);
        assert_eq!(z.connected_cracks, 6);
        assert!((z.connected_radius_ratio - 1.5).abs() < 1e-12);
        assert_eq!(z.cracks_in_zone, 11);
    }

    #[test]
    fn shapes_from_the_folded_angles() {
        let at = |degs: &[f64]| -> Vec<f64> {
            degs.iter()
                .flat_map(|&d| (0..20).map(move |k| d + k as f64 * 0.2))
                .collect()
        };
        assert_eq!(shape_of(&at(&[0.0, 180.0, 350.0])).0, "sidewalls");
        assert_eq!(shape_of(&at(&[85.0, 265.0])).0, "crown-invert");
        assert_eq!(shape_of(&at(&[58.0, 118.0, 238.0, 298.0])).0, "X");
        assert_eq!(shape_of(&(0..80).map(|k| k as f64 * 4.5).collect::<Vec<_>>()).0, "ring");
        assert_eq!(shape_of(&[10.0, 20.0]).0, "sparse");
        let (_, shares) = shape_of(&at(&[0.0, 45.0, 90.0]));
        assert!(shares.iter().all(|s| (s - 1.0 / 3.0).abs() < 1e-12), "{shares:?}");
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
