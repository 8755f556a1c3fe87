//! Drawing panels into an SVG document with plotters.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::geometry::{Panel, Polyline};
use crate::output::number;
use cgmr::prelude::Region;

const PANEL_PX: u32 = 480;
const TITLE_PX: u32 = 44;
// Pale region fills under grey streamlines, black data, red rollouts.
const DEMO_AREA_FILL: RGBColor = RGBColor(204, 224, 245);
const TARGET_BALL_FILL: RGBColor = RGBColor(250, 206, 206);
const STREAMLINE: RGBColor = RGBColor(140, 140, 140);
const ROLLOUT: RGBColor = RGBColor(215, 25, 28);

type DrawResult<T> = Result<T, DrawingAreaErrorKind<std::io::Error>>;

/// The panels side by side as an SVG document.
pub fn svg(panels: &[Panel], title: &str) -> Result<String, String> {
    let mut text = String::new();
    draw(&mut text, panels, title).map_err(|e| e.to_string())?;
    Ok(text)
}

fn draw(text: &mut String, panels: &[Panel], title: &str) -> DrawResult<()> {
    let width = PANEL_PX * panels.len().max(1) as u32;
    let root = SVGBackend::with_string(text, (width, PANEL_PX + TITLE_PX)).into_drawing_area();
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(TITLE_PX);
    head.draw(&Text::new(title, (10, 6), ("sans-serif", 15)))?;
    head.draw(&Text::new(
        "streamlines grey; D_r light blue, B_r light red; demonstrations black, rollouts red, target ringed",
        (10, 25),
        ("sans-serif", 12),
    ))?;
    for (area, panel) in body
        .split_evenly((1, panels.len().max(1)))
        .iter()
        .zip(panels)
    {
        draw_panel(area, panel, panels.len() > 1)?;
    }
    root.present()
}

fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    panel: &Panel,
    sliced: bool,
) -> DrawResult<()> {
    let e = panel.extent;
    let (a, b) = panel.axes;
    let caption = if sliced {
        format!("x{} - x{} (slice through the target)", a + 1, b + 1)
    } else {
        format!("x{} - x{}", a + 1, b + 1)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(58)
        .build_cartesian_2d(e.x0..e.x1, e.y0..e.y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_desc(format!("x{}", a + 1))
        .y_desc(format!("x{}", b + 1))
        .label_style(("sans-serif", 11))
        .x_label_formatter(&|v| number(*v))
        .y_label_formatter(&|v| number(*v))
        .draw()?;
    chart.draw_series(panel.cells.iter().map(|c| {
        let fill = match c.region {
            Region::TargetBall => TARGET_BALL_FILL,
            _ => DEMO_AREA_FILL,
        };
        Rectangle::new(c.corners, fill.filled())
    }))?;
    lines(&mut chart, &panel.streamlines, STREAMLINE.stroke_width(1))?;
    lines(&mut chart, &panel.rollouts, ROLLOUT.stroke_width(2))?;
    lines(&mut chart, &panel.demos, BLACK.stroke_width(1))?;
    chart.draw_series(
        panel
            .starts
            .iter()
            .map(|&p| Circle::new(p, 3, BLACK.filled())),
    )?;
    chart.draw_series([
        Circle::new(panel.target, 7, BLACK.stroke_width(2)),
        Circle::new(panel.target, 3, BLACK.filled()),
    ])?;
    Ok(())
}

type Plane<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn lines(chart: &mut Plane<'_, '_>, lines: &[Polyline], style: ShapeStyle) -> DrawResult<()> {
    chart.draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style)))?;
    Ok(())
}
