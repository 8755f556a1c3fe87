//! The LASA Handwriting Dataset, loaded from its original `.mat` files at run time.
//!
//! The files are licensed and never shipped with this project: point a loader at a
//! directory holding them (by convention the one named by [`DIR_ENV_VAR`]). Each file holds
//! `dt` (1x1 double) and `demos`, a 1x7 cell array of 1x1 structs with fields `pos`
//! (2x1000, mm), `t` (1x1000, s), `vel` (2x1000, mm/s), `acc` and `dt`. The loader keeps
//! `t`, `pos` and `vel` exactly as stored (`acc` and the per-demo `dt` are ignored).

use std::path::Path;

use crate::demonstration::Demonstration;
use crate::error::{DataError, LasaItem, LasaProblem};
use crate::mat5::{self, MatFile, MatValue};

/// The environment variable that, by convention, names the directory of LASA `.mat` files.
pub const DIR_ENV_VAR: &str = "CGMR_LASA_DIR";

/// The 30 motions, in the dataset's order (its file names sorted case-insensitively).
pub const MOTIONS: [&str; 30] = [
    "Angle",
    "BendedLine",
    "CShape",
    "DoubleBendedLine",
    "GShape",
    "heee",
    "JShape",
    "JShape_2",
    "Khamesh",
    "Leaf_1",
    "Leaf_2",
    "Line",
    "LShape",
    "Multi_Models_1",
    "Multi_Models_2",
    "Multi_Models_3",
    "Multi_Models_4",
    "NShape",
    "PShape",
    "RShape",
    "Saeghe",
    "Sharpc",
    "Sine",
    "Snake",
    "Spoon",
    "Sshape",
    "Trapezoid",
    "Worm",
    "WShape",
    "Zshape",
];

/// The 26 single-pattern motions (every motion but `Multi_Models_*`), in dataset order.
pub const SINGLE_PATTERN: [&str; 26] = [
    "Angle",
    "BendedLine",
    "CShape",
    "DoubleBendedLine",
    "GShape",
    "heee",
    "JShape",
    "JShape_2",
    "Khamesh",
    "Leaf_1",
    "Leaf_2",
    "Line",
    "LShape",
    "NShape",
    "PShape",
    "RShape",
    "Saeghe",
    "Sharpc",
    "Sine",
    "Snake",
    "Spoon",
    "Sshape",
    "Trapezoid",
    "Worm",
    "WShape",
    "Zshape",
];

/// The 4 multi-pattern motions, which mix several shapes and starts.
pub const MULTI_PATTERN: [&str; 4] = [
    "Multi_Models_1",
    "Multi_Models_2",
    "Multi_Models_3",
    "Multi_Models_4",
];

/// One LASA motion: its demonstrations (7 in the original files).
#[derive(Debug, Clone, PartialEq)]
pub struct LasaMotion {
    /// The motion's name (the file stem, e.g. `Angle`).
    pub name: String,
    /// The file's `dt`: the average time step across demonstrations, in seconds.
    pub dt: f64,
    /// The demonstrations, with the file's `t`, `pos` and `vel`.
    pub demos: Vec<Demonstration>,
}

/// Loads motion `name` (one of [`MOTIONS`]) from `dir/<name>.mat`.
///
/// # Errors
/// [`DataError::UnknownMotion`] for a name not in [`MOTIONS`], otherwise as [`load_file`].
pub fn load_motion(dir: impl AsRef<Path>, name: &str) -> Result<LasaMotion, DataError> {
    if !MOTIONS.contains(&name) {
        return Err(DataError::UnknownMotion {
            name: name.to_owned(),
        });
    }
    load_file(dir.as_ref().join(format!("{name}.mat")))
}

/// Loads a LASA-layout `.mat` file; the motion is named after the file stem.
///
/// # Errors
/// [`DataError::Io`], [`DataError::FileTooLarge`] or [`DataError::Mat`] if the file
/// cannot be read or decoded, [`DataError::LasaLayout`] if it lacks the LASA variables,
/// [`DataError::LasaDemonstration`] if a demonstration fails validation; all name the file.
pub fn load_file(path: impl AsRef<Path>) -> Result<LasaMotion, DataError> {
    let path = path.as_ref();
    let bytes = crate::bounded_read::read_bounded(path, mat5::MAX_FILE_BYTES)?;
    let file = mat5::parse_bytes(&bytes, Some(path))?;
    let name = path
        .file_stem()
        .map(|stem| stem.to_string_lossy().into_owned())
        .unwrap_or_default();
    motion_from(&file, name, Some(path))
}

/// Decodes a LASA-layout MAT-file from memory.
///
/// # Errors
/// As [`load_file`], without a path.
pub fn parse_motion(name: &str, bytes: &[u8]) -> Result<LasaMotion, DataError> {
    let file = mat5::parse(bytes)?;
    motion_from(&file, name.to_owned(), None)
}

fn motion_from(file: &MatFile, name: String, path: Option<&Path>) -> Result<LasaMotion, DataError> {
    let layout = |item, problem| DataError::LasaLayout {
        path: path.map(Path::to_path_buf),
        item,
        problem,
    };
    let dt_item = LasaItem::Variable("dt");
    let dt = match file.get("dt") {
        None => return Err(layout(dt_item, LasaProblem::Missing)),
        Some(MatValue::Double { dims, data }) => match data.as_slice() {
            [dt] if dt.is_finite() && *dt > 0.0 => *dt,
            [_] => {
                return Err(layout(
                    dt_item,
                    LasaProblem::WrongKind {
                        expected: "finite positive double",
                    },
                ));
            }
            _ => {
                return Err(layout(
                    dt_item,
                    LasaProblem::WrongShape { dims: dims.clone() },
                ));
            }
        },
        Some(_) => {
            return Err(layout(
                dt_item,
                LasaProblem::WrongKind { expected: "double" },
            ));
        }
    };

    let demos_item = LasaItem::Variable("demos");
    let cells = match file.get("demos") {
        None => return Err(layout(demos_item, LasaProblem::Missing)),
        Some(value) => value
            .as_cell()
            .ok_or_else(|| layout(demos_item, LasaProblem::WrongKind { expected: "cell" }))?,
    };
    if cells.is_empty() {
        return Err(layout(
            demos_item,
            LasaProblem::WrongShape {
                dims: file
                    .get("demos")
                    .map(|v| v.dims().to_vec())
                    .unwrap_or_default(),
            },
        ));
    }

    let mut demos = Vec::with_capacity(cells.len());
    for (index, cell) in cells.iter().enumerate() {
        if !matches!(cell, MatValue::Struct { dims, .. } if dims.iter().product::<usize>() == 1) {
            return Err(layout(
                LasaItem::Demo { index },
                LasaProblem::WrongKind {
                    expected: "1x1 struct",
                },
            ));
        }
        let matrix = |field: &'static str| -> Result<(&[usize], &[f64]), DataError> {
            let item = LasaItem::DemoField { index, field };
            match cell.field(field, 0) {
                None => Err(layout(item, LasaProblem::Missing)),
                Some(MatValue::Double { dims, data }) => Ok((dims, data)),
                Some(_) => Err(layout(item, LasaProblem::WrongKind { expected: "double" })),
            }
        };
        let (t_dims, times) = matrix("t")?;
        let (pos_dims, positions) = matrix("pos")?;
        let (vel_dims, velocities) = matrix("vel")?;
        let samples = times.len();
        let wrong_shape = |field, dims: &[usize]| {
            layout(
                LasaItem::DemoField { index, field },
                LasaProblem::WrongShape {
                    dims: dims.to_vec(),
                },
            )
        };
        if t_dims.len() != 2 || t_dims[0] != 1 {
            return Err(wrong_shape("t", t_dims));
        }
        // MATLAB stores a dim x n matrix column-major: exactly our sample-major layout.
        if pos_dims.len() != 2 || pos_dims[1] != samples || pos_dims[0] == 0 {
            return Err(wrong_shape("pos", pos_dims));
        }
        let dim = pos_dims[0];
        if demos
            .first()
            .is_some_and(|first: &Demonstration| first.dim() != dim)
        {
            return Err(wrong_shape("pos", pos_dims));
        }
        if vel_dims != pos_dims {
            return Err(wrong_shape("vel", vel_dims));
        }
        let demo = Demonstration::new(times.to_vec(), positions.to_vec(), velocities.to_vec(), dim)
            .map_err(|source| DataError::LasaDemonstration {
                path: path.map(Path::to_path_buf),
                index,
                source: Box::new(source),
            })?;
        demos.push(demo);
    }
    Ok(LasaMotion { name, dt, demos })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_lists_partition_and_are_in_dataset_order() {
        let mut joined: Vec<&str> = SINGLE_PATTERN
            .iter()
            .chain(&MULTI_PATTERN)
            .copied()
            .collect();
        let key = |s: &&str| s.to_lowercase();
        joined.sort_by_key(key);
        assert_eq!(joined, MOTIONS);
        let mut sorted = MOTIONS;
        sorted.sort_by_key(key);
        assert_eq!(sorted, MOTIONS);
    }

    #[test]
    fn unknown_motion_is_rejected_before_touching_the_disk() {
        assert!(matches!(
            load_motion("/nonexistent", "Circle"),
            Err(DataError::UnknownMotion { name }) if name == "Circle"
        ));
        assert!(matches!(
            load_motion("/nonexistent", "../Angle"),
            Err(DataError::UnknownMotion { .. })
        ));
    }

    #[test]
    fn missing_file_names_its_path() {
        match load_motion("/nonexistent/lasa", "Angle") {
            Err(DataError::Io { path: Some(p), .. }) => {
                assert_eq!(p, Path::new("/nonexistent/lasa/Angle.mat"));
            }
            other => panic!("{other:?}"),
        }
    }
}
