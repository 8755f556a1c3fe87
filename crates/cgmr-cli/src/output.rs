//! Output formatting: aligned text tables, numbers, points, JSON, and where output goes.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use serde::Serialize;

use crate::error::CliError;

/// A text table with a header; columns are right-aligned to their widest cell.
#[derive(Debug, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column names.
    pub fn new(header: &[&str]) -> Self {
        Table {
            header: header.iter().map(|h| (*h).to_owned()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (as many cells as columns).
    pub fn row(&mut self, cells: Vec<String>) {
        debug_assert_eq!(cells.len(), self.header.len());
        self.rows.push(cells);
    }

    /// The table as lines, each indented by `indent` spaces.
    pub fn render(&self, indent: usize) -> String {
        let columns = self.header.len();
        let widths: Vec<usize> = (0..columns)
            .map(|c| {
                std::iter::once(&self.header)
                    .chain(&self.rows)
                    .map(|r| r.get(c).map_or(0, |s| s.chars().count()))
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = String::new();
        for row in std::iter::once(&self.header).chain(&self.rows) {
            out.push_str(&" ".repeat(indent));
            let cells: Vec<String> = row
                .iter()
                .zip(&widths)
                .map(|(cell, w)| format!("{cell:>w$}"))
                .collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
        }
        out
    }
}

/// A number in 4 significant digits (whole numbers below 1e5 in full), plain for moderate
/// magnitudes, scientific otherwise.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let text = format!("{v:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            text
        }
    } else {
        format!("{v:.3e}")
    }
}

/// `(x, y, ...)` with [`number`] coordinates.
pub fn point(x: &[f64]) -> String {
    let coordinates: Vec<String> = x.iter().map(|v| number(*v)).collect();
    format!("({})", coordinates.join(", "))
}

/// A duration in milliseconds with 3 significant digits.
pub fn millis(d: std::time::Duration) -> String {
    format!("{} ms", number(d.as_secs_f64() * 1e3))
}

/// Writes `value` as pretty JSON and a newline to standard output.
pub fn print_json<T: Serialize>(value: &T) -> Result<(), CliError> {
    let stdout = Path::new("-");
    let mut out = io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value).map_err(|e| CliError::Write {
        path: stdout.to_path_buf(),
        source: e.into(),
    })?;
    writeln!(out).map_err(CliError::write(stdout))
}

/// Prints text to standard output, reporting a closed pipe or full disk as an error.
pub fn print(text: &str) -> Result<(), CliError> {
    let stdout = Path::new("-");
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(CliError::write(stdout))
}

/// Writes a line to standard error; a closed standard error is no reason to fail.
pub fn note(text: &str) {
    let _ = writeln!(io::stderr().lock(), "{text}");
}

/// A buffered writer to a file, or to standard output for `-`.
pub fn create(path: &Path) -> Result<Box<dyn Write>, CliError> {
    if path == Path::new("-") {
        Ok(Box::new(BufWriter::new(io::stdout().lock())))
    } else {
        let file = File::create(path).map_err(CliError::write(path))?;
        Ok(Box::new(BufWriter::new(file)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(number(0.0), "0");
        assert_eq!(number(1.0), "1");
        assert_eq!(number(-2.5), "-2.5");
        assert_eq!(number(123.456_78), "123.5");
        assert_eq!(number(0.012_345_6), "0.01235");
        assert_eq!(number(98_765.4), "98765");
        assert_eq!(number(1.5e6), "1.500e6");
        assert_eq!(number(1.5e-7), "1.500e-7");
        assert_eq!(number(f64::NAN), "NaN");
        assert_eq!(point(&[1.0, -0.5]), "(1, -0.5)");
    }

    #[test]
    fn tables_align_right() {
        let mut t = Table::new(&["K", "BIC"]);
        t.row(vec!["1".into(), "-12.5".into()]);
        t.row(vec!["10".into(), "3".into()]);
        assert_eq!(t.render(2), "   K    BIC\n   1  -12.5\n  10      3\n");
    }
}
