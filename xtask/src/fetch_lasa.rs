//! `cargo xtask fetch-lasa`: puts the LASA `.mat` files into the ignored `datasets/lasa/`
//! cache, downloaded from the upstream archive or imported with `--from DIR|ZIP`.

use std::fs;
use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};

use cgmr_data::lasa::{self, MOTIONS, RELEASE_DEMOS, RELEASE_SAMPLES};
use sha2::{Digest, Sha256};

use crate::lasa_dir;

/// The upstream archive of the LASA Handwriting Dataset.
pub const ARCHIVE_URL: &str =
    "https://github.com/epfl-lasa/LASAHandwritingDataset/archive/refs/heads/master.zip";

/// Largest archive accepted (the real one is about 20 MB).
const MAX_ARCHIVE_BYTES: u64 = 256 << 20;

/// SHA-256 of each file of the published dataset (the upstream repository's
/// `DataSet/*.mat`), in the order of [`MOTIONS`]. Checksums only: they identify the files,
/// they hold none of the data.
pub const RELEASE_SHA256: [(&str, &str); 30] = [
    (
        "Angle",
        "15c278073fd913e42aa4097e2d52eeba15d2e762b26805afcbe881da45561d9a",
    ),
    (
        "BendedLine",
        "3509fc2ce67a389364118f542a967d6d0390b49e77a9e20fc2aa611660e7b8a7",
    ),
    (
        "CShape",
        "c7c58ea6a1f085d0656449abedf84b1f6629b265b6ff2834147c2515557822f6",
    ),
    (
        "DoubleBendedLine",
        "0cc6e9261f7fcbd582be2bacf9b3c54ff13d0f75d010d336f28fd6a8858ff260",
    ),
    (
        "GShape",
        "4d6f5db564ae8d5351bf34dbb4f4e4523b3ba9b7045da41727e9bed5c18412d1",
    ),
    (
        "heee",
        "3f6b3f5543d6ec2a6c225fe164c3d69691154c7e0204109b7548cbdb871ef9fa",
    ),
    (
        "JShape",
        "2fbb9694c763fd3e4fb417e4330f94f30188501c5b8676e4829136ee4f5b1d3b",
    ),
    (
        "JShape_2",
        "408e1d42b69f4fd5560341771c87a0dd676aa743043ed3d0d40b94fe50a6900e",
    ),
    (
        "Khamesh",
        "b2c077bc277c2ba55bb9c764140ee0cdb0e62b23a5a0ab6b671d6564c916fd8d",
    ),
    (
        "Leaf_1",
        "4aaa8bc456607061f79c46363760d9a0bfd6a0d855d305c8f09728d805a7025d",
    ),
    (
        "Leaf_2",
        "d02e18252f10492728fdbe740c21983d12e2d55078ae831ae9f17c7fc4b57888",
    ),
    (
        "Line",
        "11f3c840454caac84e77832771906e33199bc8ee98b4118ede948d3d05a3e58c",
    ),
    (
        "LShape",
        "3aa960ed9241d4651c7e21240d63d616d215d889e08ce780fc7a5b1334474ce9",
    ),
    (
        "Multi_Models_1",
        "dce6b607987fa35c32fd1d6c3ee69f055fbbc20111c5aa657d5768e39b92ac42",
    ),
    (
        "Multi_Models_2",
        "e9d119138ab631ceebf5b12703491b6a7cd764b57974e3f888e4aed420ae739a",
    ),
    (
        "Multi_Models_3",
        "377d9743cec818d7ee9100634c4e83ad0857004a4fe72fe2211cb57812652d0f",
    ),
    (
        "Multi_Models_4",
        "9c8fb39945c9e7613f3fc5f6cbc0ba1f66c8c4e22187cdea1d0e5d3efcaeb878",
    ),
    (
        "NShape",
        "d84ac5c67c4e3e1910aeadd12e8f74a318aa3d0ce3de870fa04a735d624abe86",
    ),
    (
        "PShape",
        "19e9ef909f543e169d67657a2b00c165da070abcf7bf8ce546f5125a5e3f73cc",
    ),
    (
        "RShape",
        "dba00daa211c652089b099159828f29c444d7321aff24b2329c8d10399d10970",
    ),
    (
        "Saeghe",
        "1f0237c6b957d299ae896ce2a0647b837d4666f31a3cffa70d7bf1929776b756",
    ),
    (
        "Sharpc",
        "601eaecd1f593a33b8a72f8db933550e0e25b780336bb3438b5e9ce912186a26",
    ),
    (
        "Sine",
        "66d0b7d7d0c40c36414315904d0d8e2d728ea86dbe767a7b92151cf6c1002e1f",
    ),
    (
        "Snake",
        "d5b3bf22845a9156d8deaeb4ca906968afdfc11495c55dad01970fd72822d9ed",
    ),
    (
        "Spoon",
        "69e48934686c01d890ad7e6c34e41bfa6acb58940fca28201913f06a99d45ea9",
    ),
    (
        "Sshape",
        "0787d897e6c99162bacc9ab4f147c4e612afa5e7d4bfb3e2a883e3b28b099881",
    ),
    (
        "Trapezoid",
        "2d99174cee769f4087fdfb1ae27d6340a8bb15ad31d315c8cee9a61e046c3f3b",
    ),
    (
        "Worm",
        "da171cb8e4cd8b52fe794cab2827c6f87d595a5cd1954f009afd30750f4948c2",
    ),
    (
        "WShape",
        "5f73b81450b7968d9ea27439c431bceac04c10cf47bafad367c665820ca6da94",
    ),
    (
        "Zshape",
        "03d37147ac3bda2d3631a3e415e78b34bc188c9d5032cfd18f19aeabc408a044",
    ),
];

/// Options of `cargo xtask fetch-lasa`.
#[derive(Debug, clap::Args)]
pub struct FetchLasaArgs {
    /// Import from a folder of `.mat` files (or one holding `DataSet/`), or from a copy of the
    /// upstream `.zip`, instead of downloading.
    #[arg(long, value_name = "DIR|ZIP")]
    pub from: Option<PathBuf>,
    /// Destination folder (default: the workspace's `datasets/lasa/`).
    #[arg(long, value_name = "DIR")]
    pub dest: Option<PathBuf>,
    /// Archive to download when `--from` is not given.
    #[arg(long, default_value = ARCHIVE_URL)]
    pub url: String,
}

/// What can go wrong while fetching or importing; each message is one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FetchError {
    /// The download failed (no internet, HTTP error, ...).
    #[error(
        "downloading {url} failed: {message} (without internet, get the archive elsewhere and run `cargo xtask fetch-lasa --from FILE.zip`)"
    )]
    Download {
        /// The address.
        url: String,
        /// The client's error, on one line.
        message: String,
    },
    /// The archive is larger than any plausible LASA archive.
    #[error("the archive from {source_name} is larger than {limit} bytes")]
    TooLarge {
        /// Where it came from.
        source_name: String,
        /// The limit.
        limit: u64,
    },
    /// Reading or writing a file failed.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The zip archive is corrupt.
    #[error("{source_name} is not a readable zip archive: {message}")]
    Zip {
        /// Where it came from.
        source_name: String,
        /// The zip reader's error.
        message: String,
    },
    /// A file named like a LASA motion does not decode with the strict reader.
    #[error("{name}.mat from {source_name} is not a LASA file: {message}")]
    NotLasaFile {
        /// The motion.
        name: String,
        /// Where it came from.
        source_name: String,
        /// The reader's error, on one line.
        message: String,
    },
    /// A LASA file whose demonstrations are not those of the published dataset.
    #[error(
        "{name}.mat from {source_name} has {demos} demonstrations of {samples:?} samples in {dim} dimensions, not {RELEASE_DEMOS} of {RELEASE_SAMPLES} in 2"
    )]
    NotRelease {
        /// The motion.
        name: String,
        /// Where it came from.
        source_name: String,
        /// Its number of demonstrations.
        demos: usize,
        /// The samples of each.
        samples: Vec<usize>,
        /// Their dimension.
        dim: usize,
    },
    /// Some of the 30 motions are missing where all are required.
    #[error("{source_name} lacks {} of the 30 LASA motions: {}", missing.len(), missing.join(", "))]
    Incomplete {
        /// Where it came from.
        source_name: String,
        /// The motions not found.
        missing: Vec<&'static str>,
    },
    /// No LASA motion file was found at all.
    #[error("no LASA motion files (Angle.mat, ...) found in {source_name}")]
    NothingFound {
        /// Where it came from.
        source_name: String,
    },
}

fn io<'p>(action: &'static str, path: &'p Path) -> impl FnOnce(std::io::Error) -> FetchError + 'p {
    move |source| FetchError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Where the files come from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// A folder of `.mat` files, or one holding `DataSet/`.
    Folder(&'a Path),
    /// A copy of the upstream `.zip`.
    Zip(&'a Path),
    /// The address of the upstream `.zip`.
    Url(&'a str),
}

/// What [`fetch`] installed.
#[derive(Debug)]
pub struct Fetched {
    /// The folder the files went into.
    pub dest: PathBuf,
    /// How many motion files.
    pub installed: usize,
    /// Motions the source did not have.
    pub missing: Vec<&'static str>,
    /// Files that decode as LASA motions but differ from the published release.
    pub not_release: Vec<String>,
    /// Where the files came from.
    pub source_name: String,
}

impl Fetched {
    /// Prints the summary on stdout and one warning per missing or unknown file on stderr.
    pub fn report(&self) {
        println!(
            "installed {} of the {} LASA motions into {}",
            self.installed,
            MOTIONS.len(),
            self.dest.display()
        );
        if !self.missing.is_empty() {
            eprintln!(
                "warning: not found in {}: {}",
                self.source_name,
                self.missing.join(", ")
            );
        }
        for name in &self.not_release {
            eprintln!(
                "warning: {name}.mat from {} decodes, but its SHA-256 is not the published release's",
                self.source_name
            );
        }
    }
}

/// Runs the command: collects the motion files, checks them, installs them.
///
/// # Errors
/// [`FetchError`], one line.
pub fn run(args: &FetchLasaArgs) -> Result<(), FetchError> {
    let dest = args.dest.clone().unwrap_or_else(lasa_dir::cache_dir);
    let source = match &args.from {
        Some(from) if from.is_dir() => Source::Folder(from),
        Some(from) => Source::Zip(from),
        None => Source::Url(&args.url),
    };
    fetch(source, &dest, false)?.report();
    Ok(())
}

/// Collects the motion files from `source`, checks every one with the strict reader (the
/// published layout: [`RELEASE_DEMOS`] demonstrations of [`RELEASE_SAMPLES`] samples, 2-D)
/// and against the release's SHA-256, then installs them into `dest`. With
/// `require_all`, all 30 motions must be there. Nothing is installed unless every file
/// passes; a checksum mismatch is only reported (in [`Fetched::not_release`]).
///
/// # Errors
/// [`FetchError`], one line.
pub fn fetch(source: Source<'_>, dest: &Path, require_all: bool) -> Result<Fetched, FetchError> {
    let (files, source_name) = match source {
        Source::Folder(from) => (collect_from_dir(from)?, from.display().to_string()),
        Source::Zip(from) => {
            let file = fs::File::open(from).map_err(io("opening", from))?;
            let name = from.display().to_string();
            (collect_from_zip(file, &name)?, name)
        }
        Source::Url(url) => {
            eprintln!("downloading {url} ...");
            let bytes = download(url)?;
            (collect_from_zip(Cursor::new(bytes), url)?, url.to_owned())
        }
    };
    let missing: Vec<&'static str> = MOTIONS
        .iter()
        .copied()
        .filter(|m| !files.iter().any(|(name, _)| name == m))
        .collect();
    if require_all && !missing.is_empty() && !files.is_empty() {
        return Err(FetchError::Incomplete {
            source_name,
            missing,
        });
    }
    let not_release = verify(&files, &source_name)?;
    let installed = install(&files, &source_name, dest)?;
    Ok(Fetched {
        dest: dest.to_path_buf(),
        installed,
        missing,
        not_release,
        source_name,
    })
}

/// Decodes every file with the strict reader and checks the published layout; returns
/// the motions whose SHA-256 differs from [`RELEASE_SHA256`].
///
/// # Errors
/// [`FetchError::NotLasaFile`] or [`FetchError::NotRelease`] for the first bad file.
fn verify(files: &[(String, Vec<u8>)], source_name: &str) -> Result<Vec<String>, FetchError> {
    let mut not_release = Vec::new();
    for (name, bytes) in files {
        let motion = lasa::parse_motion(name, bytes).map_err(|e| FetchError::NotLasaFile {
            name: name.clone(),
            source_name: source_name.to_owned(),
            message: e.to_string().replace('\n', " "),
        })?;
        let samples: Vec<usize> = motion.demos.iter().map(|d| d.len()).collect();
        let dim = motion.demos[0].dim();
        if samples.len() != RELEASE_DEMOS
            || samples.iter().any(|&n| n != RELEASE_SAMPLES)
            || dim != 2
        {
            return Err(FetchError::NotRelease {
                name: name.clone(),
                source_name: source_name.to_owned(),
                demos: samples.len(),
                samples,
                dim,
            });
        }
        let known = RELEASE_SHA256.iter().find(|(motion, _)| motion == name);
        if known.is_none_or(|(_, sum)| *sum != sha256_hex(bytes)) {
            not_release.push(name.clone());
        }
    }
    Ok(not_release)
}

/// The SHA-256 of `bytes` in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn download(url: &str) -> Result<Vec<u8>, FetchError> {
    let fail = |message: String| FetchError::Download {
        url: url.to_owned(),
        message: message.replace('\n', " "),
    };
    let response = ureq::get(url).call().map_err(|e| fail(e.to_string()))?;
    let mut bytes = Vec::new();
    response
        .into_reader()
        .take(MAX_ARCHIVE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > MAX_ARCHIVE_BYTES {
        return Err(FetchError::TooLarge {
            source_name: url.to_owned(),
            limit: MAX_ARCHIVE_BYTES,
        });
    }
    Ok(bytes)
}

/// The motion a file name stands for (`Angle.mat` -> `Angle`), if any.
fn motion_of(file_name: &str) -> Option<&'static str> {
    let stem = file_name.strip_suffix(".mat")?;
    MOTIONS.iter().copied().find(|m| *m == stem)
}

/// Motion files in `dir`, or in `dir/DataSet` (the upstream layout) when `dir` has none.
fn collect_from_dir(dir: &Path) -> Result<Vec<(String, Vec<u8>)>, FetchError> {
    let mut files = read_motion_files(dir)?;
    let nested = dir.join("DataSet");
    if files.is_empty() && nested.is_dir() {
        files = read_motion_files(&nested)?;
    }
    Ok(files)
}

fn read_motion_files(dir: &Path) -> Result<Vec<(String, Vec<u8>)>, FetchError> {
    let mut files = Vec::new();
    for entry in fs::read_dir(dir).map_err(io("reading folder", dir))? {
        let path = entry.map_err(io("reading folder", dir))?.path();
        let Some(motion) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(motion_of)
        else {
            continue;
        };
        if path.is_file() {
            let bytes = fs::read(&path).map_err(io("reading", &path))?;
            files.push((motion.to_owned(), bytes));
        }
    }
    files.sort();
    Ok(files)
}

/// Motion files anywhere in a zip archive (upstream: `<repo>-master/DataSet/<Motion>.mat`);
/// the first entry of each name wins.
fn collect_from_zip<R: Read + Seek>(
    reader: R,
    source_name: &str,
) -> Result<Vec<(String, Vec<u8>)>, FetchError> {
    let zip_error = |e: zip::result::ZipError| FetchError::Zip {
        source_name: source_name.to_owned(),
        message: e.to_string(),
    };
    let mut archive = zip::ZipArchive::new(reader).map_err(zip_error)?;
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for index in 0..archive.len() {
        let mut entry = archive.by_index(index).map_err(zip_error)?;
        if !entry.is_file() {
            continue;
        }
        let file_name = entry
            .name()
            .rsplit('/')
            .next()
            .unwrap_or_default()
            .to_owned();
        let Some(motion) = motion_of(&file_name) else {
            continue;
        };
        if files.iter().any(|(name, _)| name == motion) {
            continue;
        }
        if entry.size() > MAX_ARCHIVE_BYTES {
            return Err(FetchError::TooLarge {
                source_name: format!("{source_name} ({file_name})"),
                limit: MAX_ARCHIVE_BYTES,
            });
        }
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .map_err(|e| zip_error(zip::result::ZipError::Io(e)))?;
        files.push((motion.to_owned(), bytes));
    }
    files.sort();
    Ok(files)
}

/// Writes the (checked) files into a staging folder beside `dest`, then renames each into
/// place: a failure leaves no half-written `.mat` file in `dest`.
fn install(
    files: &[(String, Vec<u8>)],
    source_name: &str,
    dest: &Path,
) -> Result<usize, FetchError> {
    if files.is_empty() {
        return Err(FetchError::NothingFound {
            source_name: source_name.to_owned(),
        });
    }
    fs::create_dir_all(dest).map_err(io("creating", dest))?;
    let staging = dest.join(format!(".fetch-partial-{}", std::process::id()));
    fs::create_dir_all(&staging).map_err(io("creating", &staging))?;
    let result = (|| {
        for (name, bytes) in files {
            let path = staging.join(format!("{name}.mat"));
            fs::write(&path, bytes).map_err(io("writing", &path))?;
        }
        for (name, _) in files {
            let (from, to) = (
                staging.join(format!("{name}.mat")),
                dest.join(format!("{name}.mat")),
            );
            fs::rename(&from, &to).map_err(io("moving into place", &to))?;
        }
        Ok(files.len())
    })();
    let _ = fs::remove_dir_all(&staging);
    result
}

/// Inputs for the tests of this command and of `bench-lasa`.
#[cfg(test)]
pub(crate) mod testing {
    use std::io::{Read, Write};
    use std::net::TcpListener;
    use std::path::PathBuf;

    use cgmr_data::lasa::{self, LasaMotion, RELEASE_DEMOS, RELEASE_SAMPLES};
    use cgmr_data::synthetic::SyntheticConfig;

    /// A made-up motion in the published layout (7 x 1000 samples, 2-D), as a
    /// compressed MAT-file; `variant` changes its values.
    pub fn release_like(variant: u64) -> Vec<u8> {
        motion_file(RELEASE_DEMOS, RELEASE_SAMPLES, variant)
    }

    pub fn motion_file(demos: usize, samples: usize, variant: u64) -> Vec<u8> {
        let demos = SyntheticConfig::builder()
            .demos(demos)
            .samples(samples)
            .dt(0.005)
            .scale(40.0)
            .noise(0.01)
            .seed(variant)
            .build()
            .unwrap()
            .generate()
            .unwrap();
        let motion = LasaMotion {
            name: String::new(),
            dt: 0.005,
            demos,
        };
        lasa::encode_motion(&motion, true).unwrap()
    }

    /// A zip in the upstream layout holding `files`.
    pub fn upstream_zip(files: &[(&str, Vec<u8>)]) -> Vec<u8> {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default();
        zip.add_directory("LASAHandwritingDataset-master/DataSet/", options)
            .unwrap();
        for (name, bytes) in files {
            zip.start_file(
                format!("LASAHandwritingDataset-master/DataSet/{name}.mat"),
                options,
            )
            .unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.start_file("LASAHandwritingDataset-master/README.md", options)
            .unwrap();
        zip.write_all(b"readme").unwrap();
        zip.finish().unwrap().into_inner()
    }

    /// Serves `body` once over HTTP on the loopback interface; returns its address.
    pub fn serve_once(body: Vec<u8>) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        std::thread::spawn(move || {
            if let Ok((mut stream, _)) = listener.accept() {
                let mut request = [0u8; 4096];
                let _ = stream.read(&mut request);
                let head = format!(
                    "HTTP/1.1 200 OK\r\nContent-Type: application/zip\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                    body.len()
                );
                let _ = stream.write_all(head.as_bytes());
                let _ = stream.write_all(&body);
            }
        });
        format!("http://127.0.0.1:{port}/master.zip")
    }

    pub fn scratch_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cgmr-fetch-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;

    fn args(from: &Path, dest: &Path) -> FetchLasaArgs {
        FetchLasaArgs {
            from: Some(from.to_path_buf()),
            dest: Some(dest.to_path_buf()),
            url: ARCHIVE_URL.to_owned(),
        }
    }

    #[test]
    fn imports_from_a_folder_in_either_layout() {
        let root = scratch_dir("dir");
        let nested = root.join("DataSet");
        fs::create_dir_all(&nested).unwrap();
        fs::write(nested.join("Angle.mat"), release_like(1)).unwrap();
        fs::write(nested.join("Sshape.mat"), release_like(2)).unwrap();
        fs::write(nested.join("README.txt"), b"not a motion").unwrap();
        let dest = root.join("cache");
        let fetched = fetch(Source::Folder(&root), &dest, false).unwrap();
        assert_eq!(fetched.installed, 2);
        assert_eq!(fetched.missing.len(), 28);
        // Made-up files decode, but are not the release: both are named.
        assert_eq!(fetched.not_release, ["Angle", "Sshape"]);
        assert_eq!(fs::read(dest.join("Angle.mat")).unwrap(), release_like(1));
        assert_eq!(fs::read(dest.join("Sshape.mat")).unwrap(), release_like(2));
        let mut names: Vec<_> = fs::read_dir(&dest)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, ["Angle.mat", "Sshape.mat"]);
        // Flat layout, through the command.
        let dest2 = root.join("cache2");
        run(&args(&nested, &dest2)).unwrap();
        assert!(dest2.join("Angle.mat").is_file());
        fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn imports_from_a_zip_in_the_upstream_layout() {
        let root = scratch_dir("zip");
        let zip_path = root.join("master.zip");
        fs::write(
            &zip_path,
            upstream_zip(&[("Angle", release_like(3)), ("Worm", release_like(4))]),
        )
        .unwrap();
        let dest = root.join("cache");
        run(&args(&zip_path, &dest)).unwrap();
        assert_eq!(fs::read(dest.join("Angle.mat")).unwrap(), release_like(3));
        assert_eq!(fs::read(dest.join("Worm.mat")).unwrap(), release_like(4));
        assert!(!dest.join("README.md").exists());
        fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn the_published_files_match_their_checksums() {
        let Ok(found) = cgmr_data::lasa::find_dir(None) else {
            eprintln!("LASA dataset not found; skipping the_published_files_match_their_checksums");
            return;
        };
        let dest = scratch_dir("release");
        let fetched = fetch(Source::Folder(&found.path), &dest, true).unwrap();
        assert_eq!((fetched.installed, fetched.missing.len()), (30, 0));
        assert!(fetched.not_release.is_empty(), "{:?}", fetched.not_release);
        fs::remove_dir_all(dest).unwrap();
    }

    #[test]
    fn bad_sources_give_one_clear_line_and_leave_nothing() {
        let root = scratch_dir("bad");
        let dest = root.join("cache");
        // A corrupt zip.
        let bogus = root.join("bogus.zip");
        fs::write(&bogus, b"this is not a zip").unwrap();
        let err = run(&args(&bogus, &dest)).unwrap_err().to_string();
        assert!(err.contains("not a readable zip archive"), "{err}");
        // A folder with a motion file that is not a MAT-file (e.g. an HTML error page).
        let folder = root.join("src");
        fs::create_dir_all(&folder).unwrap();
        fs::write(folder.join("Angle.mat"), release_like(5)).unwrap();
        fs::write(folder.join("CShape.mat"), b"<html>404</html>").unwrap();
        let err = run(&args(&folder, &dest)).unwrap_err().to_string();
        assert!(
            err.starts_with("CShape.mat from ") && err.contains("is not a LASA file: "),
            "{err}"
        );
        assert!(
            !dest.join("Angle.mat").exists(),
            "nothing installed on a failure"
        );
        // A valid LASA-layout file that is not the published one's shape.
        fs::write(folder.join("CShape.mat"), motion_file(3, 20, 0)).unwrap();
        let err = run(&args(&folder, &dest)).unwrap_err().to_string();
        assert!(
            err.contains("CShape.mat") && err.contains("has 3 demonstrations of [20, 20, 20]"),
            "{err}"
        );
        assert!(!dest.join("Angle.mat").exists());
        // All 30 required.
        fs::remove_file(folder.join("CShape.mat")).unwrap();
        let err = fetch(Source::Folder(&folder), &dest, true)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("lacks 29 of the 30 LASA motions: BendedLine, CShape"),
            "{err}"
        );
        // An empty folder, a missing path.
        let empty = root.join("empty");
        fs::create_dir_all(&empty).unwrap();
        let err = run(&args(&empty, &dest)).unwrap_err().to_string();
        assert!(err.contains("no LASA motion files"), "{err}");
        let err = run(&args(&root.join("missing.zip"), &dest))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("opening ") && err.contains("missing.zip"),
            "{err}"
        );
        assert!(!err.contains('\n'));
        fs::remove_dir_all(root).unwrap();
    }

    #[test]
    fn downloads_over_http() {
        let dest = scratch_dir("http");
        let url = serve_once(upstream_zip(&[("Line", release_like(6))]));
        let fetched = fetch(Source::Url(&url), &dest, false).unwrap();
        assert_eq!(fetched.installed, 1);
        assert_eq!(fs::read(dest.join("Line.mat")).unwrap(), release_like(6));
        fs::remove_dir_all(dest).unwrap();
    }

    #[test]
    fn a_failed_download_is_one_line() {
        let dest = scratch_dir("download");
        let args = FetchLasaArgs {
            from: None,
            dest: Some(dest.clone()),
            // A port nothing listens on: fails at once, with or without internet.
            url: "http://127.0.0.1:9/master.zip".to_owned(),
        };
        let err = run(&args).unwrap_err().to_string();
        assert!(
            err.starts_with("downloading http://127.0.0.1:9/master.zip failed: "),
            "{err}"
        );
        assert!(
            err.contains("--from FILE.zip") && !err.contains('\n'),
            "{err}"
        );
        fs::remove_dir_all(dest).unwrap();
    }
}
