//! The line protocol every peer server speaks: one JSON request per line on its stdin, one
//! JSON reply per line on its stdout; a reply `{"error": "..."}` reports a failed request.
//! Replies are read with a size bound, and every way a reply can be bad is a typed error
//! with a one-line message.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, sync_channel};
use std::time::Duration;

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The longest reply line accepted (a batch of 1e5 2-D predictions is about 4 MB).
pub(super) const MAX_REPLY_BYTES: usize = 64 << 20;

/// The longest wait for one reply (a sweep takes about a second, 1000 one-point calls of
/// the `gmr` package a few); a peer silent for longer is stopped.
pub(super) const REPLY_TIMEOUT: Duration = Duration::from_secs(600);

/// What went wrong talking to a peer server.
#[derive(Debug, thiserror::Error, PartialEq)]
pub(crate) enum ProtocolError {
    /// The server closed its stdout (it exited or crashed).
    #[error("{peer} stopped answering{status}")]
    Closed {
        /// The server.
        peer: String,
        /// `" (exit ...)"` when known.
        status: String,
    },
    /// No reply in time; the server was stopped.
    #[error("{peer} did not answer within {seconds} s and was stopped")]
    Timeout {
        /// The server.
        peer: String,
        /// The bound.
        seconds: u64,
    },
    /// A reply line longer than the bound.
    #[error("{peer} sent a reply longer than {limit} bytes")]
    TooLong {
        /// The server.
        peer: String,
        /// The bound.
        limit: usize,
    },
    /// Reading or writing the pipes failed.
    #[error("{peer}: i/o error: {message}")]
    Io {
        /// The server.
        peer: String,
        /// The error.
        message: String,
    },
    /// A reply that is not the JSON expected.
    #[error("unreadable reply from {peer}: {message}")]
    Unreadable {
        /// The server.
        peer: String,
        /// What serde said.
        message: String,
    },
    /// The server reported a failed request.
    #[error("{peer} failed: {message}")]
    Remote {
        /// The server.
        peer: String,
        /// Its one-line message.
        message: String,
    },
}

/// The outcome of one bounded line read.
#[derive(Debug, PartialEq)]
pub(super) enum Line {
    /// A complete line (without its newline).
    Complete(Vec<u8>),
    /// End of stream before any byte.
    Eof,
    /// More than the bound without a newline.
    TooLong,
}

/// Reads one line of at most `limit` bytes (newline excluded). A final line without a
/// newline counts as complete.
pub(super) fn read_bounded_line(reader: &mut impl BufRead, limit: usize) -> std::io::Result<Line> {
    let mut buf = Vec::new();
    let n = Read::take(&mut *reader, limit as u64 + 1).read_until(b'\n', &mut buf)?;
    if n == 0 {
        return Ok(Line::Eof);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
        return Ok(Line::Complete(buf));
    }
    if buf.len() > limit {
        return Ok(Line::TooLong);
    }
    Ok(Line::Complete(buf))
}

/// Decodes one reply line: an `{"error": ...}` object becomes [`ProtocolError::Remote`],
/// anything else must deserialise into `R`.
pub(super) fn parse_reply<R: DeserializeOwned>(
    peer: &str,
    line: &[u8],
) -> Result<R, ProtocolError> {
    let unreadable = |e: serde_json::Error| ProtocolError::Unreadable {
        peer: peer.to_owned(),
        message: one_line(&e.to_string()),
    };
    let value: serde_json::Value = serde_json::from_slice(line).map_err(unreadable)?;
    if let Some(error) = value.get("error") {
        let message = error
            .as_str()
            .map_or_else(|| error.to_string(), str::to_owned);
        return Err(ProtocolError::Remote {
            peer: peer.to_owned(),
            message: one_line(&message),
        });
    }
    serde_json::from_value(value).map_err(unreadable)
}

/// The first line of `s`, at most 300 characters.
pub(super) fn one_line(s: &str) -> String {
    s.lines().next().unwrap_or("").chars().take(300).collect()
}

/// A running peer server. A thread reads its stdout line by line (each line bounded), so
/// a reply can be awaited with a time bound.
pub(super) struct LineServer {
    peer: String,
    child: Child,
    stdin: ChildStdin,
    replies: Receiver<std::io::Result<Line>>,
    timeout: Duration,
}

impl LineServer {
    /// Spawns `command` with piped stdin and stdout (stderr is inherited, so a peer's own
    /// diagnostics reach the terminal).
    pub(super) fn spawn(peer: &str, command: &mut Command) -> Result<Self, ProtocolError> {
        let io = |e: std::io::Error| ProtocolError::Io {
            peer: peer.to_owned(),
            message: format!("cannot start: {e}"),
        };
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .map_err(io)?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            return Err(ProtocolError::Io {
                peer: peer.to_owned(),
                message: "no pipes to the server".to_owned(),
            });
        };
        // One reply in flight at a time: a channel of one is enough.
        let (send, replies) = sync_channel(1);
        std::thread::spawn(move || {
            let mut stdout = BufReader::new(stdout);
            loop {
                let line = read_bounded_line(&mut stdout, MAX_REPLY_BYTES);
                let last = !matches!(line, Ok(Line::Complete(_)));
                if send.send(line).is_err() || last {
                    break;
                }
            }
        });
        Ok(Self {
            peer: peer.to_owned(),
            child,
            stdin,
            replies,
            timeout: REPLY_TIMEOUT,
        })
    }

    /// The peer's name, for messages.
    pub(super) fn peer(&self) -> &str {
        &self.peer
    }

    /// Sends one request and reads its reply.
    pub(super) fn request<R: DeserializeOwned>(
        &mut self,
        request: &impl Serialize,
    ) -> Result<R, ProtocolError> {
        let mut line = serde_json::to_vec(request).map_err(|e| ProtocolError::Io {
            peer: self.peer.clone(),
            message: format!("cannot encode the request: {e}"),
        })?;
        line.push(b'\n');
        let sent = self
            .stdin
            .write_all(&line)
            .and_then(|()| self.stdin.flush());
        if sent.is_err() {
            return Err(self.closed());
        }
        let reply = match self.replies.recv_timeout(self.timeout) {
            Ok(reply) => reply,
            Err(RecvTimeoutError::Disconnected) => return Err(self.closed()),
            Err(RecvTimeoutError::Timeout) => {
                // Our own child, by its handle.
                let _ = self.child.kill();
                return Err(ProtocolError::Timeout {
                    peer: self.peer.clone(),
                    seconds: self.timeout.as_secs(),
                });
            }
        };
        match reply {
            Ok(Line::Complete(reply)) => parse_reply(&self.peer, &reply),
            Ok(Line::Eof) => Err(self.closed()),
            Ok(Line::TooLong) => Err(ProtocolError::TooLong {
                peer: self.peer.clone(),
                limit: MAX_REPLY_BYTES,
            }),
            Err(e) => Err(ProtocolError::Io {
                peer: self.peer.clone(),
                message: e.to_string(),
            }),
        }
    }

    /// The exit code of a server that stopped answering, if it has exited.
    pub(super) fn exit_code(&mut self) -> Option<i32> {
        self.child.wait().ok().and_then(|s| s.code())
    }

    fn closed(&mut self) -> ProtocolError {
        let status = match self.child.try_wait() {
            Ok(Some(s)) => format!(" ({s})"),
            _ => String::new(),
        };
        ProtocolError::Closed {
            peer: self.peer.clone(),
            status,
        }
    }
}

impl Drop for LineServer {
    fn drop(&mut self) {
        let _ = self.stdin.write_all(b"{\"op\": \"quit\"}\n");
        let _ = self.stdin.flush();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;
    use std::io::Cursor;

    #[test]
    fn dead_and_silent_servers_are_errors() {
        #[derive(Serialize)]
        struct Ping {
            op: &'static str,
        }
        let ping = Ping { op: "versions" };
        // Exits at once: its stdout closes.
        let mut gone = LineServer::spawn("true", &mut Command::new("true")).unwrap();
        let e = gone.request::<serde_json::Value>(&ping).unwrap_err();
        assert!(matches!(e, ProtocolError::Closed { .. }), "{e}");
        // Never answers: stopped after the (shortened) time bound.
        let mut silent = LineServer::spawn("sleep", Command::new("sleep").arg("30")).unwrap();
        silent.timeout = Duration::from_millis(200);
        let e = silent.request::<serde_json::Value>(&ping).unwrap_err();
        assert!(matches!(e, ProtocolError::Timeout { .. }), "{e}");
        // A missing program is an error too, not a panic.
        let missing = LineServer::spawn("nope", &mut Command::new("/nonexistent/peer"));
        assert!(matches!(missing, Err(ProtocolError::Io { .. })));
    }

    #[test]
    fn bounded_lines() {
        let mut r = Cursor::new(b"abc\ndefgh\nxy".to_vec());
        assert_eq!(
            read_bounded_line(&mut r, 4).unwrap(),
            Line::Complete(b"abc".to_vec())
        );
        assert_eq!(read_bounded_line(&mut r, 4).unwrap(), Line::TooLong);
        let mut r = Cursor::new(b"xy".to_vec());
        assert_eq!(
            read_bounded_line(&mut r, 4).unwrap(),
            Line::Complete(b"xy".to_vec())
        );
        assert_eq!(read_bounded_line(&mut r, 4).unwrap(), Line::Eof);
        // Exactly at the bound is fine.
        let mut r = Cursor::new(b"abcd\n".to_vec());
        assert_eq!(
            read_bounded_line(&mut r, 4).unwrap(),
            Line::Complete(b"abcd".to_vec())
        );
    }

    #[derive(Debug, Deserialize, PartialEq)]
    struct Reply {
        wall_s: f64,
        ll: Vec<Option<f64>>,
    }

    #[test]
    fn replies_and_errors() {
        let ok: Reply = parse_reply("p", br#"{"wall_s": 0.5, "ll": [1.0, null]}"#).unwrap();
        assert_eq!(
            ok,
            Reply {
                wall_s: 0.5,
                ll: vec![Some(1.0), None]
            }
        );
        let remote = parse_reply::<Reply>("p", br#"{"error": "boom\nmore"}"#).unwrap_err();
        assert_eq!(
            remote,
            ProtocolError::Remote {
                peer: "p".into(),
                message: "boom".into()
            }
        );
        let missing = parse_reply::<Reply>("p", br#"{"wall_s": 1}"#).unwrap_err();
        assert!(
            matches!(missing, ProtocolError::Unreadable { .. }),
            "{missing}"
        );
        let garbage = parse_reply::<Reply>("p", b"Traceback (most recent call").unwrap_err();
        assert!(matches!(garbage, ProtocolError::Unreadable { .. }));
        assert!(!garbage.to_string().contains('\n'));
    }
}
