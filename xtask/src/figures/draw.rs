//! What the figures share: plotters types, colours, line and marker drawing, label text.

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::FigureError;
use super::geometry::ShadedRun;

pub(super) type DrawResult<T> = Result<T, DrawingAreaErrorKind<std::io::Error>>;
pub(super) type Plane<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(super) type Polyline = Vec<(f64, f64)>;

pub(super) fn draw_error(
    path: &Path,
) -> impl FnOnce(DrawingAreaErrorKind<std::io::Error>) -> FigureError {
    move |e| FigureError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

// Colours chosen to read on screen and in print: pale region fills under grey streamlines,
// black data, saturated red reproductions.
pub(super) const DEMO_AREA_FILL: RGBColor = RGBColor(204, 224, 245);
pub(super) const TARGET_BALL_FILL: RGBColor = RGBColor(250, 206, 206);
pub(super) const STREAMLINE: RGBColor = RGBColor(140, 140, 140);
pub(super) const REPRODUCTION: RGBColor = RGBColor(215, 25, 28);
pub(super) const LIGHT_DEMO: RGBColor = RGBColor(175, 175, 175);
pub(super) const BAR_FILL: RGBColor = RGBColor(120, 160, 205);

pub(super) fn draw_shaded(chart: &mut Plane<'_, '_>, runs: &[ShadedRun]) -> DrawResult<()> {
    chart.draw_series(
        runs.iter()
            .map(|r| Rectangle::new(r.corners, r.shade.colour().filled())),
    )?;
    Ok(())
}

pub(super) fn draw_lines(
    chart: &mut Plane<'_, '_>,
    lines: &[Polyline],
    style: ShapeStyle,
) -> DrawResult<()> {
    chart.draw_series(lines.iter().map(|l| PathElement::new(l.clone(), style)))?;
    Ok(())
}

pub(super) fn draw_dashed(
    chart: &mut Plane<'_, '_>,
    lines: &[Polyline],
    style: ShapeStyle,
) -> DrawResult<()> {
    for line in lines {
        chart.draw_series(DashedLineSeries::new(line.iter().copied(), 7, 5, style))?;
    }
    Ok(())
}

/// A filled dot in a ring.
pub(super) fn draw_target(
    chart: &mut Plane<'_, '_>,
    at: (f64, f64),
    colour: &RGBColor,
) -> DrawResult<()> {
    chart.draw_series([
        Circle::new(at, 7, colour.stroke_width(2)),
        Circle::new(at, 3, colour.filled()),
    ])?;
    Ok(())
}

/// Axis tick text: plain for moderate magnitudes, scientific otherwise.
pub(super) fn format_tick(v: f64) -> String {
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
pub(super) fn format_value(v: f64) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
