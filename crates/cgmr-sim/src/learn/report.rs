//! What learning did: [`LearnReport`] and [`StageTimings`].

use std::time::Duration;

use cgmr_gmm::ComponentScore;

/// What learning did and how long each stage took.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct LearnReport {
    /// The chosen number of components.
    pub n_components: usize,
    /// Scores of every `K` tried, in increasing `K` (in the data's units).
    pub scores: Vec<ComponentScore>,
    /// The largest `K` tried: the end of the range, or where early stopping ended the sweep.
    pub largest_tried: usize,
    /// Whether the chosen `K` is the largest tried: the criterion was still improving at
    /// the end of the range, so a wider range may choose more components.
    pub best_is_largest_tried: bool,
    /// Whether early stopping ended the sweep before the end of the range.
    pub stopped_early: bool,
    /// Training samples after subsampling.
    pub n_samples: usize,
    /// The contraction rate the gains were asked for (1/s): explicit or derived.
    pub rate: f64,
    /// The certified contraction rate of the gains (1/s), at least [`LearnReport::rate`].
    pub certified_rate: f64,
    /// Wall-clock time of each stage.
    pub timings: StageTimings,
}

impl LearnReport {
    /// A warning for the user when the chosen `K` is the largest tried (`None` otherwise):
    /// what the command line prints after learning.
    pub fn selection_warning(&self) -> Option<String> {
        if !self.best_is_largest_tried {
            return None;
        }
        Some(format!(
            "the best number of components ({}) is the largest tried: the criterion was still \
             improving; try a wider range (e.g. components 1..={}) to see whether more fit better",
            self.n_components,
            2 * self.largest_tried
        ))
    }
}

/// Wall-clock times of the learning stages.
#[derive(Clone, Copy, Debug, Default)]
#[non_exhaustive]
pub struct StageTimings {
    /// The EM fits over the component range.
    pub selection: Duration,
    /// Conditioning the chosen mixture.
    pub regression: Duration,
    /// Building the demonstration area.
    pub area: Duration,
    /// Computing the gains.
    pub gains: Duration,
    /// Everything, from demonstrations to a ready model.
    pub total: Duration,
}
