//! Neighbour search: a cell grid builds a Verlet list of pairs closer than r_i + r_j + skin; the list is rebuilt
//! when the largest displacement since the last build (plus wall travel) exceeds half the skin. Each pair carries
//! its contact state (shear history, bond), which is carried over by a sorted merge on every rebuild; pairs whose
//! state is live (an intact bond, an active contact) are never dropped.

use crate::dem::contact::PairState;
use crate::dem::math::{Dim, VecN};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Pair<D: Dim> {
    pub i: u32,
    pub j: u32,
    pub state: PairState<D>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct NeighborList<D: Dim> {
    pub skin: f64,
    /// Sorted by (i, j), i < j.
    pub pairs: Vec<Pair<D>>,
    /// Positions at the last build.
    pub ref_pos: Vec<D::V>,
    pub builds: u64,
    /// Pairs whose first particle is a: `i_start[a]..i_start[a + 1]` (the list is sorted by i). The index by
    /// second particle that the gather read (`j_start`, `j_adj`) went with the gather: the blocks add the second
    /// shares directly (checkpoints before format 4 hold it; `checkpoint::legacy` reads past it).
    pub i_start: Vec<u32>,
    /// The pair kernel's blocks (derived from the pairs; not in the checkpoint).
    #[serde(skip)]
    pub blocks: Blocks,
}

/// The particles in blocks of consecutive indices for the pair kernel: a block's pairs (i in the block, i < j)
/// write their second particle directly when it lies in the block or the next; the few that reach further are
/// the far pairs, whose second shares are added after the blocks, in pair order. Running the even blocks at once,
/// each odd one after both its even neighbours, no two running blocks write one particle, and every particle's
/// sum is formed in an order fixed by the blocks alone (the even block's share before the odd one's), so the
/// results are the same for any thread count.
#[derive(Clone, Debug, Default)]
pub struct Blocks {
    /// Block b holds particles `start[b]..start[b + 1]`.
    pub start: Vec<u32>,
    /// The far pairs (their indices, increasing): i in block b, j at or beyond block b + 2.
    pub far: Vec<u32>,
    /// Block b's far pairs are `far[far_start[b]..far_start[b + 1]]`.
    pub far_start: Vec<u32>,
}

/// The smallest block: large enough that a block's loop dwarfs the scheduling of its task.
pub const MIN_BLOCK: usize = 512;

impl Blocks {
    /// The bytes the blocks hold allocated (`heap`).
    pub fn heap_bytes(&self) -> usize {
        let Blocks { start, far, far_start } = self;
        crate::dem::heap::vec(start) + crate::dem::heap::vec(far) + crate::dem::heap::vec(far_start)
    }

    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Blocks of one size for `n` particles whose pairs are `pairs` (sorted by i; particle a's are
    /// `i_start[a]..i_start[a + 1]`): the size is the reach j − i that 99.5 % of the particles' pairs stay within
    /// (at least `MIN_BLOCK`), so that few pairs are far once the particles are in spatial order.
    pub fn new<D: Dim>(n: usize, i_start: &[u32], pairs: &[Pair<D>]) -> Self {
        let reach_of = |a: usize| {
            pairs[i_start[a] as usize..i_start[a + 1] as usize]
                .iter()
                .map(|p| (p.j - p.i) as usize)
                .max()
        };
        let mut reach: Vec<usize> = (0..n).filter_map(reach_of).collect();
        let size = if reach.is_empty() {
            n.max(1)
        } else {
            let q = (reach.len() * 995 / 1000).min(reach.len() - 1);
            *reach.select_nth_unstable(q).1
        }
        .max(MIN_BLOCK);
        let mut start: Vec<u32> = (0..n).step_by(size).map(|a| a as u32).collect();
        start.push(n as u32);
        let mut far = vec![];
        let mut far_start = vec![0u32];
        for b in 0..start.len() - 1 {
            let limit = start.get(b + 2).copied().unwrap_or(u32::MAX);
            let (lo, hi) = (
                i_start[start[b] as usize] as usize,
                i_start[start[b + 1] as usize] as usize,
            );
            far.extend((lo..hi).filter(|&k| pairs[k].j >= limit).map(|k| k as u32));
            far_start.push(far.len() as u32);
        }
        Blocks { start, far, far_start }
    }
}

impl<D: Dim> NeighborList<D> {
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            pairs: vec![],
            ref_pos: vec![],
            builds: 0,
            i_start: vec![0],
            blocks: Blocks::default(),
        }
    }

    /// The bytes the list holds allocated (`heap`): the pairs with their states' bonds, the positions of the
    /// last build, the index and the blocks; every field, named so that a new one must be counted.
    pub fn heap_bytes(&self) -> usize {
        use crate::dem::heap::vec;
        let NeighborList {
            skin: _,
            pairs,
            ref_pos,
            builds: _,
            i_start,
            blocks,
        } = self;
        vec(pairs)
            + pairs.iter().map(|p| p.state.heap_bytes()).sum::<usize>()
            + vec(ref_pos)
            + vec(i_start)
            + blocks.heap_bytes()
    }

    /// Largest displacement since the last build.
    pub fn max_displacement(&self, pos: &[D::V]) -> f64 {
        if self.ref_pos.len() != pos.len() {
            return f64::INFINITY;
        }
        pos.par_iter()
            .zip(self.ref_pos.par_iter())
            .with_min_len(4096)
            .map(|(a, b)| (*a - *b).norm_sq())
            .reduce(|| 0.0, f64::max)
            .sqrt()
    }

    /// Rebuild the list; `extra` widens the cut-off (bond installation with a positive bond gap).
    pub fn build(&mut self, pos: &[D::V], radius: &[f64], extra: f64) {
        let n = pos.len();
        let cut_extra = self.skin + extra.max(0.0);
        let new_pairs = if n > 1 {
            candidate_pairs::<D>(pos, radius, cut_extra)
        } else {
            Vec::new()
        };
        self.merge(new_pairs);
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.builds += 1;
        self.build_adjacency(n);
    }

    /// Carry states from the old list into the new set of pairs; keep old live pairs not found again.
    fn merge(&mut self, new_pairs: Vec<(u32, u32)>) {
        let mut old = std::mem::take(&mut self.pairs).into_iter().peekable();
        let mut out = Vec::with_capacity(new_pairs.len() + 16);
        for (i, j) in new_pairs {
            while let Some(o) = old.next_if(|o| (o.i, o.j) < (i, j)) {
                if o.state.is_live() {
                    out.push(o);
                }
            }
            match old.next_if(|o| (o.i, o.j) == (i, j)) {
                Some(o) => out.push(o),
                None => out.push(Pair {
                    i,
                    j,
                    state: PairState::default(),
                }),
            }
        }
        out.extend(old.filter(|p| p.state.is_live()));
        self.pairs = out;
    }

    /// The pair index by first particle (`i_start`) and the blocks, for `n` particles.
    pub fn build_adjacency(&mut self, n: usize) {
        self.i_start = first_particle_index(&self.pairs, n);
        self.build_blocks(n);
    }

    /// The pair kernel's blocks for `n` particles (after a build, a renumbering or a load).
    pub fn build_blocks(&mut self, n: usize) {
        if self.i_start.len() != n + 1 {
            // a list not built for these particles yet (a loaded world before its first build): the build makes them
            self.blocks = Blocks::default();
            return;
        }
        self.blocks = Blocks::new(n, &self.i_start, &self.pairs);
    }

    /// Follow a renumbering of the particles (`new_of[old]`): each pair gets its particles' new indices, the
    /// lower one first (a swapped pair's state is reversed: `PairState::reverse`), the list sorted again.
    pub fn renumber(&mut self, new_of: &[u32]) {
        self.pairs.par_iter_mut().for_each(|p| {
            let (i, j) = (new_of[p.i as usize], new_of[p.j as usize]);
            if i < j {
                (p.i, p.j) = (i, j);
            } else {
                (p.i, p.j) = (j, i);
                p.state.reverse();
            }
        });
        self.pairs.par_sort_unstable_by_key(|p| (p.i, p.j));
        self.ref_pos.clear();
        self.build_adjacency(new_of.len());
    }

    /// Renumber after particles were deleted: pairs with a removed particle are dropped.
    pub fn remap(&mut self, map: &[Option<usize>]) {
        self.pairs
            .retain(|p| map[p.i as usize].is_some() && map[p.j as usize].is_some());
        for p in &mut self.pairs {
            p.i = map[p.i as usize].unwrap() as u32;
            p.j = map[p.j as usize].unwrap() as u32;
        }
        self.ref_pos.clear();
        let n = map.iter().filter(|m| m.is_some()).count();
        self.build_adjacency(n);
    }
}

/// The index of pairs sorted by first particle: particle a's are `start[a]..start[a + 1]` (`n + 1` entries).
pub fn first_particle_index<D: Dim>(pairs: &[Pair<D>], n: usize) -> Vec<u32> {
    let mut start = vec![0u32; n + 1];
    for p in pairs {
        start[p.i as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    start
}

/// The cell grid of one build: cells of side `h` (at least the largest cut-off) from the particles' lower corner,
/// `dims` cells along each axis (1 along the axes a 2D run lacks).
struct Grid<D: Dim> {
    lo: D::V,
    h: f64,
    dims: [usize; 3],
}

impl<D: Dim> Grid<D> {
    /// The grid over `pos` with cells of side `h`, widened until there are at most ~2 cells per particle (sparse
    /// or spread-out sets).
    fn new(pos: &[D::V], mut h: f64) -> Self {
        let mut lo = pos[0];
        let mut hi = pos[0];
        for p in pos {
            for k in 0..D::N {
                lo.set(k, lo.get(k).min(p.get(k)));
                hi.set(k, hi.get(k).max(p.get(k)));
            }
        }
        let cells_for = |h: f64| -> f64 { (0..D::N).map(|k| ((hi.get(k) - lo.get(k)) / h).floor() + 1.0).product() };
        while cells_for(h) > 2.0 * pos.len() as f64 + 64.0 {
            h *= 1.5;
        }
        let mut dims = [1usize; 3];
        for (k, d) in dims.iter_mut().enumerate().take(D::N) {
            *d = ((hi.get(k) - lo.get(k)) / h).floor() as usize + 1;
        }
        Grid { lo, h, dims }
    }

    /// The cell (per axis) holding point p.
    #[inline]
    fn cell_of(&self, p: &D::V) -> [usize; 3] {
        let mut c = [0usize; 3];
        for (k, ck) in c.iter_mut().enumerate().take(D::N) {
            *ck = (((p.get(k) - self.lo.get(k)) / self.h) as usize).min(self.dims[k] - 1);
        }
        c
    }

    /// A cell's flat index (the first axis fastest).
    #[inline]
    fn flat(&self, c: &[usize; 3]) -> usize {
        let mut f = 0;
        for k in (0..D::N).rev() {
            f = f * self.dims[k] + c[k];
        }
        f
    }

    /// The particles binned by cell (a counting sort): cell c holds `order[start[c]..start[c + 1]]`, in index
    /// order.
    fn bin(&self, pos: &[D::V]) -> (Vec<u32>, Vec<u32>) {
        let ncell: usize = self.dims[..D::N].iter().product();
        let cell: Vec<usize> = pos.iter().map(|p| self.flat(&self.cell_of(p))).collect();
        let mut start = vec![0u32; ncell + 1];
        for &c in &cell {
            start[c + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; pos.len()];
        for (i, &c) in cell.iter().enumerate() {
            order[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        (start, order)
    }

    /// The neighbour cell of `c` at offset `off`, if inside the grid.
    #[inline]
    fn shifted(&self, c: &[usize; 3], off: &[i64]) -> Option<[usize; 3]> {
        let mut out = [0usize; 3];
        for k in 0..D::N {
            let v = c[k] as i64 + off[k];
            if v < 0 || v >= self.dims[k] as i64 {
                return None;
            }
            out[k] = v as usize;
        }
        Some(out)
    }
}

/// The particles in spatial order (`order[new] = old`), as LAMMPS' `atom_modify sort` does: by cells of the
/// neighbour grid's size, the axis with the most cells slowest, so that a particle's neighbours lie within about
/// one slab of cells of it in the order (the pair kernel's blocks need that reach: `Blocks`), and its neighbours'
/// data near its own in memory. Within a cell, the old order (a stable sort: the same order for any thread
/// count).
pub fn spatial_order<D: Dim>(pos: &[D::V], radius: &[f64], skin: f64) -> Vec<u32> {
    if pos.is_empty() {
        return vec![];
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let grid = Grid::<D>::new(pos, 2.0 * rmax + skin);
    // axes from the fewest cells (fastest) to the most (slowest); ties by axis
    let mut axes: Vec<usize> = (0..D::N).collect();
    axes.sort_by_key(|&k| (grid.dims[k], k));
    let key = |p: &D::V| {
        let c = grid.cell_of(p);
        axes.iter().rev().fold(0usize, |f, &k| f * grid.dims[k] + c[k])
    };
    let mut keyed: Vec<(usize, u32)> = pos.par_iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The 3^N cell offsets of a stencil (the cell itself and its neighbours), the last axis slowest.
fn stencil(n: usize) -> Vec<Vec<i64>> {
    let mut o = vec![vec![]];
    for _ in 0..n {
        o = o
            .into_iter()
            .flat_map(|v| {
                (-1i64..=1).map(move |d| {
                    let mut w = v.clone();
                    w.push(d);
                    w
                })
            })
            .collect();
    }
    o
}

/// Every pair (i < j) closer than r_i + r_j + `cut_extra`, sorted by (i, j).
fn candidate_pairs<D: Dim>(pos: &[D::V], radius: &[f64], cut_extra: f64) -> Vec<(u32, u32)> {
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let grid = Grid::<D>::new(pos, 2.0 * rmax + cut_extra);
    let (start, order) = grid.bin(pos);
    let offsets = stencil(D::N);
    let chunks: Vec<Vec<(u32, u32)>> = (0..pos.len())
        .into_par_iter()
        .with_min_len(1024)
        .fold(Vec::new, |mut acc: Vec<(u32, u32)>, i| {
            let ci = grid.cell_of(&pos[i]);
            for c in offsets.iter().filter_map(|off| grid.shifted(&ci, off)) {
                let f = grid.flat(&c);
                for &j in &order[start[f] as usize..start[f + 1] as usize] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let cut = radius[i] + radius[j] + cut_extra;
                    if (pos[j] - pos[i]).norm_sq() < cut * cut {
                        acc.push((i as u32, j as u32));
                    }
                }
            }
            acc
        })
        .collect();
    // Fold boundaries depend on scheduling, but each particle's pairs stay together and the global sort below
    // fixes the order.
    let mut pairs: Vec<(u32, u32)> = chunks.into_iter().flatten().collect();
    pairs.par_sort_unstable();
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::math::{Vec2, D2};

    fn brute(pos: &[Vec2], r: &[f64], skin: f64) -> Vec<(u32, u32)> {
        let mut v = vec![];
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let c = r[i] + r[j] + skin;
                if (pos[j] - pos[i]).norm_squared() < c * c {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    #[test]
    fn grid_finds_the_same_pairs_as_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let pos: Vec<Vec2> = (0..800)
            .map(|_| Vec2::new(rng.gen::<f64>(), rng.gen::<f64>() * 0.5))
            .collect();
        let r: Vec<f64> = (0..800).map(|_| 0.01 + 0.01 * rng.gen::<f64>()).collect();
        let mut nl = NeighborList::<D2>::new(0.005);
        nl.build(&pos, &r, 0.0);
        let got: Vec<(u32, u32)> = nl.pairs.iter().map(|p| (p.i, p.j)).collect();
        assert_eq!(got, brute(&pos, &r, 0.005));
        // each pair is listed once, under its first particle
        assert_eq!(*nl.i_start.last().unwrap() as usize, got.len());
        for (a, w) in nl.i_start.windows(2).enumerate() {
            assert!(nl.pairs[w[0] as usize..w[1] as usize].iter().all(|p| p.i as usize == a));
        }
    }

    /// A loaded world whose list was never built for its particles (i_start of another length) gets no blocks
    /// until its first build, instead of indexing past the index.
    #[test]
    fn blocks_of_a_list_not_built_for_the_particles_are_empty() {
        let mut nl = NeighborList::<D2>::new(0.001);
        nl.build_blocks(5);
        assert!(nl.blocks.is_empty());
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(0.019, 0.0)];
        nl.build(&pos, &[0.01, 0.01], 0.0);
        assert_eq!(nl.blocks.start, vec![0, 2]);
        assert!(nl.blocks.far.is_empty());
    }

    /// The list's heap is counted from its allocations: a bond adds its boxed state's malloc chunk (48 B in 2D).
    #[test]
    fn a_bond_counts_its_heap_chunk() {
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(0.019, 0.0)];
        let mut nl = NeighborList::<D2>::new(0.002);
        nl.build(&pos, &[0.01, 0.01], 0.0);
        let unbonded = nl.heap_bytes();
        assert!(unbonded >= nl.pairs.capacity() * std::mem::size_of::<Pair<D2>>() + 2 * 16);
        nl.pairs[0].state.bond = Some(Box::default());
        assert_eq!(nl.heap_bytes(), unbonded + 48);
    }

    #[test]
    fn contact_state_survives_rebuild() {
        let pos = vec![Vec2::new(0.0, 0.0), Vec2::new(0.019, 0.0), Vec2::new(0.5, 0.0)];
        let r = vec![0.01; 3];
        let mut nl = NeighborList::<D2>::new(0.002);
        nl.build(&pos, &r, 0.0);
        assert_eq!(nl.pairs.len(), 1);
        nl.pairs[0].state.fs = Vec2::new(1.5, -2.0);
        nl.pairs[0].state.active = true;
        nl.build(&pos, &r, 0.0);
        assert_eq!(nl.pairs[0].state.fs, Vec2::new(1.5, -2.0));
        // a bonded pair pulled beyond the cut-off is kept
        nl.pairs[0].state.bond = Some(Box::default());
        let far = vec![Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0), Vec2::new(0.5, 0.0)];
        nl.build(&far, &r, 0.0);
        assert_eq!(nl.pairs.len(), 1);
        assert_eq!(nl.pairs[0].state.fs, Vec2::new(1.5, -2.0));
    }
}
