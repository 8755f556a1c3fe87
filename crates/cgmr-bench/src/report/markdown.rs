//! The Markdown tables of a report.

use std::fmt::Write as _;

use cgmr_eval::Summary;

use super::{BenchReport, RowSummary};

impl BenchReport {
    /// The Markdown tables: settings, one row per method (median [10%, 90%]), then per
    /// motion the medians of area and V_e per row.
    pub fn to_markdown(&self) -> String {
        let s = &self.settings;
        let mut md = String::new();
        let _ = writeln!(
            md,
            "{} motions x {} demonstrations x {} runs (seeds {}..={}); training subsample {}, \
             BIC over K = {}..={}; reproduction from each demonstration's first point, {} with \
             dt = {} s, arrival within {}% of the start's distance to the target, time cap: \
             C-GMR rows {}; GMR {} x the longest demonstration. C-GMR: the paper's activation \
             (B_r 15% of the start-target distance, alpha 0.1, no stall handling); C-GMR+: no \
             B_r, alpha 0.01, stall threshold {}% of the median demonstrated speed. V_e: {}. Convergence: {}x{} grid over {}x the data's \
             bounding box, first seed, arrival within {}% of the box's diagonal. Cells: median [10%, 90%].",
            s.motions.len(),
            s.demos,
            s.runs,
            s.seeds.first().copied().unwrap_or(0),
            s.seeds.last().copied().unwrap_or(0),
            s.subsample,
            s.components[0],
            s.components[1],
            s.integrator,
            s.dt,
            100.0 * s.tolerance_fraction,
            s.cgmr_time_cap,
            s.gmr_time_cap_factor,
            100.0 * s.stall_fraction,
            s.velocity_error_field,
            s.grid_per_side,
            s.grid_per_side,
            s.grid_box_scale,
            100.0 * s.tolerance_fraction,
        );
        md.push('\n');
        md.push_str(
            "| method | area (mm^2) | V_e (mm/s) | SEA (mm^2) | DTWD (mm) | DTWD per pair (mm) | \
             training time (s) | reproductions converged | grid converged |\n",
        );
        md.push_str("|---|---|---|---|---|---|---|---|---|\n");
        for row in &self.methods {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {}/{} | {} |",
                row.method,
                cell(&row.area),
                cell(&row.velocity_error),
                cell(&row.sea),
                cell(&row.dtwd),
                cell(&row.dtwd_per_pair),
                cell(&row.training_time_s),
                row.converged,
                row.reproductions,
                grid_cell(row.grid_converged, row.grid_starts),
            );
        }
        let _ = writeln!(
            md,
            "\nWall clock {:.1} s on {} threads (learning {:.1} s and convergence checks {:.1} s, \
             summed over jobs).",
            self.timing.wall_s,
            self.timing.threads,
            self.timing.learning_s,
            self.timing.convergence_s
        );
        if !self.failures.is_empty() {
            let _ = writeln!(
                md,
                "\n{} training(s) failed and are left out of the statistics:\n",
                self.failures.len()
            );
            for f in &self.failures {
                let _ = writeln!(
                    md,
                    "- {} on {}, seed {}: {}",
                    f.method, f.motion, f.seed, f.error
                );
            }
        }

        md.push_str(
            "\nPer motion, medians (area mm^2 / V_e mm/s; K = median chosen components):\n\n",
        );
        md.push_str("| motion | K |");
        for m in &s.methods {
            let _ = write!(md, " {m} |");
        }
        md.push_str("\n|---|---|");
        for _ in &s.methods {
            md.push_str("---|");
        }
        md.push('\n');
        for motion in &s.motions {
            let rows: Vec<&RowSummary> = self
                .per_motion
                .iter()
                .filter(|r| r.motion.as_deref() == Some(motion.as_str()))
                .collect();
            let k = rows.first().map(|r| r.n_components.median).unwrap_or(0.0);
            let _ = write!(md, "| {motion} | {k} |");
            for method in &s.methods {
                let Some(row) = rows.iter().find(|r| &r.method == method) else {
                    md.push_str(" training failed |");
                    continue;
                };
                let _ = write!(
                    md,
                    " {} / {}{} |",
                    sig(row.area.median),
                    sig(row.velocity_error.median),
                    if row.converged < row.reproductions {
                        format!(
                            " ({} of {} stuck)",
                            row.reproductions - row.converged,
                            row.reproductions
                        )
                    } else {
                        String::new()
                    }
                );
            }
            md.push('\n');
        }
        md
    }
}

fn grid_cell(converged: usize, starts: usize) -> String {
    if starts == 0 {
        "-".to_owned()
    } else {
        format!(
            "{:.1}% ({converged}/{starts})",
            100.0 * converged as f64 / starts as f64
        )
    }
}

fn cell(s: &Summary) -> String {
    format!("{} [{}, {}]", sig(s.median), sig(s.q10), sig(s.q90))
}

/// Three significant digits, without exponent for everyday magnitudes.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&magnitude) {
        return format!("{x:.2e}");
    }
    let decimals = (2 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(6.1234), "6.12");
        assert_eq!(sig(123.456), "123");
        assert_eq!(sig(12345.6), "12346");
        assert_eq!(sig(0.0012345), "0.00123");
        assert_eq!(sig(1.5e-7), "1.50e-7");
        assert_eq!(sig(-2.5), "-2.50");
    }

    #[test]
    fn grid_cells() {
        assert_eq!(grid_cell(0, 0), "-");
        assert_eq!(grid_cell(99, 100), "99.0% (99/100)");
    }
}
