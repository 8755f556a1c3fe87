//! Made-up demonstrations for examples, tests and benchmarks: deterministic, in 2-D or
//! 3-D, of any size, scale and sampling.
//!
//! Every demonstration starts near `target + scale * b(0)` and ends exactly at `target`
//! (its last sample *is* the target, as in LASA), along a [`Shape`] `b` that shrinks
//! towards the target with the envelope `e(s) = (exp(-d s) - exp(-d)) / (1 - exp(-d))`
//! of the normalised time `s = t / T` (`d` the [`decay`](SyntheticBuilder::decay), `T` the
//! duration). So sampling and scale map exactly onto the data: changing `dt` scales time,
//! changing `scale` and `target` applies `x -> s x + o`. Demonstration `i` of `n` is the
//! base shape scaled by `1 + spread c` and turned by `spread c` radians about the target
//! (`c = i - (n - 1) / 2`), so demonstrations differ but all end at the target. Optional
//! noise (seeded, vanishing at the end) makes them less regular.
//!
//! Velocities are the forward differences of the positions (see
//! [`Demonstration::from_positions`]).
//!
//! ```
//! use cgmr_data::synthetic::{Shape, SyntheticConfig};
//!
//! let demos = SyntheticConfig::builder()
//!     .shape(Shape::SCurve)
//!     .dim(3)
//!     .demos(4)
//!     .samples(100)
//!     .dt(0.02)
//!     .scale(40.0)
//!     .target(vec![1.0, 2.0, 3.0])
//!     .build()?
//!     .generate()?;
//! assert_eq!(demos.len(), 4);
//! assert_eq!((demos[0].len(), demos[0].dim()), (100, 3));
//! assert_eq!(demos[3].end(), &[1.0, 2.0, 3.0]);
//! assert!((demos[0].duration() - 99.0 * 0.02).abs() < 1e-12);
//!
//! // The defaults: three 2-D curved approaches to the origin, 200 samples at 10 ms.
//! let defaults = SyntheticConfig::default().generate()?;
//! assert_eq!((defaults.len(), defaults[0].len(), defaults[0].dim()), (3, 200, 2));
//! # Ok::<(), cgmr_data::DataError>(())
//! ```

use std::f64::consts::PI;

use crate::csv::MAX_VALUES;
use crate::demonstration::Demonstration;
use crate::error::DataError;

/// The path a synthetic demonstration follows towards its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Shape {
    /// A bent approach: `b(s) = [1, cos(pi s) / 2]`, the second coordinate swinging from
    /// one side to the other.
    #[default]
    CurvedApproach,
    /// An S: `b(s) = [1, 0.6 sin(2 pi s)]`.
    SCurve,
    /// Three quarters of a turn: `b(s) = [cos(1.5 pi s), sin(1.5 pi s)]`.
    Spiral,
}

impl Shape {
    /// The base curve at normalised time `s` in the plane of the first two coordinates.
    fn planar(self, s: f64) -> [f64; 2] {
        match self {
            Shape::CurvedApproach => [1.0, 0.5 * (PI * s).cos()],
            Shape::SCurve => [1.0, 0.6 * (2.0 * PI * s).sin()],
            Shape::Spiral => [(1.5 * PI * s).cos(), (1.5 * PI * s).sin()],
        }
    }
}

/// A validated description of synthetic demonstrations; [`SyntheticConfig::generate`]
/// makes them. Build it with [`SyntheticConfig::builder`]; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticConfig {
    shape: Shape,
    dim: usize,
    demos: usize,
    samples: usize,
    dt: f64,
    scale: f64,
    target: Option<Vec<f64>>,
    spread: f64,
    decay: f64,
    noise: f64,
    seed: u64,
}

impl Default for SyntheticConfig {
    /// Three 2-D [`Shape::CurvedApproach`]es to the origin: 200 samples at `dt = 0.01`,
    /// scale 10, spread 0.1, decay 3, no noise.
    fn default() -> Self {
        Self {
            shape: Shape::CurvedApproach,
            dim: 2,
            demos: 3,
            samples: 200,
            dt: 0.01,
            scale: 10.0,
            target: None,
            spread: 0.1,
            decay: 3.0,
            noise: 0.0,
            seed: 0,
        }
    }
}

/// Builder of [`SyntheticConfig`]; every setting is checked by [`SyntheticBuilder::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticBuilder {
    config: SyntheticConfig,
}

impl SyntheticConfig {
    /// A builder starting from the [`Default`] settings.
    pub fn builder() -> SyntheticBuilder {
        SyntheticBuilder {
            config: Self::default(),
        }
    }

    /// A builder starting from these settings.
    pub fn to_builder(&self) -> SyntheticBuilder {
        SyntheticBuilder {
            config: self.clone(),
        }
    }

    /// The dimension of the demonstrations.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Where every demonstration ends.
    pub fn target(&self) -> Vec<f64> {
        self.target.clone().unwrap_or_else(|| vec![0.0; self.dim])
    }

    /// Makes the demonstrations; the same settings always give the same values.
    ///
    /// # Errors
    /// [`DataError::NonFiniteValue`] if a velocity overflows (a huge `scale` over a tiny
    /// `dt`).
    pub fn generate(&self) -> Result<Vec<Demonstration>, DataError> {
        let target = self.target();
        let duration = (self.samples - 1) as f64 * self.dt;
        let envelope_floor = (-self.decay).exp();
        let times: Vec<f64> = (0..self.samples).map(|k| k as f64 * self.dt).collect();
        let middle = (self.demos - 1) as f64 / 2.0;
        (0..self.demos)
            .map(|i| {
                let c = i as f64 - middle;
                let (radius, angle) = (1.0 + self.spread * c, self.spread * c);
                let (sin, cos) = angle.sin_cos();
                let mut noise = SplitMix64::new(self.seed ^ (i as u64).wrapping_mul(0x9E37));
                let mut positions = Vec::with_capacity(self.samples * self.dim);
                for (k, &t) in times.iter().enumerate() {
                    // Exactly 1 at the last sample, where the envelope is exactly 0.
                    let s = if k + 1 == self.samples {
                        1.0
                    } else {
                        t / duration
                    };
                    let envelope =
                        ((-self.decay * s).exp() - envelope_floor) / (1.0 - envelope_floor);
                    let [bx, by] = self.shape.planar(s);
                    let turned = [cos * bx - sin * by, sin * bx + cos * by];
                    for (coordinate, &goal) in target.iter().enumerate() {
                        let base = match coordinate {
                            0 | 1 => radius * turned[coordinate],
                            _ => 0.5 * radius * (PI * s).sin(),
                        };
                        let jitter = self.noise * noise.symmetric_unit();
                        positions.push(goal + self.scale * envelope * (base + jitter));
                    }
                }
                Demonstration::from_positions(times.clone(), positions, self.dim)
            })
            .collect()
    }
}

impl SyntheticBuilder {
    /// The path (default [`Shape::CurvedApproach`]).
    pub fn shape(mut self, shape: Shape) -> Self {
        self.config.shape = shape;
        self
    }

    /// The dimension, 2 or 3 (default 2). In 3-D the third coordinate arcs out of the
    /// plane and back.
    pub fn dim(mut self, dim: usize) -> Self {
        self.config.dim = dim;
        self
    }

    /// How many demonstrations, at least 1 (default 3).
    pub fn demos(mut self, demos: usize) -> Self {
        self.config.demos = demos;
        self
    }

    /// Samples per demonstration, at least 2 (default 200).
    pub fn samples(mut self, samples: usize) -> Self {
        self.config.samples = samples;
        self
    }

    /// The sampling interval, in the data's time unit (default 0.01); the first sample is
    /// at time 0.
    pub fn dt(mut self, dt: f64) -> Self {
        self.config.dt = dt;
        self
    }

    /// The distance from the target at which the base shape starts (default 10).
    pub fn scale(mut self, scale: f64) -> Self {
        self.config.scale = scale;
        self
    }

    /// Where every demonstration ends, `dim` coordinates (default the origin).
    pub fn target(mut self, target: Vec<f64>) -> Self {
        self.config.target = Some(target);
        self
    }

    /// How much demonstrations differ from each other: scale `1 + spread c` and turn
    /// `spread c` radians for the `c`-th from the middle one (default 0.1; 0 makes them
    /// identical).
    pub fn spread(mut self, spread: f64) -> Self {
        self.config.spread = spread;
        self
    }

    /// How fast the motion slows down, `d > 0` in the envelope of the module docs
    /// (default 3: the speed at the end is about a twentieth of the speed at the start).
    pub fn decay(mut self, decay: f64) -> Self {
        self.config.decay = decay;
        self
    }

    /// Uniform noise of this amplitude relative to `scale` on every coordinate, shrinking
    /// with the envelope so the end stays exact (default 0).
    pub fn noise(mut self, noise: f64) -> Self {
        self.config.noise = noise;
        self
    }

    /// The seed of the noise (default 0).
    pub fn seed(mut self, seed: u64) -> Self {
        self.config.seed = seed;
        self
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// [`DataError::InvalidSetting`] naming the first bad setting: `dim` not 2 or 3,
    /// `demos` 0, `samples` below 2, more than [`MAX_VALUES`] numbers in all, `dt`,
    /// `scale` or `decay` not finite and positive, `spread` or `noise` not finite and
    /// non-negative, a `target` of the wrong length or not finite, or `decay` above 700
    /// (where `exp(-decay)` underflows).
    pub fn build(self) -> Result<SyntheticConfig, DataError> {
        let c = self.config;
        let bad = |setting, reason| Err(DataError::InvalidSetting { setting, reason });
        if !(2..=3).contains(&c.dim) {
            return bad("dim", "must be 2 or 3");
        }
        if c.demos == 0 {
            return bad("demos", "must be at least 1");
        }
        if c.samples < 2 {
            return bad("samples", "must be at least 2");
        }
        let values = (c.demos as u64)
            .saturating_mul(c.samples as u64)
            .saturating_mul(1 + 2 * c.dim as u64);
        if values > MAX_VALUES {
            return bad(
                "samples",
                "demos x samples x (1 + 2 dim) exceeds cgmr_data::csv::MAX_VALUES",
            );
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !positive(c.dt) {
            return bad("dt", "must be finite and positive");
        }
        if !positive(c.scale) {
            return bad("scale", "must be finite and positive");
        }
        if !positive(c.decay) || c.decay > 700.0 {
            return bad("decay", "must be positive and at most 700");
        }
        if !non_negative(c.spread) {
            return bad("spread", "must be finite and non-negative");
        }
        if !non_negative(c.noise) {
            return bad("noise", "must be finite and non-negative");
        }
        if let Some(target) = &c.target {
            if target.len() != c.dim {
                return bad("target", "must have dim coordinates");
            }
            if !target.iter().all(|x| x.is_finite()) {
                return bad("target", "must be finite");
            }
        }
        if !((c.samples - 1) as f64 * c.dt).is_finite() {
            return bad("dt", "(samples - 1) x dt must be finite");
        }
        Ok(c)
    }
}

/// A tiny deterministic generator (SplitMix64): the noise must not depend on a crate
/// whose streams may change between versions.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[-1, 1)`.
    fn symmetric_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shape_ends_exactly_at_the_target_and_starts_near_scale() {
        for shape in [Shape::CurvedApproach, Shape::SCurve, Shape::Spiral] {
            for dim in [2, 3] {
                let target: Vec<f64> = (0..dim).map(|c| 5.0 - c as f64).collect();
                let demos = SyntheticConfig::builder()
                    .shape(shape)
                    .dim(dim)
                    .demos(5)
                    .samples(50)
                    .scale(100.0)
                    .target(target.clone())
                    .noise(0.05)
                    .seed(7)
                    .build()
                    .unwrap()
                    .generate()
                    .unwrap();
                assert_eq!(demos.len(), 5);
                for demo in &demos {
                    assert_eq!(demo.end(), target.as_slice());
                    let distance = demo
                        .start()
                        .iter()
                        .zip(&target)
                        .map(|(x, g)| (x - g).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    // Base shapes have norm between 1 and ~1.25, radius 1 +- 0.2, noise 5%.
                    assert!((70.0..150.0).contains(&distance), "{shape:?} {distance}");
                }
                assert_ne!(demos[0], demos[1]);
            }
        }
    }

    #[test]
    fn the_same_settings_give_the_same_values_and_scale_maps_exactly() {
        let config = SyntheticConfig::builder()
            .noise(0.1)
            .seed(3)
            .build()
            .unwrap();
        assert_eq!(config.generate().unwrap(), config.generate().unwrap());
        let other_seed = config.to_builder().seed(4).build().unwrap();
        assert_ne!(config.generate().unwrap(), other_seed.generate().unwrap());
        // x -> 4 x exactly: scaling by a power of two commutes with every rounding.
        let base = SyntheticConfig::default().generate().unwrap();
        let scaled = SyntheticConfig::builder()
            .scale(40.0)
            .build()
            .unwrap()
            .generate()
            .unwrap();
        for (a, b) in base.iter().zip(&scaled) {
            let times_four: Vec<f64> = a.positions().iter().map(|x| 4.0 * x).collect();
            assert_eq!(b.positions(), times_four.as_slice());
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let setting = |builder: SyntheticBuilder| match builder.build() {
            Err(DataError::InvalidSetting { setting, .. }) => setting,
            other => panic!("{other:?}"),
        };
        let b = SyntheticConfig::builder;
        assert_eq!(setting(b().dim(1)), "dim");
        assert_eq!(setting(b().dim(4)), "dim");
        assert_eq!(setting(b().demos(0)), "demos");
        assert_eq!(setting(b().samples(1)), "samples");
        assert_eq!(setting(b().samples(usize::MAX)), "samples");
        assert_eq!(setting(b().dt(0.0)), "dt");
        assert_eq!(setting(b().dt(f64::NAN)), "dt");
        assert_eq!(setting(b().dt(1e308).samples(10)), "dt");
        assert_eq!(setting(b().scale(-1.0)), "scale");
        assert_eq!(setting(b().decay(0.0)), "decay");
        assert_eq!(setting(b().decay(701.0)), "decay");
        assert_eq!(setting(b().spread(f64::INFINITY)), "spread");
        assert_eq!(setting(b().noise(-0.1)), "noise");
        assert_eq!(setting(b().target(vec![0.0; 3])), "target");
        assert_eq!(setting(b().target(vec![0.0, f64::NAN])), "target");
        // Valid settings whose velocities overflow are a typed error from generate.
        let overflow = b().scale(1e300).dt(1e-300).build().unwrap();
        assert!(matches!(
            overflow.generate(),
            Err(DataError::NonFiniteValue { .. })
        ));
    }
}
