//! Where the LASA files are: the one lookup that tools, tests, benches and examples share.
//!
//! In order: a folder the caller names (a command-line flag), then [`DIR_ENV_VAR`], then
//! the cache [`cache_dir`]. A named folder must exist; the cache counts only when it holds
//! at least one motion file, so an empty or half-made cache reads as "not found".

use std::fmt;
use std::path::{Path, PathBuf};

use super::MOTIONS;
use crate::error::DataError;

/// The environment variable naming a folder of LASA `.mat` files.
pub const DIR_ENV_VAR: &str = "CGMR_LASA_DIR";

/// The environment variable overriding where the cache is (see [`cache_dir`]).
pub const CACHE_ENV_VAR: &str = "CGMR_LASA_CACHE";

/// Where [`find_dir`] found the folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LasaDirSource {
    /// The folder the caller named.
    Explicit,
    /// [`DIR_ENV_VAR`].
    EnvVar,
    /// The cache, [`cache_dir`].
    Cache,
}

impl fmt::Display for LasaDirSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LasaDirSource::Explicit => write!(f, "the folder given"),
            LasaDirSource::EnvVar => write!(f, "{DIR_ENV_VAR}"),
            LasaDirSource::Cache => write!(f, "the cache"),
        }
    }
}

/// A folder of LASA files and where it came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LasaDir {
    /// The folder.
    pub path: PathBuf,
    /// Which rule found it.
    pub source: LasaDirSource,
}

/// The cache folder, whether or not it exists yet:
///
/// 1. [`CACHE_ENV_VAR`] when set (and not empty);
/// 2. `datasets/lasa/` of the cgmr repository when this crate is built inside a checkout
///    of it (the folder `cargo xtask fetch-lasa` fills; git-ignored);
/// 3. otherwise a per-user cache: `$XDG_CACHE_HOME/cgmr/lasa` or `~/.cache/cgmr/lasa` on
///    Linux and other Unix systems, `~/Library/Caches/cgmr/lasa` on macOS,
///    `%LOCALAPPDATA%\cgmr\lasa` on Windows.
///
/// `None` only when none of these can be formed (no home folder).
pub fn cache_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os(CACHE_ENV_VAR).filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(dir));
    }
    repository_cache().or_else(user_cache)
}

/// `<repository>/datasets/lasa` when this crate sits at `<repository>/crates/cgmr-data`
/// of a cgmr checkout (its `datasets/README.md` marks it); a copy of the crate anywhere
/// else (a registry download, a vendored copy) has no such folder beside it.
fn repository_cache() -> Option<PathBuf> {
    let repository = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?.parent()?;
    let datasets = repository.join("datasets");
    (datasets.join("README.md").is_file() && repository.join("Cargo.toml").is_file())
        .then(|| datasets.join("lasa"))
}

fn user_cache() -> Option<PathBuf> {
    let env_dir = |name| {
        std::env::var_os(name)
            .map(PathBuf::from)
            .filter(|d| d.is_absolute())
    };
    let base = if cfg!(windows) {
        env_dir("LOCALAPPDATA")?
    } else if cfg!(target_os = "macos") {
        env_dir("HOME")?.join("Library/Caches")
    } else {
        env_dir("XDG_CACHE_HOME").or_else(|| Some(env_dir("HOME")?.join(".cache")))?
    };
    Some(base.join("cgmr").join("lasa"))
}

/// Finds the LASA folder: `explicit` if given, else [`DIR_ENV_VAR`] if set and not empty,
/// else [`cache_dir`] if it holds a motion file.
///
/// ```no_run
/// let found = cgmr_data::lasa::find_dir(None)?;
/// let angle = cgmr_data::lasa::load_motion(&found.path, "Angle")?;
/// # Ok::<(), cgmr_data::DataError>(())
/// ```
///
/// # Errors
/// [`DataError::LasaDirMissing`] for a named folder that does not exist,
/// [`DataError::LasaNotFound`] (naming the cache) when nothing is named and the cache has
/// no motion file.
pub fn find_dir(explicit: Option<&Path>) -> Result<LasaDir, DataError> {
    let env_dir = std::env::var_os(DIR_ENV_VAR).map(PathBuf::from);
    find_dir_in(explicit, env_dir.as_deref(), cache_dir().as_deref())
}

/// [`find_dir`] with the environment variable's value and the cache given, for callers
/// that keep their own cache or read the environment themselves.
///
/// # Errors
/// As [`find_dir`].
pub fn find_dir_in(
    explicit: Option<&Path>,
    env_dir: Option<&Path>,
    cache: Option<&Path>,
) -> Result<LasaDir, DataError> {
    let named = explicit
        .map(|dir| (dir, LasaDirSource::Explicit))
        .or_else(|| {
            env_dir
                .filter(|dir| !dir.as_os_str().is_empty())
                .map(|dir| (dir, LasaDirSource::EnvVar))
        });
    match named {
        Some((dir, source)) if dir.is_dir() => Ok(LasaDir {
            path: dir.to_path_buf(),
            source,
        }),
        Some((dir, origin)) => Err(DataError::LasaDirMissing {
            dir: dir.to_path_buf(),
            origin,
        }),
        None => match cache {
            Some(cache) if holds_a_motion(cache) => Ok(LasaDir {
                path: cache.to_path_buf(),
                source: LasaDirSource::Cache,
            }),
            _ => Err(DataError::LasaNotFound {
                cache: cache.map(Path::to_path_buf),
            }),
        },
    }
}

fn holds_a_motion(dir: &Path) -> bool {
    MOTIONS
        .iter()
        .any(|motion| dir.join(format!("{motion}.mat")).is_file())
}

/// Checks that `dir` has `<motion>.mat` for every motion, before any work.
///
/// # Errors
/// [`DataError::LasaFileMissing`] for the first one missing.
pub fn check_files<S: AsRef<str>>(dir: &Path, motions: &[S]) -> Result<(), DataError> {
    match motions
        .iter()
        .find(|m| !dir.join(format!("{}.mat", m.as_ref())).is_file())
    {
        Some(motion) => Err(DataError::LasaFileMissing {
            motion: motion.as_ref().to_owned(),
            dir: dir.to_path_buf(),
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("cgmr-lasa-lookup-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn order_is_explicit_then_env_then_a_cache_with_files() {
        let (a, b, cache) = (scratch_dir("a"), scratch_dir("b"), scratch_dir("cache"));
        let found = |e: Option<&Path>, v: Option<&Path>, c: Option<&Path>| {
            find_dir_in(e, v, c).map(|d| (d.path, d.source))
        };
        assert_eq!(
            found(Some(&a), Some(&b), Some(&cache)).unwrap(),
            (a.clone(), LasaDirSource::Explicit)
        );
        assert_eq!(
            found(None, Some(&b), Some(&cache)).unwrap(),
            (b.clone(), LasaDirSource::EnvVar)
        );
        // An empty cache is not a dataset.
        assert!(matches!(
            found(None, None, Some(&cache)),
            Err(DataError::LasaNotFound { cache: Some(c) }) if c == cache
        ));
        std::fs::write(cache.join("Sine.mat"), b"x").unwrap();
        assert_eq!(
            found(None, None, Some(&cache)).unwrap(),
            (cache.clone(), LasaDirSource::Cache)
        );
        // An empty variable counts as unset.
        assert_eq!(
            found(None, Some(Path::new("")), Some(&cache)).unwrap().1,
            LasaDirSource::Cache
        );
        let missing = a.join("nope");
        let err = find_dir_in(Some(&missing), None, Some(&cache)).unwrap_err();
        assert!(
            matches!(&err, DataError::LasaDirMissing { dir, origin: LasaDirSource::Explicit } if *dir == missing)
        );
        let err = find_dir_in(None, Some(&missing), None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("nope") && err.contains(DIR_ENV_VAR), "{err}");
        assert!(matches!(
            find_dir_in(None, None, None),
            Err(DataError::LasaNotFound { cache: None })
        ));
        for d in [a, b, cache] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }

    #[test]
    fn inside_this_repository_the_cache_is_datasets_lasa() {
        if std::env::var_os(CACHE_ENV_VAR).is_some() {
            return; // overridden on purpose
        }
        let repository = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .and_then(Path::parent)
            .unwrap();
        assert_eq!(cache_dir(), Some(repository.join("datasets").join("lasa")));
    }

    #[test]
    fn missing_files_are_named() {
        let dir = scratch_dir("files");
        std::fs::write(dir.join("Angle.mat"), b"x").unwrap();
        check_files(&dir, &["Angle"]).unwrap();
        let err = check_files(&dir, &["Angle", "Sshape"])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("LASA file Sshape.mat not found in "),
            "{err}"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}
