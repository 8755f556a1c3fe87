//! Reading a whole file or stream without ever holding more than a cap.
//!
//! `Read::read_to_end` doubles its buffer as it goes, so taking `limit + 1` bytes of a file
//! one byte too large grows the buffer to twice the limit before it can be refused, and a
//! size hint taken on trust lets a pipe claim anything. Here the buffer grows by doubling
//! from a small start (or from the file's size when that is known) and never past
//! `limit + 1` bytes: one byte more than is accepted, which is how "too large" is noticed.

use std::io::{ErrorKind, Read};
use std::path::Path;

use crate::error::DataError;

/// First buffer size when the size of the input is unknown (a pipe, a FIFO, a stream).
const UNKNOWN_SIZE_START: usize = 64 << 10;

/// Why [`read_capped`] stopped.
#[derive(Debug)]
pub(crate) enum CappedReadError {
    /// The input holds more than the limit.
    TooLarge,
    /// The reader failed.
    Io(std::io::Error),
}

/// Reads `reader` to its end into a buffer that starts at `initial` bytes and never grows
/// past `limit + 1` bytes.
///
/// # Errors
/// [`CappedReadError::TooLarge`] as soon as more than `limit` bytes have been read.
pub(crate) fn read_capped(
    mut reader: impl Read,
    limit: u64,
    initial: usize,
) -> Result<Vec<u8>, CappedReadError> {
    // One byte past the limit is read to tell "exactly the limit" from "more".
    let ceiling = usize::try_from(limit)
        .unwrap_or(usize::MAX)
        .saturating_add(1);
    let mut buffer: Vec<u8> = Vec::new();
    let mut filled = 0;
    let mut size = initial.clamp(1, ceiling);
    loop {
        buffer.reserve_exact(size - buffer.len());
        buffer.resize(size, 0);
        while filled < buffer.len() {
            match reader.read(&mut buffer[filled..]) {
                Ok(0) => {
                    buffer.truncate(filled);
                    return Ok(buffer);
                }
                Ok(read) => filled += read,
                Err(error) if error.kind() == ErrorKind::Interrupted => {}
                Err(error) => return Err(CappedReadError::Io(error)),
            }
        }
        if filled >= ceiling {
            return Err(CappedReadError::TooLarge);
        }
        size = size.saturating_mul(2).min(ceiling);
    }
}

/// Reads a whole file, refusing one larger than `limit` bytes. A regular file's size is
/// checked before reading and sizes the buffer; for anything else (a FIFO, a device) the
/// buffer starts small and grows only as data arrive, up to `limit + 1` bytes.
///
/// # Errors
/// [`DataError::Io`] if the file cannot be opened or read, [`DataError::FileTooLarge`]
/// beyond `limit`; both name the file.
pub(crate) fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, DataError> {
    let io = |source| DataError::Io {
        path: Some(path.to_path_buf()),
        source,
    };
    let too_large = || DataError::FileTooLarge {
        path: path.to_path_buf(),
        limit,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let known_size = file
        .metadata()
        .ok()
        .filter(|meta| meta.is_file())
        .map(|meta| meta.len());
    if known_size.is_some_and(|size| size > limit) {
        return Err(too_large());
    }
    // The size may change while reading (the file grows, or is not what it claims):
    // the cap holds either way.
    let initial = known_size.map_or(UNKNOWN_SIZE_START, |size| {
        usize::try_from(size).map_or(usize::MAX, |size| size.saturating_add(1))
    });
    read_capped(file, limit, initial).map_err(|error| match error {
        CappedReadError::TooLarge => too_large(),
        CappedReadError::Io(source) => io(source),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reader that hands out `len` bytes of `fill`, at most `chunk` per call.
    struct Chunked {
        len: usize,
        chunk: usize,
    }

    impl Read for Chunked {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.len.min(self.chunk).min(buf.len());
            buf[..n].fill(7);
            self.len -= n;
            Ok(n)
        }
    }

    #[test]
    fn reads_everything_up_to_the_limit_and_refuses_one_byte_more() {
        for (len, initial) in [(0, 1), (1, 1), (999, 16), (1000, 1), (1000, 5000)] {
            let bytes = read_capped(Chunked { len, chunk: 37 }, 1000, initial).unwrap();
            assert_eq!(bytes.len(), len);
            assert!(bytes.capacity() <= 1001, "{}", bytes.capacity());
        }
        assert!(matches!(
            read_capped(
                Chunked {
                    len: 1001,
                    chunk: 37
                },
                1000,
                1
            ),
            Err(CappedReadError::TooLarge)
        ));
        assert!(matches!(
            read_capped(
                Chunked {
                    len: usize::MAX,
                    chunk: 1 << 20
                },
                1000,
                1 << 30
            ),
            Err(CappedReadError::TooLarge)
        ));
    }

    #[test]
    fn an_oversized_regular_file_is_refused_before_reading() {
        let path = std::env::temp_dir().join(format!("cgmr-data-bounded-{}", std::process::id()));
        std::fs::write(&path, [1u8; 100]).unwrap();
        let exact = read_bounded(&path, 100);
        let over = read_bounded(&path, 99);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(exact.unwrap(), vec![1u8; 100]);
        assert!(matches!(
            over,
            Err(DataError::FileTooLarge { limit: 99, .. })
        ));
    }
}
