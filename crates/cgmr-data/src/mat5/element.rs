//! Data elements: the tag-length-value units a MAT-file is made of, and the file header.

use crate::error::MatProblem;

pub(super) const HEADER_BYTES: usize = 128;
pub(super) const MI_INT8: u32 = 1;
pub(super) const MI_INT32: u32 = 5;
pub(super) const MI_UINT32: u32 = 6;
pub(super) const MI_MATRIX: u32 = 14;
pub(super) const MI_COMPRESSED: u32 = 15;
/// Bytes of the smallest data element (a tag alone, or a small element).
pub(super) const MIN_ELEMENT_BYTES: usize = 8;

/// A problem at byte `at` of the buffer being parsed (the file or one inflated element).
pub(super) struct Fail {
    pub(super) at: usize,
    pub(super) problem: MatProblem,
}

/// One data element: its type and its bytes (padding excluded).
pub(super) struct Element<'a> {
    pub(super) data_type: u32,
    pub(super) data: &'a [u8],
    /// Offset of `data` in the outermost buffer.
    pub(super) data_at: usize,
}

impl Element<'_> {
    pub(super) fn fail(&self, problem: MatProblem) -> Fail {
        Fail {
            at: self.data_at,
            problem,
        }
    }
}

/// A cursor over `buf`, whose byte 0 is byte `base` of the outermost buffer.
pub(super) struct Reader<'a> {
    pub(super) buf: &'a [u8],
    pub(super) pos: usize,
    pub(super) base: usize,
}

impl<'a> Reader<'a> {
    pub(super) fn new(buf: &'a [u8], pos: usize, base: usize) -> Self {
        Self { buf, pos, base }
    }

    pub(super) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    pub(super) fn fail(&self, problem: MatProblem) -> Fail {
        Fail {
            at: self.base + self.pos,
            problem,
        }
    }

    pub(super) fn truncated(&self, needed: usize) -> Fail {
        self.fail(MatProblem::Truncated {
            needed: needed as u64,
            available: self.remaining() as u64,
        })
    }

    /// Fails unless `count` more elements can follow: each takes at least 8 bytes, so a
    /// count from the file that the remaining input cannot hold is refused before any loop
    /// or allocation sized by it.
    pub(super) fn require_elements(&self, count: u64) -> Result<(), Fail> {
        let needed = count.saturating_mul(MIN_ELEMENT_BYTES as u64);
        if needed > self.remaining() as u64 {
            return Err(self.fail(MatProblem::Truncated {
                needed,
                available: self.remaining() as u64,
            }));
        }
        Ok(())
    }

    /// Reads the next data element and moves past it and its padding to 8 bytes. The
    /// padding of the last element of a buffer may be missing; that is tolerated.
    /// `pad_compressed = false` at the top level of a file, where MATLAB writes
    /// compressed elements back to back without padding.
    pub(super) fn element(&mut self, pad_compressed: bool) -> Result<Element<'a>, Fail> {
        if self.remaining() < MIN_ELEMENT_BYTES {
            return Err(self.truncated(MIN_ELEMENT_BYTES));
        }
        let first = le_u32(&self.buf[self.pos..]);
        let small_bytes = first >> 16;
        if small_bytes != 0 {
            // Small data element: type and size packed in 4 bytes, data in the next 4.
            if small_bytes > 4 {
                return Err(self.fail(MatProblem::BadSmallElement { bytes: small_bytes }));
            }
            let data_at = self.pos + 4;
            let element = Element {
                data_type: first & 0xffff,
                data: &self.buf[data_at..data_at + small_bytes as usize],
                data_at: self.base + data_at,
            };
            self.pos += 8;
            return Ok(element);
        }
        let bytes = le_u32(&self.buf[self.pos + 4..]) as usize;
        if bytes > self.remaining() - 8 {
            return Err(self.truncated(8 + bytes));
        }
        let data_at = self.pos + 8;
        let element = Element {
            data_type: first,
            data: &self.buf[data_at..data_at + bytes],
            data_at: self.base + data_at,
        };
        let padding = if first == MI_COMPRESSED && !pad_compressed {
            0
        } else {
            (8 - bytes % 8) % 8
        };
        self.pos = (data_at + bytes + padding).min(self.buf.len());
        Ok(element)
    }

    /// Reads the next element, requiring type `data_type`.
    pub(super) fn expect(
        &mut self,
        data_type: u32,
        expected: &'static str,
    ) -> Result<Element<'a>, Fail> {
        let at = self.pos;
        let element = self.element(true)?;
        if element.data_type != data_type {
            return Err(Fail {
                at: self.base + at,
                problem: MatProblem::UnexpectedDataType {
                    expected,
                    found: element.data_type,
                },
            });
        }
        Ok(element)
    }

    pub(super) fn expect_end(&self) -> Result<(), Fail> {
        if self.remaining() != 0 {
            return Err(self.fail(MatProblem::TrailingBytes {
                bytes: self.remaining() as u64,
            }));
        }
        Ok(())
    }
}

pub(super) fn le_u32(bytes: &[u8]) -> u32 {
    u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]])
}

pub(super) fn check_header(bytes: &[u8]) -> Result<(), Fail> {
    let fail = |at, problem| Fail { at, problem };
    if bytes.len() < HEADER_BYTES {
        return Err(fail(
            0,
            MatProblem::Truncated {
                needed: HEADER_BYTES as u64,
                available: bytes.len() as u64,
            },
        ));
    }
    if !bytes.starts_with(b"MATLAB") {
        return Err(fail(0, MatProblem::NotMatFile));
    }
    match [bytes[126], bytes[127]] {
        [b'I', b'M'] => {}
        [b'M', b'I'] => return Err(fail(126, MatProblem::BigEndian)),
        other => return Err(fail(126, MatProblem::BadEndianIndicator { bytes: other })),
    }
    let version = u16::from_le_bytes([bytes[124], bytes[125]]);
    if version != 0x0100 {
        return Err(fail(124, MatProblem::UnsupportedVersion { version }));
    }
    Ok(())
}
