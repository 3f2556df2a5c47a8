//! Deterministic, stateless randomness: every random draw is a hash of
//! (seed, what, where), so results do not depend on thread scheduling.

/// SplitMix64's finaliser: a strong 64-bit mixing function.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a sequence of keys.
pub fn hash(keys: &[u64]) -> u64 {
    keys.iter().fold(0x5EED_u64, |h, &k| mix(h ^ mix(k)))
}

/// A small sequential generator (SplitMix64) for places where one stream is
/// consumed in a fixed order.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator whose stream is fixed by `keys`.
    pub fn new(keys: &[u64]) -> Self {
        Self(hash(keys))
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix(self.0)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f32 {
        let u1 = self.unit().max(1e-7);
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (core::f32::consts::TAU * u2).cos()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
}

/// Smooth 2D value noise in [-1, 1] with unit feature size, fixed by `seed`.
pub fn value_noise(seed: u64, x: f32, y: f32) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    // One mixing round per lattice corner: this runs several times per ray.
    let corner = |dx: i64, dy: i64| {
        let (ix, iy) = ((x0 as i64 + dx) as u64, (y0 as i64 + dy) as u64);
        let h = mix(seed
            ^ ix.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ iy.wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    };
    let top = corner(0, 0) + sx * (corner(1, 0) - corner(0, 0));
    let bottom = corner(0, 1) + sx * (corner(1, 1) - corner(0, 1));
    top + sy * (bottom - top)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_repeat_and_differ() {
        let a: Vec<u64> = (0..4).map(|_| Rng::new(&[1, 2]).next_u64()).collect();
        assert!(a.iter().all(|&v| v == a[0]));
        assert_ne!(Rng::new(&[1, 2]).next_u64(), Rng::new(&[1, 3]).next_u64());
    }

    #[test]
    fn unit_and_noise_stay_in_range() {
        let mut r = Rng::new(&[7]);
        for _ in 0..10_000 {
            let u = r.unit();
            assert!((0.0..1.0).contains(&u));
        }
        for i in 0..1000 {
            let n = value_noise(3, i as f32 * 0.37, i as f32 * -0.11);
            assert!((-1.0..=1.0).contains(&n));
        }
    }
}
