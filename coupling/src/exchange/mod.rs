//! The data exchange of the unresolved coupling, in CFDEMcoupling's terms: a void-fraction model maps particles
//! to cells (porosity ε, damage D, particle velocity Us), and a force model maps the cell fields back to one force
//! per particle. Both are chosen by name. The DEM hands over a read-only [`ParticleView`]; nothing here knows the
//! DEM's types.
//!
//! 2D convention: particles are discs of unit thickness (volume πr²·1 m), cells have the mesh thickness.

use crate::mesh::{Mesh, Vec2};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What the fluid side sees of the particles.
#[derive(Clone, Copy, Debug)]
pub struct ParticleView<'a> {
    pub pos: &'a [Vec2],
    pub radius: &'a [f64],
    pub vel: &'a [Vec2],
    /// Bonds installed at each particle, and bonds still intact (damage = broken/installed).
    pub bonds0: &'a [u32],
    pub bonds: &'a [u32],
}

/// How particles become cell porosity (CFDEM `voidFractionModel`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VoidFraction {
    /// The study's measurement circles: a circle of the given radius centred on each cell; ε = 1 − (solid area
    /// inside the circle, disc–circle lens areas to 2.5e-8·(R² + r²))/(circle area), where both count only the
    /// seepage domain: the area is the part of the circle inside the mesh, the solid that of the discs centred in
    /// the mesh (so a mesh smaller than the assembly, or its hole, reads the porosity of the rock it covers). Damage
    /// and Us over the same circle.
    Circle { radius: f64 },
    /// CFDEM's `divided`: each disc split into 19 equal-area parts (centre, rings of 6 and 12) located in the
    /// cells that contain their centroids; ε = 1 − solid/cell area.
    Divided,
}

/// Cell fields from the particles.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CellFields {
    pub porosity: Vec<f64>,
    /// Broken over installed bonds of the particles counted in the cell (0 where none).
    pub damage: Vec<f64>,
    /// Solid-area-weighted particle velocity.
    pub us: Vec<Vec2>,
}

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

/// A uniform bin grid over points, for neighbour queries.
struct Bins {
    lo: Vec2,
    h: f64,
    nx: usize,
    ny: usize,
    start: Vec<usize>,
    items: Vec<usize>,
}

impl Bins {
    fn new(points: &[Vec2], h: f64) -> Self {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if points.is_empty() {
            lo = Vec2::zeros();
            hi = Vec2::zeros();
        }
        let nx = (((hi.x - lo.x) / h) as usize + 1).min(4096);
        let ny = (((hi.y - lo.y) / h) as usize + 1).min(4096);
        let h = h.max((hi.x - lo.x) / nx as f64).max((hi.y - lo.y) / ny as f64);
        let bin = |p: &Vec2| -> usize {
            let i = (((p.x - lo.x) / h) as usize).min(nx - 1);
            let j = (((p.y - lo.y) / h) as usize).min(ny - 1);
            j * nx + i
        };
        let mut start = vec![0usize; nx * ny + 1];
        for p in points {
            start[bin(p) + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut items = vec![0usize; points.len()];
        for (k, p) in points.iter().enumerate() {
            let b = bin(p);
            items[fill[b]] = k;
            fill[b] += 1;
        }
        Bins {
            lo,
            h,
            nx,
            ny,
            start,
            items,
        }
    }

    /// Items in the bins overlapping the square of half-width `r` around `c`.
    fn near(&self, c: Vec2, r: f64, mut f: impl FnMut(usize)) {
        let i0 = ((c.x - r - self.lo.x) / self.h).floor().max(0.0) as usize;
        let j0 = ((c.y - r - self.lo.y) / self.h).floor().max(0.0) as usize;
        let i1 = (((c.x + r - self.lo.x) / self.h).floor().max(0.0) as usize).min(self.nx - 1);
        let j1 = (((c.y + r - self.lo.y) / self.h).floor().max(0.0) as usize).min(self.ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let b = j * self.nx + i;
                for &k in &self.items[self.start[b]..self.start[b + 1]] {
                    f(k);
                }
            }
        }
    }
}

/// No cell (a point outside the mesh) in [`Locator::locate_from`]'s answers.
pub const NO_CELL: u32 = u32::MAX;

/// Locates points in the cells of a mesh (bins of cell centres, then point-in-polygon). It keeps its own copy
/// of the cell polygons, so a coupler can own it beside its solver.
pub struct Locator {
    points: Vec<Vec2>,
    cells: Vec<Vec<usize>>,
    bins: Bins,
    reach: f64,
}

impl Locator {
    pub fn new(mesh: &Mesh) -> Self {
        // bin the cell centres; a cell is found from any bin within its circumradius
        let mut reach: f64 = 0.0;
        for (c, verts) in mesh.cell_vertices.iter().enumerate() {
            for &v in verts {
                reach = reach.max((mesh.points[v] - mesh.cell_centres[c]).norm());
            }
        }
        let n = mesh.n_cells().max(1) as f64;
        let area: f64 = mesh.total_volume() / mesh.thickness;
        let h = (area / n).sqrt().max(1e-300);
        Locator {
            points: mesh.points.clone(),
            cells: mesh.cell_vertices.clone(),
            bins: Bins::new(&mesh.cell_centres, h),
            reach,
        }
    }

    fn inside(&self, c: usize, p: Vec2) -> bool {
        let v = &self.cells[c];
        let pts = &self.points;
        // convex or not: winding test by ray crossing
        let mut inside = false;
        let n = v.len();
        for k in 0..n {
            let a = pts[v[k]];
            let b = pts[v[(k + 1) % n]];
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The cell containing `p` as a `u32` (`NO_CELL` outside the mesh), tried first in the cell `hint` (a
    /// particle's cell at the last exchange).
    pub fn locate_from(&self, p: Vec2, hint: u32) -> u32 {
        if (hint as usize) < self.cells.len() && self.inside(hint as usize, p) {
            return hint;
        }
        self.locate(p).map(|c| c as u32).unwrap_or(NO_CELL)
    }

    /// The cell containing `p`, or None outside the mesh. The bins are searched in rings of growing
    /// distance from `p`'s bin and the search stops at the first cell that contains `p`: on a graded mesh the
    /// reach (the largest cell's circumradius) spans many bins of small cells, and the containing cell is
    /// almost always in the first ring.
    pub fn locate(&self, p: Vec2) -> Option<usize> {
        let b = &self.bins;
        let (nx, ny) = (b.nx as i64, b.ny as i64);
        let ip = ((p.x - b.lo.x) / b.h).floor();
        let jp = ((p.y - b.lo.y) / b.h).floor();
        if !(ip.is_finite() && jp.is_finite()) {
            return None;
        }
        let kmax = (self.reach / b.h).ceil() as i64 + 1;
        let (ip, jp) = (ip as i64, jp as i64);
        let check = |i: i64, j: i64| -> Option<usize> {
            if i < 0 || j < 0 || i >= nx || j >= ny {
                return None;
            }
            let bin = (j * nx + i) as usize;
            b.items[b.start[bin]..b.start[bin + 1]]
                .iter()
                .copied()
                .find(|&c| self.inside(c, p))
        };
        for k in 0..=kmax {
            // the ring of bins at Chebyshev distance k (only the part that can overlap the grid)
            if ip + k < 0 || jp + k < 0 || ip - k >= nx || jp - k >= ny {
                continue;
            }
            if k == 0 {
                if let Some(c) = check(ip, jp) {
                    return Some(c);
                }
                continue;
            }
            for i in (ip - k)..=(ip + k) {
                for j in [jp - k, jp + k] {
                    if let Some(c) = check(i, j) {
                        return Some(c);
                    }
                }
            }
            for j in (jp - k + 1)..(jp + k) {
                for i in [ip - k, ip + k] {
                    if let Some(c) = check(i, j) {
                        return Some(c);
                    }
                }
            }
        }
        None
    }
}

/// Offsets (radius fraction, angle) and weights of the 19 equal-area parts of a disc (`divided`).
fn divided_parts() -> Vec<(f64, f64)> {
    let mut parts = vec![(0.0, 0.0)];
    // equal-area rings: centre disc holds 1/19, ring 1 holds 6/19 (radii √(1/19)…√(7/19)), ring 2 12/19
    let r1 = (4.0f64 / 19.0).sqrt();
    let r2 = (13.0f64 / 19.0).sqrt();
    for k in 0..6 {
        parts.push((r1, k as f64 * PI / 3.0));
    }
    for k in 0..12 {
        parts.push((r2, (k as f64 + 0.5) * PI / 6.0));
    }
    parts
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

/// The particles that may overlap each cell's measurement circle, kept between exchanges as a Verlet list is
/// kept between DEM cycles: built with a margin, it stays valid until some particle has moved more than the
/// margin since the build (or the particle set or radii change). Each entry is a particle index, flagged when the
/// disc lies wholly inside the circle for any move within the margin (its area is then πr² with no distance
/// computed). Entries are in particle order, so the sums are the same whenever the lists were built.
#[derive(Clone, Debug, Default)]
pub struct CircleLists {
    ref_pos: Vec<Vec2>,
    radius: Vec<f64>,
    circle: f64,
    margin: f64,
    start: Vec<usize>,
    items: Vec<u32>,
    /// How many times the lists were (re)built.
    pub builds: u64,
}

const WHOLLY_INSIDE: u32 = 1 << 31;

impl CircleLists {
    fn valid(&self, p: &ParticleView<'_>, circle: f64) -> bool {
        self.circle == circle
            && self.ref_pos.len() == p.pos.len()
            && self.radius.as_slice() == p.radius
            && self.start.len() > 1
            && p.pos
                .par_iter()
                .zip(self.ref_pos.par_iter())
                .with_min_len(4096)
                .all(|(a, b)| (a - b).norm_squared() <= self.margin * self.margin)
    }

    fn build(&mut self, mesh: &Mesh, locator: &Locator, p: &ParticleView<'_>, circle: f64) {
        assert!(
            p.pos.len() < WHOLLY_INSIDE as usize,
            "more particles than the circle lists can index"
        );
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        // a third of the largest radius: the lists outlive many exchanges of a quasi-static rock model, and a
        // wider margin would only add candidates
        let margin = rmax / 3.0;
        let reach = circle + rmax + margin;
        let bins = Bins::new(p.pos, 0.5 * reach);
        // only the particles centred in the seepage domain: the denominator is the part of the circle inside the
        // domain, so the discs outside it (an O-grid inside the square assembly, the tunnel's hole) must not add
        // their solid to it
        let in_domain: Vec<bool> = p.pos.par_iter().map(|&x| locator.locate(x).is_some()).collect();
        let per_cell: Vec<Vec<u32>> = (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let centre = mesh.cell_centres[c];
                let mut v = vec![];
                bins.near(centre, reach, |k| {
                    if !in_domain[k] {
                        return;
                    }
                    let d = (p.pos[k] - centre).norm();
                    let r = p.radius[k];
                    if d + margin <= circle - r {
                        v.push(k as u32 | WHOLLY_INSIDE);
                    } else if d - margin < circle + r {
                        v.push(k as u32);
                    }
                });
                v.sort_unstable_by_key(|e| e & !WHOLLY_INSIDE);
                v
            })
            .collect();
        self.start.clear();
        self.start.push(0);
        self.items.clear();
        for v in per_cell {
            self.items.extend_from_slice(&v);
            self.start.push(self.items.len());
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(p.pos);
        self.radius.clear();
        self.radius.extend_from_slice(p.radius);
        self.circle = circle;
        self.margin = margin;
        self.builds += 1;
    }

    /// Solid area, area-weighted velocity and installed/intact bonds of the particles centred in the circle,
    /// per cell; particles centred outside the seepage domain count in no circle.
    fn sums(
        &mut self,
        mesh: &Mesh,
        locator: &Locator,
        p: &ParticleView<'_>,
        circle: f64,
    ) -> Vec<(f64, Vec2, f64, f64)> {
        if !self.valid(p, circle) {
            self.build(mesh, locator, p, circle);
        }
        (0..mesh.n_cells())
            .into_par_iter()
            .map(|c| {
                let centre = mesh.cell_centres[c];
                let (mut s, mut u, mut n0, mut n1) = (0.0, Vec2::zeros(), 0.0, 0.0);
                for &e in &self.items[self.start[c]..self.start[c + 1]] {
                    let k = (e & !WHOLLY_INSIDE) as usize;
                    let r = p.radius[k];
                    let centred = if e & WHOLLY_INSIDE != 0 {
                        // the value circle_intersection returns for a disc inside the circle
                        let a = PI * r * r;
                        s += a;
                        u += p.vel[k] * a;
                        true
                    } else {
                        let d2 = (p.pos[k] - centre).norm_squared();
                        let reach = circle + r;
                        if d2 >= reach * reach {
                            continue;
                        }
                        let d = d2.sqrt();
                        let a = circle_intersection(circle, r, d);
                        if a > 0.0 {
                            s += a;
                            u += p.vel[k] * a;
                        }
                        d <= circle
                    };
                    if centred {
                        n0 += p.bonds0[k] as f64;
                        n1 += p.bonds[k] as f64;
                    }
                }
                (s, u, n0, n1)
            })
            .collect()
    }
}

/// Map the particles to cell fields. `circle_areas`: for the circle model, the part of each circle inside the
/// domain ([`circle_domain_areas`]); None counts the whole circle.
pub fn map_particles(
    mesh: &Mesh,
    locator: &Locator,
    model: &VoidFraction,
    p: ParticleView<'_>,
    circle_areas: Option<&[f64]>,
) -> CellFields {
    map_particles_with(mesh, locator, model, p, circle_areas, &mut CircleLists::default())
}

/// [`map_particles`] with circle lists kept by the caller between calls (a coupler keeps them between exchanges).
pub fn map_particles_with(
    mesh: &Mesh,
    locator: &Locator,
    model: &VoidFraction,
    p: ParticleView<'_>,
    circle_areas: Option<&[f64]>,
    lists: &mut CircleLists,
) -> CellFields {
    let nc = mesh.n_cells();
    let mut solid = vec![0.0f64; nc];
    let mut b0 = vec![0.0f64; nc];
    let mut b1 = vec![0.0f64; nc];
    let mut us = vec![Vec2::zeros(); nc];
    let area_of = |k: usize| -> f64 { PI * p.radius[k] * p.radius[k] };
    let denom: Vec<f64>;
    match model {
        VoidFraction::Circle { radius } => {
            for (c, (s, u, n0, n1)) in lists.sums(mesh, locator, &p, *radius).into_iter().enumerate() {
                solid[c] = s;
                us[c] = u;
                b0[c] = n0;
                b1[c] = n1;
            }
            denom = match circle_areas {
                Some(a) => a.to_vec(),
                None => vec![PI * radius * radius; nc],
            };
        }
        VoidFraction::Divided => {
            let parts = divided_parts();
            for k in 0..p.pos.len() {
                let w = area_of(k) / parts.len() as f64;
                let mut home = None;
                for (m, &(f, ang)) in parts.iter().enumerate() {
                    let q = p.pos[k] + Vec2::new(ang.cos(), ang.sin()) * (f * p.radius[k]);
                    if let Some(c) = locator.locate(q) {
                        solid[c] += w;
                        us[c] += p.vel[k] * w;
                        if m == 0 {
                            home = Some(c);
                        }
                    }
                }
                if let Some(c) = home {
                    b0[c] += p.bonds0[k] as f64;
                    b1[c] += p.bonds[k] as f64;
                }
            }
            denom = (0..nc).map(|c| mesh.cell_volumes[c] / mesh.thickness).collect();
        }
    }
    let porosity = (0..nc).map(|c| 1.0 - solid[c] / denom[c]).collect();
    let damage = (0..nc)
        .map(|c| if b0[c] > 0.0 { 1.0 - b1[c] / b0[c] } else { 0.0 })
        .collect();
    let us = (0..nc)
        .map(|c| {
            if solid[c] > 0.0 {
                us[c] / solid[c]
            } else {
                Vec2::zeros()
            }
        })
        .collect();
    CellFields { porosity, damage, us }
}

/// How cell fields become particle forces (CFDEM `forceModels`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ForceModel {
    /// The study's seepage force F = −V_p ∇p/(1−ε), p = ρ_f g h the pore pressure.
    Seepage,
    /// Di Felice drag from the relative velocity (the study's C = (0.63 + 4.8/√Re_p)², χ = 3.7 −
    /// 0.65 exp(−(1.5 − log10 Re)²/2)), per unit solid volume of the equivalent sphere, times the disc volume.
    DiFelice,
    /// CFDEM's `GidaspowDrag` (Ergun below ε = 0.8, Wen & Yu above): β = 150 φν ρ/(ε d²) + 1.75 ρ|U_r|/d, or
    /// ¾ ρ ε C_d|U_r| ε^(−2.65)/d with C_d = 24/Re (1 + 0.15 Re^0.687); F = V_p β U_r.
    ErgunWenYu,
    /// CFDEM's `KochHillDrag`: F0(φ), F3(φ), F = ε(F0 + ½F3 Re), β = 18 ν ρ ε F/d²; F = V_p β U_r.
    KochHill,
}

/// The drag coefficient β (kg/(m³·s)) per unit particle volume of the named drag laws, with φ = 1 − ε,
/// Re = ε d |U_r| ρ/μ (CFDEM's forms, dem-models.md §3.5).
pub fn drag_beta(model: &ForceModel, eps: f64, d: f64, speed: f64, rho: f64, mu: f64) -> f64 {
    let nu = mu / rho;
    let phi = 1.0 - eps;
    let re = eps * d * speed / nu;
    match model {
        ForceModel::ErgunWenYu => {
            if eps > 0.8 {
                let cd_ur = if re > 0.0 {
                    24.0 * nu / (d * eps) * (1.0 + 0.15 * re.powf(0.687))
                } else {
                    24.0 * nu / (d * eps)
                };
                0.75 * rho * eps * cd_ur / (d * eps.powf(2.65))
            } else {
                150.0 * phi * nu * rho / (eps * d * d) + 1.75 * speed * rho / d
            }
        }
        ForceModel::KochHill => {
            let f0 = if phi < 0.4 {
                (1.0 + 3.0 * (phi / 2.0).sqrt() + 135.0 / 64.0 * phi * phi.max(1e-300).ln() + 16.14 * phi)
                    / (1.0 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi.powi(3))
            } else {
                10.0 * phi / eps.powi(3)
            };
            let f3 = 0.0673 + 0.212 * phi + 0.0232 / eps.powi(5);
            let f = eps * (f0 + 0.5 * f3 * re);
            18.0 * nu * rho * eps * f / (d * d)
        }
        _ => 0.0,
    }
}

/// n × n discs of radius r touching on a square lattice (spacing 2r) from the origin: porosity 1 − π/4
/// everywhere, the regular packing the mapping is verified on. Returns (centres, radii).
pub fn square_packing(n: usize, r: f64) -> (Vec<Vec2>, Vec<f64>) {
    let mut pos = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            pos.push(Vec2::new((2 * i + 1) as f64 * r, (2 * j + 1) as f64 * r));
        }
    }
    (pos, vec![r; n * n])
}

/// Interpolate a cell field to a point: inverse-distance weights over the containing cell and its face
/// neighbours (the containing cell alone when the point sits on its centre).
pub fn interpolate(mesh: &Mesh, cell: usize, field: &[Vec2], p: Vec2) -> Vec2 {
    let mut sum = Vec2::zeros();
    let mut wsum = 0.0;
    let mut add = |c: usize| {
        let d = (mesh.cell_centres[c] - p).norm();
        if d < 1e-12 {
            return true;
        }
        let w = 1.0 / d;
        sum += field[c] * w;
        wsum += w;
        false
    };
    if add(cell) {
        return field[cell];
    }
    for &f in mesh.cell_faces(cell) {
        let face = &mesh.faces[f];
        if let Some(nb) = face.neighbour {
            let other = if face.owner == cell { nb } else { face.owner };
            if add(other) {
                return field[other];
            }
        }
    }
    sum / wsum
}

/// Fluid properties the forces need.
#[derive(Clone, Copy, Debug)]
pub struct ForceInputs<'a> {
    pub rho: f64,
    pub mu: f64,
    pub g: f64,
    /// Head gradient per cell (∇h), Darcy velocity per cell, porosity per cell.
    pub grad_h: &'a [Vec2],
    pub darcy: &'a [Vec2],
    pub porosity: &'a [f64],
    /// ε is clamped to [eps_min, eps_max] inside the force laws.
    pub eps_min: f64,
    pub eps_max: f64,
}

/// One force per particle (N per metre of thickness in 2D); particles outside the mesh get none.
pub fn particle_forces(
    mesh: &Mesh,
    locator: &Locator,
    model: &ForceModel,
    p: ParticleView<'_>,
    fin: ForceInputs<'_>,
) -> Vec<Vec2> {
    particle_forces_with(mesh, locator, model, p, fin, &mut vec![])
}

/// [`particle_forces`] with each particle's cell kept by the caller between calls (`NO_CELL` where none): a
/// particle is looked for in its last cell first.
pub fn particle_forces_with(
    mesh: &Mesh,
    locator: &Locator,
    model: &ForceModel,
    p: ParticleView<'_>,
    fin: ForceInputs<'_>,
    cells: &mut Vec<u32>,
) -> Vec<Vec2> {
    cells.resize(p.pos.len(), NO_CELL);
    cells
        .par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(k, c)| *c = locator.locate_from(p.pos[k], *c));
    let cells = &*cells;
    (0..p.pos.len())
        .into_par_iter()
        .map(|k| {
            if cells[k] == NO_CELL {
                return Vec2::zeros();
            }
            let c = cells[k] as usize;
            let eps = fin.porosity[c].clamp(fin.eps_min, fin.eps_max);
            let vp = PI * p.radius[k] * p.radius[k];
            match model {
                ForceModel::Seepage => {
                    let gh = interpolate(mesh, c, fin.grad_h, p.pos[k]);
                    -(gh * (fin.rho * fin.g)) * (vp / (1.0 - eps))
                }
                ForceModel::ErgunWenYu | ForceModel::KochHill => {
                    let q = interpolate(mesh, c, fin.darcy, p.pos[k]);
                    let ur = q / eps - p.vel[k];
                    let beta = drag_beta(model, eps, 2.0 * p.radius[k], ur.norm(), fin.rho, fin.mu);
                    ur * (beta * vp)
                }
                ForceModel::DiFelice => {
                    let q = interpolate(mesh, c, fin.darcy, p.pos[k]);
                    let ur = q / eps - p.vel[k];
                    let speed = ur.norm();
                    if speed == 0.0 {
                        return Vec2::zeros();
                    }
                    let d = 2.0 * p.radius[k];
                    let re = fin.rho * d * eps * speed / fin.mu;
                    let cd = (0.63 + 4.8 / re.sqrt()).powi(2);
                    let chi = 3.7 - 0.65 * (-(1.5 - re.log10()).powi(2) / 2.0).exp();
                    // sphere of diameter d: F = ½ C_d ρ (πd²/4) |εU_r| εU_r ε^(−χ); per unit volume (πd³/6)
                    let f_sphere = 0.5 * cd * fin.rho * (PI * d * d / 4.0) * (eps * speed) * eps * eps.powf(-chi);
                    let per_volume = f_sphere / (PI * d * d * d / 6.0);
                    ur * (per_volume * vp / speed)
                }
            }
        })
        .collect()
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

    #[test]
    fn porosity_of_a_regular_packing_within_one_percent() {
        let r = 0.5e-3;
        let (pos, rad) = square_packing(100, r); // 0.1 m square
        let vel = vec![Vec2::new(1.0, -2.0); pos.len()];
        let b0 = vec![4u32; pos.len()];
        let b1: Vec<u32> = (0..pos.len()).map(|k| if k % 2 == 0 { 3 } else { 4 }).collect();
        let view = ParticleView {
            pos: &pos,
            radius: &rad,
            vel: &vel,
            bonds0: &b0,
            bonds: &b1,
        };
        let mesh = rectangle(0.1, 0.1, 10, 10).unwrap();
        let loc = Locator::new(&mesh);
        let want = 1.0 - PI / 4.0;
        // circles of 10 particle diameters: a smaller circle samples the lattice unevenly (a 4-diameter circle is
        // off by up to 3.6 % depending on where it sits, 8 diameters by 1 %)
        for model in [VoidFraction::Circle { radius: 0.01 }, VoidFraction::Divided] {
            let f = map_particles(&mesh, &loc, &model, view, None);
            for c in 0..mesh.n_cells() {
                let centre = mesh.cell_centres[c];
                let interior = centre.x > 0.01 && centre.x < 0.09 && centre.y > 0.01 && centre.y < 0.09;
                if interior || model == VoidFraction::Divided {
                    assert!(
                        ((f.porosity[c] - want) / want).abs() < 0.01,
                        "{model:?} cell {c}: {}",
                        f.porosity[c]
                    );
                }
                assert!((f.us[c] - Vec2::new(1.0, -2.0)).norm() < 1e-9);
                // damage: every other particle lost one of its four bonds → D = 1/8 (2 %)
                if interior {
                    assert!((f.damage[c] - 0.125).abs() < 0.02 * 0.125, "{}", f.damage[c]);
                }
            }
        }
    }

    /// Kept circle lists give bit for bit what a fresh mapping gives, through small moves (no rebuild), a move
    /// past the margin (rebuild) and a deletion (rebuild).
    #[test]
    fn kept_circle_lists_map_as_a_fresh_mapping() {
        let (mut pos, mut rad) = square_packing(60, 0.8e-3);
        for (k, r) in rad.iter_mut().enumerate() {
            *r *= 0.8 + 0.2 * ((k * 7919) % 101) as f64 / 100.0;
        }
        let vel: Vec<Vec2> = (0..pos.len()).map(|k| Vec2::new(k as f64, 1.0)).collect();
        let b0 = vec![4u32; pos.len()];
        let b1: Vec<u32> = (0..pos.len()).map(|k| (k % 5) as u32).collect();
        let mesh = rectangle(0.096, 0.096, 12, 12).unwrap();
        let loc = Locator::new(&mesh);
        let model = VoidFraction::Circle { radius: 0.006 };
        let mut lists = CircleLists::default();
        let check = |pos: &[Vec2], rad: &[f64], vel: &[Vec2], b0: &[u32], b1: &[u32], lists: &mut CircleLists| {
            let view = ParticleView {
                pos,
                radius: rad,
                vel,
                bonds0: b0,
                bonds: b1,
            };
            let kept = map_particles_with(&mesh, &loc, &model, view, None, lists);
            let fresh = map_particles(&mesh, &loc, &model, view, None);
            assert_eq!(kept.porosity, fresh.porosity);
            assert_eq!(kept.damage, fresh.damage);
            assert_eq!(kept.us, fresh.us);
        };
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.builds, 1);
        // every particle moves a tenth of the smallest radius: the lists stay
        for (k, p) in pos.iter_mut().enumerate() {
            let a = k as f64;
            *p += Vec2::new(a.cos(), a.sin()) * 0.064e-3;
        }
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.builds, 1);
        // one particle jumps two diameters: rebuilt
        pos[1830] += Vec2::new(3.2e-3, -1.0e-3);
        check(&pos, &rad, &vel, &b0, &b1, &mut lists);
        assert_eq!(lists.builds, 2);
        // a deletion (excavation) renumbers the particles: rebuilt
        pos.remove(5);
        rad.remove(5);
        check(&pos, &rad, &vel[1..], &b0[1..], &b1[1..], &mut lists);
        assert_eq!(lists.builds, 3);
    }

    /// A packed bed under Ergun's pressure drop ΔP/L = 150 μ(1−ε)²U/(ε³d²) + 1.75 ρ(1−ε)U²/(ε³d) (U superficial):
    /// in the volume-averaged balance −ε∇p − β_G(u_f − u_s) = 0 (CFDEM model A), the drag per unit bed volume,
    /// (1−ε)·β·U_r with U_r = U/ε, carries the fluid's share ε·ΔP/L (the solid's share (1−ε)ΔP/L is the
    /// pressure-gradient force).
    #[test]
    fn ergun_drag_reproduces_the_ergun_pressure_drop() {
        let (eps, d, mu, rho) = (0.4, 1e-3, 1e-3, 1000.0);
        let u_sup = 1e-6;
        let ur = u_sup / eps;
        let beta = drag_beta(&ForceModel::ErgunWenYu, eps, d, ur, rho, mu);
        let per_bed_volume = (1.0 - eps) * beta * ur;
        let ergun = 150.0 * mu * (1.0 - eps).powi(2) * u_sup / (eps.powi(3) * d * d)
            + 1.75 * rho * (1.0 - eps) * u_sup * u_sup / (eps.powi(3) * d);
        assert!(
            ((per_bed_volume - eps * ergun) / ergun).abs() < 1e-6,
            "{per_bed_volume} vs ε·{ergun}"
        );
        // Koch–Hill in the same limit gives a drag of the same order (its own fit to lattice-Boltzmann data)
        let kh = drag_beta(&ForceModel::KochHill, eps, d, ur, rho, mu) * (1.0 - eps) * ur;
        assert!(kh > 0.3 * eps * ergun && kh < 3.0 * eps * ergun, "{kh} vs ε·{ergun}");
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

    #[test]
    fn locator_finds_every_cell_centre() {
        let mesh =
            crate::mesh::square_with_tunnel(0.05, 0.01, 8, 32, crate::mesh::RingPlacement::VerticesOnCircle).unwrap();
        let loc = Locator::new(&mesh);
        for c in 0..mesh.n_cells() {
            assert_eq!(loc.locate(mesh.cell_centres[c]), Some(c));
        }
        assert_eq!(loc.locate(Vec2::new(0.0, 0.0)), None, "inside the tunnel");
    }

    #[test]
    fn summed_seepage_force_equals_the_pressure_gradient_over_the_solid() {
        // uniform head gradient: the summed force is −∇p × (solid volume)/(1 − ε); with ε from the same
        // particles, (solid volume)/(1 − ε) = the cell volume they fill, so ΣF = −∇p × V_cells within 1 %.
        let r = 0.5e-3;
        let (pos, rad) = square_packing(100, r);
        let vel = vec![Vec2::zeros(); pos.len()];
        let b = vec![0u32; pos.len()];
        let view = ParticleView {
            pos: &pos,
            radius: &rad,
            vel: &vel,
            bonds0: &b,
            bonds: &b,
        };
        let mesh = rectangle(0.1, 0.1, 10, 10).unwrap();
        let loc = Locator::new(&mesh);
        let cells = map_particles(&mesh, &loc, &VoidFraction::Divided, view, None);
        let gh = vec![Vec2::new(0.3, -0.1); mesh.n_cells()];
        let q = vec![Vec2::zeros(); mesh.n_cells()];
        let fin = ForceInputs {
            rho: 1000.0,
            mu: 1e-3,
            g: 9.81,
            grad_h: &gh,
            darcy: &q,
            porosity: &cells.porosity,
            eps_min: 0.05,
            eps_max: 0.95,
        };
        let f = particle_forces(&mesh, &loc, &ForceModel::Seepage, view, fin);
        let total: Vec2 = f.iter().sum();
        let grad_p = Vec2::new(0.3, -0.1) * (1000.0 * 9.81);
        let solid: f64 = rad.iter().map(|r| PI * r * r).sum();
        let eps = 1.0 - PI / 4.0;
        let want = -grad_p * (solid / (1.0 - eps));
        assert!((total - want).norm() / want.norm() < 0.01, "{total} vs {want}");
    }
}
