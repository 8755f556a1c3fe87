//! The benchmark's settings: [`BenchConfig`] and its builder, validated once, and the
//! loading of the configured motions.

use std::ops::RangeInclusive;
use std::path::Path;

use cgmr_data::lasa::{self, LasaMotion};

use crate::BenchError;
use crate::methods::{FitSettings, Method};
use crate::report::SettingsRecord;

/// Settings of a benchmark run. Build with [`BenchConfig::builder`]; validated once by
/// [`BenchConfigBuilder::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    pub(super) motions: Vec<String>,
    pub(super) methods: Vec<Method>,
    pub(super) runs: usize,
    pub(super) first_seed: u64,
    pub(super) demos: usize,
    pub(super) fit: FitSettings,
    pub(super) dt: f64,
    pub(super) tolerance_fraction: f64,
    pub(super) grid: usize,
    pub(super) keep_figures: bool,
}

/// Builder of [`BenchConfig`]. Defaults are the protocol's: the 26 single-pattern motions,
/// every available method, 10 runs (seeds 0..10), the first 3 demonstrations, training
/// subsample 10, BIC over K = 1..=15, explicit Euler with dt = 2 ms, arrival within 1% of
/// the start's distance to the target, a 10x10 convergence grid for the first seed, C-GMR+
/// stall threshold 5% of the median demonstrated speed, GMR time cap 4x the longest
/// demonstration (twice C-GMR's `t_max`), no figure data kept.
#[derive(Debug, Clone)]
pub struct BenchConfigBuilder {
    motions: Vec<String>,
    methods: Vec<Method>,
    runs: usize,
    first_seed: u64,
    demos: usize,
    subsample: usize,
    components: RangeInclusive<usize>,
    stall_fraction: f64,
    gmr_time_cap_factor: f64,
    dt: f64,
    tolerance_fraction: f64,
    grid: usize,
    keep_figures: bool,
}

impl BenchConfig {
    /// Starts from the protocol's defaults.
    pub fn builder() -> BenchConfigBuilder {
        BenchConfigBuilder {
            motions: lasa::SINGLE_PATTERN
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            methods: Method::AVAILABLE.to_vec(),
            runs: 10,
            first_seed: 0,
            demos: 3,
            subsample: 10,
            components: 1..=15,
            stall_fraction: cgmr_sim::PLUS_STALL_FRACTION,
            gmr_time_cap_factor: 4.0,
            dt: 0.002,
            tolerance_fraction: cgmr_eval::DEFAULT_TOLERANCE_FRACTION,
            grid: 10,
            keep_figures: false,
        }
    }

    /// The motions, in run order.
    pub fn motions(&self) -> &[String] {
        &self.motions
    }

    /// The method rows, in table order.
    pub fn methods(&self) -> &[Method] {
        &self.methods
    }

    /// The seeds of the runs.
    pub fn seeds(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.runs as u64).map(|i| self.first_seed + i)
    }

    /// Number of (motion, seed) jobs.
    pub fn job_count(&self) -> usize {
        self.motions.len() * self.runs
    }

    /// Loads every configured motion from `dir`, checking each has enough demonstrations.
    ///
    /// # Errors
    /// [`BenchError::Data`] naming the motion and file, [`BenchError::TooFewDemonstrations`].
    pub fn load_motions(&self, dir: &Path) -> Result<Vec<LasaMotion>, BenchError> {
        self.motions
            .iter()
            .map(|name| {
                let motion = lasa::load_motion(dir, name).map_err(|source| BenchError::Data {
                    motion: name.clone(),
                    source: Box::new(source),
                })?;
                self.check_motion(&motion)?;
                Ok(motion)
            })
            .collect()
    }

    pub(super) fn check_motion(&self, motion: &LasaMotion) -> Result<(), BenchError> {
        if motion.demos.len() < self.demos {
            return Err(BenchError::TooFewDemonstrations {
                motion: motion.name.clone(),
                available: motion.demos.len(),
                requested: self.demos,
            });
        }
        let expected = motion.demos[0].dim();
        if let Some((demo, d)) = motion
            .demos
            .iter()
            .enumerate()
            .find(|(_, d)| d.dim() != expected)
        {
            return Err(BenchError::MixedDimensions {
                motion: motion.name.clone(),
                demo,
                expected,
                found: d.dim(),
            });
        }
        Ok(())
    }

    pub(super) fn settings_record(&self) -> SettingsRecord {
        SettingsRecord {
            motions: self.motions.clone(),
            methods: self.methods.iter().map(|m| m.name().to_owned()).collect(),
            runs: self.runs,
            seeds: self.seeds().collect(),
            demos: self.demos,
            subsample: self.fit.subsample,
            components: [*self.fit.components.start(), *self.fit.components.end()],
            dt: self.dt,
            integrator: "explicit Euler".to_owned(),
            tolerance_fraction: self.tolerance_fraction,
            grid_tolerance: "tolerance_fraction x the diagonal of the data's bounding box (absolute)"
                .to_owned(),
            cgmr_time_cap: "certified: set at the switch (t_max = 2 x longest demonstration, or a stall) from the certified distance then, the Euler contraction factor per sub-step and the norm-equivalence constant, plus one recorded step"
                .to_owned(),
            gmr_time_cap_factor: self.fit.gmr_time_cap_factor,
            stall_fraction: self.fit.stall_fraction,
            grid_per_side: self.grid,
            grid_box_scale: cgmr_eval::GRID_BOX_SCALE,
            velocity_error_field:
                "C-GMR rows: controlled field with omega = c(x) (steady state), B_r (none for C-GMR+) from each demonstration's first point; GMR: the GMR field"
                    .to_owned(),
        }
    }
}

impl BenchConfigBuilder {
    /// Motions by name (each one of `cgmr_data::lasa::MOTIONS`).
    pub fn motions<S: AsRef<str>>(mut self, names: &[S]) -> Self {
        self.motions = names.iter().map(|s| s.as_ref().to_owned()).collect();
        self
    }

    /// The method rows.
    pub fn methods(mut self, methods: &[Method]) -> Self {
        self.methods = methods.to_vec();
        self
    }

    /// Runs (seeds) per motion (>= 1).
    pub fn runs(mut self, runs: usize) -> Self {
        self.runs = runs;
        self
    }

    /// The first run's seed; run `i` uses `first_seed + i`.
    pub fn first_seed(mut self, seed: u64) -> Self {
        self.first_seed = seed;
        self
    }

    /// Demonstrations used per motion, the first ones of the file (>= 1).
    pub fn demos(mut self, demos: usize) -> Self {
        self.demos = demos;
        self
    }

    /// Training subsampling step (>= 1).
    pub fn subsample(mut self, step: usize) -> Self {
        self.subsample = step;
        self
    }

    /// Component counts searched by BIC.
    pub fn components(mut self, range: RangeInclusive<usize>) -> Self {
        self.components = range;
        self
    }

    /// C-GMR+ stall threshold, a fraction of the median demonstrated speed (> 0).
    pub fn stall_fraction(mut self, fraction: f64) -> Self {
        self.stall_fraction = fraction;
        self
    }

    /// The GMR row's time cap as a multiple of the longest demonstration (> 0).
    pub fn gmr_time_cap_factor(mut self, factor: f64) -> Self {
        self.gmr_time_cap_factor = factor;
        self
    }

    /// Rollout time step in seconds (> 0).
    pub fn dt(mut self, dt: f64) -> Self {
        self.dt = dt;
        self
    }

    /// Arrival tolerance as a fraction of the start's distance to the target (> 0).
    pub fn tolerance_fraction(mut self, fraction: f64) -> Self {
        self.tolerance_fraction = fraction;
        self
    }

    /// Convergence grid points per side for the first seed (0 skips the check).
    pub fn grid(mut self, per_side: usize) -> Self {
        self.grid = per_side;
        self
    }

    /// Keep the first seed's models and reproductions for the figures.
    pub fn keep_figures(mut self, keep: bool) -> Self {
        self.keep_figures = keep;
        self
    }

    /// Validates the settings.
    ///
    /// # Errors
    /// [`BenchError::NothingSelected`], [`BenchError::UnknownMotion`],
    /// [`BenchError::Duplicate`], [`BenchError::InvalidSetting`] for the first bad one.
    pub fn build(self) -> Result<BenchConfig, BenchError> {
        if self.motions.is_empty() {
            return Err(BenchError::NothingSelected { list: "motions" });
        }
        if self.methods.is_empty() {
            return Err(BenchError::NothingSelected { list: "methods" });
        }
        for (i, name) in self.motions.iter().enumerate() {
            if !lasa::MOTIONS.contains(&name.as_str()) {
                return Err(BenchError::UnknownMotion { name: name.clone() });
            }
            if self.motions[..i].contains(name) {
                return Err(BenchError::Duplicate {
                    name: name.clone(),
                    list: "motions",
                });
            }
        }
        for (i, method) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(method) {
                return Err(BenchError::Duplicate {
                    name: method.name().to_owned(),
                    list: "methods",
                });
            }
        }
        let at_least_one = |setting, value: usize| {
            if value == 0 {
                Err(BenchError::InvalidSetting {
                    setting,
                    value: 0.0,
                    expected: "1 or more",
                })
            } else {
                Ok(())
            }
        };
        at_least_one("runs", self.runs)?;
        at_least_one("demos", self.demos)?;
        at_least_one("subsample", self.subsample)?;
        at_least_one("components (lower end)", *self.components.start())?;
        if self.components.start() > self.components.end() {
            return Err(BenchError::InvalidSetting {
                setting: "components (upper end)",
                value: *self.components.end() as f64,
                expected: "at least the lower end",
            });
        }
        if self.first_seed.checked_add(self.runs as u64).is_none() {
            return Err(BenchError::InvalidSetting {
                setting: "first_seed",
                value: self.first_seed as f64,
                expected: "first_seed + runs to fit in u64",
            });
        }
        let positive = |setting, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(BenchError::InvalidSetting {
                    setting,
                    value,
                    expected: "a finite value > 0",
                })
            }
        };
        positive("stall_fraction", self.stall_fraction)?;
        positive("gmr_time_cap_factor", self.gmr_time_cap_factor)?;
        positive("dt", self.dt)?;
        positive("tolerance_fraction", self.tolerance_fraction)?;
        if self.grid > 1000 {
            return Err(BenchError::InvalidSetting {
                setting: "grid",
                value: self.grid as f64,
                expected: "at most 1000 points per side",
            });
        }
        Ok(BenchConfig {
            motions: self.motions,
            methods: self.methods,
            runs: self.runs,
            first_seed: self.first_seed,
            demos: self.demos,
            fit: FitSettings {
                components: self.components,
                subsample: self.subsample,
                stall_fraction: self.stall_fraction,
                gmr_time_cap_factor: self.gmr_time_cap_factor,
            },
            dt: self.dt,
            tolerance_fraction: self.tolerance_fraction,
            grid: self.grid,
            keep_figures: self.keep_figures,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_name_what_is_wrong() {
        let err = |b: BenchConfigBuilder| b.build().unwrap_err().to_string();
        assert!(err(BenchConfig::builder().motions(&["Angle", "Nope"])).contains("`Nope`"));
        assert!(err(BenchConfig::builder().motions(&["Angle", "Angle"])).contains("twice"));
        assert!(err(BenchConfig::builder().motions::<&str>(&[])).contains("no motions"));
        assert!(err(BenchConfig::builder().methods(&[])).contains("no methods"));
        assert!(err(BenchConfig::builder().methods(&[Method::Gmr, Method::Gmr])).contains("`GMR`"));
        assert!(err(BenchConfig::builder().runs(0)).contains("`runs`"));
        assert!(err(BenchConfig::builder().demos(0)).contains("`demos`"));
        assert!(err(BenchConfig::builder().dt(f64::NAN)).contains("`dt`"));
        assert!(err(BenchConfig::builder().dt(0.0)).contains("`dt`"));
        assert!(err(BenchConfig::builder().tolerance_fraction(-1.0)).contains("tolerance"));
        assert!(
            err(BenchConfig::builder().components(RangeInclusive::new(3, 2)))
                .contains("components")
        );
        assert!(err(BenchConfig::builder().first_seed(u64::MAX)).contains("first_seed"));
    }

    #[test]
    fn defaults_are_the_protocols() {
        let config = BenchConfig::builder().build().unwrap();
        assert_eq!(config.motions().len(), 26);
        assert_eq!(config.methods(), &Method::AVAILABLE);
        assert_eq!(config.job_count(), 260);
        assert_eq!(
            config.seeds().collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
        let s = config.settings_record();
        assert_eq!(
            (s.demos, s.subsample, s.components, s.dt),
            (3, 10, [1, 15], 0.002)
        );
    }
}
