//! Partition: a Verlet pair list built from a cell list (docs/model.md, "State", O(N) per rebuild).
//!
//! A pair (i, j) is listed when, at the build, |r_ij| < R_i + R_j + skin. Between builds each
//! bubble's *drift* is bounded by s = max|r − r_build| + max(0, R − R_build) over bubbles
//! plus the affine motion of a shrinking box; the list stays exact while 2 s ≤ skin, because
//! a pair can only come into contact after its centres approach, or its radii grow, by
//! more than the skin. Radii growth counts: gas exchange creates contacts without motion.
//! Cells follow the largest bubble: their size is ≥ 2 R_max + skin at every build.
//! Allocation (`new`) is separate from update (`ensure`); updates reuse the buffers.

use super::simd::Exec;
use super::space::PeriodicBox;

/// One listed pair with the periodic image that joins them at build time:
/// the separation r_i − r_j is `pos[i] − pos[j] + (sx Lx, sy Ly)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pair {
    pub i: u32,
    pub j: u32,
    pub sx: f32,
    pub sy: f32,
}

impl Pair {
    /// The separation r_i − r_j of this pair (docs/model.md, "State") for positions as they are now.
    #[inline]
    pub fn separation(&self, pos: &[[f64; 2]], bx: &PeriodicBox) -> [f64; 2] {
        let (i, j) = (self.i as usize, self.j as usize);
        [
            pos[i][0] - pos[j][0] + self.sx as f64 * bx.lx,
            pos[i][1] - pos[j][1] + self.sy as f64 * bx.ly,
        ]
    }
}

/// Serialized with its pair order and reference state (not its build scratch): the order of
/// the pairs is the order of the force sums, so a resumed run needs it to stay bit-identical.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighbourList {
    pub pairs: Vec<Pair>,
    /// Absolute skin (a length).
    pub skin: f64,
    ref_pos: Vec<[f64; 2]>,
    ref_radius: Vec<f64>,
    ref_box: Option<PeriodicBox>,
    /// Cutoff 2 R_max + skin at the last build.
    ref_cut: f64,
    #[serde(skip)]
    cell_head: Vec<u32>,
    #[serde(skip)]
    cell_next: Vec<u32>,
    /// Scratch of a build: positions wrapped into the box, and how many box lengths
    /// each was moved by (so that pairs need no rounding).
    #[serde(skip)]
    wrapped: Vec<[f64; 2]>,
    #[serde(skip)]
    image: Vec<[f64; 2]>,
    /// The same pairs gathered per bubble for the vectorised kernels (derived: kept only
    /// when asked for, rebuilt with the list and after a resume).
    #[serde(skip)]
    gathered: Gathered,
    #[serde(skip)]
    gathering: bool,
    /// How the validity check and the rebuild's pair search run (never what they give).
    #[serde(skip)]
    exec: Exec,
    /// Scratch of a threaded rebuild: the pairs found in each band of cell rows.
    #[serde(skip)]
    bands: Vec<Vec<Pair>>,
    pub builds: u64,
}

const NONE: u32 = u32::MAX;

/// The list cannot be built: the box is smaller than twice the interaction cutoff.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("box {lx:.4} × {ly:.4} is smaller than twice the neighbour cutoff {cut:.4}")]
pub struct BoxTooSmall {
    pub lx: f64,
    pub ly: f64,
    pub cut: f64,
}

impl NeighbourList {
    pub fn new(skin: f64) -> Self {
        NeighbourList {
            skin,
            ..Default::default()
        }
    }

    /// Drop the list so that the next `ensure` rebuilds it (after bubbles were removed).
    pub fn invalidate(&mut self) {
        self.ref_box = None;
    }

    /// Follow the removal of bubbles (`new_index[old]` is the new index or `u32::MAX`):
    /// pairs of removed bubbles go, the others are renumbered. Removal creates no contact,
    /// and the survivors' growth from the redistributed gas is covered by the drift bound.
    pub fn follow_removal(&mut self, new_index: &[u32]) {
        if self.ref_box.is_none() || new_index.len() != self.ref_pos.len() {
            self.invalidate();
            return;
        }
        self.pairs.retain_mut(|p| {
            let (i, j) = (new_index[p.i as usize], new_index[p.j as usize]);
            p.i = i;
            p.j = j;
            i != NONE && j != NONE
        });
        let mut keep = 0;
        for (old, &new) in new_index.iter().enumerate() {
            if new != NONE {
                self.ref_pos[keep] = self.ref_pos[old];
                self.ref_radius[keep] = self.ref_radius[old];
                keep += 1;
            }
        }
        self.ref_pos.truncate(keep);
        self.ref_radius.truncate(keep);
        if self.gathering {
            self.gathered.build(keep, &self.pairs);
        }
    }

    /// Keep the pairs gathered per bubble as well (for `gather`'s vectorised kernels, whose
    /// table costs about 100 bytes per bubble); off by default and after a resume.
    pub fn set_gathered(&mut self, on: bool) {
        self.gathering = on;
        if !on {
            self.gathered = Gathered::default();
        } else if self.ref_box.is_some() {
            self.gathered.build(self.ref_pos.len(), &self.pairs);
        }
    }

    /// Serve kernels that run as `exec`: keep the gathered table when they are vectorised,
    /// and run the validity check and the rebuild's pair search on its pool when it has
    /// one (the list is the same either way).
    pub fn set_exec(&mut self, exec: Exec) {
        self.exec = exec;
        self.set_gathered(exec.vectorised);
    }

    /// The pairs gathered per bubble (valid after `ensure` or `build` once `set_gathered`).
    pub fn gathered(&self) -> &Gathered {
        &self.gathered
    }

    /// Whether the list is exact for this configuration (without rebuilding).
    pub fn is_valid(&self, pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> bool {
        let Some(rb) = self.ref_box else { return false };
        if pos.len() != self.ref_pos.len() {
            return false;
        }
        let n = pos.len();
        let (pos, radius, ref_pos, ref_radius) = (&pos[..n], &radius[..n], &self.ref_pos[..n], &self.ref_radius[..n]);
        let [d2max, grow] = self.exec.max_of(n, |k| {
            let dx = pos[k][0] - ref_pos[k][0] * (bx.lx / rb.lx);
            let dy = pos[k][1] - ref_pos[k][1] * (bx.ly / rb.ly);
            [dx * dx + dy * dy, radius[k] - ref_radius[k]]
        });
        // Affine compression moves a pair at distance ≤ cutoff by at most (1 − s) · cutoff.
        let shrink = (1.0 - (bx.lx / rb.lx).min(bx.ly / rb.ly)).max(0.0) * self.ref_cut;
        2.0 * (d2max.sqrt() + grow) + shrink <= self.skin
    }

    /// Rebuild when needed; returns whether it rebuilt.
    pub fn ensure(&mut self, pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> Result<bool, BoxTooSmall> {
        if self.is_valid(pos, radius, bx) {
            return Ok(false);
        }
        self.build(pos, radius, bx)?;
        Ok(true)
    }

    /// Build from scratch with a cell list of side ≥ 2 R_max + skin.
    /// Positions need not lie inside the box: each pair stores the image shift that joins
    /// the positions as they are, so the list stays valid while bubbles move continuously.
    pub fn build(&mut self, pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> Result<(), BoxTooSmall> {
        let [rmax] = self.exec.max_of(radius.len(), |k| [radius[k]]);
        let cut = 2.0 * rmax + self.skin;
        if 2.0 * cut > bx.lx.min(bx.ly) {
            return Err(BoxTooSmall {
                lx: bx.lx,
                ly: bx.ly,
                cut,
            });
        }
        self.pairs.clear();
        self.wrapped.clear();
        self.image.clear();
        for p in pos {
            let kx = (p[0] / bx.lx).floor();
            let ky = (p[1] / bx.ly).floor();
            let mut w = [p[0] - kx * bx.lx, p[1] - ky * bx.ly];
            let mut k = [kx, ky];
            // round-off can leave w == L: fold it back
            if w[0] >= bx.lx {
                w[0] -= bx.lx;
                k[0] += 1.0;
            }
            if w[1] >= bx.ly {
                w[1] -= bx.ly;
                k[1] += 1.0;
            }
            self.wrapped.push(w);
            self.image.push(k);
        }
        // cells at least as wide as the cutoff, but not more than about four per bubble: a
        // dilute box (a small phi_initial) would ask for more cells than memory holds, and
        // wider cells find the same pairs. A packing has far fewer cells than that (about
        // 0.2 N / φ), so its grid, and the order of its pairs, is the cutoff's.
        let (fx, fy) = ((bx.lx / cut).floor(), (bx.ly / cut).floor());
        let shrink = (fx * fy / (4.0 * pos.len() as f64 + 16.0)).sqrt().max(1.0);
        let ncx = ((fx / shrink).floor() as usize).max(1);
        let ncy = ((fy / shrink).floor() as usize).max(1);
        if ncx < 3 || ncy < 3 {
            self.build_brute(radius, bx);
        } else {
            self.build_cells(radius, bx, ncx, ncy);
        }
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.ref_radius.clear();
        self.ref_radius.extend_from_slice(radius);
        self.ref_box = Some(*bx);
        self.ref_cut = cut;
        if self.gathering {
            self.gathered.build(pos.len(), &self.pairs);
        }
        self.builds += 1;
        Ok(())
    }

    fn build_brute(&mut self, radius: &[f64], bx: &PeriodicBox) {
        let search = Search::new(&self.wrapped, &self.image, self.skin, radius, bx);
        for i in 0..radius.len() {
            for j in i + 1..radius.len() {
                search.try_pair(i, j, &mut self.pairs);
            }
        }
    }

    fn build_cells(&mut self, radius: &[f64], bx: &PeriodicBox, ncx: usize, ncy: usize) {
        let n = radius.len();
        self.cell_head.clear();
        self.cell_head.resize(ncx * ncy, NONE);
        self.cell_next.clear();
        self.cell_next.resize(n, NONE);
        let cell_of = |p: [f64; 2]| {
            let cx = ((p[0] / bx.lx * ncx as f64) as usize).min(ncx - 1);
            let cy = ((p[1] / bx.ly * ncy as f64) as usize).min(ncy - 1);
            cy * ncx + cx
        };
        // Insert in reverse so that each cell's chain runs in increasing index order.
        for k in (0..n).rev() {
            let c = cell_of(self.wrapped[k]);
            self.cell_next[k] = self.cell_head[c];
            self.cell_head[c] = k as u32;
        }
        let search = Search::new(&self.wrapped, &self.image, self.skin, radius, bx);
        let cells = Cells {
            head: &self.cell_head,
            next: &self.cell_next,
            ncx,
            ncy,
        };
        // Bands of cell rows searched apart and joined in row order: the list of the
        // serial search, in its order (the order of the force sums).
        if self
            .exec
            .bands(ncy, n, &mut self.bands, |rows, out| cells.search(&search, rows, out))
        {
            for band in &self.bands {
                self.pairs.extend_from_slice(band);
            }
        } else {
            cells.search(&search, 0..ncy, &mut self.pairs);
        }
    }
}

/// What a pair search reads: the wrapped positions and their image counts, the radii.
struct Search<'a> {
    wrapped: &'a [[f64; 2]],
    image: &'a [[f64; 2]],
    skin: f64,
    radius: &'a [f64],
    bx: &'a PeriodicBox,
}

impl<'a> Search<'a> {
    fn new(wrapped: &'a [[f64; 2]], image: &'a [[f64; 2]], skin: f64, radius: &'a [f64], bx: &'a PeriodicBox) -> Self {
        Search {
            wrapped,
            image,
            skin,
            radius,
            bx,
        }
    }

    /// Test one pair on the wrapped positions; the stored shift refers to the raw ones.
    #[inline(always)]
    fn try_pair(&self, i: usize, j: usize, out: &mut Vec<Pair>) {
        let (w, k, bx) = (self.wrapped, self.image, self.bx);
        let half = |d: f64, l: f64| {
            if d > 0.5 * l {
                -1.0
            } else if d < -0.5 * l {
                1.0
            } else {
                0.0
            }
        };
        let dx = w[i][0] - w[j][0];
        let dy = w[i][1] - w[j][1];
        let (hx, hy) = (half(dx, bx.lx), half(dy, bx.ly));
        let rx = dx + hx * bx.lx;
        let ry = dy + hy * bx.ly;
        let sx = hx - (k[i][0] - k[j][0]);
        let sy = hy - (k[i][1] - k[j][1]);
        let c = self.radius[i] + self.radius[j] + self.skin;
        if rx * rx + ry * ry < c * c {
            let (i, j) = (i as u32, j as u32);
            out.push(Pair {
                i,
                j,
                sx: sx as f32,
                sy: sy as f32,
            });
        }
    }
}

/// The cell list of a build: each cell's first bubble and each bubble's next in its cell.
struct Cells<'a> {
    head: &'a [u32],
    next: &'a [u32],
    ncx: usize,
    ncy: usize,
}

impl Cells<'_> {
    /// The pairs whose first bubble lies in these cell rows, row by row, cell by cell.
    fn search(&self, search: &Search<'_>, rows: std::ops::Range<usize>, out: &mut Vec<Pair>) {
        let (ncx, ncy) = (self.ncx, self.ncy);
        // Half stencil: self, E, NE, N, NW.
        const STENCIL: [(isize, isize); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];
        for cy in rows {
            for cx in 0..ncx {
                let c = cy * ncx + cx;
                let mut i = self.head[c];
                while i != NONE {
                    let mut j = self.next[i as usize];
                    while j != NONE {
                        search.try_pair(i as usize, j as usize, out);
                        j = self.next[j as usize];
                    }
                    for (ox, oy) in STENCIL {
                        let nx = (cx as isize + ox).rem_euclid(ncx as isize) as usize;
                        let ny = (cy as isize + oy).rem_euclid(ncy as isize) as usize;
                        let mut j = self.head[ny * ncx + nx];
                        while j != NONE {
                            search.try_pair(i as usize, j as usize, out);
                            j = self.next[j as usize];
                        }
                    }
                    i = self.next[i as usize];
                }
            }
        }
    }
}

/// All overlapping pairs by an O(N²) minimum-image search, as sorted (i < j) index pairs.
/// The independent reference for tests of the list.
pub fn brute_force_contacts(pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let [dx, dy] = bx.min_image(pos[i], pos[j]);
            let s = radius[i] + radius[j];
            if dx * dx + dy * dy < s * s {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

impl NeighbourList {
    /// Overlapping pairs according to the list, as sorted (i < j) index pairs.
    pub fn contacts(&self, pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> Vec<(u32, u32)> {
        let mut out: Vec<(u32, u32)> = self
            .pairs
            .iter()
            .filter(|p| {
                let [dx, dy] = p.separation(pos, bx);
                let s = radius[p.i as usize] + radius[p.j as usize];
                dx * dx + dy * dy < s * s
            })
            .map(|p| (p.i.min(p.j), p.i.max(p.j)))
            .collect();
        out.sort_unstable();
        out
    }
}

/// Bubbles per group: one lane each. Fixed whatever the machine (AVX2 runs it as two halves),
/// so that the table, and with it every result, is the same everywhere.
pub const LANES: usize = 8;

/// A padding slot: the bubble itself shifted by half a box in both directions, at distance
/// √(Lx² + Ly²)/2, farther than any contact since the box is at least twice the list's cutoff.
pub(super) const PAD_SHIFT: f32 = 0.5;

/// The gathered neighbour table of a half pair list (rebuilt with the list): each bubble's
/// neighbours in slots, [`LANES`] bubbles to a group, read by the kernels of gather.rs.
#[derive(Clone, Debug, Default)]
pub struct Gathered {
    pub(super) bubbles: usize,
    pub(super) pairs: usize,
    /// Slots of group g are `start[g]..start[g + 1]`, k-major: slot `start[g] + k LANES + ℓ`
    /// is the k-th neighbour of bubble `g LANES + ℓ`.
    pub(super) start: Vec<u32>,
    pub(super) nbr: Vec<u32>,
    /// Image shift of the neighbour in box lengths: the separation from it is
    /// `pos[b] − pos[nbr] + (sx Lx, sy Ly)`.
    pub(super) sx: Vec<f32>,
    pub(super) sy: Vec<f32>,
    degree: Vec<u32>,
}

impl Gathered {
    /// Bubbles the table was built for.
    pub fn bubbles(&self) -> usize {
        self.bubbles
    }

    /// Slots including padding (twice the listed pairs without padding).
    pub fn slots(&self) -> usize {
        self.nbr.len()
    }

    /// Build from a half pair list over `n` bubbles; each bubble's neighbours keep the
    /// order of `pairs`.
    pub fn build(&mut self, n: usize, pairs: &[Pair]) {
        assert!(2 * pairs.len() < u32::MAX as usize, "slots fit in 32 bits");
        self.bubbles = n;
        self.pairs = pairs.len();
        let groups = n.div_ceil(LANES);
        self.degree.clear();
        self.degree.resize(groups * LANES, 0);
        for p in pairs {
            self.degree[p.i as usize] += 1;
            self.degree[p.j as usize] += 1;
        }
        self.start.clear();
        self.start.push(0);
        let mut total = 0u32;
        for g in 0..groups {
            let longest = self.degree[g * LANES..(g + 1) * LANES]
                .iter()
                .copied()
                .max()
                .unwrap_or(0);
            total += longest * LANES as u32;
            self.start.push(total);
        }
        let total = total as usize;
        self.nbr.clear();
        self.nbr.resize(total, 0);
        self.sx.clear();
        self.sx.resize(total, PAD_SHIFT);
        self.sy.clear();
        self.sy.resize(total, PAD_SHIFT);
        for g in 0..groups {
            let slots = self.start[g] as usize..self.start[g + 1] as usize;
            for (s, nb) in slots.clone().zip(&mut self.nbr[slots]) {
                *nb = (g * LANES + s % LANES).min(n.saturating_sub(1)) as u32;
            }
        }
        // the degree array becomes each bubble's fill cursor
        self.degree.iter_mut().for_each(|d| *d = 0);
        for p in pairs {
            self.place(p.i as usize, p.j, p.sx, p.sy);
            self.place(p.j as usize, p.i, -p.sx, -p.sy);
        }
    }

    #[inline]
    fn place(&mut self, b: usize, other: u32, sx: f32, sy: f32) {
        let k = self.degree[b] as usize;
        self.degree[b] += 1;
        let s = self.start[b / LANES] as usize + k * LANES + b % LANES;
        self.nbr[s] = other;
        self.sx[s] = sx;
        self.sy[s] = sy;
    }

    pub(super) fn groups(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::prepare::{draw_radii, random_foam};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A list built, and checked, on pools of 2 and 3 threads is the serial one: the same
    /// pairs in the same order (the order of the force sums), and the same verdicts.
    #[test]
    fn the_list_on_threads_is_the_serial_list_pair_for_pair() {
        for (seed, n) in [(1u64, 300usize), (2, 5000), (3, 20_011)] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let radius = draw_radii(&mut rng, n, 1.0, 0.3);
            let foam = random_foam(&mut rng, radius, 0.9);
            let mut serial = NeighbourList::new(0.3);
            serial
                .build(&foam.pos, &foam.radius, &foam.bx)
                .expect("box large enough");
            assert!(serial.pairs.len() > n, "n = {n}: a dense list");
            // a small drift the list still covers, and a larger one it does not
            let moved = |d: f64| -> Vec<[f64; 2]> {
                foam.pos
                    .iter()
                    .enumerate()
                    .map(|(k, p)| [p[0] + d * ((k % 7) as f64 - 3.0) / 3.0, p[1]])
                    .collect()
            };
            let (near, far) = (moved(0.05), moved(0.4));
            for threads in [2, 3] {
                let mut list = NeighbourList::new(0.3);
                list.set_exec(Exec::with_threads(threads));
                list.build(&foam.pos, &foam.radius, &foam.bx).expect("box large enough");
                assert_eq!(list.pairs, serial.pairs, "n = {n} on {threads} threads");
                for p in [&near, &far] {
                    assert_eq!(
                        list.is_valid(p, &foam.radius, &foam.bx),
                        serial.is_valid(p, &foam.radius, &foam.bx),
                        "n = {n} on {threads} threads"
                    );
                }
                assert!(list.is_valid(&near, &foam.radius, &foam.bx));
                assert!(!list.is_valid(&far, &foam.radius, &foam.bx));
            }
        }
    }

    /// In a box so dilute that cells of the cutoff's width would outnumber the bubbles many
    /// times over (the smallest accepted `phi_initial`), the grid is capped and its wider
    /// cells still find every overlapping pair the brute-force search finds.
    #[test]
    fn a_capped_grid_of_a_dilute_box_finds_every_contact() {
        let n = 400;
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let radius = draw_radii(&mut rng, n, 1.0, 0.21);
        let mut foam = random_foam(&mut rng, radius, 1e-3);
        // pairs overlapping across every distance and direction, some across the boundary
        for k in (0..n).step_by(2) {
            let a = k as f64 * 0.7;
            let d = 0.3 + 1.5 * (k as f64 / n as f64);
            let q = [foam.pos[k][0] + d * a.cos(), foam.pos[k][1] + d * a.sin()];
            foam.pos[k + 1] = [q[0].rem_euclid(foam.bx.lx), q[1].rem_euclid(foam.bx.ly)];
        }
        let mut list = NeighbourList::new(0.3);
        list.build(&foam.pos, &foam.radius, &foam.bx).expect("box large enough");
        let rmax = foam.radius.iter().cloned().fold(0.0, f64::max);
        let cells = (foam.bx.lx / (2.0 * rmax + 0.3)).floor().powi(2);
        assert!(
            cells > 40.0 * n as f64,
            "the cap binds: {cells} cells of the cutoff's width"
        );
        let brute = brute_force_contacts(&foam.pos, &foam.radius, &foam.bx);
        assert!(brute.len() >= n / 4, "{} contacts", brute.len());
        assert_eq!(list.contacts(&foam.pos, &foam.radius, &foam.bx), brute);
    }
}
