//! SVG figures of `cargo xtask bench-lasa` (paper section 3), one module per figure:
//!
//! - [`fig4()`]: one panel per motion with the stabilised field's streamlines, the regions
//!   `D_r` / `B_r` / `C_r`, the demonstrations, the reproductions and the target (Fig. 4).
//! - [`quantile_bars`]: one bar per method at the median with a 10%-90% error bar, on a
//!   linear or logarithmic axis (Fig. 5 and 8).
//! - [`fig9()`]: generalisation of one motion, (a) from many starts with the line style telling
//!   whether the rollout ever was in `D_r`, (b) steered to another target (Fig. 9).
//!
//! Geometry (`geometry.rs`: extents, clipped and thinned polylines, region cells,
//! streamlines) is computed first, with every input error reported as a [`FigureError`];
//! drawing comes after (`draw.rs` holds what the figures share). Points that are not finite
//! are skipped, and lines are clipped to the panel, so odd data gives an odd picture, never
//! a panic.

mod bars;
mod draw;
mod fig4;
mod fig9;
mod geometry;
#[cfg(test)]
mod tests;

use std::path::PathBuf;

use cgmr_sim::SimError;

pub use bars::{QuantileRow, quantile_bars};
pub use fig4::{Fig4Panel, fig4};
pub use fig9::fig9;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// Nothing was given to draw.
    #[error("{what} is empty: nothing to draw")]
    Empty {
        /// What is empty.
        what: &'static str,
    },
    /// A panel of [`fig4()`] has no demonstration to frame it.
    #[error("panel {panel:?} has no demonstration")]
    NoDemonstrations {
        /// The panel's name.
        panel: String,
    },
    /// The figures show planar motions only.
    #[error("{what} is {dim}-dimensional; the figures draw 2-D motions only")]
    NotPlanar {
        /// What has the wrong dimension.
        what: &'static str,
        /// Its dimension.
        dim: usize,
    },
    /// No finite point to frame a plot with.
    #[error("{what} has no finite point to frame the plot")]
    NoFiniteData {
        /// What was looked at.
        what: &'static str,
    },
    /// The model refused a start or target.
    #[error("{figure}, panel {panel:?}: {source}")]
    Simulation {
        /// The figure being drawn.
        figure: &'static str,
        /// The panel being drawn.
        panel: String,
        /// The model's error (boxed: it is large).
        source: Box<SimError>,
    },
    /// plotters failed (typically writing the file).
    #[error("drawing {path}: {message}")]
    Draw {
        /// The figure's file.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
}
