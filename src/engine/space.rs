//! Space: the periodic rectangle and its minimum-image convention (docs/model.md, "State").

/// A periodic Lx × Ly rectangle with origin at 0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeriodicBox {
    pub lx: f64,
    pub ly: f64,
}

impl PeriodicBox {
    pub fn square(l: f64) -> Self {
        PeriodicBox { lx: l, ly: l }
    }

    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }

    /// Minimum-image separation a − b.
    #[inline]
    pub fn min_image(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let mut dx = a[0] - b[0];
        let mut dy = a[1] - b[1];
        dx -= self.lx * (dx / self.lx).round();
        dy -= self.ly * (dy / self.ly).round();
        [dx, dy]
    }

    /// The image of `p` inside [0, Lx) × [0, Ly).
    #[inline]
    pub fn wrap(&self, p: [f64; 2]) -> [f64; 2] {
        let w = |x: f64, l: f64| {
            let y = x - l * (x / l).floor();
            // floor can leave y == l by round-off; fold it back
            if y >= l { y - l } else { y }
        };
        [w(p[0], self.lx), w(p[1], self.ly)]
    }

    /// The Morton (Z-order) key of a point of the box on a 2¹⁶ × 2¹⁶ grid: points close in
    /// space get close keys, so arrays sorted by it keep neighbours close in memory.
    pub fn morton_key(&self, p: [f64; 2]) -> u32 {
        let [x, y] = self.wrap(p);
        let cell = |v: f64, l: f64| ((v / l * 65536.0) as u32).min(65535);
        let spread = |v: u32| {
            // interleave: bit k of v goes to bit 2k
            let mut v = v & 0xffff;
            v = (v | (v << 8)) & 0x00ff_00ff;
            v = (v | (v << 4)) & 0x0f0f_0f0f;
            v = (v | (v << 2)) & 0x3333_3333;
            (v | (v << 1)) & 0x5555_5555
        };
        spread(cell(x, self.lx)) | (spread(cell(y, self.ly)) << 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Z-order: the quadrants in the order (low x, low y), (high x, low y), (low x, high y),
    /// (high x, high y), recursively; points on the far edge fold back into the box.
    #[test]
    fn morton_keys_follow_the_z_curve() {
        let bx = PeriodicBox { lx: 2.0, ly: 4.0 };
        let k = |x: f64, y: f64| bx.morton_key([x, y]);
        assert!(k(0.1, 0.1) < k(1.9, 0.1) && k(1.9, 0.1) < k(0.1, 3.9) && k(0.1, 3.9) < k(1.9, 3.9));
        assert_eq!(k(0.0, 0.0), 0);
        assert_eq!(k(2.0, 4.0), 0, "the far corner is the origin's image");
        assert_eq!(k(1.999_999_99, 3.999_999_99), u32::MAX);
    }

    #[test]
    fn min_image_is_shortest_and_antisymmetric() {
        let b = PeriodicBox { lx: 2.0, ly: 3.0 };
        let d = b.min_image([0.1, 0.2], [1.9, 2.9]);
        assert!((d[0] - 0.2).abs() < 1e-15 && (d[1] - 0.3).abs() < 1e-15);
        let e = b.min_image([1.9, 2.9], [0.1, 0.2]);
        assert_eq!([-d[0], -d[1]], e);
    }

    #[test]
    fn wrap_lands_in_box() {
        let b = PeriodicBox::square(1.0);
        for x in [-2.5, -1e-18, 0.0, 0.999_999_999, 1.0, 7.25] {
            let w = b.wrap([x, x]);
            assert!((0.0..1.0).contains(&w[0]), "{x} -> {}", w[0]);
        }
    }
}
