//! Fig 5, the lowest elbow: the elbow circles of a few wrist targets in the
//! right shoulder frame S, the lowest elbow (Eq 7) and, where it breaks a
//! limit, the lowest feasible elbow.

use std::path::PathBuf;

use melarm_core::{Side, Swivel, Vec3, elbow_circle, ik_wrist};
use melarm_sim::sim_arm_model;
use plotters::prelude::*;

use super::{FigureReport, FiguresConfig};
use crate::error::ToolError;
use crate::files::write_csv;
use crate::palette;
use crate::svg::{DrawResult, LEGEND, LegendEntry, Mark, Panel, draw_legend, panel, svg};

/// One wrist target of Fig 5.
#[derive(Debug, Clone, PartialEq)]
pub struct ElbowCase {
    /// The wrist target in S, metres.
    pub wrist: Vec3,
    /// Points of the elbow circle, one per degree.
    pub circle: Vec<Vec3>,
    /// The lowest elbow (swivel 0).
    pub lowest: Vec3,
    /// The joint limit the lowest elbow violates, if any.
    pub violation: Option<melarm_core::Error>,
    /// The lowest feasible elbow and its swivel angle, when the lowest
    /// violates a limit and a feasible swivel exists.
    pub feasible: Option<(Vec3, f64)>,
}

/// Fig 5's wrist targets, in front of and below the right shoulder: the
/// first two keep the lowest elbow within Table 1's limits, the other three
/// make it turn the humerus (t3) past 60 degrees, so the lowest feasible
/// elbow swivels away from it.
pub const FIG5_WRISTS: [[f64; 3]; 5] = [
    [0.0, 0.55, -0.95],
    [0.3, 0.6, -0.85],
    [0.49, 0.12, -1.03],
    [-0.27, 0.13, -1.02],
    [0.63, 0.26, -0.8],
];

/// Fig 5's data for the given wrist targets (right arm).
///
/// # Errors
/// [`ToolError::Sim`] ([`melarm_sim::SimError::Core`]) for a target the
/// arm cannot reach at all.
pub fn lowest_elbow_cases(wrists: &[[f64; 3]]) -> Result<Vec<ElbowCase>, ToolError> {
    let arm = sim_arm_model(Side::Right);
    wrists
        .iter()
        .map(|w| {
            let wrist = Vec3::from(*w);
            let c = elbow_circle(&arm, &wrist)?;
            let circle = (0..360).map(|d| c.point((d as f64).to_radians())).collect();
            let lowest = c.point(0.0);
            let violation = ik_wrist(&arm, &wrist, Swivel::Lowest).err();
            let feasible = match violation {
                Some(_) => ik_wrist(&arm, &wrist, Swivel::LOWEST_FEASIBLE)
                    .ok()
                    .map(|s| (s.elbow, s.swivel)),
                None => None,
            };
            Ok(ElbowCase {
                wrist,
                circle,
                lowest,
                violation,
                feasible,
            })
        })
        .collect()
}

/// A sentence on a case's lowest elbow: within the limits, or which limit
/// it breaks and where the lowest feasible elbow is.
fn elbow_case_text(c: &ElbowCase) -> String {
    match (&c.violation, &c.feasible) {
        (None, _) => "lowest elbow within the limits".to_string(),
        (Some(melarm_core::Error::JointLimit { joint, value, .. }), f) => format!(
            "lowest elbow breaks joint {joint}'s limit (t{joint} = {:.0} deg); {}",
            value.to_degrees(),
            match f {
                Some((_, phi)) => format!("lowest feasible at swivel {:.1} deg", phi.to_degrees()),
                None => "no feasible elbow".to_string(),
            }
        ),
        (Some(e), _) => format!("lowest elbow refused: {e}"),
    }
}

/// Writes Fig 5's data (`fig5_lowest_elbow.csv`, shoulder frame S) and
/// returns its path.
fn fig5_csv(cfg: &FiguresConfig, cases: &[ElbowCase]) -> Result<PathBuf, ToolError> {
    let csv = cfg.out.join("fig5_lowest_elbow.csv");
    let mut rows = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let p = |kind: &str, v: &Vec3, extra: f64| {
            format!("{k},{kind},{:.6},{:.6},{:.6},{extra:.9}", v.x, v.y, v.z)
        };
        rows.push(p("wrist", &c.wrist, 0.0));
        rows.push(p("lowest", &c.lowest, 0.0));
        if let Some((e, phi)) = &c.feasible {
            rows.push(p("lowest_feasible", e, *phi));
        }
        for v in &c.circle {
            rows.push(p("circle", v, 0.0));
        }
    }
    write_csv(&csv, "target,kind,x,y,z,swivel", rows.into_iter())?;
    Ok(csv)
}

/// The colour of Fig 5's target `k`.
fn target_colour(k: usize) -> RGBColor {
    palette::rgb(palette::TARGETS[k % palette::TARGETS.len()])
}

/// One of Fig 5's views of the cases (0: side, y-z; 1: front, x-z).
fn fig5_view(area: &Panel<'_>, cases: &[ElbowCase], view: usize, xl: &str) -> DrawResult {
    let proj = |v: &Vec3| if view == 0 { (v.y, v.z) } else { (v.x, v.z) };
    let mut series = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let col = target_colour(k);
        let mut circ: Vec<(f64, f64)> = c.circle.iter().map(proj).collect();
        circ.push(proj(&c.circle[0]));
        series.push(("", col, circ, Mark::Line));
        let arm = |e: &Vec3| vec![(0.0, 0.0), proj(e), proj(&c.wrist)];
        series.push(("", col, arm(&c.lowest), Mark::Line));
        if let Some((e, _)) = &c.feasible {
            series.push(("", BLACK, arm(e), Mark::Line));
            series.push(("", BLACK, vec![proj(e)], Mark::Square));
        }
        series.push(("", col, vec![proj(&c.lowest)], Mark::Square));
        if c.violation.is_some() {
            series.push(("", BLACK, vec![proj(&c.lowest)], Mark::Cross));
        }
        series.push(("", col, vec![proj(&c.wrist)], Mark::Triangle));
    }
    series.push(("", BLACK, vec![(0.0, 0.0)], Mark::Ring));
    let title = if view == 0 {
        "Fig 5 (a) side view (y-z), right shoulder frame S"
    } else {
        "Fig 5 (b) front view (x-z), right shoulder frame S"
    };
    panel(
        area,
        title,
        xl,
        "z up, S (m)",
        &series,
        true,
        SeriesLabelPosition::UpperRight,
    )
}

/// Fig 5's legend: one line per target, then what each mark means.
fn fig5_legend(legend: &Panel<'_>, cases: &[ElbowCase]) -> DrawResult {
    let targets: Vec<LegendEntry> = cases
        .iter()
        .enumerate()
        .map(|(k, c)| {
            (
                Mark::Line,
                target_colour(k),
                format!(
                    "target {}: wrist ({:.2}, {:.2}, {:.2}) m, {}",
                    k + 1,
                    c.wrist.x,
                    c.wrist.y,
                    c.wrist.z,
                    elbow_case_text(c)
                ),
            )
        })
        .collect();
    draw_legend(legend, (16, 16), LEGEND, &targets)?;
    let grey = palette::rgb(palette::MARK);
    let marks = [
        (Mark::Ring, BLACK, "shoulder (origin of S)".to_string()),
        (
            Mark::Triangle,
            grey,
            "wrist target (its target's colour)".to_string(),
        ),
        (
            Mark::Line,
            grey,
            "elbow circle and lowest-elbow arm (colour)".to_string(),
        ),
        (
            Mark::Square,
            grey,
            "lowest elbow, Eq 7 (its target's colour)".to_string(),
        ),
        (
            Mark::Cross,
            BLACK,
            "lowest elbow breaks a Table 1 limit".to_string(),
        ),
        (
            Mark::Square,
            BLACK,
            "lowest feasible elbow and its arm (black)".to_string(),
        ),
    ];
    draw_legend(legend, (16, 130), LEGEND, &marks[..3])?;
    draw_legend(legend, (480, 130), LEGEND, &marks[3..])
}

/// Fig 5: the elbow circles drawn, and the key numbers.
pub(super) fn fig5(cfg: &FiguresConfig) -> Result<FigureReport, ToolError> {
    let cases = lowest_elbow_cases(&FIG5_WRISTS)?;
    let csv = fig5_csv(cfg, &cases)?;
    let path = cfg.out.join("fig5_lowest_elbow.svg");
    svg(&path, (1100, 740), |root| {
        let (top, legend) = root.split_vertically(540);
        let (a, b) = top.split_horizontally(550);
        fig5_view(&a, &cases, 0, "y forward, S (m)")?;
        fig5_view(&b, &cases, 1, "x right, S (m)")?;
        fig5_legend(&legend, &cases)
    })?;
    let violated = cases.iter().filter(|c| c.violation.is_some()).count();
    let swivels: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            c.feasible
                .map(|(_, phi)| format!("{:.1} deg", phi.to_degrees()))
        })
        .collect();
    Ok(FigureReport {
        name: "fig5_lowest_elbow",
        files: vec![path, csv],
        line: format!(
            "Fig 5  lowest elbow: {} wrist targets, {} violate a joint limit at the lowest \
             elbow; lowest feasible swivels {}",
            cases.len(),
            violated,
            if swivels.is_empty() {
                "none".to_string()
            } else {
                swivels.join(", ")
            }
        ),
    })
}
