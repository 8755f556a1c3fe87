//! Splitting input into numbered lines: `\n`, `\r\n` and a lone `\r` all end a line, and a
//! leading UTF-8 byte-order mark is skipped.

const BYTE_ORDER_MARK: &[u8] = b"\xEF\xBB\xBF";

/// The lines of `input` as `(one-based number, bytes without the terminator)`. A final
/// line without a terminator is a line; a terminator at the very end does not start one.
pub(super) fn numbered_lines(input: &[u8]) -> NumberedLines<'_> {
    NumberedLines {
        rest: input.strip_prefix(BYTE_ORDER_MARK).unwrap_or(input),
        number: 0,
    }
}

pub(super) struct NumberedLines<'a> {
    rest: &'a [u8],
    number: usize,
}

impl NumberedLines<'_> {
    /// The number of the last line returned (0 before the first).
    pub(super) fn last_number(&self) -> usize {
        self.number
    }
}

impl<'a> Iterator for NumberedLines<'a> {
    type Item = (usize, &'a [u8]);

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        self.number += 1;
        let end = self
            .rest
            .iter()
            .position(|&b| b == b'\n' || b == b'\r')
            .unwrap_or(self.rest.len());
        let line = &self.rest[..end];
        let terminator = match self.rest[end..] {
            [b'\r', b'\n', ..] => 2,
            [] => 0,
            _ => 1,
        };
        self.rest = &self.rest[end + terminator..];
        Some((self.number, line))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(input: &[u8]) -> Vec<(usize, &[u8])> {
        numbered_lines(input).collect()
    }

    #[test]
    fn every_line_ending_and_the_byte_order_mark() {
        let expected: Vec<(usize, &[u8])> = vec![(1, b"a"), (2, b"b"), (3, b""), (4, b"c")];
        for input in [
            &b"a\nb\n\nc"[..],
            b"a\r\nb\r\n\r\nc\r\n",
            b"a\rb\r\rc\r",
            b"\xEF\xBB\xBFa\nb\r\n\rc\n",
        ] {
            assert_eq!(lines(input), expected, "{input:?}");
        }
        assert!(lines(b"").is_empty());
        assert!(lines(BYTE_ORDER_MARK).is_empty());
        assert_eq!(lines(b"\n"), vec![(1, &b""[..])]);
        // Only a leading mark is skipped.
        assert_eq!(
            lines(b"a\n\xEF\xBB\xBFb"),
            vec![(1, &b"a"[..]), (2, BYTE_ORDER_MARK_B)]
        );
    }

    const BYTE_ORDER_MARK_B: &[u8] = b"\xEF\xBB\xBFb";
}
