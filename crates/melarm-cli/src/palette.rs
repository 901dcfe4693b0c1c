//! The one colour palette of every figure: the SVGs drawn here, and (read
//! through `melarm.palette()`) the Python package's matplotlib figures and
//! its 3D viewer, so that an arm, a law or a joint has one colour wherever
//! it is drawn.

use plotters::style::RGBColor;

/// The right arm (the master).
pub const RIGHT: &str = "#e4572e";
/// The left arm (the slave).
pub const LEFT: &str = "#2e86de";
/// The slave laws, by their command-line names.
pub const LAWS: [(&str, &str); 4] = [
    ("secant", "#2e86de"),
    ("open-loop", "#888888"),
    ("admittance", "#3cb043"),
    ("user", "#8e44ad"),
];
/// The goal map: an accepted goal.
pub const ACCEPTED: &str = "#3cb043";
/// The goal map: a refused goal that names no joint (out of reach).
pub const NO_JOINT: &str = "#b0b0b0";
/// The goal map's binding joints 1 to 7.
pub const JOINTS: [&str; 7] = [
    "#e4572e", "#2e86de", "#8e44ad", "#f39c12", "#8b5a2b", "#d63a9a", "#1a9e9e",
];
/// Fig 5's targets, in order.
pub const TARGETS: [&str; 5] = [RIGHT, LEFT, "#3cb043", "#8e44ad", "#f39c12"];
/// The background shade of each phase, in [`melarm_sim::Phase`] order.
pub const PHASES: [&str; 6] = [
    "#f0f0f0", "#fff4d6", "#e3f2e1", "#e1ecf7", "#f3e1f0", "#ffffff",
];
/// A figure's line of the table top (Fig 3).
pub const TABLE_LINE: &str = "#707070";
/// A figure's neutral grey: a legend swatch that stands for every colour
/// of its kind (Fig 5's marks).
pub const MARK: &str = "#606060";
/// A figure's warning red: a sweep point where a run failed (`melarm
/// compare`).
pub const WARN: &str = "#c02020";
/// The 3D viewer's box, table, torsos and force arrow.
pub const SCENE: [(&str, &str); 4] = [
    ("box", "#f2c14e"),
    ("table", "#9aa5a8"),
    ("torso", "#5d6d7e"),
    ("force", "#27ae60"),
];

/// Every colour by a dotted name (`right`, `law.secant`, `joint.4`,
/// `phase.1`, `scene.box`, `figure.warn`, ...): what `melarm.palette()` returns.
pub fn entries() -> Vec<(String, &'static str)> {
    let mut out = vec![
        ("right".to_string(), RIGHT),
        ("left".to_string(), LEFT),
        ("goal.accepted".to_string(), ACCEPTED),
        ("goal.no_joint".to_string(), NO_JOINT),
    ];
    out.extend(LAWS.iter().map(|(n, c)| (format!("law.{n}"), *c)));
    out.extend(
        JOINTS
            .iter()
            .enumerate()
            .map(|(k, c)| (format!("joint.{}", k + 1), *c)),
    );
    out.extend(
        TARGETS
            .iter()
            .enumerate()
            .map(|(k, c)| (format!("target.{k}"), *c)),
    );
    out.extend(
        PHASES
            .iter()
            .enumerate()
            .map(|(k, c)| (format!("phase.{k}"), *c)),
    );
    out.extend(SCENE.iter().map(|(n, c)| (format!("scene.{n}"), *c)));
    out.extend([
        ("figure.table_line".to_string(), TABLE_LINE),
        ("figure.mark".to_string(), MARK),
        ("figure.warn".to_string(), WARN),
    ]);
    out
}

/// The colour of a law by its command-line name (the user law's for any
/// other name).
pub fn law(name: &str) -> &'static str {
    LAWS.iter()
        .find(|(n, _)| *n == name)
        .map_or(LAWS[3].1, |(_, c)| c)
}

/// `#rrggbb` as a plotters colour.
///
/// # Panics
/// On text that is not `#` and six hex digits: the palette's constants
/// are, and a unit test reads every one.
pub(crate) fn rgb(hex: &str) -> RGBColor {
    let byte = |k: usize| u8::from_str_radix(&hex[k..k + 2], 16).expect("a palette colour");
    assert!(hex.len() == 7 && hex.starts_with('#'), "a palette colour");
    RGBColor(byte(1), byte(3), byte(5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_is_a_colour_and_names_are_unique() {
        let e = entries();
        for (name, hex) in &e {
            let RGBColor(r, g, b) = rgb(hex);
            assert_eq!(format!("#{r:02x}{g:02x}{b:02x}"), *hex, "{name}");
        }
        let mut names: Vec<_> = e.iter().map(|(n, _)| n.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), e.len());
        assert_eq!(law("secant"), "#2e86de");
        assert_eq!(law("mine"), law("user"));
    }
}
