//! Circle geometry of the `circle` void-fraction model: the disc–circle lens area ([`circle_intersection`], with
//! a polynomial arccos, [`fast_acos`]) and the part of each cell's measurement circle inside the seepage domain
//! ([`circle_domain_areas`]).

use crate::mesh::{Mesh, Vec2};
use rayon::prelude::*;
use std::f64::consts::PI;

/// arccos x from Abramowitz & Stegun 4.4.46 (√(1−x) times a degree-7 polynomial on [0, 1], reflected for x < 0):
/// absolute error ≤ 2.2e-8 rad (measured; A&S state 2e-8), four times cheaper than the library's correctly rounded acos, which was half of the
/// mapping's time (two per disc straddling a measurement circle, every exchange).
pub fn fast_acos(x: f64) -> f64 {
    const A: [f64; 8] = [
        1.5707963050,
        -0.2145988016,
        0.0889789874,
        -0.0501743046,
        0.0308918810,
        -0.0170881256,
        0.0066700901,
        -0.0012624911,
    ];
    let y = x.abs().min(1.0);
    // Estrin's scheme: the same polynomial in three levels of independent products instead of a chain of seven
    let y2 = y * y;
    let y4 = y2 * y2;
    let p = ((A[0] + A[1] * y) + (A[2] + A[3] * y) * y2) + ((A[4] + A[5] * y) + (A[6] + A[7] * y) * y2) * y4;
    let r = (1.0 - y).sqrt() * p;
    if x < 0.0 {
        PI - r
    } else {
        r
    }
}

/// Area of the intersection of two circles (radii a, b, centre distance d); the angles from [`fast_acos`], so
/// the area is within 2.5e-8·(a² + b²) of the exact lens.
#[inline]
pub fn circle_intersection(a: f64, b: f64, d: f64) -> f64 {
    if d >= a + b {
        return 0.0;
    }
    let (small, big) = if a < b { (a, b) } else { (b, a) };
    if d <= big - small {
        return PI * small * small;
    }
    let a2 = a * a;
    let b2 = b * b;
    // one division for both cosines: 1/(2da) = b·t and 1/(2db) = a·t with t = 1/(2dab)
    let t = 0.5 / (d * a * b);
    let alpha = fast_acos((d * d + a2 - b2) * (b * t));
    let beta = fast_acos((d * d + b2 - a2) * (a * t));
    a2 * alpha + b2 * beta - 0.5 * ((-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b)).max(0.0).sqrt()
}

/// The area of each cell's measurement circle that lies inside the seepage domain (a circle near the tunnel or the
/// outer boundary reaches out of the rock: counting that part as pore space would make the porosity, and hence
/// K, spuriously high there). Exact for the mesh's polygonal boundary: the area of a circle within a polygon is
/// the sum, over the polygon's edges, of the signed area the circle shares with the triangle (centre, edge) —
/// the boundary faces run with the domain on their left (the owner cell's counter-clockwise order), the tunnel's
/// the other way round, so holes subtract themselves. A circle farther than its radius from every boundary face
/// lies wholly in the domain.
pub fn circle_domain_areas(mesh: &Mesh, radius: f64) -> Vec<f64> {
    let full = PI * radius * radius;
    let boundary: Vec<(Vec2, Vec2)> = mesh.faces[mesh.n_internal_faces..]
        .iter()
        .map(|f| (mesh.points[f.vertices[0]], mesh.points[f.vertices[1]]))
        .collect();
    let segment_distance = |p: Vec2, (a, b): (Vec2, Vec2)| {
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        (p - (a + ab * t)).norm()
    };
    (0..mesh.n_cells())
        .into_par_iter()
        .map(|c| {
            let centre = mesh.cell_centres[c];
            if boundary.iter().all(|&s| segment_distance(centre, s) >= radius) {
                return full;
            }
            boundary
                .iter()
                .map(|&(a, b)| circle_triangle_area(a - centre, b - centre, radius))
                .sum()
        })
        .collect()
}

/// Signed area shared by the circle of radius `r` about the origin and the triangle (origin, a, b): positive when
/// the triangle runs counter-clockwise. The edge a → b is cut where it crosses the circle; a piece inside adds
/// its triangle with the origin, a piece outside the circular sector it spans.
fn circle_triangle_area(a: Vec2, b: Vec2, r: f64) -> f64 {
    let d = b - a;
    let (qa, qb, qc) = (d.norm_squared(), a.dot(&d), a.norm_squared() - r * r);
    let mut cuts = [0.0, 1.0, 1.0, 1.0];
    let mut n = 1;
    let disc = qb * qb - qa * qc;
    if qa > 0.0 && disc > 0.0 {
        let s = disc.sqrt();
        for t in [(-qb - s) / qa, (-qb + s) / qa] {
            if t > 0.0 && t < 1.0 {
                cuts[n] = t;
                n += 1;
            }
        }
    }
    let cross = |p: Vec2, q: Vec2| p.x * q.y - p.y * q.x;
    let mut area = 0.0;
    for w in cuts[..=n].windows(2) {
        let (p, q) = (a + d * w[0], a + d * w[1]);
        let m = (p + q) * 0.5;
        area += if m.norm_squared() <= r * r {
            0.5 * cross(p, q)
        } else {
            0.5 * r * r * cross(p, q).atan2(p.dot(&q))
        };
    }
    area
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::rectangle;

    #[test]
    fn circle_intersection_limits() {
        assert_eq!(circle_intersection(1.0, 1.0, 2.5), 0.0);
        assert!((circle_intersection(2.0, 0.5, 0.3) - PI * 0.25).abs() < 1e-15);
        // two unit circles at distance 1: 2π/3 − √3/2, within the stated 2.5e-8·(a² + b²)
        let want = 2.0 * PI / 3.0 - 3f64.sqrt() / 2.0;
        assert!((circle_intersection(1.0, 1.0, 1.0) - want).abs() < 4e-8);
        // a 1 mm disc straddling an 8 mm circle at every depth: within 2.5e-8·(a² + b²) of the exact lens
        let exact = |a: f64, b: f64, d: f64| {
            let al = ((d * d + a * a - b * b) / (2.0 * d * a)).acos();
            let be = ((d * d + b * b - a * a) / (2.0 * d * b)).acos();
            a * a * al + b * b * be - 0.5 * ((-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b)).sqrt()
        };
        for k in 1..200 {
            let d = 7e-3 + 2e-3 * k as f64 / 200.0;
            let err = (circle_intersection(8e-3, 1e-3, d) - exact(8e-3, 1e-3, d)).abs();
            assert!(err <= 2.5e-8 * (64e-6 + 1e-6), "d {d}: {err:e}");
        }
    }

    #[test]
    fn fast_acos_within_its_stated_error() {
        let mut worst: f64 = 0.0;
        for k in 0..=200_000 {
            let x = -1.0 + 2.0 * k as f64 / 200_000.0;
            worst = worst.max((fast_acos(x) - x.acos()).abs());
        }
        assert!(worst <= 2.2e-8, "{worst:e}");
        assert_eq!(fast_acos(1.0), 0.0);
        assert!((fast_acos(-1.0) - PI).abs() < 1e-9);
    }

    /// The area of the circle (centre, r) where `keep` holds, by an m × m midpoint grid over its square.
    fn grid_area(centre: Vec2, r: f64, m: usize, keep: impl Fn(Vec2) -> bool) -> f64 {
        let h = 2.0 * r / m as f64;
        let mut inside = 0u64;
        for i in 0..m {
            for j in 0..m {
                let q = centre + Vec2::new(-r + (i as f64 + 0.5) * h, -r + (j as f64 + 0.5) * h);
                if (q - centre).norm_squared() < r * r && keep(q) {
                    inside += 1;
                }
            }
        }
        inside as f64 * h * h
    }

    #[test]
    fn circle_areas_inside_the_domain() {
        // a cell whose circle lies wholly in the rock keeps πR²; at a straight outer side a segment is cut off
        let mesh = rectangle(0.1, 0.1, 20, 20).unwrap();
        let a = circle_domain_areas(&mesh, 0.01);
        let full = PI * 1e-4;
        for (x, ac) in mesh.cell_centres.iter().zip(&a) {
            if x.x > 0.011 && x.x < 0.089 && x.y > 0.011 && x.y < 0.089 {
                assert!((ac - full).abs() < 1e-12 * full);
            }
        }
        // the cell at (0.0025, 0.0525): the circle minus the segment beyond x = 0, to round-off
        let at = |p: Vec2| {
            (0..mesh.n_cells())
                .find(|&c| (mesh.cell_centres[c] - p).norm() < 1e-9)
                .unwrap()
        };
        let (r, d) = (0.01f64, 0.0025f64);
        let segment = r * r * (d / r).acos() - d * (r * r - d * d).sqrt();
        let c = at(Vec2::new(0.0025, 0.0525));
        assert!(
            ((a[c] - (full - segment)) / full).abs() < 1e-12,
            "{} vs {}",
            a[c],
            full - segment
        );
        // the corner cell: the circle loses a segment beyond each side and keeps their overlap (a closed form
        // by inclusion–exclusion is long; a 4,000 × 4,000 midpoint grid of the circle's square is within 1e-6)
        let c = at(Vec2::new(0.0025, 0.0025));
        let grid = grid_area(Vec2::new(0.0025, 0.0025), r, 4000, |q| q.x > 0.0 && q.y > 0.0);
        assert!(((a[c] - grid) / full).abs() < 1e-5, "{} vs grid {grid}", a[c]);
    }

    #[test]
    fn circle_areas_exclude_the_tunnel_hole() {
        // circles about cells next to the wall of a tunnel (a polygon of 64 sides): the part of the circle inside
        // the polygonal hole is removed, against a midpoint grid
        let mesh =
            crate::mesh::square_with_tunnel(0.05, 0.01, 10, 64, crate::mesh::RingPlacement::VerticesOnCircle).unwrap();
        let r = 0.008;
        let a = circle_domain_areas(&mesh, r);
        let hole: Vec<Vec2> = {
            let p = mesh.patch_index("tunnel").unwrap();
            mesh.patches[p]
                .faces()
                .map(|f| mesh.points[mesh.faces[f].vertices[0]])
                .collect()
        };
        let in_hole = |q: Vec2| {
            // crossing number against the hole polygon
            let mut inside = false;
            for k in 0..hole.len() {
                let (u, v) = (hole[k], hole[(k + 1) % hole.len()]);
                if (u.y > q.y) != (v.y > q.y) && q.x < u.x + (q.y - u.y) / (v.y - u.y) * (v.x - u.x) {
                    inside = !inside;
                }
            }
            inside
        };
        let mut checked = 0;
        for (c, (&x, &area)) in mesh.cell_centres.iter().zip(&a).enumerate() {
            if x.norm() > 0.014 || x.x < 0.0 || x.y < 0.0 {
                continue;
            }
            let grid = grid_area(x, r, 1500, |q| !in_hole(q));
            let full = PI * r * r;
            assert!(area < full, "cell {c} reaches into the hole");
            assert!(((area - grid) / full).abs() < 2e-4, "cell {c}: {area} vs grid {grid}");
            checked += 1;
            if checked == 3 {
                break;
            }
        }
        assert_eq!(checked, 3);
    }
}
