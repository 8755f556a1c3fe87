//! What a panel shows, in data coordinates: the extent, region cells, streamlines,
//! demonstrations, rollouts, the target.
//!
//! The benchmark's figures (`xtask/src/figures/`) draw a fuller 2-D version (clipping,
//! thinning, arrowheads) for the paper's layouts; this is the minimal version the command
//! line needs, for any plane of an `m`-dimensional model: the field and the regions are drawn on the slice through the
//! target (the other coordinates fixed at the target's), curves are projected.

use cgmr::prelude::*;

/// Region cells per side of a panel.
const REGION_CELLS: usize = 60;
/// Streamline seeds per side of a panel.
const STREAMLINE_SEEDS: usize = 15;
/// Steps per streamline, each a tenth of the seed spacing long.
const STREAMLINE_STEPS: usize = 14;
/// Margin around the data, as a fraction of the larger side.
const MARGIN: f64 = 0.1;

/// A polyline in the panel's plane.
pub type Polyline = Vec<(f64, f64)>;

/// A square box `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extent {
    /// Left.
    pub x0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y0: f64,
    /// Top.
    pub y1: f64,
}

impl Extent {
    /// The square box with a margin around the finite points; `None` without any.
    fn around(points: impl Iterator<Item = (f64, f64)>) -> Option<Extent> {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            return None;
        }
        let (cx, cy) = (0.5 * x0 + 0.5 * x1, 0.5 * y0 + 0.5 * y1);
        let mut side = (x1 - x0).max(y1 - y0) * (1.0 + 2.0 * MARGIN);
        if !(side > 0.0 && side.is_finite()) {
            side = (0.2 * cx.abs().max(cy.abs())).max(1.0);
        }
        let half = 0.5 * side;
        Some(Extent {
            x0: cx - half,
            x1: cx + half,
            y0: cy - half,
            y1: cy + half,
        })
    }

    /// The side length.
    pub fn size(&self) -> f64 {
        self.x1 - self.x0
    }

    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

/// A shaded rectangle: neighbouring cells of one row in the same region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Lower-left and upper-right corners.
    pub corners: [(f64, f64); 2],
    /// `D_r` or `B_r` (`C_r` is left blank).
    pub region: Region,
}

/// Everything one panel draws.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Coordinate indices on the horizontal and vertical axes.
    pub axes: (usize, usize),
    /// The box drawn.
    pub extent: Extent,
    /// `D_r` and `B_r` on the slice.
    pub cells: Vec<Cell>,
    /// Streamlines of the controlled field on the slice.
    pub streamlines: Vec<Polyline>,
    /// Demonstrations, projected.
    pub demos: Vec<Polyline>,
    /// Rollouts, projected.
    pub rollouts: Vec<Polyline>,
    /// Where the rollouts start.
    pub starts: Vec<(f64, f64)>,
    /// The target, projected.
    pub target: (f64, f64),
}

/// The planes drawn for an `m`-dimensional model: `(x1, x2)`, and for `m >= 3` also
/// `(x1, x3)` and `(x2, x3)`.
pub fn planes(dim: usize) -> Vec<(usize, usize)> {
    match dim {
        0 | 1 => Vec::new(),
        2 => vec![(0, 1)],
        _ => vec![(0, 1), (0, 2), (1, 2)],
    }
}

fn project(positions: &[f64], dim: usize, (a, b): (usize, usize)) -> Polyline {
    positions.chunks_exact(dim).map(|p| (p[a], p[b])).collect()
}

/// The panel of plane `axes`: the field is the controlled one with `omega` at its steady
/// state for the target ball of a rollout from `ball_start`.
///
/// # Errors
/// The model's error for a start it rejects.
pub fn panel(
    model: &CgmrModel,
    ball_start: &[f64],
    demos: &[Demonstration],
    rollouts: &[Trajectory],
    axes: (usize, usize),
) -> Result<Panel, cgmr::Error> {
    let m = model.dim();
    let target = model.target();
    let demos: Vec<Polyline> = demos
        .iter()
        .map(|d| project(d.positions(), m, axes))
        .collect();
    let starts = rollouts
        .iter()
        .filter(|t| !t.is_empty())
        .map(|t| (t.position(0)[axes.0], t.position(0)[axes.1]))
        .collect();
    let rollouts: Vec<Polyline> = rollouts
        .iter()
        .map(|t| project(t.positions(), m, axes))
        .collect();
    let projected_target = (target[axes.0], target[axes.1]);
    let extent = Extent::around(
        demos
            .iter()
            .chain(&rollouts)
            .flatten()
            .copied()
            .chain(std::iter::once(projected_target)),
    )
    .unwrap_or(Extent {
        x0: projected_target.0 - 1.0,
        x1: projected_target.0 + 1.0,
        y0: projected_target.1 - 1.0,
        y1: projected_target.1 + 1.0,
    });
    let ball = model.ball_for(ball_start)?;
    let cells = region_cells(model, &ball, &extent, axes);
    let streamlines = streamlines(&model.steady_state_field(ball), target, &extent, axes);
    Ok(Panel {
        axes,
        extent,
        cells,
        streamlines,
        demos,
        rollouts,
        starts,
        target: projected_target,
    })
}

/// `D_r` and `B_r` over a grid of cells on the slice, merged along rows.
fn region_cells(
    model: &CgmrModel,
    ball: &TargetBall,
    extent: &Extent,
    (a, b): (usize, usize),
) -> Vec<Cell> {
    let mut scratch = model.scratch();
    let mut x = model.target().to_vec();
    let step = extent.size() / REGION_CELLS as f64;
    let mut cells = Vec::new();
    for j in 0..REGION_CELLS {
        let (y0, y1) = (
            extent.y0 + j as f64 * step,
            extent.y0 + (j + 1) as f64 * step,
        );
        let mut run: Option<(usize, Region)> = None;
        for i in 0..=REGION_CELLS {
            let region = (i < REGION_CELLS).then(|| {
                x[a] = extent.x0 + (i as f64 + 0.5) * step;
                x[b] = 0.5 * (y0 + y1);
                model.classify(&x, ball, &mut scratch)
            });
            if run.map(|(_, r)| r) == region {
                continue;
            }
            if let Some((first, r)) = run
                && r != Region::Contraction
            {
                cells.push(Cell {
                    corners: [
                        (extent.x0 + first as f64 * step, y0),
                        (extent.x0 + i as f64 * step, y1),
                    ],
                    region: r,
                });
            }
            run = region.map(|r| (i, r));
        }
    }
    cells
}

/// Streamlines of the field's projection onto the slice from a grid of seeds, each
/// followed for a fixed length along the normalised direction (RK4), so that slow and
/// fast parts draw alike; a line stops where the field vanishes or leaves the panel.
fn streamlines<F: VectorField>(
    field: &F,
    base: &[f64],
    extent: &Extent,
    (a, b): (usize, usize),
) -> Vec<Polyline> {
    let mut scratch = field.scratch();
    let mut x = base.to_vec();
    let mut v = vec![0.0; base.len()];
    let spacing = extent.size() / STREAMLINE_SEEDS as f64;
    let h = 0.1 * spacing;
    let mut direction = |(u, w): (f64, f64)| -> Option<(f64, f64)> {
        x[a] = u;
        x[b] = w;
        field.velocity(&x, &mut v, &mut scratch);
        let speed = v[a].hypot(v[b]);
        (speed > 0.0 && speed.is_finite()).then(|| (v[a] / speed, v[b] / speed))
    };
    let mut lines = Vec::new();
    for j in 0..STREAMLINE_SEEDS {
        for i in 0..STREAMLINE_SEEDS {
            let mut p = (
                extent.x0 + (i as f64 + 0.5) * spacing,
                extent.y0 + (j as f64 + 0.5) * spacing,
            );
            let mut line = vec![p];
            for _ in 0..STREAMLINE_STEPS {
                let along = |p: (f64, f64), d: (f64, f64), s: f64| (p.0 + s * d.0, p.1 + s * d.1);
                let Some(k1) = direction(p) else { break };
                let Some(k2) = direction(along(p, k1, 0.5 * h)) else {
                    break;
                };
                let Some(k3) = direction(along(p, k2, 0.5 * h)) else {
                    break;
                };
                let Some(k4) = direction(along(p, k3, h)) else {
                    break;
                };
                let next = (
                    p.0 + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                    p.1 + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                );
                if !extent.contains(next) {
                    break;
                }
                p = next;
                line.push(p);
            }
            if line.len() >= 2 {
                lines.push(line);
            }
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extents_are_square_with_a_margin() {
        let e = Extent::around([(0.0, 0.0), (10.0, 2.0)].into_iter()).unwrap();
        assert_eq!(e.size(), 12.0);
        assert_eq!((e.x0, e.x1), (-1.0, 11.0));
        assert_eq!((e.y0, e.y1), (-5.0, 7.0));
        let point = Extent::around([(3.0, 4.0), (f64::NAN, 1.0)].into_iter()).unwrap();
        assert!(point.size() > 0.0 && point.contains((3.0, 4.0)));
        assert!(Extent::around(std::iter::empty()).is_none());
    }

    #[test]
    fn planes_of_each_dimension() {
        assert!(planes(1).is_empty());
        assert_eq!(planes(2), [(0, 1)]);
        assert_eq!(planes(3), [(0, 1), (0, 2), (1, 2)]);
    }
}
