//! Which cell holds a point: [`Locator`] (bins of cell centres, then point-in-polygon), and the bin grid the
//! `circle` model's particle lists use as well.

use crate::mesh::{Mesh, Vec2};

/// A uniform bin grid over points, for neighbour queries.
pub(super) struct Bins {
    lo: Vec2,
    h: f64,
    nx: usize,
    ny: usize,
    start: Vec<usize>,
    items: Vec<usize>,
}

impl Bins {
    pub(super) fn new(points: &[Vec2], h: f64) -> Self {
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
    pub(super) fn near(&self, c: Vec2, r: f64, mut f: impl FnMut(usize)) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
