//! Fig. 4: every motion with its demonstrations, reproductions, regions and streamlines.

use std::path::Path;

use cgmr_core::Trajectory;
use cgmr_data::Demonstration;
use cgmr_sim::CgmrModel;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::FigureError;
use super::draw::{
    DrawResult, Polyline, REPRODUCTION, STREAMLINE, draw_error, draw_lines, draw_shaded,
    draw_target, format_tick,
};
use super::geometry::{
    Extent, STREAMLINE_SEEDS, STREAMLINE_STEPS, ShadedRun, THINNING, check_planar_demos,
    check_planar_model, clipped_runs, demo_points, positions_2d, region_runs, streamlines,
};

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

const FIG4_COLUMNS: usize = 6;
const FIG4_PANEL_PX: u32 = 300;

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
/// `method` names the row in the title.
pub fn fig4(path: &Path, method: &str, panels: &[Fig4Panel<'_>]) -> Result<(), FigureError> {
    if panels.is_empty() {
        return Err(FigureError::Empty {
            what: "the panel list",
        });
    }
    let geometries = panels
        .iter()
        .map(fig4_geometry)
        .collect::<Result<Vec<_>, _>>()?;
    draw_fig4(path, method, &geometries).map_err(draw_error(path))
}

fn draw_fig4(path: &Path, method: &str, panels: &[Fig4Geometry<'_>]) -> DrawResult<()> {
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
    let key = format!(
        "{method}: streamlines of the stabilised field (grey); D_r light blue, B_r light red, C_r white;"
    );
    for (line, text) in [
        key.as_str(),
        "demonstrations black (dot at the start), reproductions red, target ringed.",
    ]
    .iter()
    .enumerate()
    {
        title.draw(&Text::new(
            *text,
            (10, 8 + 19 * line as i32),
            ("sans-serif", 14),
        ))?;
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
