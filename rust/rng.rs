//! A small counter-based random number generator (SplitMix64).
//!
//! Written here rather than taken from `rand` because the built-in scenario suite and
//! every seeded plan must stay bit-identical across releases, and `rand` does not
//! promise stable value streams across versions. Streams are keyed by tuples
//! (e.g. `(seed, replan, iteration, k)`), so parallel consumers never share state.

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A deterministic stream of random numbers.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// The stream for one seed.
    pub fn new(seed: u64) -> Self {
        Self::keyed(&[seed])
    }

    /// The stream for a tuple of keys; different tuples give unrelated streams.
    pub fn keyed(keys: &[u64]) -> Self {
        let mut state = 0x005E_ED0F_91A5_7E55;
        for &k in keys {
            state = mix(state ^ mix(k.wrapping_add(GOLDEN)));
        }
        Self { state }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix(self.state)
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box–Muller; one draw per call keeps streams simple to key).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1], so ln is finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

impl Rng {
    /// A standard normal from one draw and one table lookup: the quantile at the middle
    /// of one of [`NORMAL_LEVELS`] equally likely bins, the table scaled to unit variance
    /// (its tails end at ±3.6). For the model's per-cell draws, one per worked cell of
    /// every rollout, where [`Rng::normal`]'s logarithm and cosine were a quarter of a
    /// random model's plan (the world, the simulator under its own model, draws its
    /// finish and burrs so too); the camera and the walls' making keep [`Rng::normal`].
    pub fn quantised_normal(&mut self) -> f64 {
        static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
        let table = TABLE.get_or_init(|| {
            let quantile = |p: f64| {
                // Φ is increasing: bisection to well below the table's spacing
                let (mut lo, mut hi) = (-10.0, 10.0);
                for _ in 0..80 {
                    let m = 0.5 * (lo + hi);
                    if normal_cdf(m) < p {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                0.5 * (lo + hi)
            };
            let t: Vec<f64> = (0..NORMAL_LEVELS)
                .map(|k| quantile((k as f64 + 0.5) / NORMAL_LEVELS as f64))
                .collect();
            let sd = (t.iter().map(|x| x * x).sum::<f64>() / NORMAL_LEVELS as f64).sqrt();
            t.iter().map(|x| x / sd).collect()
        });
        table[(self.next_u64() >> (64 - NORMAL_LEVELS.trailing_zeros())) as usize]
    }
}

/// The levels of [`Rng::quantised_normal`] (a power of two: a draw's top bits pick one).
pub const NORMAL_LEVELS: usize = 4096;

/// Φ(z), the standard normal CDF, from erfc by Abramowitz & Stegun 7.1.26 (absolute
/// error below 1.5·10⁻⁷, ample for a cost or a table of quantiles).
pub(crate) fn normal_cdf(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erfc = poly * (-x * x).exp();
    if z >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quantised_normal_has_the_normals_moments_and_shape() {
        let mut r = Rng::new(9);
        let n = 400_000;
        let xs: Vec<f64> = (0..n).map(|_| r.quantised_normal()).collect();
        let n = n as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n;
        let kurt = xs.iter().map(|x| x.powi(4)).sum::<f64>() / n;
        assert!(mean.abs() < 0.006 && (var - 1.0).abs() < 0.01, "{mean} {var}");
        assert!((kurt - 3.0).abs() < 0.06, "kurtosis {kurt}");
        for (z, p) in [(-1.96, 0.025), (-1.0, 0.158_655), (0.0, 0.5), (1.0, 0.841_345)] {
            let share = xs.iter().filter(|&&x| x < z).count() as f64 / n;
            assert!((share - p).abs() < 0.003, "P(X < {z}) = {share}, not {p}");
        }
        assert!(xs.iter().all(|x| x.abs() < 3.7));
    }

    #[test]
    fn streams_are_reproducible_and_keyed() {
        let a: Vec<u64> = (0..4).map(|_| Rng::keyed(&[1, 2]).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(Rng::keyed(&[1, 2]).next_u64(), Rng::keyed(&[2, 1]).next_u64());
        assert_ne!(Rng::keyed(&[1]).next_u64(), Rng::keyed(&[1, 0]).next_u64());
    }

    #[test]
    fn uniform_and_normal_moments() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut s, mut s2, mut u) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
            let v = r.uniform();
            assert!((0.0..1.0).contains(&v));
            u += v;
        }
        let n = n as f64;
        assert!((s / n).abs() < 0.01, "normal mean {}", s / n);
        assert!((s2 / n - 1.0).abs() < 0.02, "normal variance {}", s2 / n);
        assert!((u / n - 0.5).abs() < 0.01, "uniform mean {}", u / n);
    }
}
