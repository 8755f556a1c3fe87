//! The CSV reader: header, rows, demonstration blocks; linear in the input, with every
//! allocation bounded by the caps of the parent module.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::Path;

use super::lines::numbered_lines;
use super::{MAX_DIM, MAX_VALUES, NamedDemonstration};
use crate::demonstration::Demonstration;
use crate::error::{CsvProblem, DataError};

/// Longest piece of input text an error keeps, in characters.
const MAX_EXCERPT_CHARS: usize = 64;

/// The rows of one demonstration while it is being read.
struct Block {
    id: String,
    first_line: usize,
    lines: Vec<usize>,
    times: Vec<f64>,
    positions: Vec<f64>,
    velocities: Vec<f64>,
}

/// What the header says about every row.
#[derive(Clone, Copy)]
struct Layout {
    dim: usize,
    has_velocities: bool,
}

impl Layout {
    fn columns(self) -> usize {
        2 + self.dim * if self.has_velocities { 2 } else { 1 }
    }

    /// Numbers one sample adds to memory: its time, position and velocity (read or
    /// computed).
    fn values_per_sample(self) -> u64 {
        1 + 2 * self.dim as u64
    }
}

/// At most [`MAX_EXCERPT_CHARS`] characters of `text`, for an error message.
fn excerpt(text: &str) -> String {
    match text.char_indices().nth(MAX_EXCERPT_CHARS) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_owned(),
    }
}

/// The text of a line, trimmed.
fn line_text(bytes: &[u8]) -> Result<&str, CsvProblem> {
    std::str::from_utf8(bytes)
        .map(str::trim)
        .map_err(|error| CsvProblem::NotUtf8 {
            byte: error.valid_up_to() + 1,
        })
}

fn is_skipped(text: &str) -> bool {
    text.is_empty() || text.starts_with('#')
}

pub(super) fn parse(
    input: &[u8],
    path: Option<&Path>,
) -> Result<Vec<NamedDemonstration>, DataError> {
    parse_limited(input, path, MAX_VALUES)
}

/// [`parse`] with the cap on numbers given (so tests can reach it with small inputs).
pub(super) fn parse_limited(
    input: &[u8],
    path: Option<&Path>,
    max_values: u64,
) -> Result<Vec<NamedDemonstration>, DataError> {
    let error = |line: usize, problem: CsvProblem| DataError::Csv {
        path: path.map(Path::to_path_buf),
        line,
        problem,
    };
    let mut lines = numbered_lines(input);
    let mut header = None;
    for (line, bytes) in lines.by_ref() {
        let text = line_text(bytes).map_err(|p| error(line, p))?;
        if !is_skipped(text) {
            header = Some((line, text));
            break;
        }
    }
    let Some((header_line, header)) = header else {
        return Err(error(lines.last_number().max(1), CsvProblem::MissingHeader));
    };
    let layout = parse_header(header).map_err(|p| error(header_line, p))?;
    let columns = layout.columns();

    let mut demos = Vec::new();
    // The line each id started on: an id may not come back once another has started.
    let mut started: HashMap<String, usize> = HashMap::new();
    let mut current: Option<Block> = None;
    let mut values: u64 = 0;
    let mut fields: Vec<&str> = Vec::with_capacity(columns);
    let mut numbers: Vec<f64> = Vec::with_capacity(columns - 1);
    for (line, bytes) in lines {
        let text = line_text(bytes).map_err(|p| error(line, p))?;
        if is_skipped(text) {
            continue;
        }
        fields.clear();
        // One field more than expected is enough to know the row is wrong: a line of
        // commas must not become a list as long as the line.
        fields.extend(text.split(',').map(str::trim).take(columns + 1));
        if fields.len() != columns {
            return Err(error(
                line,
                CsvProblem::WrongFieldCount {
                    expected: columns,
                    found: text.split(',').count(),
                },
            ));
        }
        let id = fields[0];
        if id.is_empty() {
            return Err(error(line, CsvProblem::EmptyDemoId));
        }
        numbers.clear();
        for (column, field) in fields.iter().enumerate().skip(1) {
            let value = field.parse::<f64>().map_err(|_| {
                error(
                    line,
                    CsvProblem::BadNumber {
                        column,
                        text: excerpt(field),
                    },
                )
            })?;
            numbers.push(value);
        }
        values += layout.values_per_sample();
        if values > max_values {
            return Err(error(line, CsvProblem::TooManyValues { limit: max_values }));
        }
        if current.as_ref().is_none_or(|b| b.id != id) {
            match started.entry(id.to_owned()) {
                Entry::Occupied(first) => {
                    return Err(error(
                        line,
                        CsvProblem::DemoReappears {
                            demo: excerpt(id),
                            first_line: *first.get(),
                        },
                    ));
                }
                Entry::Vacant(slot) => {
                    slot.insert(line);
                }
            }
            if let Some(done) = current.take() {
                demos.push(finish(done, layout).map_err(|(l, p)| error(l, p))?);
            }
            current = Some(Block {
                id: id.to_owned(),
                first_line: line,
                lines: Vec::new(),
                times: Vec::new(),
                positions: Vec::new(),
                velocities: Vec::new(),
            });
        }
        if let Some(block) = current.as_mut() {
            block.lines.push(line);
            block.times.push(numbers[0]);
            block.positions.extend_from_slice(&numbers[1..=layout.dim]);
            block
                .velocities
                .extend_from_slice(&numbers[1 + layout.dim..]);
        }
    }
    match current {
        Some(done) => {
            demos.push(finish(done, layout).map_err(|(l, p)| error(l, p))?);
            Ok(demos)
        }
        None => Err(error(header_line, CsvProblem::NoData)),
    }
}

fn parse_header(header: &str) -> Result<Layout, CsvProblem> {
    // Enough names for the widest valid header and one more, whatever the line holds.
    let names: Vec<&str> = header
        .split(',')
        .map(str::trim)
        .take(2 * MAX_DIM + 3)
        .collect();
    let expect = |column: usize, expected: String| -> Result<(), CsvProblem> {
        match names.get(column) {
            Some(found) if *found == expected => Ok(()),
            found => Err(CsvProblem::BadHeaderColumn {
                column,
                expected,
                found: found.map_or_else(String::new, |f| excerpt(f)),
            }),
        }
    };
    expect(0, "demo".to_owned())?;
    expect(1, "t".to_owned())?;
    let dim = names[2..]
        .iter()
        .take(MAX_DIM + 1)
        .enumerate()
        .take_while(|(c, name)| **name == format!("x{}", c + 1))
        .count();
    if dim == 0 {
        return Err(match names.get(2) {
            None => CsvProblem::NoPositionColumns,
            Some(found) => CsvProblem::BadHeaderColumn {
                column: 2,
                expected: "x1".to_owned(),
                found: excerpt(found),
            },
        });
    }
    if dim > MAX_DIM {
        return Err(CsvProblem::TooManyDimensions { limit: MAX_DIM });
    }
    let rest = names.len() - 2 - dim;
    if rest == 0 {
        return Ok(Layout {
            dim,
            has_velocities: false,
        });
    }
    for c in 0..dim {
        expect(2 + dim + c, format!("v{}", c + 1))?;
    }
    if rest > dim {
        return Err(CsvProblem::BadHeaderColumn {
            column: 2 + 2 * dim,
            expected: String::new(),
            found: excerpt(names[2 + 2 * dim]),
        });
    }
    Ok(Layout {
        dim,
        has_velocities: true,
    })
}

fn finish(block: Block, layout: Layout) -> Result<NamedDemonstration, (usize, CsvProblem)> {
    let Layout {
        dim,
        has_velocities,
    } = layout;
    let built = if has_velocities {
        Demonstration::new(block.times, block.positions, block.velocities, dim)
    } else {
        Demonstration::from_positions(block.times, block.positions, dim)
    };
    match built {
        Ok(demonstration) => Ok(NamedDemonstration {
            id: block.id,
            demonstration,
        }),
        Err(source) => {
            let sample = match &source {
                DataError::NonFiniteValue { sample, .. }
                | DataError::TimeNotIncreasing { sample } => Some(*sample),
                _ => None,
            };
            let line = sample
                .and_then(|s| block.lines.get(s).copied())
                .unwrap_or(block.first_line);
            Err((
                line,
                CsvProblem::InvalidDemonstration {
                    demo: excerpt(&block.id),
                    source: Box::new(source),
                },
            ))
        }
    }
}
