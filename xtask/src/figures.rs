//! SVG figures of `cargo xtask bench-lasa` (paper section 3):
//!
//! - [`fig4`]: one panel per motion with the stabilised field's streamlines, the regions
//!   `D_r` / `B_r` / `C_r`, the demonstrations, the reproductions and the target (Fig. 4).
//! - [`quantile_bars`]: one bar per method at the median with a 10%-90% error bar, on a
//!   linear or logarithmic axis (Fig. 5 and 8).
//! - [`fig9`]: generalisation of one motion, (a) from many starts with the line style telling
//!   whether the rollout ever was in `D_r`, (b) steered to another target (Fig. 9).
//!
//! Geometry (extents, clipped and thinned polylines, region cells, streamlines) is computed
//! first, with every input error reported as a [`FigureError`]; drawing comes after. Points
//! that are not finite are skipped, and lines are clipped to the panel, so odd data gives an
//! odd picture, never a panic.

use std::path::{Path, PathBuf};

use cgmr_data::Demonstration;
use cgmr_eval::Summary;
use cgmr_region::{Region, TargetBall};
use cgmr_sim::{CgmrModel, RolloutConfig, SimError, Trajectory, VectorField};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One motion of [`fig4`]: its demonstrations, the learned model and its reproductions
/// (typically one rollout from each demonstration's start).
pub struct Fig4Panel<'a> {
    /// The motion's name, the panel's title.
    pub name: &'a str,
    /// The demonstrations (at least one); they frame the panel.
    pub demos: &'a [Demonstration],
    /// The learned model; its field and regions are drawn for `demos[0]`'s start.
    pub model: &'a CgmrModel,
    /// Rollouts of the model, drawn in red (may be empty).
    pub reproductions: &'a [Trajectory],
}

/// One bar of [`quantile_bars`].
pub struct QuantileRow {
    /// The method's name, written under its bar.
    pub method: String,
    /// The values' median (bar height) and 10% / 90% quantiles (error bar).
    pub summary: Summary,
}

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
    /// A panel of [`fig4`] has no demonstration to frame it.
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

type DrawResult<T> = Result<T, DrawingAreaErrorKind<std::io::Error>>;
type Plane<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Polyline = Vec<(f64, f64)>;

fn draw_error(path: &Path) -> impl FnOnce(DrawingAreaErrorKind<std::io::Error>) -> FigureError {
    move |e| FigureError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

// Colours chosen to read on screen and in print: pale region fills under grey streamlines,
// black data, saturated red reproductions.
const DEMO_AREA_FILL: RGBColor = RGBColor(204, 224, 245);
const TARGET_BALL_FILL: RGBColor = RGBColor(250, 206, 206);
const STREAMLINE: RGBColor = RGBColor(140, 140, 140);
const REPRODUCTION: RGBColor = RGBColor(215, 25, 28);
const LIGHT_DEMO: RGBColor = RGBColor(175, 175, 175);
const BAR_FILL: RGBColor = RGBColor(120, 160, 205);

/// plotters labels the decades from `ceil(log10(low))`; rounding can make that skip the
/// bottom decade, which this factor on the bottom avoids.
const LOG_AXIS_SLACK: f64 = 1.0 - 1e-9;
/// Region cells per side of a panel.
const REGION_CELLS: usize = 80;
/// Streamline seeds per side of a panel.
const STREAMLINE_SEEDS: usize = 15;
/// RK4 steps per streamline, each a tenth of the seed spacing long.
const STREAMLINE_STEPS: usize = 14;
/// Polylines are thinned to points at least this fraction of the panel apart.
const THINNING: f64 = 1.0 / 500.0;

const FIG4_COLUMNS: usize = 6;
const FIG4_PANEL_PX: u32 = 300;
const FIG9_PX: u32 = 640;
/// Extra height above a [`fig9`] panel's data for the legend.
const LEGEND_ROOM: f64 = 0.22;
const FIG9_STARTS_PER_SIDE: (usize, usize) = (5, 4);

// ---------------------------------------------------------------------------------------
// Geometry
// ---------------------------------------------------------------------------------------

/// An axis-aligned box `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Extent {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

fn is_finite_point(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

impl Extent {
    /// The bounding box of the finite points, if there is one.
    fn of_points(points: impl IntoIterator<Item = [f64; 2]>) -> Option<Extent> {
        let mut extent: Option<Extent> = None;
        for p in points.into_iter().filter(|p| is_finite_point(*p)) {
            extent = Some(match extent {
                None => Extent {
                    x0: p[0],
                    x1: p[0],
                    y0: p[1],
                    y1: p[1],
                },
                Some(e) => e.including(p),
            });
        }
        extent
    }

    fn including(self, p: [f64; 2]) -> Extent {
        if !is_finite_point(p) {
            return self;
        }
        Extent {
            x0: self.x0.min(p[0]),
            x1: self.x1.max(p[0]),
            y0: self.y0.min(p[1]),
            y1: self.y1.max(p[1]),
        }
    }

    fn center(&self) -> [f64; 2] {
        [0.5 * self.x0 + 0.5 * self.x1, 0.5 * self.y0 + 0.5 * self.y1]
    }

    fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// The larger side.
    fn size(&self) -> f64 {
        self.width().max(self.height())
    }

    /// Scaled by `factor` about its centre.
    fn scaled(&self, factor: f64) -> Extent {
        let [cx, cy] = self.center();
        let (hw, hh) = (0.5 * factor * self.width(), 0.5 * factor * self.height());
        Extent {
            x0: cx - hw,
            x1: cx + hw,
            y0: cy - hh,
            y1: cy + hh,
        }
    }

    /// A square box around this one, `1 + 2 margin` times its larger side, so that panels
    /// keep the motion's aspect ratio; a degenerate box (one point) gets a unit-ish side.
    fn squared_with_margin(&self, margin: f64) -> Extent {
        let [cx, cy] = self.center();
        let mut side = self.size() * (1.0 + 2.0 * margin);
        if !(side > 0.0 && side.is_finite()) {
            side = (0.2 * cx.abs().max(cy.abs())).max(1.0);
        }
        let half = 0.5 * side;
        Extent {
            x0: cx - half,
            x1: cx + half,
            y0: cy - half,
            y1: cy + half,
        }
    }

    /// Each side at least a quarter of the larger one (a point gets a unit-ish square), so
    /// that starts spread over a straight-line motion too.
    fn widened(&self) -> Extent {
        let size = self.size();
        if !(size > 0.0 && size.is_finite()) {
            return self.squared_with_margin(0.0);
        }
        let [cx, cy] = self.center();
        let (hw, hh) = (
            0.5 * self.width().max(0.25 * size),
            0.5 * self.height().max(0.25 * size),
        );
        Extent {
            x0: cx - hw,
            x1: cx + hw,
            y0: cy - hh,
            y1: cy + hh,
        }
    }

    /// Taller by [`LEGEND_ROOM`] of its height, added on top, where the legend goes.
    fn with_legend_room(&self) -> Extent {
        Extent {
            y1: self.y1 + LEGEND_ROOM * self.height(),
            ..*self
        }
    }

    fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }

    /// The part of segment `a`-`b` inside the box (Liang-Barsky), if any.
    fn clip_segment(&self, a: [f64; 2], b: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
        let d = [b[0] - a[0], b[1] - a[1]];
        if !is_finite_point(d) {
            return None;
        }
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for (p, q) in [
            (-d[0], a[0] - self.x0),
            (d[0], self.x1 - a[0]),
            (-d[1], a[1] - self.y0),
            (d[1], self.y1 - a[1]),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    if r > t1 {
                        return None;
                    }
                    t0 = t0.max(r);
                } else {
                    if r < t0 {
                        return None;
                    }
                    t1 = t1.min(r);
                }
            }
        }
        // Exact end points when not clipped, so that runs join up.
        let at = |t: f64| match t {
            0.0 => a,
            1.0 => b,
            _ => [a[0] + t * d[0], a[1] + t * d[1]],
        };
        Some((at(t0), at(t1)))
    }
}

/// Splits a polyline into the runs that lie inside `extent` (cut at its border and at
/// non-finite points), dropping points closer than `min_step` to the last kept one (the
/// last point of each run is always kept). Runs of fewer than two points are dropped.
fn clipped_runs(
    points: impl IntoIterator<Item = [f64; 2]>,
    extent: &Extent,
    min_step: f64,
) -> Vec<Polyline> {
    fn flush(run: &mut Polyline, pending: &mut Option<[f64; 2]>, runs: &mut Vec<Polyline>) {
        if let Some(p) = pending.take() {
            run.push((p[0], p[1]));
        }
        if run.len() >= 2 {
            runs.push(std::mem::take(run));
        } else {
            run.clear();
        }
    }
    let mut runs = Vec::new();
    let mut run: Polyline = Vec::new();
    let mut pending: Option<[f64; 2]> = None;
    let mut previous: Option<[f64; 2]> = None;
    for p in points {
        if !is_finite_point(p) {
            flush(&mut run, &mut pending, &mut runs);
            previous = None;
            continue;
        }
        match previous {
            None => {
                if extent.contains(p) {
                    run.push((p[0], p[1]));
                }
            }
            Some(a) => match extent.clip_segment(a, p) {
                None => flush(&mut run, &mut pending, &mut runs),
                Some((from, to)) => {
                    if run.is_empty() {
                        run.push((from[0], from[1]));
                    }
                    let left = to != p;
                    let (lx, ly) = run[run.len() - 1];
                    let step = (to[0] - lx).hypot(to[1] - ly);
                    if step >= min_step || left {
                        run.push((to[0], to[1]));
                        pending = None;
                    } else {
                        pending = Some(to);
                    }
                    if left {
                        flush(&mut run, &mut pending, &mut runs);
                    }
                }
            },
        }
        previous = Some(p);
    }
    flush(&mut run, &mut pending, &mut runs);
    runs
}

fn positions_2d(positions: &[f64]) -> impl Iterator<Item = [f64; 2]> + '_ {
    positions.chunks_exact(2).map(|c| [c[0], c[1]])
}

fn demo_points(demos: &[Demonstration]) -> impl Iterator<Item = [f64; 2]> + '_ {
    demos.iter().flat_map(|d| positions_2d(d.positions()))
}

fn check_planar_demos(demos: &[Demonstration]) -> Result<(), FigureError> {
    match demos.iter().find(|d| d.dim() != 2) {
        Some(d) => Err(FigureError::NotPlanar {
            what: "a demonstration",
            dim: d.dim(),
        }),
        None => Ok(()),
    }
}

fn check_planar_model(model: &CgmrModel) -> Result<(), FigureError> {
    if model.dim() == 2 {
        Ok(())
    } else {
        Err(FigureError::NotPlanar {
            what: "the model",
            dim: model.dim(),
        })
    }
}

/// How a region cell is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Shade {
    DemonstrationArea,
    TargetBall,
}

impl Shade {
    fn colour(self) -> RGBColor {
        match self {
            Shade::DemonstrationArea => DEMO_AREA_FILL,
            Shade::TargetBall => TARGET_BALL_FILL,
        }
    }
}

/// A shaded rectangle: a run of equally shaded cells of one grid row.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ShadedRun {
    corners: [(f64, f64); 2],
    shade: Shade,
}

/// Classifies the centres of a `cells x cells` grid over `extent` and merges each row's
/// neighbouring cells of equal shade into one rectangle (far fewer SVG elements).
fn shaded_runs(
    extent: &Extent,
    cells: usize,
    mut shade_of: impl FnMut([f64; 2]) -> Option<Shade>,
) -> Vec<ShadedRun> {
    let (dx, dy) = (
        extent.width() / cells as f64,
        extent.height() / cells as f64,
    );
    let mut runs = Vec::new();
    for j in 0..cells {
        let (y0, y1) = (extent.y0 + j as f64 * dy, extent.y0 + (j + 1) as f64 * dy);
        let y = 0.5 * (y0 + y1);
        let mut current: Option<(usize, Shade)> = None;
        for i in 0..=cells {
            let shade = if i < cells {
                shade_of([extent.x0 + (i as f64 + 0.5) * dx, y])
            } else {
                None
            };
            match current {
                Some((_, s)) if Some(s) == shade => {}
                _ => {
                    if let Some((first, s)) = current {
                        runs.push(ShadedRun {
                            corners: [
                                (extent.x0 + first as f64 * dx, y0),
                                (extent.x0 + i as f64 * dx, y1),
                            ],
                            shade: s,
                        });
                    }
                    current = shade.map(|s| (i, s));
                }
            }
        }
    }
    runs
}

/// The regions of `model` for target ball `ball`: `D_r` and `B_r` shaded, `C_r` not.
fn region_runs(model: &CgmrModel, ball: &TargetBall, extent: &Extent) -> Vec<ShadedRun> {
    let mut scratch = model.scratch();
    shaded_runs(extent, REGION_CELLS, |p| {
        match model.classify(&p, ball, &mut scratch) {
            Region::Demonstration => Some(Shade::DemonstrationArea),
            Region::TargetBall => Some(Shade::TargetBall),
            Region::Contraction => None,
        }
    })
}

/// The demonstration area `D_tot` of `model` (independent of any start), shaded.
fn demonstration_area_runs(model: &CgmrModel, extent: &Extent) -> Vec<ShadedRun> {
    let mut gmr_scratch = model.gmr().scratch();
    shaded_runs(extent, REGION_CELLS, |p| {
        model.gmr().evaluate(&p, &mut gmr_scratch);
        model
            .area()
            .contains(gmr_scratch.log_densities())
            .then_some(Shade::DemonstrationArea)
    })
}

/// Streamlines of `field` (2-D) from a `seeds x seeds` grid of cell centres over `extent`,
/// each followed for `steps` RK4 steps of the normalised direction field, so every line
/// has the same length whatever the local speed; plus a small arrowhead at each end. Stops
/// where the field vanishes, stops being finite, or leaves the extent.
fn streamlines<F: VectorField>(
    field: &F,
    extent: &Extent,
    seeds: usize,
    steps: usize,
) -> Vec<Polyline> {
    let mut scratch = field.scratch();
    let mut velocity = [0.0; 2];
    let spacing = extent.size() / seeds as f64;
    let h = 0.1 * spacing;
    let mut direction = |x: [f64; 2]| -> Option<[f64; 2]> {
        if !is_finite_point(x) {
            return None;
        }
        field.velocity(&x, &mut velocity, &mut scratch);
        let speed = velocity[0].hypot(velocity[1]);
        (speed > 0.0 && speed.is_finite()).then(|| [velocity[0] / speed, velocity[1] / speed])
    };
    let mut lines = Vec::new();
    for j in 0..seeds {
        for i in 0..seeds {
            let mut x = [
                extent.x0 + (i as f64 + 0.5) * extent.width() / seeds as f64,
                extent.y0 + (j as f64 + 0.5) * extent.height() / seeds as f64,
            ];
            let mut line = vec![(x[0], x[1])];
            let mut last_direction = None;
            for _ in 0..steps {
                let Some(k1) = direction(x) else { break };
                let Some(k2) = direction([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]) else {
                    break;
                };
                let Some(k3) = direction([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]) else {
                    break;
                };
                let Some(k4) = direction([x[0] + h * k3[0], x[1] + h * k3[1]]) else {
                    break;
                };
                let next = [
                    x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                    x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                ];
                if !is_finite_point(next) || !extent.contains(next) {
                    break;
                }
                last_direction = Some([next[0] - x[0], next[1] - x[1]]);
                x = next;
                line.push((x[0], x[1]));
            }
            if line.len() < 2 {
                continue;
            }
            lines.push(line);
            if let Some(d) = last_direction {
                let norm = d[0].hypot(d[1]);
                if norm > 0.0 {
                    lines.push(arrowhead(x, [d[0] / norm, d[1] / norm], 0.22 * spacing));
                }
            }
        }
    }
    lines
}

/// Two barbs at `tip` pointing along the unit `direction`.
fn arrowhead(tip: [f64; 2], direction: [f64; 2], length: f64) -> Polyline {
    let (sin, cos) = 0.45_f64.sin_cos();
    let back = [-direction[0], -direction[1]];
    let barb = |s: f64| {
        (
            tip[0] + length * (back[0] * cos - s * back[1] * sin),
            tip[1] + length * (s * back[0] * sin + back[1] * cos),
        )
    };
    vec![barb(1.0), (tip[0], tip[1]), barb(-1.0)]
}

// ---------------------------------------------------------------------------------------
// Fig. 4
// ---------------------------------------------------------------------------------------

/// Everything one panel of [`fig4`] draws, in data coordinates.
struct Fig4Geometry<'a> {
    name: &'a str,
    extent: Extent,
    regions: Vec<ShadedRun>,
    streamlines: Vec<Polyline>,
    demos: Vec<Polyline>,
    demo_starts: Vec<(f64, f64)>,
    reproductions: Vec<Polyline>,
    target: (f64, f64),
}

fn fig4_geometry<'a>(panel: &Fig4Panel<'a>) -> Result<Fig4Geometry<'a>, FigureError> {
    let first = panel
        .demos
        .first()
        .ok_or_else(|| FigureError::NoDemonstrations {
            panel: panel.name.to_owned(),
        })?;
    check_planar_demos(panel.demos)?;
    check_planar_model(panel.model)?;
    let model = panel.model;
    let target = [model.target()[0], model.target()[1]];
    let extent = Extent::of_points(demo_points(panel.demos))
        .ok_or(FigureError::NoFiniteData {
            what: "the demonstrations",
        })?
        .including(target)
        .squared_with_margin(0.08);
    let ball = model
        .ball_for(first.start())
        .map_err(|source| FigureError::Simulation {
            figure: "fig4",
            panel: panel.name.to_owned(),
            source: Box::new(source),
        })?;
    let min_step = THINNING * extent.size();
    let regions = region_runs(model, &ball, &extent);
    let field = model.steady_state_field(ball);
    let streamlines = streamlines(&field, &extent, STREAMLINE_SEEDS, STREAMLINE_STEPS);
    let demos = panel
        .demos
        .iter()
        .flat_map(|d| clipped_runs(positions_2d(d.positions()), &extent, min_step))
        .collect();
    let demo_starts = panel
        .demos
        .iter()
        .map(|d| (d.start()[0], d.start()[1]))
        .filter(|&(x, y)| extent.contains([x, y]))
        .collect();
    let reproductions = panel
        .reproductions
        .iter()
        .filter(|t| t.dim() == 2)
        .flat_map(|t| clipped_runs(positions_2d(t.positions()), &extent, min_step))
        .collect();
    Ok(Fig4Geometry {
        name: panel.name,
        extent,
        regions,
        streamlines,
        demos,
        demo_starts,
        reproductions,
        target: (target[0], target[1]),
    })
}

/// Fig. 4: a grid of panels ([`FIG4_COLUMNS`] wide), one per motion, each showing the
/// streamlines of the stabilised field (`omega = c(x)`, grey), `D_r` (light blue), `B_r`
/// (light red) and `C_r` (white) for the first demonstration's start, the demonstrations
/// (black, a dot at each start), the reproductions (red) and the target (black ring).
/// Each panel frames its demonstrations and target with a margin, in equal x/y scale.
///
/// # Errors
/// [`FigureError::Empty`] without panels, [`FigureError::NoDemonstrations`] for a panel
/// without demonstrations, [`FigureError::NotPlanar`] / [`FigureError::NoFiniteData`] for
/// data that cannot be framed, [`FigureError::Simulation`] if the model rejects the start,
/// [`FigureError::Draw`] if the file cannot be written.
pub fn fig4(path: &Path, panels: &[Fig4Panel<'_>]) -> Result<(), FigureError> {
    if panels.is_empty() {
        return Err(FigureError::Empty {
            what: "the panel list",
        });
    }
    let geometries = panels
        .iter()
        .map(fig4_geometry)
        .collect::<Result<Vec<_>, _>>()?;
    draw_fig4(path, &geometries).map_err(draw_error(path))
}

fn draw_fig4(path: &Path, panels: &[Fig4Geometry<'_>]) -> DrawResult<()> {
    let columns = panels.len().min(FIG4_COLUMNS);
    let rows = panels.len().div_ceil(columns);
    let title_px = 48;
    let grid_width = columns as u32 * FIG4_PANEL_PX;
    // Wide enough for the two-line key even with one or two panels.
    let size = (grid_width.max(620), rows as u32 * FIG4_PANEL_PX + title_px);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, grid) = root.split_vertically(title_px);
    let (grid, _) = grid.split_horizontally(grid_width);
    for (line, text) in [
        "C-GMR: streamlines of the stabilised field (grey); D_r light blue, B_r light red, C_r white;",
        "demonstrations black (dot at the start), reproductions red, target ringed.",
    ]
    .iter()
    .enumerate()
    {
        title.draw(&Text::new(*text, (10, 8 + 19 * line as i32), ("sans-serif", 14)))?;
    }
    for (area, panel) in grid.split_evenly((rows, columns)).iter().zip(panels) {
        draw_fig4_panel(area, panel)?;
    }
    root.present()
}

fn draw_fig4_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    panel: &Fig4Geometry<'_>,
) -> DrawResult<()> {
    let e = panel.extent;
    let mut chart = ChartBuilder::on(area)
        .caption(panel.name, ("sans-serif", 16))
        .margin(6)
        .x_label_area_size(20)
        .y_label_area_size(36)
        .build_cartesian_2d(e.x0..e.x1, e.y0..e.y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(4)
        .y_labels(4)
        .label_style(("sans-serif", 10))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .draw()?;
    draw_shaded(&mut chart, &panel.regions)?;
    draw_lines(&mut chart, &panel.streamlines, STREAMLINE.stroke_width(1))?;
    // Reproductions under the thinner demonstrations, so that both stay visible.
    draw_lines(
        &mut chart,
        &panel.reproductions,
        REPRODUCTION.stroke_width(2),
    )?;
    draw_lines(&mut chart, &panel.demos, BLACK.stroke_width(1))?;
    chart.draw_series(
        panel
            .demo_starts
            .iter()
            .map(|&p| Circle::new(p, 2, BLACK.filled())),
    )?;
    draw_target(&mut chart, panel.target, &BLACK)?;
    Ok(())
}

fn draw_shaded(chart: &mut Plane<'_, '_>, runs: &[ShadedRun]) -> DrawResult<()> {
    chart.draw_series(
        runs.iter()
            .map(|r| Rectangle::new(r.corners, r.shade.colour().filled())),
    )?;
    Ok(())
}

fn draw_lines(chart: &mut Plane<'_, '_>, lines: &[Polyline], style: ShapeStyle) -> DrawResult<()> {
    chart.draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style)))?;
    Ok(())
}

fn draw_dashed(chart: &mut Plane<'_, '_>, lines: &[Polyline], style: ShapeStyle) -> DrawResult<()> {
    for line in lines {
        chart.draw_series(DashedLineSeries::new(line.iter().copied(), 7, 5, style))?;
    }
    Ok(())
}

/// A filled dot in a ring.
fn draw_target(chart: &mut Plane<'_, '_>, at: (f64, f64), colour: &RGBColor) -> DrawResult<()> {
    chart.draw_series([
        Circle::new(at, 7, colour.stroke_width(2)),
        Circle::new(at, 3, colour.filled()),
    ])?;
    Ok(())
}

/// Axis tick text: plain for moderate magnitudes, scientific otherwise.
fn format_tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_owned()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let decimals = if a >= 100.0 {
            0
        } else {
            (2.0 - a.log10().floor()).clamp(0.0, 6.0) as usize
        };
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    }
}

/// Three significant digits.
fn format_value(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_owned()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let decimals = (2.0 - a.log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{v:.decimals$}")
    }
}

// ---------------------------------------------------------------------------------------
// Fig. 5 / 8
// ---------------------------------------------------------------------------------------

/// One bar, ready to draw: values already clamped to the axis.
#[derive(Clone, Debug, PartialEq)]
struct Bar {
    method: String,
    /// `(q10, median, q90)`, or `None` when a value is not finite (no bar drawn).
    values: Option<(f64, f64, f64)>,
    /// The median as given, for the label.
    median: f64,
}

/// The y-axis of a bar chart.
#[derive(Clone, Debug, PartialEq)]
struct BarAxis {
    low: f64,
    high: f64,
    /// Values `<= 0` drawn at `low` on a log axis: the caption says so.
    clamped: usize,
    /// Rows without a finite summary.
    skipped: usize,
}

/// Bars and axis for `rows`: a linear axis from `min(0, q10)` to a bit above the largest
/// `q90`; a log axis spanning whole decades around the positive values, non-positive values
/// clamped to its bottom (`floor`).
fn bar_layout(rows: &[QuantileRow], log_scale: bool) -> (Vec<Bar>, BarAxis) {
    let finite = |s: &Summary| s.q10.is_finite() && s.median.is_finite() && s.q90.is_finite();
    let values = || {
        rows.iter()
            .filter(|r| finite(&r.summary))
            .flat_map(|r| [r.summary.q10, r.summary.median, r.summary.q90])
    };
    let skipped = rows.iter().filter(|r| !finite(&r.summary)).count();
    let (low, high) = if log_scale {
        let positive = values().filter(|v| *v > 0.0);
        let (min, max) = positive.fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        if max > 0.0 {
            let low = 10f64.powf(min.log10().floor());
            let mut high = 10f64.powf(max.log10().ceil());
            if high <= low {
                high = low * 10.0;
            }
            (low, high)
        } else {
            (0.1, 1.0)
        }
    } else {
        let (min, max) = values().fold((0.0_f64, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let span = max - min;
        if span > 0.0 && span.is_finite() {
            (
                if min < 0.0 { min - 0.08 * span } else { 0.0 },
                max + 0.12 * span,
            )
        } else {
            (0.0, 1.0)
        }
    };
    let mut clamped = 0;
    let bars = rows
        .iter()
        .map(|r| {
            let s = &r.summary;
            let values = finite(s).then(|| {
                let mut clamp = |v: f64| {
                    if log_scale && v <= 0.0 {
                        clamped += 1;
                        low
                    } else {
                        v
                    }
                };
                (clamp(s.q10), clamp(s.median), clamp(s.q90))
            });
            Bar {
                method: r.method.clone(),
                values,
                median: s.median,
            }
        })
        .collect();
    (
        bars,
        BarAxis {
            low,
            high,
            clamped,
            skipped,
        },
    )
}

/// Fig. 5 / 8: one bar per method at the median, with a black 10%-90% error bar and the
/// median written above it; method names under the bars; a logarithmic y-axis (whole
/// decades) when `log_scale`. On a log axis, values `<= 0` are drawn at the axis' bottom and
/// a caption says how many; rows whose summary is not finite get no bar and a caption too.
///
/// # Errors
/// [`FigureError::Empty`] without rows, [`FigureError::Draw`] if the file cannot be written.
pub fn quantile_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    rows: &[QuantileRow],
    log_scale: bool,
) -> Result<(), FigureError> {
    if rows.is_empty() {
        return Err(FigureError::Empty {
            what: "the method rows",
        });
    }
    let (bars, axis) = bar_layout(rows, log_scale);
    let mut notes = Vec::new();
    if axis.clamped > 0 {
        notes.push(format!(
            "{} value(s) <= 0 drawn at the axis floor {} (log scale)",
            axis.clamped,
            format_value(axis.low)
        ));
    }
    if axis.skipped > 0 {
        notes.push(format!(
            "{} method(s) without finite values: no bar",
            axis.skipped
        ));
    }
    let width = (140 * bars.len() as u32 + 140).max(520);
    let root = SVGBackend::new(path, (width, 460)).into_drawing_area();
    let drawn = (|| -> DrawResult<()> {
        root.fill(&WHITE)?;
        let chart = BarChart {
            title,
            y_label,
            bars: &bars,
            axis: &axis,
            notes: &notes,
        };
        let x_range = -0.5..bars.len() as f64 - 0.5;
        if log_scale {
            draw_bars(
                &root,
                &chart,
                x_range,
                (axis.low * LOG_AXIS_SLACK..axis.high).log_scale(),
            )?;
        } else {
            draw_bars(&root, &chart, x_range, axis.low..axis.high)?;
        }
        root.present()
    })();
    drawn.map_err(draw_error(path))
}

/// What a bar chart shows, apart from its axes' types.
struct BarChart<'a> {
    title: &'a str,
    y_label: &'a str,
    bars: &'a [Bar],
    axis: &'a BarAxis,
    notes: &'a [String],
}

/// Draws `chart` with y-axis `y_range` (linear or logarithmic: different types).
fn draw_bars<Y>(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    chart: &BarChart<'_>,
    x_range: std::ops::Range<f64>,
    y_range: Y,
) -> DrawResult<()>
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let BarChart {
        title,
        y_label,
        bars,
        axis,
        notes,
    } = *chart;
    let note_px = 18 * notes.len() as u32;
    let (plot, footer) = root.split_vertically(root.dim_in_pixel().1 - note_px);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(x_range, y_range)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc(y_label)
        .y_labels(10)
        .y_label_formatter(&|v| format_tick(*v))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(WHITE)
        .draw()?;
    let half_bar = 0.32;
    let name_style = TextStyle::from(("sans-serif", 13)).pos(Pos::new(HPos::Center, VPos::Top));
    let value_style = TextStyle::from(("sans-serif", 11)).pos(Pos::new(HPos::Right, VPos::Bottom));
    for (i, bar) in bars.iter().enumerate() {
        let x = i as f64;
        chart.draw_series([EmptyElement::at((x, axis.low))
            + Text::new(bar.method.clone(), (0, 8), name_style.clone())])?;
        let Some((q10, median, q90)) = bar.values else {
            continue;
        };
        chart.draw_series([Rectangle::new(
            [(x - half_bar, axis.low), (x + half_bar, median)],
            BAR_FILL.filled(),
        )])?;
        let cap = 0.12;
        let whisker = BLACK.stroke_width(2);
        chart.draw_series([
            PathElement::new(vec![(x, q10), (x, q90)], whisker),
            PathElement::new(vec![(x - cap, q10), (x + cap, q10)], whisker),
            PathElement::new(vec![(x - cap, q90), (x + cap, q90)], whisker),
        ])?;
        // Left of the error bar's caps, just above the bar's top.
        chart.draw_series([EmptyElement::at((x - cap, median))
            + Text::new(format_value(bar.median), (-4, -3), value_style.clone())])?;
    }
    for (j, note) in notes.iter().enumerate() {
        footer.draw(&Text::new(
            note.as_str(),
            (12, 2 + 18 * j as i32),
            ("sans-serif", 12),
        ))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Fig. 9
// ---------------------------------------------------------------------------------------

/// Starts spread over `box_`: a `columns x rows` grid including the border.
fn grid_starts(box_: &Extent, (columns, rows): (usize, usize)) -> Vec<[f64; 2]> {
    let fraction = |i: usize, n: usize| {
        if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.5
        }
    };
    (0..rows)
        .flat_map(|j| {
            (0..columns).map(move |i| {
                [
                    box_.x0 + fraction(i, columns) * box_.width(),
                    box_.y0 + fraction(j, rows) * box_.height(),
                ]
            })
        })
        .collect()
}

/// Rollouts from `starts`, each with whether it ever was in `D_r`.
fn rollouts_from(
    model: &CgmrModel,
    starts: &[[f64; 2]],
    panel: &'static str,
) -> Result<Vec<(Trajectory, bool)>, FigureError> {
    starts
        .iter()
        .filter(|s| is_finite_point(**s))
        .map(|s| {
            model
                .rollout(s, &RolloutConfig::default())
                .map(|r| {
                    let in_demo_area = r.regions.contains(&Region::Demonstration);
                    (r.trajectory, in_demo_area)
                })
                .map_err(|source| FigureError::Simulation {
                    figure: "fig9",
                    panel: panel.to_owned(),
                    source: Box::new(source),
                })
        })
        .collect()
}

/// Everything one panel of [`fig9`] draws.
struct Fig9Geometry {
    title: String,
    extent: Extent,
    area: Vec<ShadedRun>,
    demos: Vec<Polyline>,
    solid: Vec<Polyline>,
    dashed: Vec<Polyline>,
    starts: Vec<(f64, f64)>,
    old_target: Option<(f64, f64)>,
    target: (f64, f64),
}

/// Fig. 9 (a) in `path_a`: rollouts of `model` from a 5 x 4 grid of starts over the demos'
/// bounding box enlarged 1.5 times; solid black when the rollout started in or entered
/// `D_r`, dashed black when it stayed in `C_r` / `B_r`; demonstrations light grey, `D_r`
/// light blue. (b) in `path_b`: the model steered to `new_target`, rolled out from each
/// demonstration's start and six points on that box's border, the new target marked in red
/// and the original one as a grey ring.
///
/// # Errors
/// [`FigureError::Empty`] without demonstrations, [`FigureError::NotPlanar`] /
/// [`FigureError::NoFiniteData`] for data that cannot be framed,
/// [`FigureError::Simulation`] if the model rejects a start or the new target,
/// [`FigureError::Draw`] if a file cannot be written.
pub fn fig9(
    path_a: &Path,
    path_b: &Path,
    demos: &[Demonstration],
    model: &CgmrModel,
    new_target: [f64; 2],
) -> Result<(), FigureError> {
    if demos.is_empty() {
        return Err(FigureError::Empty {
            what: "the demonstrations",
        });
    }
    check_planar_demos(demos)?;
    check_planar_model(model)?;
    let data_box = Extent::of_points(demo_points(demos)).ok_or(FigureError::NoFiniteData {
        what: "the demonstrations",
    })?;
    let target = [model.target()[0], model.target()[1]];
    let start_box = data_box.including(target).widened().scaled(1.5);

    let starts_a = grid_starts(&start_box, FIG9_STARTS_PER_SIDE);
    let extent_a = start_box.squared_with_margin(0.05).with_legend_room();
    let a = fig9_geometry(
        "Generalisation: rollouts from different starts".to_owned(),
        model,
        demos,
        extent_a,
        &rollouts_from(model, &starts_a, "a")?,
        &starts_a,
        None,
    );

    let moved =
        model
            .with_target(new_target.to_vec())
            .map_err(|source| FigureError::Simulation {
                figure: "fig9",
                panel: "b".to_owned(),
                source: Box::new(source),
            })?;
    let mut starts_b: Vec<[f64; 2]> = demos.iter().map(|d| [d.start()[0], d.start()[1]]).collect();
    let b = &start_box;
    let cx = b.center()[0];
    starts_b.extend([
        [b.x0, b.y0],
        [b.x1, b.y0],
        [b.x0, b.y1],
        [b.x1, b.y1],
        [cx, b.y0],
        [cx, b.y1],
    ]);
    let extent_b = start_box
        .including(new_target)
        .squared_with_margin(0.05)
        .with_legend_room();
    let mut rollouts_b = rollouts_from(&moved, &starts_b, "b")?;
    // All drawn solid in (b): the line style of (a) is about D_r, not the new target.
    for r in &mut rollouts_b {
        r.1 = true;
    }
    let b_geometry = fig9_geometry(
        format!(
            "New target x* = [{}, {}]",
            format_value(new_target[0]),
            format_value(new_target[1])
        ),
        &moved,
        demos,
        extent_b,
        &rollouts_b,
        &starts_b,
        Some((target[0], target[1])),
    );
    draw_fig9(path_a, &a, true).map_err(draw_error(path_a))?;
    draw_fig9(path_b, &b_geometry, false).map_err(draw_error(path_b))
}

fn fig9_geometry(
    title: String,
    model: &CgmrModel,
    demos: &[Demonstration],
    extent: Extent,
    rollouts: &[(Trajectory, bool)],
    starts: &[[f64; 2]],
    old_target: Option<(f64, f64)>,
) -> Fig9Geometry {
    let min_step = THINNING * extent.size();
    let mut solid = Vec::new();
    let mut dashed = Vec::new();
    for (trajectory, in_demo_area) in rollouts {
        let runs = clipped_runs(positions_2d(trajectory.positions()), &extent, min_step);
        if *in_demo_area {
            solid.extend(runs);
        } else {
            dashed.extend(runs);
        }
    }
    Fig9Geometry {
        title,
        extent,
        area: demonstration_area_runs(model, &extent),
        demos: demos
            .iter()
            .flat_map(|d| clipped_runs(positions_2d(d.positions()), &extent, min_step))
            .collect(),
        solid,
        dashed,
        starts: starts
            .iter()
            .filter(|s| extent.contains(**s))
            .map(|s| (s[0], s[1]))
            .collect(),
        old_target,
        target: (model.target()[0], model.target()[1]),
    }
}

fn draw_fig9(path: &Path, g: &Fig9Geometry, with_dashes: bool) -> DrawResult<()> {
    let e = g.extent;
    // Canvas in the extent's aspect ratio, so that x and y keep about equal scales.
    let aspect = if e.width() > 0.0 {
        e.height() / e.width()
    } else {
        1.0
    };
    let height = (f64::from(FIG9_PX) * aspect.clamp(0.5, 2.0)).round() as u32;
    let root = SVGBackend::new(path, (FIG9_PX, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&g.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(e.x0..e.x1, e.y0..e.y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(6)
        .y_labels(6)
        .label_style(("sans-serif", 12))
        .x_label_formatter(&|v| format_tick(*v))
        .y_label_formatter(&|v| format_tick(*v))
        .draw()?;
    draw_shaded(&mut chart, &g.area)?;
    draw_lines(&mut chart, &g.demos, LIGHT_DEMO.stroke_width(2))?;
    let solid = BLACK.stroke_width(1);
    draw_lines(&mut chart, &g.solid, solid)?;
    draw_dashed(&mut chart, &g.dashed, solid)?;
    chart.draw_series(g.starts.iter().map(|&p| Circle::new(p, 3, BLACK.filled())))?;
    if let Some(old) = g.old_target {
        chart.draw_series([Circle::new(old, 7, LIGHT_DEMO.stroke_width(2))])?;
    }
    let target_colour = if g.old_target.is_some() {
        REPRODUCTION
    } else {
        BLACK
    };
    draw_target(&mut chart, g.target, &target_colour)?;

    // Legend entries from empty series, so that each style is listed once.
    let nothing = std::iter::empty::<PathElement<(f64, f64)>>;
    chart
        .draw_series(nothing())?
        .label("D_r (demonstration area)")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], DEMO_AREA_FILL.filled()));
    chart
        .draw_series(nothing())?
        .label("demonstrations")
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], LIGHT_DEMO.stroke_width(2))
        });
    chart
        .draw_series(nothing())?
        .label(if with_dashes {
            "started in or entered D_r"
        } else {
            "rollouts to the new target"
        })
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], solid));
    let (target_label, old_target_label) = if g.old_target.is_some() {
        ("new target", Some("original target"))
    } else {
        ("target", None)
    };
    chart
        .draw_series(nothing())?
        .label(target_label)
        .legend(move |(x, y)| Circle::new((x + 10, y), 4, target_colour.filled()));
    if let Some(label) = old_target_label {
        chart
            .draw_series(nothing())?
            .label(label)
            .legend(|(x, y)| Circle::new((x + 10, y), 5, LIGHT_DEMO.stroke_width(2)));
    }
    if with_dashes {
        chart
            .draw_series(nothing())?
            .label("stayed in C_r and B_r")
            .legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 20, y)], 5, 3, solid));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
    root.present()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cgmr_sim::CgmrConfig;
    use std::path::PathBuf;

    /// A fresh directory for one test's files (left in place for inspection).
    fn out_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join("cgmr-xtask-figures").join(test);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Three made-up curved approaches to the origin (as in cgmr-sim's doctest).
    fn synthetic_demos(count: usize) -> Vec<Demonstration> {
        (0..count)
            .map(|i| {
                let times: Vec<f64> = (0..200).map(|j| j as f64 * 0.01).collect();
                let positions = times
                    .iter()
                    .flat_map(|t| {
                        let s = (-1.5 * t).exp();
                        [10.0 * s + i as f64 * 0.5, 5.0 * s * (2.0 * t).cos()]
                    })
                    .collect();
                Demonstration::from_positions(times, positions, 2).unwrap()
            })
            .collect()
    }

    fn learn(demos: &[Demonstration]) -> CgmrModel {
        let config = CgmrConfig::builder().components(1..=3).build().unwrap();
        config.learn(demos).unwrap().0
    }

    fn reproduce(model: &CgmrModel, demos: &[Demonstration]) -> Vec<Trajectory> {
        demos
            .iter()
            .map(|d| {
                model
                    .rollout(d.start(), &RolloutConfig::default())
                    .unwrap()
                    .trajectory
            })
            .collect()
    }

    /// The file is an SVG document of at least `min_bytes`; returns its text.
    fn assert_svg(path: &Path, min_bytes: usize) -> String {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(
            text.trim_start().starts_with("<svg"),
            "{} is not an SVG",
            path.display()
        );
        assert!(
            text.trim_end().ends_with("</svg>"),
            "{} is truncated",
            path.display()
        );
        assert!(
            text.len() >= min_bytes,
            "{} has only {} bytes",
            path.display(),
            text.len()
        );
        text
    }

    const EXTENT: Extent = Extent {
        x0: 0.0,
        x1: 10.0,
        y0: 0.0,
        y1: 10.0,
    };

    #[test]
    fn clip_segment_keeps_inside_cuts_crossing_and_drops_outside() {
        assert_eq!(
            EXTENT.clip_segment([1.0, 1.0], [2.0, 3.0]),
            Some(([1.0, 1.0], [2.0, 3.0]))
        );
        let (a, b) = EXTENT.clip_segment([5.0, 5.0], [15.0, 5.0]).unwrap();
        assert_eq!((a, b), ([5.0, 5.0], [10.0, 5.0]));
        let (a, b) = EXTENT.clip_segment([-10.0, -10.0], [20.0, 20.0]).unwrap();
        assert!((a[0] - 0.0).abs() < 1e-12 && (b[1] - 10.0).abs() < 1e-12);
        assert_eq!(EXTENT.clip_segment([-1.0, 5.0], [-1.0, 6.0]), None);
        assert_eq!(EXTENT.clip_segment([11.0, -1.0], [20.0, 5.0]), None);
        // A segment whose difference overflows is skipped, not drawn as NaN.
        assert_eq!(EXTENT.clip_segment([-f64::MAX, 0.0], [f64::MAX, 0.0]), None);
        // A point on the border is inside.
        assert_eq!(
            EXTENT.clip_segment([0.0, 0.0], [0.0, 0.0]),
            Some(([0.0, 0.0], [0.0, 0.0]))
        );
    }

    #[test]
    fn clipped_runs_split_at_the_border_and_at_non_finite_points() {
        let points = [
            [1.0, 1.0],
            [2.0, 2.0],
            [20.0, 2.0], // leaves
            [20.0, 8.0],
            [8.0, 8.0], // comes back
            [7.0, 8.0],
            [f64::NAN, 8.0],
            [6.0, 6.0],
            [5.0, 5.0],
        ];
        let runs = clipped_runs(points, &EXTENT, 0.0);
        assert_eq!(runs.len(), 3);
        assert_eq!(runs[0], vec![(1.0, 1.0), (2.0, 2.0), (10.0, 2.0)]);
        assert_eq!(runs[1], vec![(10.0, 8.0), (8.0, 8.0), (7.0, 8.0)]);
        assert_eq!(runs[2], vec![(6.0, 6.0), (5.0, 5.0)]);
        for point in runs.iter().flatten() {
            assert!(EXTENT.contains([point.0, point.1]));
        }
        // Entirely outside, single points, nothing finite: no run.
        assert!(clipped_runs([[20.0, 20.0], [30.0, 30.0]], &EXTENT, 0.0).is_empty());
        assert!(clipped_runs([[1.0, 1.0]], &EXTENT, 0.0).is_empty());
        assert!(clipped_runs([[f64::INFINITY, 1.0], [f64::NAN, 0.0]], &EXTENT, 0.0).is_empty());
    }

    #[test]
    fn thinning_drops_close_points_but_keeps_the_ends() {
        let points: Vec<[f64; 2]> = (0..=1000).map(|i| [i as f64 * 0.001, 0.0]).collect();
        let runs = clipped_runs(points, &EXTENT, 0.1);
        assert_eq!(runs.len(), 1);
        let run = &runs[0];
        assert!(run.len() <= 12, "{} points kept", run.len());
        assert_eq!(run[0], (0.0, 0.0));
        assert_eq!(run[run.len() - 1], (1.0, 0.0));
    }

    #[test]
    fn extents_skip_non_finite_points_and_survive_degenerate_data() {
        assert_eq!(Extent::of_points([]), None);
        assert_eq!(Extent::of_points([[f64::NAN, 0.0]]), None);
        let e = Extent::of_points([[1.0, 2.0], [f64::INFINITY, 0.0], [3.0, -2.0]]).unwrap();
        assert_eq!(
            e,
            Extent {
                x0: 1.0,
                x1: 3.0,
                y0: -2.0,
                y1: 2.0
            }
        );
        let square = e.squared_with_margin(0.1);
        assert!((square.width() - 4.8).abs() < 1e-12 && (square.height() - 4.8).abs() < 1e-12);
        assert_eq!(square.center(), [2.0, 0.0]);
        // A single point, at zero and far out: a finite square of positive side.
        for p in [[0.0, 0.0], [1e300, -1e300]] {
            let s = Extent::of_points([p]).unwrap().squared_with_margin(0.1);
            assert!(s.width() > 0.0 && s.width().is_finite() && s.contains(p));
            let w = Extent::of_points([p]).unwrap().widened();
            assert!(w.width() > 0.0 && w.height() > 0.0);
        }
        // A horizontal line gets some height.
        let line = Extent::of_points([[0.0, 1.0], [8.0, 1.0]])
            .unwrap()
            .widened();
        assert_eq!((line.width(), line.height()), (8.0, 2.0));
    }

    #[test]
    fn shaded_runs_merge_equal_cells_of_a_row() {
        let runs = shaded_runs(&EXTENT, 10, |p| {
            if p[0] < 5.0 {
                Some(Shade::DemonstrationArea)
            } else if p[0] > 8.0 {
                Some(Shade::TargetBall)
            } else {
                None
            }
        });
        assert_eq!(runs.len(), 20);
        assert_eq!(
            runs[0],
            ShadedRun {
                corners: [(0.0, 0.0), (5.0, 1.0)],
                shade: Shade::DemonstrationArea
            }
        );
        assert_eq!(
            runs[1],
            ShadedRun {
                corners: [(8.0, 0.0), (10.0, 1.0)],
                shade: Shade::TargetBall
            }
        );
        assert!(shaded_runs(&EXTENT, 10, |_| None).is_empty());
    }

    /// `xdot = -x`.
    struct Decay;
    impl VectorField for Decay {
        type Scratch = ();
        fn dim(&self) -> usize {
            2
        }
        fn scratch(&self) {}
        fn velocity(&self, x: &[f64], out: &mut [f64], _: &mut ()) {
            out[0] = -x[0];
            out[1] = -x[1];
        }
    }

    #[test]
    fn streamlines_follow_the_field_and_stay_in_the_extent() {
        let extent = Extent {
            x0: -5.0,
            x1: 5.0,
            y0: -5.0,
            y1: 5.0,
        };
        let lines = streamlines(&Decay, &extent, 4, 10);
        assert!(lines.len() >= 16, "{} lines", lines.len());
        // Streamlines (every other polyline, before its arrowhead) shrink towards 0.
        let mut checked = 0;
        for line in lines.iter().filter(|l| l.len() > 3) {
            let norm = |p: &(f64, f64)| p.0.hypot(p.1);
            assert!(norm(&line[line.len() - 1]) < norm(&line[0]));
            // Unit-speed steps of a tenth of the seed spacing (10 / 4).
            let (a, b) = (line[0], line[1]);
            assert!(((b.0 - a.0).hypot(b.1 - a.1) - 0.25).abs() < 1e-6);
            checked += 1;
        }
        assert_eq!(checked, 16);
        for p in lines.iter().flatten() {
            assert!(p.0.is_finite() && p.1.is_finite());
        }
    }

    fn row(method: &str, values: &[f64]) -> QuantileRow {
        QuantileRow {
            method: method.to_owned(),
            summary: Summary::from_values(values).unwrap(),
        }
    }

    #[test]
    fn bar_layout_clamps_non_positive_values_on_a_log_axis() {
        // a: q10 = median = 0, q90 = 1.6; b: q10 = 0.03, median 40, q90 = 500.
        let rows = [
            row("a", &[0.0, 0.0, 2.0]),
            row("b", &[0.03, 0.03, 40.0, 500.0, 500.0]),
        ];
        let (bars, axis) = bar_layout(&rows, true);
        assert_eq!((axis.low, axis.high), (0.01, 1000.0));
        assert_eq!(axis.clamped, 2); // a's q10 and median
        assert_eq!(bars[0].values.unwrap().0, 0.01);
        assert_eq!(bars[0].values.unwrap().2, 1.6);
        assert_eq!(bars[0].median, 0.0);
        let (_, linear) = bar_layout(&rows, false);
        assert_eq!((linear.low, linear.clamped), (0.0, 0));
        assert!(linear.high > 500.0);
        // Negative values extend a linear axis downwards (q10 = -3.5 here).
        let (_, negative) = bar_layout(&[row("c", &[-4.0, 1.0])], false);
        assert!(negative.low < -3.5);
        // Nothing positive: a default decade.
        let (_, empty) = bar_layout(&[row("d", &[0.0])], true);
        assert_eq!((empty.low, empty.high, empty.clamped), (0.1, 1.0, 3));
        // A summary edited to hold NaN gets no bar.
        let mut odd = row("e", &[1.0]);
        odd.summary.median = f64::NAN;
        let (bars, axis) = bar_layout(&[odd], true);
        assert_eq!((bars[0].values, axis.skipped), (None, 1));
    }

    #[test]
    fn ticks_and_values_are_short() {
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(250.0), "250");
        assert_eq!(format_tick(-2.5), "-2.5");
        assert_eq!(format_tick(0.01), "0.01");
        assert_eq!(format_tick(1e6), "1e6");
        assert_eq!(format_tick(1e-5), "1e-5");
        assert_eq!(format_value(0.76812), "0.768");
        assert_eq!(format_value(6.1), "6.10");
        assert_eq!(format_value(1234.5), "1234");
    }

    #[test]
    fn renders_all_three_figures_from_a_synthetic_model() {
        let dir = out_dir("synthetic");
        let demos = synthetic_demos(3);
        let model = learn(&demos);
        let reproductions = reproduce(&model, &demos);
        let single = &demos[..1];
        let panels = [
            Fig4Panel {
                name: "Synthetic",
                demos: &demos,
                model: &model,
                reproductions: &reproductions,
            },
            // A single demonstration and no reproduction draw too.
            Fig4Panel {
                name: "Single",
                demos: single,
                model: &model,
                reproductions: &[],
            },
        ];
        let fig4_path = dir.join("fig4.svg");
        fig4(&fig4_path, &panels).unwrap();
        let svg = assert_svg(&fig4_path, 20_000);
        assert!(svg.contains("Synthetic") && svg.contains("Single"));
        assert!(svg.contains("<rect") && svg.contains("<polyline"));
        // Region fills and reproductions are present.
        assert!(svg.contains("#CCE0F5") || svg.to_lowercase().contains("#cce0f5"));
        assert!(svg.to_lowercase().contains("#d7191c"));

        let rows = [
            row("C-GMR", &[0.5, 0.7, 0.9, 1.4]),
            row("SEDS", &[0.0, 0.0, 0.0, 1.0, 3.0]),
            row("GMR", &[2.0]),
        ];
        for (name, log) in [("bars_log.svg", true), ("bars_linear.svg", false)] {
            let path = dir.join(name);
            quantile_bars(&path, "Area error", "area (mm^2)", &rows, log).unwrap();
            let svg = assert_svg(&path, 2_000);
            assert!(svg.contains("C-GMR") && svg.contains("SEDS") && svg.contains("Area error"));
            assert_eq!(svg.contains("axis floor"), log, "{name}: clamping caption");
        }

        let (a, b) = (dir.join("fig9a.svg"), dir.join("fig9b.svg"));
        fig9(&a, &b, &demos, &model, [-5.0, 5.0]).unwrap();
        let svg_a = assert_svg(&a, 10_000);
        assert!(svg_a.contains("stroke-dasharray") || svg_a.contains("stayed in"));
        assert_svg(&b, 10_000);
        eprintln!("synthetic figures in {}", dir.display());
    }

    #[test]
    fn bad_inputs_are_errors() {
        let dir = out_dir("errors");
        let path = dir.join("x.svg");
        assert!(matches!(fig4(&path, &[]), Err(FigureError::Empty { .. })));
        assert!(matches!(
            quantile_bars(&path, "t", "y", &[], true),
            Err(FigureError::Empty { .. })
        ));
        let demos = synthetic_demos(2);
        let model = learn(&demos);
        let no_demos = [Fig4Panel {
            name: "Empty",
            demos: &[],
            model: &model,
            reproductions: &[],
        }];
        match fig4(&path, &no_demos) {
            Err(FigureError::NoDemonstrations { panel }) => assert_eq!(panel, "Empty"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            fig9(&path, &path, &[], &model, [0.0, 0.0]),
            Err(FigureError::Empty { .. })
        ));
        match fig9(&path, &path, &demos, &model, [f64::NAN, 0.0]) {
            Err(FigureError::Simulation { panel, .. }) => assert_eq!(panel, "b"),
            other => panic!("{other:?}"),
        }
        let flat =
            Demonstration::from_positions(vec![0.0, 1.0], vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0], 3)
                .unwrap();
        assert!(matches!(
            fig9(&path, &path, &[flat], &model, [0.0, 0.0]),
            Err(FigureError::NotPlanar { dim: 3, .. })
        ));
        // An unwritable path is a drawing error naming the file.
        let missing = dir.join("no-such-dir").join("x.svg");
        match quantile_bars(&missing, "t", "y", &[row("a", &[1.0])], false) {
            Err(FigureError::Draw { path, .. }) => assert_eq!(path, missing),
            other => panic!("{other:?}"),
        }
    }

    /// The LASA directory (the one lookup: `CGMR_LASA_DIR`, then the cache), or `None`
    /// (with a note) when it is absent outside CI.
    fn lasa_dir(test: &str) -> Option<PathBuf> {
        match crate::lasa_dir::resolve(None) {
            Ok(dir) => Some(dir),
            Err(error) if std::env::var_os("CI").is_some() => panic!("{error}"),
            Err(error) => {
                eprintln!("{error}; skipping {test}");
                None
            }
        }
    }

    #[test]
    fn renders_lasa_figures() {
        let Some(lasa) = lasa_dir("renders_lasa_figures") else {
            return;
        };
        let dir = out_dir("lasa");
        let config = CgmrConfig::builder().components(1..=8).build().unwrap();
        let motions: Vec<_> = ["Sshape", "Angle", "GShape", "Worm"]
            .iter()
            .map(|name| {
                let motion = cgmr_data::load_motion(&lasa, name).unwrap();
                let (model, _) = config.learn(&motion.demos).unwrap();
                let reproductions = reproduce(&model, &motion.demos);
                (motion, model, reproductions)
            })
            .collect();
        let panels: Vec<Fig4Panel<'_>> = motions
            .iter()
            .map(|(motion, model, reproductions)| Fig4Panel {
                name: &motion.name,
                demos: &motion.demos,
                model,
                reproductions,
            })
            .collect();
        let path = dir.join("fig4.svg");
        fig4(&path, &panels).unwrap();
        assert_svg(&path, 50_000);
        let (sshape, model, _) = &motions[0];
        let (a, b) = (dir.join("fig9a.svg"), dir.join("fig9b.svg"));
        fig9(&a, &b, &sshape.demos, model, [-25.0, 25.0]).unwrap();
        assert_svg(&a, 10_000);
        assert_svg(&b, 10_000);
        eprintln!("LASA figures in {}", dir.display());
    }
}
