//! `campaign.svg`: each law's success rate and internal force against
//! each swept parameter of a campaign (the rows of `report.csv`).

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::report::BINS;
use super::{CampaignSpec, ReportRow};
use crate::compare::stats::{Z95, wilson};
use crate::error::ToolError;
use crate::palette;
use crate::svg::{DrawResult, Panel, svg, tick};
use melarm_sim::RUN_OPTIONS;
use melarm_sim::options::SLAVE_LAWS;

/// Panels drawn side by side at most; further parameters are in the CSV.
const MAX_PARAMETERS: usize = 4;

/// A column's width, pixels.
pub(super) const COLUMN: u32 = 420;
/// The legend's column, right of the panels (never over the data), pixels.
pub(super) const LEGEND_WIDTH: u32 = 170;
/// One panel's height, pixels.
const PANEL: u32 = 300;
/// The note under the panels (what the points and bars are), pixels.
const NOTE: u32 = 56;

/// How far apart the laws are drawn at one x, as a fraction of the
/// smallest step between the values: enough to tell the bars apart, not
/// enough to suggest another value.
const DODGE: f64 = 0.12;

/// Writes the figure: a column per swept parameter (at most four), the
/// success rate on top (with its Wilson 95% interval) and the
/// internal-force RMS of the successful runs below (median, with a bar
/// from the first to the third quartile), a line per law, each law with
/// its own marker and dash and shifted a little in x so that equal values
/// stay visible; the legend in a column of its own on the right, a note
/// under the panels saying what the bars are. A parameter whose values are
/// not numbers (a goal) or a random parameter's bins are drawn at their
/// ranks, labelled with the values (a bin as its range).
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub(super) fn write_svg(
    spec: &CampaignSpec,
    rows: &[ReportRow],
    path: &Path,
) -> Result<(), ToolError> {
    let mut params: Vec<&str> = Vec::new();
    for r in rows {
        if !params.contains(&r.parameter.as_str()) {
            params.push(&r.parameter);
        }
    }
    params.truncate(MAX_PARAMETERS);
    let n = params.len().max(1) as u32;
    let laws = laws(rows);
    let width = COLUMN * n + LEGEND_WIDTH;
    svg(path, (width, 2 * PANEL + NOTE), |root| {
        let (body, note) = root.split_vertically(2 * PANEL);
        let (panels, legend) = body.split_horizontally(COLUMN * n);
        for (col, area) in panels.split_evenly((1, n as usize)).iter().enumerate() {
            let Some(p) = params.get(col) else { break };
            let mine: Vec<&ReportRow> = rows.iter().filter(|r| r.parameter == *p).collect();
            let (top, bottom) = area.split_vertically(PANEL);
            // A random parameter's whole range, so that every bin has its
            // place, a bin without runs too.
            let range = spec.random.get(*p).map(|d| d.uniform);
            draw(&top, p, &mine, &laws, range, true)?;
            draw(&bottom, p, &mine, &laws, range, false)?;
        }
        draw_legend(&legend, &laws)?;
        draw_note(&note)
    })
}

/// The laws of the rows, in [`SLAVE_LAWS`] order.
fn laws(rows: &[ReportRow]) -> Vec<&str> {
    let mut laws: Vec<&str> = rows.iter().map(|r| r.slave.as_str()).collect();
    laws.sort_by_key(|l| SLAVE_LAWS.iter().position(|(k, _)| k == l));
    laws.dedup();
    laws
}

/// A law's marker and dash, by its place in [`SLAVE_LAWS`] (so that one
/// law looks the same in every campaign).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Style {
    /// A solid line, circles.
    Circle,
    /// A dashed line, squares.
    Square,
    /// A dotted line, triangles.
    Triangle,
}

/// The marker and dash of `law`.
pub(super) fn style(law: &str) -> Style {
    match SLAVE_LAWS.iter().position(|(k, _)| *k == law) {
        Some(0) | None => Style::Circle,
        Some(1) => Style::Square,
        _ => Style::Triangle,
    }
}

/// The axis label of a parameter: its name and its unit (from
/// [`RUN_OPTIONS`]), e.g. `calibration_error (m)`.
pub(super) fn axis_label(param: &str) -> String {
    if param.is_empty() {
        return "slave law".to_string();
    }
    let unit = RUN_OPTIONS
        .iter()
        .find(|o| o.name == param)
        .map_or("", |o| o.unit);
    match unit {
        // The model errors are fractions of the true values.
        "" if param.ends_with("_error") => format!("{param} (relative)"),
        "" => param.to_string(),
        u => format!("{param} ({u})"),
    }
}

/// The x of each row: its number, or (for values that are not numbers
/// and for a random parameter's bins) its rank among the values, with the
/// labels of the ranks; then every law shifted by its own small offset
/// ([`DODGE`] of the smallest step between values), so that two laws at
/// one value are drawn side by side.
pub(super) fn xs(
    rows: &[&ReportRow],
    laws: &[&str],
    range: Option<[f64; 2]>,
) -> (Vec<f64>, Vec<String>) {
    let bins: Vec<[f64; 2]> = rows.iter().filter_map(|r| r.bin).collect();
    let (x, labels): (Vec<f64>, Vec<String>) = if bins.len() == rows.len() && !bins.is_empty() {
        // A random parameter's bins at their places among all the bins
        // (an empty bin keeps its place), labelled as ranges.
        let (first, width) = match range {
            Some([lo, hi]) => (lo, (hi - lo) / BINS as f64),
            None => (
                bins.iter().map(|b| b[0]).fold(f64::INFINITY, f64::min),
                bins[0][1] - bins[0][0],
            ),
        };
        let place = |b: [f64; 2]| {
            if width > 0.0 {
                ((b[0] - first) / width).round().max(0.0)
            } else {
                0.0
            }
        };
        let last = match range {
            Some(_) => BINS - 1,
            None => bins.iter().map(|b| place(*b)).fold(0.0, f64::max) as usize,
        };
        let labels = (0..=last)
            .map(|k| {
                let a = first + k as f64 * width;
                format!("{}–{}", tick(&a), tick(&(a + width)))
            })
            .collect();
        (bins.iter().map(|b| place(*b)).collect(), labels)
    } else if rows.iter().any(|r| !r.x.is_finite()) {
        // Values that are not numbers at their ranks, by label.
        let mut labels: Vec<String> = rows.iter().map(|r| r.value.clone()).collect();
        labels.sort();
        labels.dedup();
        let x = rows
            .iter()
            .map(|r| labels.iter().position(|k| *k == r.value).unwrap_or(0) as f64)
            .collect();
        (x, labels)
    } else {
        (rows.iter().map(|r| r.x).collect(), Vec::new())
    };
    let mut distinct: Vec<f64> = x.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let step = distinct
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        1.0
    };
    let centre = (laws.len().max(1) - 1) as f64 / 2.0;
    let dodged = rows
        .iter()
        .zip(&x)
        .map(|(r, x)| {
            let k = laws.iter().position(|l| *l == r.slave).unwrap_or(0) as f64;
            x + (k - centre) * DODGE * step
        })
        .collect();
    (dodged, labels)
}

/// A row's point and bar: the success rate and its Wilson 95% interval,
/// or the median internal-force RMS and its quartiles.
fn value(r: &ReportRow, success: bool) -> (f64, f64, f64) {
    if success {
        let (lo, hi) = wilson(r.successes, r.runs, Z95);
        (r.success_rate(), lo, hi)
    } else {
        let [a, b, c] = r.internal_rms_n;
        (b, a, c)
    }
}

fn draw(
    area: &Panel<'_>,
    param: &str,
    rows: &[&ReportRow],
    laws: &[&str],
    range: Option<[f64; 2]>,
    success: bool,
) -> DrawResult {
    let (x, labels) = xs(rows, laws, range);
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
    // Ranks: every label on the axis, one without runs too.
    let (lo, hi) = if labels.is_empty() {
        (lo, hi)
    } else {
        (lo.min(0.0), hi.max((labels.len() - 1) as f64))
    };
    let pad = if hi > lo { (hi - lo) * 0.08 } else { 0.5 };
    let top = if success {
        1.05
    } else {
        rows.iter()
            .map(|r| r.internal_rms_n[2])
            .filter(|v| v.is_finite())
            .fold(1.0f64, f64::max)
            * 1.1
    };
    let name = if param.is_empty() { "law" } else { param };
    let caption = if success {
        format!("Success rate against {name}")
    } else {
        format!("Internal force RMS against {name}")
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 14))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(52)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..top)?;
    let label_of = |v: &f64| {
        if labels.is_empty() {
            tick(v)
        } else {
            let i = v.round();
            if (v - i).abs() < 1e-9 && i >= 0.0 {
                labels.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        }
    };
    let mut mesh = chart.configure_mesh();
    if !labels.is_empty() {
        // One tick per rank: a step of 1 is the finest with this many.
        mesh.x_labels(labels.len() + 1);
    }
    mesh.x_desc(axis_label(param))
        .y_desc(if success {
            "success rate (runs that ran)"
        } else {
            "internal force RMS, successful runs (N)"
        })
        .x_label_formatter(&label_of)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    if success {
        // A value whose runs were all refused has no rate: said, not drawn
        // as 0.
        let font = ("sans-serif", 11)
            .into_font()
            .color(&palette::rgb(palette::WARN))
            .pos(Pos::new(HPos::Center, VPos::Bottom));
        let mut seen = Vec::new();
        for (r, x) in rows.iter().zip(&x) {
            if r.runs == 0 && r.refused > 0 && !seen.contains(&r.value) {
                seen.push(r.value.clone());
                chart.draw_series(std::iter::once(Text::new(
                    "all refused",
                    (*x, 0.03),
                    font.clone(),
                )))?;
            }
        }
    }
    for law in laws {
        let c = palette::rgb(palette::law(law));
        let mut pts: Vec<(f64, (f64, f64, f64))> = rows
            .iter()
            .zip(&x)
            .filter(|(r, _)| r.slave == *law)
            .map(|(r, x)| (*x, value(r, success)))
            .filter(|(_, v)| v.0.is_finite())
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let line: Vec<(f64, f64)> = pts.iter().map(|(x, v)| (*x, v.0)).collect();
        let st = style(law);
        match st {
            Style::Circle => {
                chart.draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?;
            }
            Style::Square => {
                chart.draw_series(DashedLineSeries::new(line.clone(), 8, 5, c.stroke_width(2)))?;
            }
            Style::Triangle => {
                chart.draw_series(DashedLineSeries::new(line.clone(), 2, 4, c.stroke_width(2)))?;
            }
        }
        chart.draw_series(
            pts.iter()
                .filter(|(_, v)| v.1.is_finite() && v.2.is_finite())
                .map(|(x, v)| PathElement::new(vec![(*x, v.1), (*x, v.2)], c.stroke_width(1))),
        )?;
        match st {
            Style::Circle => {
                chart.draw_series(line.iter().map(|p| Circle::new(*p, 4, c.filled())))?;
            }
            Style::Square => {
                chart.draw_series(line.iter().map(|p| {
                    EmptyElement::at(*p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())
                }))?;
            }
            Style::Triangle => {
                chart.draw_series(line.iter().map(|p| TriangleMarker::new(*p, 5, c.filled())))?;
            }
        }
    }
    Ok(())
}

/// The legend, in its own column: a swatch (the law's dash and marker)
/// and the law's name per law.
fn draw_legend(area: &Panel<'_>, laws: &[&str]) -> DrawResult {
    let font = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    area.draw(&Text::new("slave law", (12, 40), font.clone()))?;
    for (k, law) in laws.iter().enumerate() {
        let c = palette::rgb(palette::law(law));
        let y = 64 + 22 * k as i32;
        let (x0, x1) = (12, 40);
        let line = vec![(x0, y), (x1, y)];
        match style(law) {
            Style::Circle => {
                area.draw(&PathElement::new(line, c.stroke_width(2)))?;
                area.draw(&Circle::new((26, y), 4, c.filled()))?;
            }
            Style::Square => {
                area.draw(&DashedPathElement::new(line, 8, 5, c.stroke_width(2)))?;
                area.draw(&Rectangle::new([(22, y - 4), (30, y + 4)], c.filled()))?;
            }
            Style::Triangle => {
                area.draw(&DashedPathElement::new(line, 2, 4, c.stroke_width(2)))?;
                area.draw(&TriangleMarker::new((26, y), 5, c.filled()))?;
            }
        }
        area.draw(&Text::new(law.to_string(), (x1 + 8, y), font.clone()))?;
    }
    Ok(())
}

/// What the points and bars are, under the panels.
fn draw_note(area: &Panel<'_>) -> DrawResult {
    let font = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, line) in NOTE_LINES.iter().enumerate() {
        area.draw(&Text::new(*line, (12, 14 + 18 * k as i32), font.clone()))?;
    }
    Ok(())
}

/// The note's lines.
pub(super) const NOTE_LINES: [&str; 2] = [
    "Top: success rate over the runs that ran (refused runs left out), bar: Wilson 95% interval. \
     Bottom: internal force RMS, median of the successful runs, bar: first to third quartile.",
    "Each law slightly shifted in x at a shared value. A random parameter is cut into 5 equal \
     bins of its range, drawn at their ranks and labelled low–high.",
];

#[cfg(test)]
mod tests {
    //! The figure's layout: units, the legend's place, the laws apart,
    //! random parameters in bins.
    use super::*;
    use crate::campaign::fixtures::result_of;
    use crate::campaign::{CampaignSpec, RunResult, report};

    /// Rows of a campaign over calibration_error with a random box mass
    /// and two laws, every run a success.
    fn rows() -> (CampaignSpec, Vec<ReportRow>) {
        let spec = CampaignSpec::from_json(
            r#"{"grid": {"slave": ["secant", "open-loop"], "calibration_error": [0.0, 0.005]},
                "random": {"box_mass": {"uniform": [5.0, 15.0]}}, "seeds": 10}"#,
        )
        .unwrap();
        let results: Vec<RunResult> = spec
            .runs()
            .unwrap()
            .iter()
            .map(|r| {
                result_of(
                    r,
                    Some(serde_json::json!({
                        "success": true,
                        "internal_force_rms_n": 10.0,
                        "internal_force_peak_n": 20.0,
                    })),
                    None,
                    false,
                )
            })
            .collect();
        let rows = report(&spec, &results);
        (spec, rows)
    }

    /// Every `<text>` element: (x, y, text).
    fn texts(svg: &str) -> Vec<(f64, f64, String)> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .map(|n| {
                let a = |k: &str| {
                    n.attribute(k)
                        .and_then(|v| v.parse().ok())
                        .unwrap_or(f64::NAN)
                };
                (a("x"), a("y"), n.text().unwrap_or("").trim().to_string())
            })
            .collect()
    }

    #[test]
    fn the_figure_has_units_a_legend_beside_the_data_and_a_note() {
        let (spec, rows) = rows();
        let path =
            std::env::temp_dir().join(format!("melarm-campaign-plot-{}.svg", std::process::id()));
        write_svg(&spec, &rows, &path).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let t = texts(&svg);
        let has = |s: &str| t.iter().any(|(_, _, x)| x == s);
        assert!(has("calibration_error (m)"), "{t:?}");
        assert!(has("box_mass (kg)"), "{t:?}");
        assert!(has("internal force RMS, successful runs (N)"));
        // Two swept parameters: the panels end at 2 columns; every legend
        // entry is right of them, over no data.
        let panels = f64::from(2 * COLUMN);
        for law in ["secant", "open-loop"] {
            let (x, _, _) = t.iter().find(|(_, _, s)| s == law).unwrap();
            assert!(*x > panels, "{law} at x = {x}, the panels end at {panels}");
        }
        assert!(has(NOTE_LINES[0]), "{t:?}");
        assert!(NOTE_LINES[0].contains("Wilson 95%"));
        // The random box mass in bins labelled as ranges.
        assert!(has("5–7"), "{t:?}");
        assert!(has("13–15"), "{t:?}");
    }

    #[test]
    fn the_laws_are_drawn_apart_and_a_random_parameter_in_bins() {
        let (_, rows) = rows();
        let laws = laws(&rows);
        assert_eq!(laws, ["secant", "open-loop"]);
        let cal: Vec<&ReportRow> = rows
            .iter()
            .filter(|r| r.parameter == "calibration_error")
            .collect();
        let (x, labels) = xs(&cal, &laws, None);
        assert!(labels.is_empty());
        for (i, a) in cal.iter().enumerate() {
            for (j, b) in cal.iter().enumerate() {
                if a.value == b.value && a.slave != b.slave {
                    assert!((x[i] - x[j]).abs() > 1e-6, "{} at {}", a.value, x[i]);
                    // Apart, yet nearer each other than the next value.
                    assert!((x[i] - x[j]).abs() < 0.5 * 0.005);
                }
            }
        }
        let mass: Vec<&ReportRow> = rows.iter().filter(|r| r.parameter == "box_mass").collect();
        assert!(mass.iter().all(|r| r.bin.is_some()));
        let (_, labels) = xs(&mass, &laws, Some([5.0, 15.0]));
        assert_eq!(labels, ["5–7", "7–9", "9–11", "11–13", "13–15"]);
        // A first bin without runs keeps its place (and its label).
        let later: Vec<&ReportRow> = mass.iter().copied().filter(|r| r.x > 7.0).collect();
        let (x, labels) = xs(&later, &laws, Some([5.0, 15.0]));
        assert_eq!(labels[0], "5–7");
        assert!(x.iter().all(|x| *x > 0.5), "{x:?}");
        assert_eq!(mass[0].value, "5 to 7");
        assert_eq!(mass[0].x, 6.0);
        assert_eq!(style("secant"), Style::Circle);
        assert_ne!(style("open-loop"), style("secant"));
        assert_eq!(axis_label("model_error"), "model_error (relative)");
        assert_eq!(axis_label("slave"), "slave");
        assert_eq!(axis_label("plan_margin"), "plan_margin (deg)");
    }
}
