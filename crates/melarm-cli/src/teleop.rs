//! Teleoperation: the master follows box targets streamed as JSON lines
//! (the operator's master arm or joystick), the slave corrects by force as
//! usual.
//!
//! Each line is one object `{"t": s, "position": [x, y, z]}` with an
//! optional `"rotation": [[r00, r01, r02], [r10, ...], [r20, ...]]` (a
//! proper rotation, rows; `null` keeps the current one): at `t` seconds
//! after the grips close, the box centre (robot frame, metres) should go to
//! `position`. Blank lines are skipped. `t` must be finite, not negative,
//! not decrease, and fall before the end of the run. When the stream ends,
//! the master finishes its move and the box is placed and released.
//!
//! **Time.** Every `t`, in the input and in what the tool prints, counts
//! from the moment the grips close (the end of the automatic approach and
//! search); the summary's events also keep the simulated time since the
//! start, as `t`.
//!
//! **Three ways to feed it**:
//! - a file: every line is read and checked before the run starts, so a
//!   bad line anywhere is refused before anything is simulated;
//! - standard input, as fast as the simulation goes: the simulation waits
//!   for each next line before simulating past the line before, so that a
//!   recorded stream replays exactly (a line left unsent holds the run
//!   where it is);
//! - `--realtime` (a file or standard input): the simulation is paced to
//!   the wall clock and lines are read on their own thread, so a target
//!   takes effect when it arrives, or at its `t` if that is later
//!   (`"t": 0` means now).

use std::collections::VecDeque;
use std::io::BufRead;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use melarm_core::{Mat3, Short, Vec3};
use serde::Deserialize;

use crate::error::ToolError;
use melarm_sim::Phase;
use melarm_sim::{SimError, Status, Transfer, check_box_rotation};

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

/// A bad line: its number (from 1) and what is wrong, without a position
/// of its own (the line number is the one place).
pub type LineError = (usize, String);

/// Reads [`TargetLine`]s from a stream, with line numbers, checking each
/// line alone (JSON, keys, `t`, the rotation) and against the one before.
#[derive(Debug)]
pub struct TargetReader<R> {
    inner: R,
    line: usize,
    last_t: f64,
    buf: String,
    end: f64,
}

/// The text of a JSON error on one line: serde's message without its own
/// "at line 1 column C" (each line is parsed alone, so its line would
/// always be 1), the column kept; NaN and infinities named as such.
fn json_message(text: &str, e: &serde_json::Error) -> String {
    let col = e.column();
    let at = text
        .char_indices()
        .nth(col.saturating_sub(1))
        .map_or("", |(i, _)| &text[i..]);
    let word = at.trim_start_matches(['-', '+']).to_ascii_lowercase();
    if e.is_syntax() && ["nan", "inf"].iter().any(|w| word.starts_with(w)) {
        return format!(
            "column {col}: NaN and infinities are not valid JSON: give a finite number \
             (a rotation may be null: keep the current one)"
        );
    }
    let full = e.to_string();
    let bare = full
        .rsplit_once(" at line ")
        .map_or(full.as_str(), |(m, _)| m);
    format!(
        "column {col}: {bare} (expected {{\"t\": s, \"position\": [x, y, z]}} with an optional \
         \"rotation\": 3x3 rows)"
    )
}

impl<R: BufRead> TargetReader<R> {
    /// A reader of `inner` whose targets may come at any `t`.
    pub fn new(inner: R) -> TargetReader<R> {
        TargetReader::with_end(inner, f64::INFINITY)
    }

    /// A reader of `inner` that refuses a `t` past `end` seconds (the
    /// run's duration: a target after the grip comes later still).
    pub fn with_end(inner: R, end: f64) -> TargetReader<R> {
        TargetReader {
            inner,
            line: 0,
            last_t: 0.0,
            buf: String::new(),
            end,
        }
    }

    /// The next target and its line number, `Ok(None)` at the end of the
    /// stream.
    ///
    /// # Errors
    /// `(line, message)` for a line that is not a valid target (bad JSON,
    /// NaN or an infinity, an unknown key, a non-finite, negative,
    /// decreasing or too late `t`, a position that is not three numbers, a
    /// rotation that is not proper) or a stream that cannot be read.
    pub fn next_target(&mut self) -> Result<Option<(usize, TargetLine)>, LineError> {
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
            let tl: TargetLine =
                serde_json::from_str(text).map_err(|e| (self.line, json_message(text, &e)))?;
            if !(tl.t.is_finite() && tl.t >= 0.0) {
                return Err((
                    self.line,
                    format!("t = {} must be finite and >= 0", Short(tl.t)),
                ));
            }
            if tl.t < self.last_t {
                return Err((
                    self.line,
                    format!(
                        // Full precision (Debug: shortest round trip, an
                        // exponent for huge values): the two may differ in
                        // the last digits only.
                        "t = {:?} s is earlier than the previous target's ({:?} s)",
                        tl.t, self.last_t
                    ),
                ));
            }
            if tl.t >= self.end {
                return Err((self.line, past_end(tl.t, self.end, None)));
            }
            if let Some(r) = tl.rotation() {
                check_box_rotation(&r).map_err(|e| (self.line, rotation_message(&e)))?;
            }
            self.last_t = tl.t;
            return Ok(Some((self.line, tl)));
        }
    }
}

/// A refused rotation, in the stream's words.
fn rotation_message(e: &SimError) -> String {
    match e {
        SimError::InvalidParameter { value, reason, .. } => {
            format!("rotation {reason} (value {})", Short(*value))
        }
        other => other.to_string(),
    }
}

/// Why a `t` comes too late: `end` seconds after the grip (or, before the
/// grip is known, the run's whole duration).
fn past_end(t: f64, end: f64, grip: Option<f64>) -> String {
    match grip {
        Some(g) => format!(
            "t = {} s after the grip is past the end of the run: the grips closed at {} s and \
             the run stops at {} s (--duration), {} s after the grip",
            Short(t),
            Short(g),
            Short(g + end),
            Short(end)
        ),
        None => format!(
            "t = {} s is past the end of the run ({} s, --duration; the grip closes after the \
             approach, so a target must come earlier still)",
            Short(t),
            Short(end)
        ),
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

/// What the reader thread of a live feed sends.
type LiveItem = Result<Option<(usize, TargetLine)>, LineError>;

/// Where the targets come from.
pub(crate) enum Feed<R> {
    /// Every line read and checked before the run (a file, or a stream
    /// that has ended).
    Checked(VecDeque<(usize, TargetLine)>),
    /// Read as the simulation needs each next line (standard input).
    Stream {
        /// The stream.
        reader: TargetReader<R>,
        /// The line read ahead (`Some(None)`: the stream has ended).
        ahead: Option<Option<(usize, TargetLine)>>,
    },
    /// Read on their own thread as lines arrive; the simulation paced to
    /// the wall clock.
    Live {
        /// Lines from the reader thread.
        rx: mpsc::Receiver<LiveItem>,
        /// Lines arrived, not yet due.
        queue: VecDeque<(usize, TargetLine)>,
        /// The stream has ended.
        ended: bool,
        /// A bad line, reported once the lines before it are taken.
        error: Option<LineError>,
        /// The wall clock and the simulated time when pacing started.
        start: Option<(Instant, f64)>,
    },
}

/// What the feed has for the current instant.
enum Due {
    /// A target due now.
    Target(usize, TargetLine),
    /// Nothing due yet.
    NotYet,
    /// No more targets will come.
    End,
}

/// Reads every target of `reader` and checks it; the targets in order.
///
/// # Errors
/// The first bad line.
pub(crate) fn read_all<R: BufRead>(
    reader: &mut TargetReader<R>,
) -> Result<VecDeque<(usize, TargetLine)>, LineError> {
    let mut all = VecDeque::new();
    while let Some(x) = reader.next_target()? {
        all.push_back(x);
    }
    Ok(all)
}

impl<R: BufRead + Send + 'static> Feed<R> {
    /// A live feed: `reader` read on its own thread.
    pub(crate) fn live(mut reader: TargetReader<R>) -> Feed<R> {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            loop {
                let item = reader.next_target();
                let last = !matches!(item, Ok(Some(_)));
                if tx.send(item).is_err() || last {
                    break;
                }
            }
        });
        Feed::Live {
            rx,
            queue: VecDeque::new(),
            ended: false,
            error: None,
            start: None,
        }
    }
}

impl<R: BufRead> Feed<R> {
    /// A live feed of lines read already (a file replayed in real time):
    /// each is due at its `t`.
    pub(crate) fn replayed(lines: VecDeque<(usize, TargetLine)>) -> Feed<R> {
        let (_, rx) = mpsc::channel();
        Feed::Live {
            rx,
            queue: lines,
            ended: true,
            error: None,
            start: None,
        }
    }

    /// The target due at `after_grip` seconds after the grip, if any. A
    /// target is checked against the end of the run (`end` seconds after
    /// the grip) as it is taken.
    fn due(&mut self, after_grip: f64, end: f64, grip: f64) -> Result<Due, LineError> {
        let late = |(line, tl): &(usize, TargetLine)| {
            if tl.t >= end {
                Err((*line, past_end(tl.t, end, Some(grip))))
            } else {
                Ok(())
            }
        };
        let front = match self {
            Feed::Checked(q) => {
                // Every line is known: the last is the latest.
                if let Some(last) = q.back() {
                    late(last)?;
                }
                q.front().copied()
            }
            Feed::Stream { reader, ahead } => {
                if ahead.is_none() {
                    *ahead = Some(reader.next_target()?);
                }
                let next = ahead.flatten();
                if let Some(x) = &next {
                    late(x)?;
                }
                next
            }
            Feed::Live {
                rx,
                queue,
                ended,
                error,
                ..
            } => {
                while let Ok(item) = rx.try_recv() {
                    match item {
                        Ok(Some(x)) => queue.push_back(x),
                        Ok(None) => *ended = true,
                        Err(e) => *error = Some(e),
                    }
                }
                if let Some(x) = queue.back() {
                    late(x)?;
                }
                match queue.front().copied() {
                    None if error.is_some() => return Err(error.take().unwrap_or_default()),
                    None if !*ended => return Ok(Due::NotYet),
                    f => f,
                }
            }
        };
        let Some((line, tl)) = front else {
            return Ok(Due::End);
        };
        if tl.t > after_grip {
            return Ok(Due::NotYet);
        }
        match self {
            Feed::Checked(q) | Feed::Live { queue: q, .. } => {
                q.pop_front();
            }
            Feed::Stream { ahead, .. } => *ahead = None,
        }
        Ok(Due::Target(line, tl))
    }

    /// Sleeps until the wall clock has caught up with the simulation (a
    /// live feed; any other does not wait).
    fn pace(&mut self, sim_time: f64) {
        if let Feed::Live { start, .. } = self {
            let (wall0, sim0) = *start.get_or_insert((Instant::now(), sim_time));
            let ahead = (sim_time - sim0) - wall0.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
    }
}

/// What a teleoperated run took from its stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Taken {
    /// Targets handed to the master (accepted or refused).
    pub targets: usize,
    /// The stream ended and the box was sent to be placed (a run stopped
    /// earlier, by a failure or a bad line, has not seen the stream's end).
    pub ended: bool,
}

/// Drives `transfer` from `feed`: each target is handed to the master
/// when the simulated time after the grip reaches its `t` (and, for a
/// live feed, once it has arrived); `after_step` runs after every step
/// (the command line writes the new log rows there).
pub(crate) fn drive<R: BufRead>(
    transfer: &mut Transfer,
    feed: &mut Feed<R>,
    duration: f64,
    taken: &mut Taken,
    after_step: &mut dyn FnMut(&Transfer) -> Result<(), ToolError>,
) -> Result<TeleopEnd, ToolError> {
    transfer.use_stream();
    loop {
        if let Some(g) = transfer.grip_time()
            && transfer.phase() == Phase::Transfer
            && !taken.ended
        {
            let after = transfer.time() - g;
            loop {
                match feed.due(after, duration - g, g) {
                    Ok(Due::Target(line, tl)) => {
                        taken.targets += 1;
                        // The reader checked the rotation and the numbers;
                        // what is left is the simulator's own refusal.
                        if let Err(e) = transfer.set_master_target(tl.position(), tl.rotation()) {
                            transfer.stop_on_input(line, e.to_string());
                            return Ok(TeleopEnd::BadInput);
                        }
                    }
                    Ok(Due::NotYet) => break,
                    Ok(Due::End) => {
                        transfer.place();
                        taken.ended = true;
                        break;
                    }
                    Err((line, message)) => {
                        transfer.stop_on_input(line, message);
                        return Ok(TeleopEnd::BadInput);
                    }
                }
            }
        }
        feed.pace(transfer.time());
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

    fn read(text: &str) -> Result<Vec<(usize, TargetLine)>, LineError> {
        read_all(&mut TargetReader::with_end(text.as_bytes(), 100.0)).map(Vec::from)
    }

    #[test]
    fn lines_parse_with_numbers_and_blank_lines_skipped() {
        let v = read(
            "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n\n{\"t\": 1.5, \"position\": [0, 0.5, -1.2], \
             \"rotation\": [[1,0,0],[0,1,0],[0,0,1]]}\n{\"t\": 2, \"position\": [0, 0.5, -1.2], \
             \"rotation\": null}\n",
        )
        .unwrap();
        assert_eq!(v.len(), 3);
        assert_eq!(v[0].0, 1);
        assert_eq!(v[1].0, 3);
        assert_eq!(v[1].1.rotation(), Some(Mat3::identity()));
        assert_eq!(v[2].1.rotation(), None);
    }

    #[test]
    fn malformed_lines_name_their_number_once() {
        for (text, line, needle) in [
            ("{\"t\": 0, \"position\": [0, 0.4]}\n", 1, "position"),
            (
                "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\nnot json\n",
                2,
                "column 2: expected",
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
            (
                "{\"t\": 0, \"position\": [0, NaN, -1.2]}\n",
                1,
                "NaN and infinities are not valid JSON",
            ),
            (
                "{\"t\": 0, \"position\": [0, -Infinity, -1.2]}\n",
                1,
                "NaN and infinities are not valid JSON",
            ),
            (
                "{\"t\": 0, \"position\": [0, 0.4, -1.2], \"rotation\": [[1,0,0],[0,1,0],[0,0,-1]]}\n",
                1,
                "is a reflection",
            ),
            (
                "{\"t\": 0, \"position\": [0, 0.4, -1.2], \"rotation\": [[2,0,0],[0,1,0],[0,0,1]]}\n",
                1,
                "proper rotation",
            ),
            (
                "{\"t\": 100, \"position\": [0, 0.4, -1.2]}\n",
                1,
                "past the end",
            ),
        ] {
            let (l, m) = read(text).unwrap_err();
            assert_eq!(l, line, "{text}: {m}");
            assert!(m.contains(needle), "{text}: {m}");
            // One place only: the line number is the caller's to print.
            assert!(!m.contains("line"), "{text}: {m}");
        }
    }

    #[test]
    fn a_reflection_reports_its_determinant() {
        let (_, m) = read(
            "{\"t\": 0, \"position\": [0, 0.4, -1.2], \"rotation\": [[1,0,0],[0,1,0],[0,0,-1]]}",
        )
        .unwrap_err();
        assert!(m.contains("value -1"), "{m}");
    }

    #[test]
    fn a_checked_feed_refuses_a_target_past_the_end_at_the_grip() {
        let q = read(
            "{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n{\"t\": 50, \"position\": [0, 0.4, -1.2]}",
        )
        .unwrap();
        let mut feed: Feed<&[u8]> = Feed::Checked(q.into());
        // The grip closed at 60 s of a 100 s run: 40 s are left.
        let (line, m) = match feed.due(0.0, 40.0, 60.0) {
            Err(e) => e,
            Ok(_) => panic!("accepted"),
        };
        assert_eq!(line, 2);
        assert!(m.contains("past the end of the run"), "{m}");
        let q = read("{\"t\": 0, \"position\": [0, 0.4, -1.2]}").unwrap();
        let mut feed: Feed<&[u8]> = Feed::Checked(q.into());
        assert!(matches!(feed.due(0.0, 40.0, 60.0), Ok(Due::Target(1, _))));
        assert!(matches!(feed.due(0.0, 40.0, 60.0), Ok(Due::End)));
    }

    #[test]
    fn a_live_feed_takes_lines_as_they_arrive() {
        let reader = TargetReader::with_end(
            std::io::Cursor::new(b"{\"t\": 0, \"position\": [0, 0.4, -1.2]}\n{\"t\": 5, \"position\": [0, 0.4, -1.2]}\n".to_vec()),
            100.0,
        );
        let mut feed = Feed::live(reader);
        // Nothing is due until the thread has delivered it; then the first
        // line is due at once, the second at its t.
        let first = loop {
            match feed.due(0.0, 90.0, 10.0).unwrap() {
                Due::NotYet => std::thread::yield_now(),
                d => break d,
            }
        };
        assert!(matches!(first, Due::Target(1, _)));
        assert!(matches!(feed.due(1.0, 90.0, 10.0).unwrap(), Due::NotYet));
        assert!(matches!(
            feed.due(5.0, 90.0, 10.0).unwrap(),
            Due::Target(2, _)
        ));
        let end = loop {
            match feed.due(6.0, 90.0, 10.0).unwrap() {
                Due::NotYet => std::thread::yield_now(),
                d => break d,
            }
        };
        assert!(matches!(end, Due::End));
    }
}
