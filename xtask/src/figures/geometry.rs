//! Figure geometry in data coordinates: extents, clipped and thinned polylines, region
//! cells and streamlines. Nothing here draws.

use cgmr_core::VectorField;
use cgmr_data::Demonstration;
use cgmr_region::{Region, TargetBall};
use cgmr_sim::CgmrModel;
use plotters::style::RGBColor;

use super::FigureError;
use super::draw::{DEMO_AREA_FILL, Polyline, TARGET_BALL_FILL};

/// Region cells per side of a panel.
pub(super) const REGION_CELLS: usize = 80;
/// Streamline seeds per side of a panel.
pub(super) const STREAMLINE_SEEDS: usize = 15;
/// RK4 steps per streamline, each a tenth of the seed spacing long.
pub(super) const STREAMLINE_STEPS: usize = 14;
/// Polylines are thinned to points at least this fraction of the panel apart.
pub(super) const THINNING: f64 = 1.0 / 500.0;
/// Extra height above a [`fig9()`](super::fig9()) panel's data for the legend.
const LEGEND_ROOM: f64 = 0.22;

/// An axis-aligned box `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Extent {
    pub(super) x0: f64,
    pub(super) x1: f64,
    pub(super) y0: f64,
    pub(super) y1: f64,
}

pub(super) fn is_finite_point(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

impl Extent {
    /// The bounding box of the finite points, if there is one.
    pub(super) fn of_points(points: impl IntoIterator<Item = [f64; 2]>) -> Option<Extent> {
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

    pub(super) fn including(self, p: [f64; 2]) -> Extent {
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

    pub(super) fn center(&self) -> [f64; 2] {
        [0.5 * self.x0 + 0.5 * self.x1, 0.5 * self.y0 + 0.5 * self.y1]
    }

    pub(super) fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    pub(super) fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// The larger side.
    pub(super) fn size(&self) -> f64 {
        self.width().max(self.height())
    }

    /// Scaled by `factor` about its centre.
    pub(super) fn scaled(&self, factor: f64) -> Extent {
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
    pub(super) fn squared_with_margin(&self, margin: f64) -> Extent {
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
    pub(super) fn widened(&self) -> Extent {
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
    pub(super) fn with_legend_room(&self) -> Extent {
        Extent {
            y1: self.y1 + LEGEND_ROOM * self.height(),
            ..*self
        }
    }

    pub(super) fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }

    /// The part of segment `a`-`b` inside the box (Liang-Barsky), if any.
    pub(super) fn clip_segment(&self, a: [f64; 2], b: [f64; 2]) -> Option<([f64; 2], [f64; 2])> {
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
pub(super) fn clipped_runs(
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

pub(super) fn positions_2d(positions: &[f64]) -> impl Iterator<Item = [f64; 2]> + '_ {
    positions.chunks_exact(2).map(|c| [c[0], c[1]])
}

pub(super) fn demo_points(demos: &[Demonstration]) -> impl Iterator<Item = [f64; 2]> + '_ {
    demos.iter().flat_map(|d| positions_2d(d.positions()))
}

pub(super) fn check_planar_demos(demos: &[Demonstration]) -> Result<(), FigureError> {
    match demos.iter().find(|d| d.dim() != 2) {
        Some(d) => Err(FigureError::NotPlanar {
            what: "a demonstration",
            dim: d.dim(),
        }),
        None => Ok(()),
    }
}

pub(super) fn check_planar_model(model: &CgmrModel) -> Result<(), FigureError> {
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
pub(super) enum Shade {
    DemonstrationArea,
    TargetBall,
}

impl Shade {
    pub(super) fn colour(self) -> RGBColor {
        match self {
            Shade::DemonstrationArea => DEMO_AREA_FILL,
            Shade::TargetBall => TARGET_BALL_FILL,
        }
    }
}

/// A shaded rectangle: a run of equally shaded cells of one grid row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ShadedRun {
    pub(super) corners: [(f64, f64); 2],
    pub(super) shade: Shade,
}

/// Classifies the centres of a `cells x cells` grid over `extent` and merges each row's
/// neighbouring cells of equal shade into one rectangle (far fewer SVG elements).
pub(super) fn shaded_runs(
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
pub(super) fn region_runs(model: &CgmrModel, ball: &TargetBall, extent: &Extent) -> Vec<ShadedRun> {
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
pub(super) fn demonstration_area_runs(model: &CgmrModel, extent: &Extent) -> Vec<ShadedRun> {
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
pub(super) fn streamlines<F: VectorField>(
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
pub(super) fn arrowhead(tip: [f64; 2], direction: [f64; 2], length: f64) -> Polyline {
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

#[cfg(test)]
mod tests {
    use super::*;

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

    use cgmr_core::test_fields::Decay;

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
}
