//! Teleoperation: the master follows box targets streamed as JSON lines
//! (the operator's master arm or joystick), the slave corrects by force as
//! usual.
//!
//! Each line is one object `{"t": s, "position": [x, y, z]}` with an
//! optional `"rotation": [[r00, r01, r02], [r10, ...], [r20, ...]]` (a
//! proper rotation, rows): at `t` seconds after the grips close, the box
//! centre (robot frame, metres) should go to `position`. Blank lines are
//! skipped. `t` must be finite, not negative and not decrease. When the
//! stream ends, the master finishes its move and the box is placed and
//! released.

use std::io::BufRead;

use melarm_core::{Mat3, Vec3};
use serde::Deserialize;

use crate::error::ToolError;
use melarm_sim::Phase;
use melarm_sim::{Status, Transfer};

/// One streamed target.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetLine {
    /// Seconds after the grips close.
    pub t: f64,
    /// Box centre, robot frame, metres.
    pub position: [f64; 3],
    /// Box rotation, as rows; `None`: keep the current one.
    #[serde(default)]
    pub rotation: Option<[[f64; 3]; 3]>,
}

impl TargetLine {
    /// The position as a vector.
    pub fn position(&self) -> Vec3 {
        Vec3::from(self.position)
    }
    /// The rotation as a matrix.
    pub fn rotation(&self) -> Option<Mat3> {
        self.rotation.map(|r| Mat3::from_fn(|i, j| r[i][j]))
    }
}

/// Reads [`TargetLine`]s from a stream, with line numbers.
#[derive(Debug)]
pub struct TargetReader<R> {
    inner: R,
    line: usize,
    last_t: f64,
    buf: String,
}

impl<R: BufRead> TargetReader<R> {
    /// A reader of `inner`.
    pub fn new(inner: R) -> TargetReader<R> {
        TargetReader {
            inner,
            line: 0,
            last_t: 0.0,
            buf: String::new(),
        }
    }

    /// The next target and its line number, `Ok(None)` at the end of the
    /// stream.
    ///
    /// # Errors
    /// `(line, message)` for a line that is not a valid target (bad JSON,
    /// an unknown key, a non-finite or decreasing `t`, a position that is
    /// not three numbers) or a stream that cannot be read.
    pub fn next_target(&mut self) -> Result<Option<(usize, TargetLine)>, (usize, String)> {
        loop {
            self.buf.clear();
            self.line += 1;
            let n = self
                .inner
                .read_line(&mut self.buf)
                .map_err(|e| (self.line, format!("cannot read the stream: {e}")))?;
            if n == 0 {
                return Ok(None);
            }
            let text = self.buf.trim();
            if text.is_empty() {
                continue;
            }
            let tl: TargetLine = serde_json::from_str(text).map_err(|e| {
                (
                    self.line,
                    format!(
                        "{e} (expected {{\"t\": s, \"position\": [x, y, z]}} with an optional \
                         \"rotation\": 3x3 rows)"
                    ),
                )
            })?;
            if !(tl.t.is_finite() && tl.t >= 0.0) {
                return Err((
                    self.line,
                    format!("t = {} must be finite and >= 0", melarm_core::Short(tl.t)),
                ));
            }
            if tl.t < self.last_t {
                return Err((
                    self.line,
                    format!(
                        // Full precision (Debug: shortest round trip, an
                        // exponent for huge values): the two may differ in
                        // the last digits only.
                        "t = {:?} s is earlier than the line before ({:?} s)",
                        tl.t, self.last_t
                    ),
                ));
            }
            self.last_t = tl.t;
            return Ok(Some((self.line, tl)));
        }
    }
}

/// Why a teleoperated run ended.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TeleopEnd {
    /// It ran to the end (success or a safe stop).
    Finished(Status),
    /// A line of the stream was bad: the run stopped safely there.
    BadInput,
}

/// Drives `transfer` from `reader`: targets are applied when the
/// simulated time reaches their `t` after the grip; `after_step` runs after
/// every step (the command line writes the new log rows there).
pub(crate) fn drive<R: BufRead>(
    transfer: &mut Transfer,
    reader: &mut TargetReader<R>,
    mut next: Option<(usize, TargetLine)>,
    after_step: &mut dyn FnMut(&Transfer) -> Result<(), ToolError>,
) -> Result<TeleopEnd, ToolError> {
    transfer.use_stream();
    loop {
        if let Some(g) = transfer.grip_time()
            && transfer.phase() == Phase::Transfer
        {
            while let Some((line, tl)) = next {
                if g + tl.t > transfer.time() {
                    break;
                }
                if let Err(e) = transfer.set_master_target(tl.position(), tl.rotation()) {
                    transfer.stop_on_input(line, e.to_string());
                    return Ok(TeleopEnd::BadInput);
                }
                next = match reader.next_target() {
                    Ok(n) => n,
                    Err((line, message)) => {
                        transfer.stop_on_input(line, message);
                        return Ok(TeleopEnd::BadInput);
                    }
                };
            }
            if next.is_none() {
                transfer.place();
            }
        }
        let status = transfer.step()?;
        after_step(transfer)?;
        if status.is_done() {
            return Ok(TeleopEnd::Finished(status));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str) -> Result<Vec<(usize, TargetLine)>, (usize, String)> {
        let mut r = TargetReader::new(text.as_bytes());
        let mut v = Vec::new();
        while let Some(x) = r.next_target()? {
            v.push(x);
        }
        Ok(v)
    }

    #[test]
    fn lines_parse_with_numbers_and_blank_lines_skipped() {
        let v = read_all(
            "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n\n{\"t\": 1.5, \"position\": [0, 0.5, -1.2], \
             \"rotation\": [[1,0,0],[0,1,0],[0,0,1]]}\n",
        )
        .unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].0, 1);
        assert_eq!(v[1].0, 3);
        assert_eq!(v[1].1.rotation(), Some(Mat3::identity()));
    }

    #[test]
    fn malformed_lines_name_their_number() {
        for (text, line, needle) in [
            ("{\"t\": 0, \"position\": [0, 0.4]}\n", 1, "position"),
            (
                "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\nnot json\n",
                2,
                "expected",
            ),
            (
                "{\"t\": 2, \"position\": [0, 0.4, -1.2]}\n{\"t\": 1, \"position\": [0, 0.4, -1.2]}\n",
                2,
                "earlier",
            ),
            ("{\"t\": -1, \"position\": [0, 0.4, -1.2]}\n", 1, ">= 0"),
            (
                "{\"t\": 0, \"position\": [0, 0.4, -1.2], \"speed\": 3}\n",
                1,
                "unknown field",
            ),
        ] {
            let (l, m) = read_all(text).unwrap_err();
            assert_eq!(l, line, "{text}: {m}");
            assert!(m.contains(needle), "{text}: {m}");
        }
    }
}
