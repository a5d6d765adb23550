//! The pair sums on several threads with each pair evaluated once, bit for bit the serial
//! loop's (`fused`, `energy::forces`).
//!
//! The half list is cut into chunks of consecutive pairs, one task each. A bubble all of
//! whose pairs lie in one chunk is that chunk's *own*: the task adds its terms in list
//! order into a sum that starts at +0.0, exactly as the serial loop does, so its sum has the
//! serial bits. A bubble with pairs in two chunks or more is *shared*: the tasks store the
//! terms of its pairs, and afterwards its sum is formed from them in list order, again as
//! the serial loop forms it. Only the pairs are divided, never a sum, so the bits depend
//! neither on the number of chunks nor on the threads. The list is ordered by cell rows
//! (`partition`), so the shared bubbles are the few rows where two chunks meet.
//!
//! A listed pair that does not overlap contributes nothing in the serial loop; here its
//! stored term is +0.0, which changes no sum that starts at +0.0 (no sum of such terms is
//! −0.0).

use super::partition::Pair;
use rayon::prelude::*;
use std::sync::Mutex;

/// `owner` of a bubble whose pairs lie in several chunks.
const SHARED: u32 = u32::MAX;
/// `owner` of a bubble without pairs (its sums are zero).
const ALONE: u32 = u32::MAX - 1;

/// Chunks per thread of the pool: a few, so that a thread slowed by the machine's other
/// work is balanced by the others, and few, since each meeting of two chunks adds shared
/// bubbles.
pub const CHUNKS_PER_THREAD: usize = 2;

/// Bubbles per task of the final pass (each bubble's sums written once).
const WRITE_BLOCK: usize = 4096;

/// The chunks of a half list and who owns which bubble's sums; rebuilt with the list.
#[derive(Debug, Default)]
pub struct Split {
    bubbles: usize,
    pairs: usize,
    /// Chunk c holds the pairs `bounds[c]..bounds[c + 1]`.
    bounds: Vec<usize>,
    /// Per bubble: the chunk that owns it, `SHARED` or `ALONE`.
    owner: Vec<u32>,
    /// Per bubble: its place among its chunk's own sums, or for a shared bubble its index
    /// in `shared_start`.
    slot: Vec<u32>,
    /// Per pair: where its terms go in its chunk's own sums, for i and for j (`SHARED`:
    /// stored instead), so that the tasks read one array in order.
    dest: Vec<[u32; 2]>,
    /// Chunk c's own sums are `own_start[c]..own_start[c + 1]` of the sums buffer.
    own_start: Vec<usize>,
    /// Chunk c's stored terms (its pairs with a shared end, in order) are
    /// `term_start[c]..term_start[c + 1]` of the terms buffer.
    term_start: Vec<usize>,
    /// Shared bubble k's terms, in list order: `entries[shared_start[k]..shared_start[k + 1]]`,
    /// each (stored term, whether the bubble is the pair's j).
    shared_start: Vec<usize>,
    entries: Vec<(u32, bool)>,
    /// The sums and terms buffers (f64, `T` per entry), kept between calls.
    scratch: Mutex<(Vec<f64>, Vec<f64>)>,
}

impl Clone for Split {
    fn clone(&self) -> Split {
        Split {
            bubbles: self.bubbles,
            pairs: self.pairs,
            bounds: self.bounds.clone(),
            owner: self.owner.clone(),
            slot: self.slot.clone(),
            dest: self.dest.clone(),
            own_start: self.own_start.clone(),
            term_start: self.term_start.clone(),
            shared_start: self.shared_start.clone(),
            entries: self.entries.clone(),
            scratch: Mutex::default(),
        }
    }
}

impl Split {
    /// Cut `pairs` over `n` bubbles into `chunks` chunks of nearly equal length.
    pub fn build(n: usize, pairs: &[Pair], chunks: usize) -> Split {
        let chunks = chunks.clamp(1, pairs.len().max(1));
        let bounds: Vec<usize> = (0..=chunks).map(|c| c * pairs.len() / chunks).collect();
        let (mut first, mut last) = (vec![u32::MAX; n], vec![0u32; n]);
        for c in 0..chunks {
            for p in &pairs[bounds[c]..bounds[c + 1]] {
                for b in [p.i as usize, p.j as usize] {
                    first[b] = first[b].min(c as u32);
                    last[b] = c as u32;
                }
            }
        }
        let mut owner = vec![ALONE; n];
        let mut slot = vec![0u32; n];
        let mut own_count = vec![0usize; chunks];
        let mut shared = 0u32;
        for b in 0..n {
            if first[b] == u32::MAX {
                continue;
            }
            if first[b] == last[b] {
                owner[b] = first[b];
                slot[b] = own_count[first[b] as usize] as u32;
                own_count[first[b] as usize] += 1;
            } else {
                owner[b] = SHARED;
                slot[b] = shared;
                shared += 1;
            }
        }
        let prefix = |counts: &[usize]| {
            let mut v = vec![0usize];
            v.extend(counts.iter().scan(0, |s, &c| {
                *s += c;
                Some(*s)
            }));
            v
        };
        let own_start = prefix(&own_count);
        // the stored terms and, per shared bubble, the terms that make its sum
        let mut term_count = vec![0usize; chunks];
        let mut per_shared = vec![0usize; shared as usize];
        for c in 0..chunks {
            for p in &pairs[bounds[c]..bounds[c + 1]] {
                let (i, j) = (p.i as usize, p.j as usize);
                if owner[i] == SHARED || owner[j] == SHARED {
                    term_count[c] += 1;
                    for b in [i, j].into_iter().filter(|&b| owner[b] == SHARED) {
                        per_shared[slot[b] as usize] += 1;
                    }
                }
            }
        }
        let term_start = prefix(&term_count);
        let at = |b: usize| if owner[b] == SHARED { SHARED } else { slot[b] };
        let dest = pairs.iter().map(|p| [at(p.i as usize), at(p.j as usize)]).collect();
        let shared_start = prefix(&per_shared);
        let mut entries = vec![(0u32, false); shared_start[shared as usize]];
        let mut fill = shared_start.clone();
        let mut t = 0u32;
        for p in pairs {
            let (i, j) = (p.i as usize, p.j as usize);
            if owner[i] != SHARED && owner[j] != SHARED {
                continue;
            }
            for (b, is_j) in [(i, false), (j, true)] {
                if owner[b] == SHARED {
                    let k = slot[b] as usize;
                    entries[fill[k]] = (t, is_j);
                    fill[k] += 1;
                }
            }
            t += 1;
        }
        Split {
            bubbles: n,
            pairs: pairs.len(),
            bounds,
            owner,
            slot,
            dest,
            own_start,
            term_start,
            shared_start,
            entries,
            scratch: Mutex::default(),
        }
    }

    /// Whether this split was built for these bubbles and pairs, in more than one chunk.
    pub fn fits(&self, n: usize, pairs: usize) -> bool {
        self.bubbles == n && self.pairs == pairs && self.bounds.len() > 2
    }

    /// Chunks of the split.
    pub fn chunks(&self) -> usize {
        self.bounds.len().saturating_sub(1)
    }

    /// Bubbles whose sums are formed after the tasks (those with pairs in several chunks).
    pub fn shared(&self) -> usize {
        self.shared_start.len().saturating_sub(1)
    }
}

/// The per-bubble sums of `term` over the half list on `pool`: the term of pair (i, j) is
/// added to i, and to j subtracted where `minus_on_j` says so (forces, fluxes) or added
/// (chords). `term` is None where the pair does not overlap. `out` is overwritten with the
/// serial loop's bits.
pub(super) fn pair_sums<const T: usize>(
    s: &Split,
    pool: &rayon::ThreadPool,
    pairs: &[Pair],
    minus_on_j: [bool; T],
    term: impl Fn(&Pair) -> Option<[f64; T]> + Sync,
    out: &mut [[f64; T]],
) {
    assert!(s.fits(out.len(), pairs.len()), "the split was built for this list");
    let chunks = s.chunks();
    let mut scratch = s.scratch.lock().unwrap_or_else(|e| e.into_inner());
    let (sums, terms) = &mut *scratch;
    sums.resize(T * s.own_start[chunks], 0.0);
    terms.resize(T * s.term_start[chunks], 0.0);
    let (sums, _) = sums.as_chunks_mut::<T>();
    let (terms, _) = terms.as_chunks_mut::<T>();
    let add = |acc: &mut [f64; T], v: &[f64; T], is_j: bool| {
        for t in 0..T {
            if is_j && minus_on_j[t] {
                acc[t] -= v[t];
            } else {
                acc[t] += v[t];
            }
        }
    };
    pool.install(|| {
        // each chunk's own sums and stored terms, as disjoint slices
        let mut tasks = Vec::with_capacity(chunks);
        let (mut sums_rest, mut terms_rest) = (&mut sums[..], &mut terms[..]);
        for c in 0..chunks {
            let (own, r) = sums_rest.split_at_mut(s.own_start[c + 1] - s.own_start[c]);
            let (kept, r2) = terms_rest.split_at_mut(s.term_start[c + 1] - s.term_start[c]);
            (sums_rest, terms_rest) = (r, r2);
            tasks.push((c, own, kept));
        }
        tasks.into_par_iter().for_each(|(c, own, kept)| {
            own.iter_mut().for_each(|a| *a = [0.0; T]);
            let mut next = 0;
            let range = s.bounds[c]..s.bounds[c + 1];
            for (p, &[di, dj]) in pairs[range.clone()].iter().zip(&s.dest[range]) {
                let v = term(p);
                if di == SHARED || dj == SHARED {
                    kept[next] = v.unwrap_or([0.0; T]);
                    next += 1;
                }
                let Some(v) = v else { continue };
                if di != SHARED {
                    add(&mut own[di as usize], &v, false);
                }
                if dj != SHARED {
                    add(&mut own[dj as usize], &v, true);
                }
            }
        });
        let (sums, terms) = (&*sums, &*terms);
        out.par_chunks_mut(WRITE_BLOCK).enumerate().for_each(|(blk, out)| {
            for (k, o) in out.iter_mut().enumerate() {
                let b = blk * WRITE_BLOCK + k;
                *o = match s.owner[b] {
                    ALONE => [0.0; T],
                    SHARED => {
                        let q = s.slot[b] as usize;
                        let mut acc = [0.0; T];
                        for &(t, is_j) in &s.entries[s.shared_start[q]..s.shared_start[q + 1]] {
                            add(&mut acc, &terms[t as usize], is_j);
                        }
                        acc
                    }
                    c => sums[s.own_start[c as usize] + s.slot[b] as usize],
                };
            }
        });
    });
}
