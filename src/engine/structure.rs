//! Structure (docs/model.md, "Structure"): contacts, the rattler rule, mean coordination z.

use super::energy::Overlap;
use super::partition::Pair;
use super::space::PeriodicBox;

/// Isostatic coordination of the infinite system, z_c = 2D.
pub const Z_C: f64 = 4.0;

/// Contacts: listed pairs whose overlap ε exceeds `tol` (rattler contacts sit at ε ≈ 0 in a
/// relaxed packing, so a strictly positive tolerance keeps them out).
pub fn contacts(pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox, pairs: &[Pair], tol: f64) -> Vec<Pair> {
    pairs
        .iter()
        .filter(|p| {
            let [dx, dy] = p.separation(pos, bx);
            Overlap::at(dx, dy, radius[p.i as usize] + radius[p.j as usize]).eps > tol
        })
        .copied()
        .collect()
}

/// The contact graph's edges, as the rattler rule takes them.
pub fn edges(contacts: &[Pair]) -> Vec<(u32, u32)> {
    contacts.iter().map(|p| (p.i, p.j)).collect()
}

/// The result of the rattler rule (not the mechanics backbone, which is built from it).
#[derive(Clone, Debug, PartialEq)]
pub struct RattlerRule {
    /// `true` for rattlers.
    pub rattler: Vec<bool>,
    /// Contacts among non-rattlers.
    pub contacts: usize,
    /// Number of non-rattlers N'.
    pub non_rattlers: usize,
}

impl RattlerRule {
    /// Rattler rule: a bubble with fewer than D + 1 = 3 contacts among non-rattlers is a
    /// rattler; remove iteratively until none is left.
    pub fn find(n: usize, contacts: &[(u32, u32)]) -> RattlerRule {
        const MIN_CONTACTS: u32 = 3;
        let mut deg = vec![0u32; n];
        let mut adj_start = vec![0usize; n + 1];
        for &(i, j) in contacts {
            deg[i as usize] += 1;
            deg[j as usize] += 1;
        }
        for k in 0..n {
            adj_start[k + 1] = adj_start[k] + deg[k] as usize;
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![0u32; adj_start[n]];
        for &(i, j) in contacts {
            adj[fill[i as usize]] = j;
            fill[i as usize] += 1;
            adj[fill[j as usize]] = i;
            fill[j as usize] += 1;
        }
        let mut rattler = vec![false; n];
        let mut stack: Vec<u32> = (0..n as u32).filter(|&k| deg[k as usize] < MIN_CONTACTS).collect();
        for &k in &stack {
            rattler[k as usize] = true;
        }
        while let Some(k) = stack.pop() {
            for &m in &adj[adj_start[k as usize]..adj_start[k as usize + 1]] {
                let m = m as usize;
                if !rattler[m] {
                    deg[m] -= 1;
                    if deg[m] < MIN_CONTACTS {
                        rattler[m] = true;
                        stack.push(m as u32);
                    }
                }
            }
        }
        let kept = contacts
            .iter()
            .filter(|&&(i, j)| !rattler[i as usize] && !rattler[j as usize])
            .count();
        let non_rattlers = rattler.iter().filter(|&&r| !r).count();
        RattlerRule {
            rattler,
            contacts: kept,
            non_rattlers,
        }
    }

    /// Mean coordination z = 2 · contacts / N'; NaN when every bubble is a rattler: without
    /// a backbone there is no coordination to average (0 would read as a value of z).
    pub fn z(&self) -> f64 {
        if self.non_rattlers == 0 {
            f64::NAN
        } else {
            2.0 * self.contacts as f64 / self.non_rattlers as f64
        }
    }

    /// Finite-size isostatic value z_iso = 2D − 2(D−1)/N' (Goodrich, Liu, Nagel 2012).
    pub fn z_iso(&self) -> f64 {
        if self.non_rattlers == 0 {
            f64::NAN
        } else {
            Z_C - 2.0 / self.non_rattlers as f64
        }
    }

    pub fn rattler_fraction(&self) -> f64 {
        let n = self.rattler.len();
        if n == 0 {
            0.0
        } else {
            (n - self.non_rattlers) as f64 / n as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::partition::NeighbourList;

    fn triangular(nx: usize, ny: usize, a: f64, r: f64) -> (Vec<[f64; 2]>, Vec<f64>, PeriodicBox) {
        let f = crate::engine::prepare::triangular_lattice(nx, ny, a, r);
        (f.pos, f.radius, f.bx)
    }

    fn backbone_of(pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> RattlerRule {
        let mut list = NeighbourList::new(0.1 * radius[0]);
        list.build(pos, radius, bx).unwrap();
        let c = contacts(pos, radius, bx, &list.pairs, 1e-9);
        RattlerRule::find(pos.len(), &edges(&c))
    }

    #[test]
    fn compressed_triangular_lattice_is_all_backbone_with_z_6() {
        let (pos, radius, bx) = triangular(10, 10, 1.0, 0.52);
        let b = backbone_of(&pos, &radius, &bx);
        assert_eq!(b.non_rattlers, 100);
        assert_eq!(b.contacts, 300);
        assert!((b.z() - 6.0).abs() < 1e-12);
    }

    #[test]
    fn bubble_in_a_hole_with_two_contacts_is_a_rattler() {
        let (mut pos, mut radius, bx) = triangular(10, 10, 1.0, 0.52);
        // shrink bubble 55 and move it toward two adjacent neighbours (at 0° and 60°)
        let k = 55;
        radius[k] = 0.35;
        pos[k][0] += 0.2 * (30f64).to_radians().cos();
        pos[k][1] += 0.2 * (30f64).to_radians().sin();
        let b = backbone_of(&pos, &radius, &bx);
        let nc = contacts_of(k, &pos, &radius, &bx);
        assert_eq!(nc, 2, "set-up must give the hole bubble exactly two contacts");
        assert!(b.rattler[k]);
        assert_eq!(b.non_rattlers, 99);
        assert_eq!(b.rattler.iter().filter(|&&r| r).count(), 1);
    }

    fn contacts_of(k: usize, pos: &[[f64; 2]], radius: &[f64], bx: &PeriodicBox) -> usize {
        (0..pos.len())
            .filter(|&m| m != k)
            .filter(|&m| {
                let [dx, dy] = bx.min_image(pos[k], pos[m]);
                (dx * dx + dy * dy).sqrt() < radius[k] + radius[m] - 1e-9
            })
            .count()
    }

    #[test]
    fn removal_cascades_along_a_chain() {
        // A chain hanging off a rigid triangle-rich cluster: every chain member has ≤ 2
        // contacts, and the end of the chain with 3 contacts only through the chain
        // collapses once its neighbours go.
        // Hand-built graph: K4 (0..4) is rigid (each has 3), then 4-5-6 chain, and 7
        // touching 5, 6 and 4 (3 contacts, all of which become rattlers or stay?).
        let c: Vec<(u32, u32)> = vec![
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 2),
            (1, 3),
            (2, 3), // K4: rigid
            (3, 4),
            (4, 5),
            (5, 6),
            (6, 7),
            (7, 4),
            (5, 7), // 4 has 3 (3,5,7); 5 has 3 (4,6,7); 6 has 2; 7 has 3 (6,4,5)
        ];
        let b = RattlerRule::find(8, &c);
        // 6 goes first (2 contacts); then 7 has (4,5) = 2 → goes; then 5 has (4) → goes;
        // then 4 has (3) → goes. K4 remains: 4 bubbles, 6 contacts, z = 3.
        for k in 4..8 {
            assert!(b.rattler[k], "bubble {k}");
        }
        for k in 0..4 {
            assert!(!b.rattler[k]);
        }
        assert_eq!(b.contacts, 6);
        assert!((b.z() - 3.0).abs() < 1e-12);
    }
}
