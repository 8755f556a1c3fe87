//! The LASA benchmark harness: the configuration ([`BenchConfig`], `config.rs`), the run
//! over (motion x seed) jobs (`run.rs`) and what it returns.

mod config;
mod run;

use cgmr_data::Demonstration;
use cgmr_sim::CgmrModel;

pub use config::{BenchConfig, BenchConfigBuilder};

use crate::methods::Method;
use crate::report::BenchReport;

/// What a run returns: the serialisable report and, when asked for, what the figures need.
#[derive(Debug, Clone)]
pub struct BenchOutput {
    /// Every figure of the run, aggregated.
    pub report: BenchReport,
    /// Per motion, the first seed's C-GMR and C-GMR+ models and reproductions (empty unless
    /// [`BenchConfigBuilder::keep_figures`] was set).
    pub figures: Vec<MotionFigure>,
}

/// The data of one motion's panel in the figures (first seed).
#[derive(Debug, Clone)]
pub struct MotionFigure {
    /// The motion.
    pub name: String,
    /// The row drawn: C-GMR or C-GMR+.
    pub method: Method,
    /// The demonstrations used.
    pub demos: Vec<Demonstration>,
    /// The row's model.
    pub model: CgmrModel,
    /// Its reproductions, one per demonstration.
    pub reproductions: Vec<cgmr_core::Trajectory>,
}
