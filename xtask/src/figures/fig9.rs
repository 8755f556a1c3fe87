//! Fig. 9: generalisation from many starts (a) and to a new target (b).

use std::path::Path;

use cgmr_core::{RolloutConfig, Trajectory};
use cgmr_data::Demonstration;
use cgmr_region::Region;
use cgmr_sim::CgmrModel;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::FigureError;
use super::draw::{
    DEMO_AREA_FILL, DrawResult, LIGHT_DEMO, Polyline, REPRODUCTION, draw_dashed, draw_error,
    draw_lines, draw_shaded, draw_target, format_tick, format_value,
};
use super::geometry::{
    Extent, ShadedRun, THINNING, check_planar_demos, check_planar_model, clipped_runs, demo_points,
    demonstration_area_runs, is_finite_point, positions_2d,
};

const FIG9_PX: u32 = 640;
const FIG9_STARTS_PER_SIDE: (usize, usize) = (5, 4);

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
