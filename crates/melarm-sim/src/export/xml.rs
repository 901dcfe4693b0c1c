//! A small XML writer for the exports, and the numbers written exactly.

use core::fmt::Write as _;

use melarm_core::Vec3;

/// A number as Rust's shortest round-trip decimal (exact on reading).
pub(super) fn num(v: f64) -> String {
    // "-0" would read back the same, but is noise in a file meant to be read.
    if v == 0.0 { "0".into() } else { format!("{v}") }
}

/// A vector as three numbers, space-separated.
pub(super) fn vec3(v: &Vec3) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// A small indenting XML writer: the exports use only fixed names and
/// numbers, so nothing needs escaping.
#[derive(Default)]
pub(super) struct Xml {
    /// The text so far.
    pub(super) text: String,
    open: Vec<&'static str>,
}

impl Xml {
    fn indent(&mut self) {
        for _ in 0..self.open.len() {
            self.text.push_str("  ");
        }
    }
    pub(super) fn line(&mut self, s: &str) {
        self.indent();
        self.text.push_str(s);
        self.text.push('\n');
    }
    pub(super) fn comment(&mut self, s: &str) {
        debug_assert!(!s.contains("--"), "XML forbids -- in a comment");
        self.line(&format!("<!--{s}-->"));
    }
    fn tag(&mut self, name: &str, attrs: &[(&str, String)], end: &str) {
        self.indent();
        self.text.push('<');
        self.text.push_str(name);
        for (k, v) in attrs {
            let _ = write!(self.text, " {k}=\"{v}\"");
        }
        self.text.push_str(end);
        self.text.push('\n');
    }
    pub(super) fn open(&mut self, name: &'static str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, ">");
        self.open.push(name);
    }
    pub(super) fn empty(&mut self, name: &str, attrs: &[(&str, String)]) {
        self.tag(name, attrs, "/>");
    }
    pub(super) fn close(&mut self) {
        if let Some(name) = self.open.pop() {
            self.line(&format!("</{name}>"));
        }
    }
}

#[cfg(test)]
mod tests {
    //! The numbers read back exactly.
    use super::*;

    #[test]
    fn numbers_read_back_exactly() {
        for v in [
            0.63,
            -1.0471975511965976,
            1e-300,
            6.02e23,
            -0.0,
            1.0 / 3.0,
            f64::MAX,
        ] {
            let back: f64 = num(v).parse().unwrap();
            assert_eq!(back, v);
        }
        assert_eq!(num(-0.0), "0");
    }
}
