//! Made-up demonstrations for examples and tests: deterministic curved approaches to a
//! target, in 2-D or 3-D, of any size, scale and sampling.
//!
//! TODO(merge): a stand-in for `cgmr_data::synthetic` (branch `data`), with the same
//! builder names and, for the settings offered here, the same values (its default
//! `Shape::CurvedApproach`, spread 0.1, decay 3, no noise). Delete this file at the merge;
//! `cgmr::data::synthetic` then re-exports the real module and every user compiles as is.
//!
//! Demonstration `i` of `n` follows `target + scale e(s) R(spread c) (1 + spread c)
//! [1, cos(pi s) / 2 (, sin(pi s) / 2)]`, with `s = t / T` the normalised time,
//! `e(s) = (exp(-3 s) - exp(-3)) / (1 - exp(-3))` and `c = i - (n - 1) / 2`: every
//! demonstration ends exactly at the target.

use std::f64::consts::PI;

use cgmr_core::{CoreError, check_point, check_positive};
use cgmr_data::{DataError, Demonstration};

const SPREAD: f64 = 0.1;
const DECAY: f64 = 3.0;

/// Validated settings of made-up demonstrations; [`SyntheticConfig::generate`] makes them.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticConfig {
    dim: usize,
    demos: usize,
    samples: usize,
    dt: f64,
    scale: f64,
    target: Option<Vec<f64>>,
}

/// Builder of [`SyntheticConfig`].
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticBuilder {
    config: SyntheticConfig,
}

impl Default for SyntheticConfig {
    /// Three 2-D curved approaches to the origin: 200 samples at `dt = 0.01`, scale 10.
    fn default() -> Self {
        SyntheticConfig {
            dim: 2,
            demos: 3,
            samples: 200,
            dt: 0.01,
            scale: 10.0,
            target: None,
        }
    }
}

impl SyntheticConfig {
    /// A builder starting from the defaults.
    pub fn builder() -> SyntheticBuilder {
        SyntheticBuilder {
            config: SyntheticConfig::default(),
        }
    }

    /// Where every demonstration ends.
    pub fn target(&self) -> Vec<f64> {
        self.target.clone().unwrap_or_else(|| vec![0.0; self.dim])
    }

    /// Makes the demonstrations; the same settings always give the same values.
    ///
    /// # Errors
    /// [`DataError::NonFiniteValue`] if a velocity overflows (a huge scale over a tiny
    /// `dt`).
    pub fn generate(&self) -> Result<Vec<Demonstration>, DataError> {
        let target = self.target();
        let duration = (self.samples - 1) as f64 * self.dt;
        let floor = (-DECAY).exp();
        let times: Vec<f64> = (0..self.samples).map(|k| k as f64 * self.dt).collect();
        let middle = (self.demos - 1) as f64 / 2.0;
        (0..self.demos)
            .map(|i| {
                let c = i as f64 - middle;
                let (radius, angle) = (1.0 + SPREAD * c, SPREAD * c);
                let (sin, cos) = angle.sin_cos();
                let mut positions = Vec::with_capacity(self.samples * self.dim);
                for (k, &t) in times.iter().enumerate() {
                    let s = if k + 1 == self.samples {
                        1.0
                    } else {
                        t / duration
                    };
                    let envelope = ((-DECAY * s).exp() - floor) / (1.0 - floor);
                    let (bx, by) = (1.0, 0.5 * (PI * s).cos());
                    let turned = [cos * bx - sin * by, sin * bx + cos * by];
                    for (coordinate, &goal) in target.iter().enumerate() {
                        let base = match coordinate {
                            0 | 1 => radius * turned[coordinate],
                            _ => 0.5 * radius * (PI * s).sin(),
                        };
                        positions.push(goal + self.scale * envelope * base);
                    }
                }
                Demonstration::from_positions(times.clone(), positions, self.dim)
            })
            .collect()
    }
}

impl SyntheticBuilder {
    /// The dimension, 2 or 3 (default 2); in 3-D the third coordinate arcs out of the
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

    /// The sampling interval (default 0.01); the first sample is at time 0.
    pub fn dt(mut self, dt: f64) -> Self {
        self.config.dt = dt;
        self
    }

    /// The distance from the target at which the motion starts (default 10).
    pub fn scale(mut self, scale: f64) -> Self {
        self.config.scale = scale;
        self
    }

    /// Where every demonstration ends (default the origin).
    pub fn target(mut self, target: Vec<f64>) -> Self {
        self.config.target = Some(target);
        self
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first bad setting (`dim` not 2 or 3,
    /// `demos` 0, `samples` below 2 or above a million, `dt` or `scale` not finite and
    /// positive); [`CoreError::DimensionMismatch`] / [`CoreError::NonFinite`] for a bad
    /// target.
    pub fn build(self) -> Result<SyntheticConfig, CoreError> {
        let c = self.config;
        let bad = |parameter, value: usize, expected| {
            Err(CoreError::InvalidParameter {
                parameter,
                value: value as f64,
                expected,
            })
        };
        if !(2..=3).contains(&c.dim) {
            return bad("dim", c.dim, "2 or 3");
        }
        if c.demos == 0 || c.demos > 1000 {
            return bad("demos", c.demos, "1 to 1000");
        }
        if !(2..=1_000_000).contains(&c.samples) {
            return bad("samples", c.samples, "2 to 1000000");
        }
        check_positive("dt", c.dt)?;
        check_positive("scale", c.scale)?;
        check_positive("duration", (c.samples - 1) as f64 * c.dt)?;
        if let Some(target) = &c.target {
            check_point("target", target, c.dim)?;
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demonstrations_end_at_the_target_and_start_a_scale_away() {
        let demos = SyntheticConfig::builder()
            .dim(3)
            .demos(4)
            .samples(50)
            .dt(0.5)
            .scale(40.0)
            .target(vec![1.0, 2.0, 3.0])
            .build()
            .unwrap()
            .generate()
            .unwrap();
        assert_eq!(demos.len(), 4);
        for demo in &demos {
            assert_eq!((demo.len(), demo.dim()), (50, 3));
            assert_eq!(demo.end(), &[1.0, 2.0, 3.0]);
            // 49 steps of 0.5 computed as k * dt: exact in binary.
            assert_eq!(demo.duration(), 24.5);
            let d0 = cgmr_core::distance(demo.start(), &[1.0, 2.0, 3.0]);
            assert!(d0 > 30.0 && d0 < 60.0, "{d0}");
        }
        assert!(SyntheticConfig::builder().dim(1).build().is_err());
        assert!(SyntheticConfig::builder().samples(1).build().is_err());
        assert!(SyntheticConfig::builder().dt(0.0).build().is_err());
        assert!(
            SyntheticConfig::builder()
                .target(vec![0.0])
                .build()
                .is_err()
        );
    }
}
