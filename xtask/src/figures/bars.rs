//! Fig. 5 and 8: one bar per method at the median with a 10%-90% error bar.

use std::path::Path;

use cgmr_eval::Summary;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::FigureError;
use super::draw::{BAR_FILL, DrawResult, draw_error, format_tick, format_value};

/// One bar of [`quantile_bars`].
pub struct QuantileRow {
    /// The method's name, written under its bar.
    pub method: String,
    /// The values' median (bar height) and 10% / 90% quantiles (error bar).
    pub summary: Summary,
}

/// plotters labels the decades from `ceil(log10(low))`; rounding can make that skip the
/// bottom decade, which this factor on the bottom avoids.
const LOG_AXIS_SLACK: f64 = 1.0 - 1e-9;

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
