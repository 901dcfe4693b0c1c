//! `campaign.svg`: each law's success rate and internal force against
//! each swept parameter of a campaign (the rows of `report.csv`).

use std::path::Path;

use plotters::prelude::*;

use super::ReportRow;
use crate::error::ToolError;
use crate::palette;
use crate::svg::{DrawResult, Panel, svg, tick};

/// Panels drawn side by side at most; further parameters are in the CSV.
const MAX_PARAMETERS: usize = 4;

/// Writes the figure: a column per swept parameter (at most four), the
/// success rate on top and the internal-force RMS of the successful runs
/// below (median, with a bar from the first to the third quartile), a
/// line per law. A parameter whose values are not numbers (a goal) is
/// drawn at the values' ranks.
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written.
pub(super) fn write_svg(rows: &[ReportRow], path: &Path) -> Result<(), ToolError> {
    let mut params: Vec<&str> = Vec::new();
    for r in rows {
        if !params.contains(&r.parameter.as_str()) {
            params.push(&r.parameter);
        }
    }
    params.truncate(MAX_PARAMETERS);
    let n = params.len().max(1) as u32;
    svg(path, (420 * n, 640), |root| {
        for (col, area) in root.split_evenly((1, n as usize)).iter().enumerate() {
            let Some(p) = params.get(col) else { break };
            let mine: Vec<&ReportRow> = rows.iter().filter(|r| r.parameter == *p).collect();
            let (top, bottom) = area.split_vertically(300);
            draw(&top, p, &mine, true)?;
            draw(&bottom, p, &mine, false)?;
        }
        Ok(())
    })
}

/// The x of each row: its number, or the rank of its label.
fn xs(rows: &[&ReportRow]) -> (Vec<f64>, Vec<String>) {
    if rows.iter().all(|r| r.x.is_finite()) {
        return (rows.iter().map(|r| r.x).collect(), Vec::new());
    }
    let mut labels: Vec<String> = rows.iter().map(|r| r.value.clone()).collect();
    labels.dedup();
    labels.sort();
    labels.dedup();
    let x = rows
        .iter()
        .map(|r| labels.iter().position(|l| *l == r.value).unwrap_or(0) as f64)
        .collect();
    (x, labels)
}

fn draw(area: &Panel<'_>, param: &str, rows: &[&ReportRow], success: bool) -> DrawResult {
    let (x, labels) = xs(rows);
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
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
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc(if success {
            "successful runs (fraction)"
        } else {
            "internal force RMS, successful runs (N)"
        })
        .x_label_formatter(&label_of)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let mut laws: Vec<&str> = rows.iter().map(|r| r.slave.as_str()).collect();
    laws.dedup();
    laws.sort();
    laws.dedup();
    for law in laws {
        let c = palette::rgb(palette::law(law));
        let mut pts: Vec<(f64, &ReportRow)> = rows
            .iter()
            .zip(&x)
            .filter(|(r, _)| r.slave == law)
            .map(|(r, x)| (*x, *r))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let y = |r: &ReportRow| {
            if success {
                r.success_rate()
            } else {
                r.internal_rms_n[1]
            }
        };
        let line: Vec<(f64, f64)> = pts
            .iter()
            .map(|(x, r)| (*x, y(r)))
            .filter(|p| p.1.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))?
            .label(law)
            .legend(move |(px, py)| {
                PathElement::new(vec![(px, py), (px + 18, py)], c.stroke_width(2))
            });
        chart.draw_series(line.iter().map(|p| Circle::new(*p, 3, c.filled())))?;
        if !success {
            chart.draw_series(
                pts.iter()
                    .filter(|(_, r)| r.internal_rms_n[0].is_finite())
                    .map(|(x, r)| {
                        PathElement::new(
                            vec![(*x, r.internal_rms_n[0]), (*x, r.internal_rms_n[2])],
                            c.stroke_width(1),
                        )
                    }),
            )?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
