//! The LASA Handwriting Dataset, loaded from its original `.mat` files at run time.
//!
//! The files are licensed and never shipped with this project: point a loader at a
//! directory holding them, or let [`find_dir`] look for one (an explicit folder, then
//! [`DIR_ENV_VAR`], then the cache [`cache_dir`]). Each file holds
//! `dt` (1x1 double) and `demos`, a 1x7 cell array of 1x1 structs with fields `pos`
//! (2x1000, mm), `t` (1x1000, s), `vel` (2x1000, mm/s), `acc` and `dt`. The loader keeps
//! `t`, `pos` and `vel` exactly as stored (`acc` and the per-demo `dt` are ignored).

mod lookup;

use std::path::Path;

use crate::demonstration::Demonstration;
use crate::error::{DataError, LasaItem, LasaProblem};
use crate::mat5::{self, MatFile, MatValue};

pub use lookup::{
    CACHE_ENV_VAR, DIR_ENV_VAR, LasaDir, LasaDirSource, cache_dir, check_files, find_dir,
    find_dir_in,
};

/// Demonstrations in each file of the published dataset.
pub const RELEASE_DEMOS: usize = 7;
/// Samples in each demonstration of the published dataset.
pub const RELEASE_SAMPLES: usize = 1000;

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
pub const SINGLE_PATTERN: [&str; 26] = pick::<26>(false);

/// The 4 multi-pattern motions (`Multi_Models_1..4`), which mix several shapes and starts.
pub const MULTI_PATTERN: [&str; 4] = pick::<4>(true);

/// The motions of [`MOTIONS`] that are (or are not) multi-pattern, in order; `N` must be
/// their count, or compilation fails.
const fn pick<const N: usize>(multi: bool) -> [&'static str; N] {
    let mut picked = [""; N];
    let (mut from, mut to) = (0, 0);
    while from < MOTIONS.len() {
        if is_multi_pattern(MOTIONS[from]) == multi {
            picked[to] = MOTIONS[from];
            to += 1;
        }
        from += 1;
    }
    assert!(to == N, "wrong motion count");
    picked
}

const fn is_multi_pattern(name: &str) -> bool {
    let (name, prefix) = (name.as_bytes(), b"Multi_Models_");
    if name.len() < prefix.len() {
        return false;
    }
    let mut k = 0;
    while k < prefix.len() {
        if name[k] != prefix[k] {
            return false;
        }
        k += 1;
    }
    true
}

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

/// Encodes a motion in the LASA layout (`dt`, and `demos` as a cell of structs with
/// `pos`, `t`, `vel`, `acc` and `dt`), which [`parse_motion`] reads back exactly. `acc` is
/// the forward difference of `vel` (last one zero), each demonstration's `dt` its mean
/// step. For test files and for users' own data in the layout LASA tools expect.
///
/// ```
/// use cgmr_data::{lasa, synthetic::SyntheticConfig};
///
/// let demos = SyntheticConfig::default().generate()?;
/// let motion = lasa::LasaMotion { name: "Made".into(), dt: 0.01, demos };
/// let bytes = lasa::encode_motion(&motion, true)?;
/// assert_eq!(lasa::parse_motion("Made", &bytes)?, motion);
/// # Ok::<(), cgmr_data::DataError>(())
/// ```
///
/// # Errors
/// [`DataError::NoDemonstrations`] without demonstrations, [`DataError::MixedDimensions`]
/// if their dimensions differ, [`DataError::InvalidSetting`] for a `dt` that is not
/// finite and positive, [`DataError::CannotEncode`] beyond the format's sizes.
pub fn encode_motion(motion: &LasaMotion, compress: bool) -> Result<Vec<u8>, DataError> {
    let dim = crate::joint::common_dim(&motion.demos)?;
    if !(motion.dt.is_finite() && motion.dt > 0.0) {
        return Err(DataError::InvalidSetting {
            setting: "dt",
            reason: "must be finite and positive",
        });
    }
    let double = |dims: Vec<usize>, data: Vec<f64>| MatValue::Double { dims, data };
    let items = motion
        .demos
        .iter()
        .map(|demo| {
            let n = demo.len();
            let velocities = demo.velocities();
            let mut acc = vec![0.0; n * dim];
            for k in 0..n - 1 {
                let step = demo.times()[k + 1] - demo.times()[k];
                for c in 0..dim {
                    acc[k * dim + c] =
                        (velocities[(k + 1) * dim + c] - velocities[k * dim + c]) / step;
                }
            }
            let fields = vec![
                ("pos", double(vec![dim, n], demo.positions().to_vec())),
                ("t", double(vec![1, n], demo.times().to_vec())),
                ("vel", double(vec![dim, n], velocities.to_vec())),
                ("acc", double(vec![dim, n], acc)),
                (
                    "dt",
                    double(vec![1, 1], vec![demo.duration() / (n - 1) as f64]),
                ),
            ];
            MatValue::Struct {
                dims: vec![1, 1],
                fields: fields
                    .into_iter()
                    .map(|(name, value)| (name.to_owned(), vec![value]))
                    .collect(),
            }
        })
        .collect::<Vec<_>>();
    let demos = MatValue::Cell {
        dims: vec![1, items.len()],
        items,
    };
    let dt = double(vec![1, 1], vec![motion.dt]);
    mat5::encode(&[("dt", &dt), ("demos", &demos)], compress)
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
