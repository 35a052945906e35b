//! Which cell holds a point: [`Locator`] (bins of cell centres, then the cell shapes' test: `cells.rs`), and the
//! bin grid the `circle` model's particle lists use as well. One source for the plane and 3D meshes.

use super::cells::{component, CellShapes, ExchangeGeometry};
use crate::mesh::{FvVector, Mesh};

/// A uniform bin grid over points (2 or 3 components), for neighbour queries. The bins are numbered x
/// fastest, then y, then z.
pub(super) struct Bins<V: FvVector> {
    lo: [f64; 3],
    h: f64,
    n: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
    _v: std::marker::PhantomData<V>,
}

impl<V: FvVector> Bins<V> {
    pub(super) fn new(points: &[V], h: f64) -> Self {
        let d = V::DIM;
        let mut lo = [0.0f64; 3];
        let mut hi = [0.0f64; 3];
        if !points.is_empty() {
            for i in 0..d {
                lo[i] = f64::INFINITY;
                hi[i] = f64::NEG_INFINITY;
            }
            for p in points {
                for i in 0..d {
                    lo[i] = lo[i].min(p.get(i));
                    hi[i] = hi[i].max(p.get(i));
                }
            }
        }
        // at most 2^24 bins: 4096 a side in the plane, 256 in 3D
        let cap = if d == 2 { 4096 } else { 256 };
        let mut n = [1usize; 3];
        for i in 0..d {
            n[i] = (((hi[i] - lo[i]) / h) as usize + 1).min(cap);
        }
        let mut h = h;
        for i in 0..d {
            h = h.max((hi[i] - lo[i]) / n[i] as f64);
        }
        let mut bins = Bins {
            lo,
            h,
            n,
            start: vec![0usize; n[0] * n[1] * n[2] + 1],
            items: vec![0usize; points.len()],
            _v: std::marker::PhantomData,
        };
        for p in points {
            let b = bins.bin(p);
            bins.start[b + 1] += 1;
        }
        for k in 0..n[0] * n[1] * n[2] {
            bins.start[k + 1] += bins.start[k];
        }
        let mut fill = bins.start.clone();
        for (k, p) in points.iter().enumerate() {
            let b = bins.bin(p);
            bins.items[fill[b]] = k;
            fill[b] += 1;
        }
        bins
    }

    fn bin(&self, p: &V) -> usize {
        let mut b = 0;
        for i in (0..3).rev() {
            let k = (((component(p, i) - self.lo[i]) / self.h) as usize).min(self.n[i] - 1);
            b = b * self.n[i] + k;
        }
        b
    }

    fn items_of(&self, b: usize) -> &[usize] {
        &self.items[self.start[b]..self.start[b + 1]]
    }

    /// Items in the bins overlapping the square (cube) of half-width `r` around `c`.
    pub(super) fn near(&self, c: V, r: f64, mut f: impl FnMut(usize)) {
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for i in 0..V::DIM {
            lo[i] = ((c.get(i) - r - self.lo[i]) / self.h).floor().max(0.0) as usize;
            hi[i] = (((c.get(i) + r - self.lo[i]) / self.h).floor().max(0.0) as usize).min(self.n[i] - 1);
        }
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    for &item in self.items_of((k * self.n[1] + j) * self.n[0] + i) {
                        f(item);
                    }
                }
            }
        }
    }
}

/// No cell (a point outside the mesh) in [`Locator::locate_from`]'s answers.
pub const NO_CELL: u32 = u32::MAX;

/// Locates points in the cells of a mesh (bins of cell centres, then the cell shapes' test). It keeps its own
/// copy of the cell shapes, so a coupler can own it beside its solver.
pub struct Locator<M: ExchangeGeometry = Mesh> {
    shapes: M::Shapes,
    n_cells: usize,
    /// Each cell's face neighbours (CSR), in the order of its faces.
    adjacent_start: Vec<u32>,
    adjacent: Vec<u32>,
    bins: Bins<M::V>,
    reach: f64,
}

impl<M: ExchangeGeometry> Locator<M> {
    pub fn new(mesh: &M) -> Self {
        // bin the cell centres; a cell is found from any bin within its circumradius
        let shapes = mesh.shapes();
        let reach = shapes.reach();
        let centres: Vec<M::V> = (0..mesh.n_cells()).map(|c| mesh.cell_centre(c)).collect();
        let h = mesh.mean_cell_size().max(1e-300);
        let (mut adjacent_start, mut adjacent) = (vec![0u32], vec![]);
        for c in 0..mesh.n_cells() {
            for &f in mesh.faces_of(c) {
                if let Some(nb) = mesh.neighbour(f) {
                    let owner = mesh.owner(f);
                    adjacent.push(if owner == c { nb } else { owner } as u32);
                }
            }
            adjacent_start.push(adjacent.len() as u32);
        }
        Locator {
            shapes,
            n_cells: mesh.n_cells(),
            adjacent_start,
            adjacent,
            bins: Bins::new(&centres, h),
            reach,
        }
    }

    /// Whether cell `c` holds `p`.
    pub fn inside(&self, c: usize, p: M::V) -> bool {
        self.shapes.inside(c, p)
    }

    /// The cell containing `p` as a `u32` (`NO_CELL` outside the mesh), tried first in the cell `hint` (a
    /// particle's cell at the last exchange, a satellite point's particle's cell) and then in the hint's face
    /// neighbours, where a point that has left its cell almost always is.
    pub fn locate_from(&self, p: M::V, hint: u32) -> u32 {
        let h = hint as usize;
        if h < self.n_cells {
            if self.shapes.inside(h, p) {
                return hint;
            }
            let nb = &self.adjacent[self.adjacent_start[h] as usize..self.adjacent_start[h + 1] as usize];
            if let Some(&c) = nb.iter().find(|&&c| self.shapes.inside(c as usize, p)) {
                return c;
            }
        }
        self.locate(p).map(|c| c as u32).unwrap_or(NO_CELL)
    }

    /// The cell containing `p`, or None outside the mesh. The bins are searched in shells of growing
    /// (Chebyshev) distance from `p`'s bin and the search stops at the first cell that contains `p`: on a graded
    /// mesh the reach (the largest cell's circumradius) spans many bins of small cells, and the containing cell
    /// is almost always in the first shell.
    pub fn locate(&self, p: M::V) -> Option<usize> {
        let b = &self.bins;
        let d = <M::V as FvVector>::DIM;
        let mut at = [0i64; 3];
        let mut n = [1i64; 3];
        for i in 0..d {
            let x = ((p.get(i) - b.lo[i]) / b.h).floor();
            if !x.is_finite() {
                return None;
            }
            at[i] = x as i64;
            n[i] = b.n[i] as i64;
        }
        let kmax = (self.reach / b.h).ceil() as i64 + 1;
        let check = |i: i64, j: i64, k: i64| -> Option<usize> {
            if i < 0 || j < 0 || k < 0 || i >= n[0] || j >= n[1] || k >= n[2] {
                return None;
            }
            let bin = ((k * n[1] + j) * n[0] + i) as usize;
            b.items_of(bin).iter().copied().find(|&c| self.shapes.inside(c, p))
        };
        let [ip, jp, kp] = at;
        for s in 0..=kmax {
            // the shell of bins at Chebyshev distance s (only the part that can overlap the grid)
            if (0..d).any(|i| at[i] + s < 0 || at[i] - s >= n[i]) {
                continue;
            }
            if s == 0 {
                if let Some(c) = check(ip, jp, kp) {
                    return Some(c);
                }
                continue;
            }
            if d == 2 {
                // the ring: its rows, then the rest of its columns
                for i in (ip - s)..=(ip + s) {
                    for j in [jp - s, jp + s] {
                        if let Some(c) = check(i, j, 0) {
                            return Some(c);
                        }
                    }
                }
                for j in (jp - s + 1)..(jp + s) {
                    for i in [ip - s, ip + s] {
                        if let Some(c) = check(i, j, 0) {
                            return Some(c);
                        }
                    }
                }
            } else {
                for k in (kp - s)..=(kp + s) {
                    let cap = k == kp - s || k == kp + s;
                    for j in (jp - s)..=(jp + s) {
                        let side = cap || j == jp - s || j == jp + s;
                        let mut i = ip - s;
                        while i <= ip + s {
                            if let Some(c) = check(i, j, k) {
                                return Some(c);
                            }
                            // inside the shell's caps and sides every bin; elsewhere only the two ends
                            i += if side || i == ip + s { 1 } else { 2 * s };
                        }
                    }
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Vec2;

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

    /// Every cell tried.
    fn brute<M: ExchangeGeometry>(loc: &Locator<M>, p: M::V) -> bool {
        (0..loc.n_cells).any(|c| loc.inside(c, p))
    }

    #[test]
    fn a_point_is_found_exactly_where_some_cell_holds_it_in_holes_beyond_and_on_faces() {
        // the study's block with its tunnel, extruded: points in the hole, beyond the block, on faces and inside
        let plane = crate::mesh::square_with_tunnel(0.05, 0.01, 6, 32, crate::mesh::RingPlacement::FaceCentresOnCircle)
            .unwrap();
        let mesh = crate::mesh::extrude(&plane, 0.0, 0.02, 3, "back", "front").unwrap();
        let loc = Locator::new(&mesh);
        let plane_loc = Locator::new(&plane);
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..20_000 {
            let p = crate::mesh::Vec3::new(0.12 * rnd() - 0.06, 0.12 * rnd() - 0.06, 0.03 * rnd() - 0.005);
            let found = loc.locate(p);
            assert_eq!(found.is_some(), brute(&loc, p), "{p:?}");
            if let Some(c) = found {
                assert!(loc.inside(c, p));
                inside += 1;
            } else {
                outside += 1;
            }
            let q = Vec2::new(p.x, p.y);
            assert_eq!(plane_loc.locate(q).is_some(), brute(&plane_loc, q), "{q:?}");
        }
        assert!(inside > 1000 && outside > 1000, "{inside} in, {outside} out");
        // every face centre is in a cell (a point on a shared face is in both: one is found)
        for f in 0..mesh.n_faces() {
            assert!(loc.locate(mesh.face_centres[f]).is_some(), "face {f}");
        }
    }
}
