//! Where the LASA `.mat` files are for the xtask commands: `cgmr_data`'s lookup (`--data`,
//! then `CGMR_LASA_DIR`, then the cache, `datasets/lasa/` in this workspace), with how to
//! get the data added to every "not found" message.

use std::path::{Path, PathBuf};

use cgmr_data::DataError;
use cgmr_data::lasa::{self, DIR_ENV_VAR, LasaDir, LasaDirSource};

/// The cache folder relative to the workspace root (git-ignored), unless
/// `CGMR_LASA_CACHE` moves it.
pub const CACHE_DIR: &str = "datasets/lasa";

/// How to get the data, appended to every "not found" message.
pub const HOW_TO_GET: &str = "set --data or CGMR_LASA_DIR, or run `cargo xtask fetch-lasa`";

/// No usable LASA folder, or a missing motion file: the library's error, with the hint.
#[derive(Debug, thiserror::Error)]
#[error("{} ({HOW_TO_GET})", describe(.0))]
pub struct LasaDirError(pub DataError);

/// The library's message, naming the flag for a folder given on the command line.
fn describe(error: &DataError) -> String {
    match error {
        DataError::LasaDirMissing {
            dir,
            origin: LasaDirSource::Explicit,
        } => format!("LASA folder {} (from --data) does not exist", dir.display()),
        DataError::LasaNotFound { cache } => format!(
            "LASA dataset not found (not in --data, {DIR_ENV_VAR} or the cache {})",
            cache
                .as_deref()
                .map_or_else(|| "?".into(), |c| c.display().to_string())
        ),
        other => other.to_string(),
    }
}

/// The workspace root (the xtask crate's parent folder).
pub fn workspace_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

/// The cache folder's absolute path: the library's [`lasa::cache_dir`], which inside this
/// workspace is `datasets/lasa/`.
pub fn cache_dir() -> PathBuf {
    lasa::cache_dir().unwrap_or_else(|| workspace_root().join(CACHE_DIR))
}

/// The folder to read and where it came from ([`lasa::find_dir_in`] with this workspace's
/// cache).
///
/// # Errors
/// [`LasaDirError`] for a named folder that does not exist or when nothing is found.
pub fn find(flag: Option<&Path>) -> Result<LasaDir, LasaDirError> {
    find_in(flag, env_dir().as_deref(), &cache_dir())
}

/// [`find`] with the environment variable's value and the cache given.
///
/// # Errors
/// As [`find`].
pub fn find_in(
    flag: Option<&Path>,
    env_dir: Option<&Path>,
    cache: &Path,
) -> Result<LasaDir, LasaDirError> {
    lasa::find_dir_in(flag, env_dir, Some(cache)).map_err(LasaDirError)
}

/// The value of `CGMR_LASA_DIR`, if set.
pub fn env_dir() -> Option<PathBuf> {
    std::env::var_os(DIR_ENV_VAR).map(PathBuf::from)
}

/// The folder to read ([`find`] without the origin).
///
/// # Errors
/// As [`find`].
pub fn resolve(flag: Option<&Path>) -> Result<PathBuf, LasaDirError> {
    find(flag).map(|found| found.path)
}

/// Checks that `dir` has `<motion>.mat` for every motion, before any work.
///
/// # Errors
/// [`LasaDirError`] naming the first one missing.
pub fn check_files<S: AsRef<str>>(dir: &Path, motions: &[S]) -> Result<(), LasaDirError> {
    lasa::check_files(dir, motions).map_err(LasaDirError)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_flag_and_how_to_get_the_data() {
        let missing = std::env::temp_dir().join(format!("cgmr-xtask-nope-{}", std::process::id()));
        let err = find(Some(&missing)).unwrap_err().to_string();
        assert!(
            err.contains("(from --data) does not exist") && err.contains("fetch-lasa"),
            "{err}"
        );
        let err = LasaDirError(DataError::LasaNotFound {
            cache: Some(missing.clone()),
        })
        .to_string();
        assert!(
            err.starts_with("LASA dataset not found (not in --data, CGMR_LASA_DIR or the cache ")
                && err.contains("cgmr-xtask-nope")
                && err.ends_with("run `cargo xtask fetch-lasa`)"),
            "{err}"
        );
        let err = check_files(&std::env::temp_dir(), &["Sshape"])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("LASA file Sshape.mat not found in "),
            "{err}"
        );
    }

    #[test]
    fn the_cache_is_the_workspace_datasets_folder() {
        if std::env::var_os(lasa::CACHE_ENV_VAR).is_none() {
            assert_eq!(cache_dir(), workspace_root().join(CACHE_DIR));
        }
    }
}
