//! `goals.svg`: one top view of the goal map per height, cells coloured by
//! verdict, and its legend.

use std::path::Path;

use melarm_core::Short;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{GoalMap, GoalVerdict, TABLE_Y};
use crate::error::ToolError;
use crate::palette;
use crate::svg::{DrawResult, Panel, svg, tick};

/// The colour of a goal's cell.
fn cell_colour(v: &GoalVerdict) -> RGBColor {
    palette::rgb(match (v, v.joint()) {
        (GoalVerdict::Accepted, _) => palette::ACCEPTED,
        (_, Some(j)) => palette::JOINTS[usize::from(j.clamp(1, 7) - 1)],
        _ => palette::NO_JOINT,
    })
}

/// One line of the goal map's legend: swatch colour, its mix, whether it
/// carries the branch-jump dot, and the text.
type LegendEntry = (RGBColor, f64, bool, String);

/// Draws the goal map to `path`: a title, one panel per height, the
/// legend.
pub(super) fn draw_goal_map(map: &GoalMap, path: &Path) -> Result<(), ToolError> {
    let cols = 4usize;
    let rows = map.zs.len().div_ceil(cols).max(1);
    let (pw, ph) = (300u32, 330u32);
    let legend_w = 250u32;
    let head = 40u32;
    let w = pw * cols as u32 + legend_w;
    let h = ph * rows as u32 + head;
    let entries = legend_entries(map);
    svg(path, (w, h), |root| {
        let (top, body) = root.split_vertically(head);
        let acc = map.accepted();
        let title = match map.accepted_ranges() {
            Some([x, y, z]) => format!(
                "Accepted box-centre goals, robot frame R (m): {acc} of {}; x {:.2} to {:.2}, \
                 y {:.2} to {:.2}, z {:.2} to {:.2}",
                map.cells.len(),
                x[0],
                x[1],
                y[0],
                y[1],
                z[0],
                z[1]
            ),
            None => format!("Accepted box-centre goals: none of {}", map.cells.len()),
        };
        top.draw(&Text::new(
            title,
            (12, 12),
            ("sans-serif", 17).into_font().color(&BLACK),
        ))?;
        let (grid_area, legend) = body.split_horizontally(pw * cols as u32);
        let panels = grid_area.split_evenly((rows, cols));
        for (k, (area, &z)) in panels.iter().zip(&map.zs).enumerate() {
            draw_level(area, map, k, z)?;
        }
        draw_legend(&legend, &entries, map)
    })
}

/// One height of the goal map: the grid's cells coloured by verdict, the
/// box start and the default goal marked at the resting height.
fn draw_level(area: &Panel<'_>, map: &GoalMap, k: usize, z: f64) -> DrawResult {
    let half = 0.5 * map.step;
    let xr = (map.xs.first().copied().unwrap_or(-0.4) - half - 0.02)
        ..(map.xs.last().copied().unwrap_or(0.4) + half + 0.02);
    let yr = (map.ys.first().copied().unwrap_or(0.15).min(TABLE_Y[0]) - half - 0.02)
        ..(map.ys.last().copied().unwrap_or(1.0).max(TABLE_Y[1]) + half + 0.02);
    let resting = map.layout.resting_z();
    let caption = if (z - resting).abs() < 1e-9 {
        format!("z = {z:.2} m (box resting on the table)")
    } else {
        format!("z = {z:.2} m ({:+.0} mm)", 1000.0 * (z - resting))
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 13))
        .margin(6)
        .x_label_area_size(32)
        .y_label_area_size(40)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc("x right, R (m)")
        .y_desc("y forward, R (m)")
        .x_labels(5)
        .y_labels(6)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .label_style(("sans-serif", 10))
        .axis_desc_style(("sans-serif", 11))
        .draw()?;
    let level = &map.cells[k * map.xs.len() * map.ys.len()..][..map.xs.len() * map.ys.len()];
    chart.draw_series(level.iter().map(|c| {
        let col = cell_colour(&c.verdict);
        let style = if c.verdict.arm() == Some("left") {
            col.mix(0.45).filled()
        } else {
            col.filled()
        };
        let d = 0.46 * map.step;
        Rectangle::new(
            [
                (c.goal[0] - d, c.goal[1] - d),
                (c.goal[0] + d, c.goal[1] + d),
            ],
            style,
        )
    }))?;
    chart.draw_series(
        level
            .iter()
            .filter(|c| matches!(c.verdict, GoalVerdict::BranchJump { .. }))
            .map(|c| Circle::new((c.goal[0], c.goal[1]), 2, WHITE.filled())),
    )?;
    if (z - resting).abs() < 1e-9 {
        let start = map.layout.box_start;
        let goal = map.layout.default_goal();
        chart.draw_series(std::iter::once(Circle::new(
            (start[0], start[1]),
            6,
            BLACK.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Cross::new(
            (goal[0], goal[1]),
            6,
            BLACK.stroke_width(2),
        )))?;
    }
    Ok(())
}

/// The legend lines for the verdicts that occur in the map.
fn legend_entries(map: &GoalMap) -> Vec<LegendEntry> {
    let mut joints_seen = [false; 7];
    let (mut any_left, mut any_jump) = (false, false);
    let mut nojoint: Vec<&'static str> = Vec::new();
    for c in &map.cells {
        let v = &c.verdict;
        if v.is_accepted() {
            continue;
        }
        match v.joint() {
            Some(j) => joints_seen[usize::from(j.clamp(1, 7) - 1)] = true,
            None => {
                if !nojoint.contains(&v.reason()) {
                    nojoint.push(v.reason());
                }
            }
        }
        any_left |= v.arm() == Some("left");
        any_jump |= matches!(v, GoalVerdict::BranchJump { .. });
    }
    let mut entries: Vec<LegendEntry> = vec![(
        palette::rgb(palette::ACCEPTED),
        1.0,
        false,
        "accepted".to_string(),
    )];
    for (j, seen) in joints_seen.iter().enumerate() {
        if *seen {
            entries.push((
                palette::rgb(palette::JOINTS[j]),
                1.0,
                false,
                format!("refused: joint {} binds", j + 1),
            ));
        }
    }
    if !nojoint.is_empty() {
        let what = nojoint
            .iter()
            .map(|r| r.replace('_', " "))
            .collect::<Vec<_>>()
            .join(", ");
        entries.push((
            palette::rgb(palette::NO_JOINT),
            1.0,
            false,
            format!("refused: {what}"),
        ));
    }
    // The swatches of the two marks use the first binding joint's colour.
    let first = joints_seen
        .iter()
        .position(|s| *s)
        .map_or(palette::rgb(palette::NO_JOINT), |j| {
            palette::rgb(palette::JOINTS[j])
        });
    if any_left {
        entries.push((first, 0.45, false, "pale: the left arm binds".to_string()));
    }
    if any_jump {
        entries.push((first, 1.0, true, "white dot: the joint jumps".to_string()));
    }
    entries
}

/// The legend, drawn by hand: one swatch and one line per entry, the two
/// marks, and how the map was made.
fn draw_legend(legend: &Panel<'_>, entries: &[LegendEntry], map: &GoalMap) -> DrawResult {
    let font = ("sans-serif", 12).into_font().color(&BLACK);
    let left = font.clone().pos(Pos::new(HPos::Left, VPos::Center));
    legend.draw(&Text::new("Legend", (12, 14), font.clone()))?;
    let mut y = 40;
    for (col, mix, dot, text) in entries {
        legend.draw(&Rectangle::new(
            [(12, y), (28, y + 16)],
            col.mix(*mix).filled(),
        ))?;
        if *dot {
            legend.draw(&Circle::new((20, y + 8), 2, WHITE.filled()))?;
        }
        legend.draw(&Text::new(text.as_str(), (36, y + 8), left.clone()))?;
        y += 24;
    }
    y += 8;
    legend.draw(&Circle::new((20, y + 8), 6, BLACK.stroke_width(2)))?;
    legend.draw(&Text::new("box start", (36, y + 8), left.clone()))?;
    y += 24;
    legend.draw(&Cross::new((20, y + 8), 6, BLACK.stroke_width(2)))?;
    legend.draw(&Text::new("default goal", (36, y + 8), left))?;
    y += 40;
    for line in [
        "Each cell: the transfer from".to_string(),
        "the box start to that goal".to_string(),
        format!(
            "(lift {} cm, carry, set down),",
            Short(map.layout.lift_height * 100.0)
        ),
        "checked every 2 mm for both".to_string(),
        format!("arms, {} deg inside", Short(map.plan_margin.to_degrees())),
        "Table 1's limits".to_string(),
        "(melarm_sim::check_goal).".to_string(),
        "The binding joint is the first".to_string(),
        "one out along the path.".to_string(),
        "y 0.15-1.00: the table's extent.".to_string(),
    ] {
        legend.draw(&Text::new(line.as_str(), (12, y), font.clone()))?;
        y += 16;
    }
    Ok(())
}
