//! The SVG toolkit of the tools' figures (`melarm figures`, `goals`,
//! `compare`, `campaign`): a file drawn through plotters' SVG backend (text
//! stays SVG text, so no system fonts are needed), panels of marked series
//! with labelled axes, hand-drawn legends, axis labels and the colour of a
//! slave law.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::ToolError;
use crate::palette;
use melarm_sim::SlaveMode;

/// A drawing area of an SVG file.
pub(crate) type Panel<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// What a drawing function returns.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Draws an SVG file of `size` pixels at `path`: a white background, then
/// `draw` on the whole area.
///
/// # Errors
/// [`ToolError::Io`] when the file cannot be written or a drawing fails.
pub(crate) fn svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Panel<'_>) -> DrawResult,
) -> Result<(), ToolError> {
    {
        let root = SVGBackend::new(path, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        draw(&root).map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    Ok(())
}

/// A plotting failure on `path` as [`ToolError::Io`].
fn plot_err(path: &Path, e: impl std::fmt::Display) -> ToolError {
    ToolError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// The range of `vals`, padded by 5% on each side (at least 1e-6);
/// `-1..1` when there is no finite value.
fn bounds(vals: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad)..(hi + pad)
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mark {
    /// A polyline through the points.
    Line,
    /// A small dot at each point.
    Dot,
    /// Each consecutive pair of points is a separate segment.
    Segments,
    /// Each consecutive pair of points is the opposite corners of a pale
    /// filled rectangle.
    Fill,
    /// A cross at each point.
    Cross,
    /// A square at each point.
    Square,
    /// A triangle at each point.
    Triangle,
    /// A ring at each point.
    Ring,
}

/// One plotted series: label (empty: not in the legend), colour, points,
/// and how they are drawn.
pub(crate) type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>, Mark);

/// The pale fill of [`Mark::Fill`].
const FILL_ALPHA: f64 = 0.3;

/// One line of a hand-drawn legend ([`draw_legend`]): its swatch's mark
/// and colour, and its text.
pub(crate) type LegendEntry = (Mark, RGBColor, String);

/// The spacing of a hand-drawn legend ([`draw_legend`]), pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LegendLayout {
    /// From one entry's line to the next.
    pub row: i32,
    /// Length of a [`Mark::Line`] or [`Mark::Segments`] swatch; every
    /// swatch is centred on its middle, and the text starts 8 pixels after
    /// its end.
    pub line: i32,
}

/// The legends of `melarm figures`: 20 pixels a line, 16-pixel lines.
pub(crate) const LEGEND: LegendLayout = LegendLayout { row: 20, line: 16 };

/// Draws one legend swatch of `mark` centred at pixel `(x, y)` of `area`
/// (a line swatch `line` pixels long).
fn draw_swatch(
    area: &Panel<'_>,
    mark: Mark,
    c: RGBColor,
    (x, y): (i32, i32),
    line: i32,
) -> DrawResult {
    match mark {
        Mark::Line | Mark::Segments => {
            let h = line / 2;
            area.draw(&PathElement::new(
                vec![(x - h, y), (x + h, y)],
                c.stroke_width(2),
            ))?;
        }
        Mark::Dot => area.draw(&Circle::new((x, y), 3, c.filled()))?,
        Mark::Fill => {
            area.draw(&Rectangle::new(
                [(x - 8, y - 6), (x + 8, y + 6)],
                c.mix(FILL_ALPHA).filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(x - 8, y - 6), (x + 8, y + 6)],
                c.stroke_width(1),
            ))?;
        }
        Mark::Cross => area.draw(&Cross::new((x, y), 5, c.stroke_width(2)))?,
        Mark::Square => area.draw(&Rectangle::new(
            [(x - 4, y - 4), (x + 4, y + 4)],
            c.filled(),
        ))?,
        Mark::Triangle => area.draw(&TriangleMarker::new((x, y), 6, c.filled()))?,
        Mark::Ring => area.draw(&Circle::new((x, y), 6, c.stroke_width(2)))?,
    }
    Ok(())
}

/// A legend drawn by hand in `area`: one swatch and one line of text per
/// entry, from pixel `(x, y)` (the left end of the first line swatch)
/// down, spaced by `layout`.
pub(crate) fn draw_legend(
    area: &Panel<'_>,
    (x, y): (i32, i32),
    layout: LegendLayout,
    entries: &[LegendEntry],
) -> DrawResult {
    let font = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (mark, c, text)) in entries.iter().enumerate() {
        let yk = y + layout.row * k as i32;
        draw_swatch(area, *mark, *c, (x + layout.line / 2, yk), layout.line)?;
        area.draw(&Text::new(
            text.as_str(),
            (x + layout.line + 8, yk),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// The colour of a slave law ([`palette::law`]).
pub(crate) fn law_colour(law: SlaveMode) -> RGBColor {
    palette::rgb(palette::law(law.name()))
}

/// An axis label: the value to six decimals at most, never `-0`.
pub(crate) fn tick(v: &f64) -> String {
    // `+ 0.0` turns -0.0 into 0.0.
    format!("{}", (v * 1e6).round() / 1e6 + 0.0)
}

/// One panel with labelled axes: `series` are (label, colour, points,
/// mark); `equal` gives both axes the same scale; the legend of the
/// labelled series goes to `legend_at`.
pub(crate) fn panel(
    area: &Panel<'_>,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series<'_>],
    equal: bool,
    legend_at: SeriesLabelPosition,
) -> DrawResult {
    panel_marked(
        area,
        title,
        (xlabel, ylabel),
        series,
        equal,
        Some(legend_at),
        &[],
    )
}

/// The colour of [`panel_marked`]'s vertical marks: a purple no slave law
/// is drawn in.
pub(crate) const MARK_COLOUR: RGBColor = RGBColor(140, 80, 180);

/// A vertical mark across a panel: its x, and the label written beside
/// its top.
pub(crate) type VMark<'a> = (f64, &'a str);

/// [`panel`] with vertical marks at given x (thin dashed lines, labelled
/// at the top), and the legend inside the panel at `legend_at` or, for `None`,
/// left to the caller (drawn outside the data with [`draw_legend`]).
pub(crate) fn panel_marked(
    area: &Panel<'_>,
    title: &str,
    (xlabel, ylabel): (&str, &str),
    series: &[Series<'_>],
    equal: bool,
    legend_at: Option<SeriesLabelPosition>,
    marks: &[VMark<'_>],
) -> DrawResult {
    let mut xr = bounds(series.iter().flat_map(|s| s.2.iter().map(|p| p.0)));
    let mut yr = bounds(series.iter().flat_map(|s| s.2.iter().map(|p| p.1)));
    if equal {
        // Same scale on both axes for the geometric views.
        let (w, h) = area.dim_in_pixel();
        let sx = (xr.end - xr.start) / f64::from(w.max(1));
        let sy = (yr.end - yr.start) / f64::from(h.max(1));
        let s = sx.max(sy);
        let (cx, cy) = (0.5 * (xr.start + xr.end), 0.5 * (yr.start + yr.end));
        xr = (cx - 0.5 * s * f64::from(w))..(cx + 0.5 * s * f64::from(w));
        yr = (cy - 0.5 * s * f64::from(h))..(cy + 0.5 * s * f64::from(h));
    }
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let (y0, y1) = (chart.y_range().start, chart.y_range().end);
    for &(x, text) in marks {
        // Dashed, in a colour no law has, so a mark is never read as data.
        let dash = (y1 - y0) / 80.0;
        chart.draw_series((0..40).map(|k| {
            let a = y0 + 2.0 * f64::from(k) * dash;
            PathElement::new(vec![(x, a), (x, a + dash)], MARK_COLOUR.stroke_width(1))
        }))?;
        chart.draw_series(std::iter::once(Text::new(
            text.to_string(),
            (x, y1),
            ("sans-serif", 11)
                .into_font()
                .color(&MARK_COLOUR)
                .pos(Pos::new(HPos::Left, VPos::Top)),
        )))?;
    }
    for (label, colour, pts, mark) in series {
        let (c, mark) = (*colour, *mark);
        let pairs = || pts.chunks_exact(2).map(|p| (p[0], p[1]));
        let anno =
            match mark {
                Mark::Line => {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
                }
                Mark::Dot => chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 2, c.mix(0.6).filled())))?,
                Mark::Segments => chart.draw_series(
                    pairs().map(|(a, b)| PathElement::new(vec![a, b], c.stroke_width(1))),
                )?,
                Mark::Fill => chart.draw_series(
                    pairs().map(|(a, b)| Rectangle::new([a, b], c.mix(FILL_ALPHA).filled())),
                )?,
                Mark::Cross => {
                    chart.draw_series(pts.iter().map(|p| Cross::new(*p, 5, c.stroke_width(2))))?
                }
                Mark::Square => chart.draw_series(pts.iter().map(|p| {
                    EmptyElement::at(*p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())
                }))?,
                Mark::Triangle => {
                    chart.draw_series(pts.iter().map(|p| TriangleMarker::new(*p, 6, c.filled())))?
                }
                Mark::Ring => {
                    chart.draw_series(pts.iter().map(|p| Circle::new(*p, 6, c.stroke_width(2))))?
                }
            };
        if !label.is_empty() {
            anno.label(*label).legend(move |(x, y)| match mark {
                Mark::Line | Mark::Segments => {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)).into_dyn()
                }
                Mark::Fill => Rectangle::new(
                    [(x, y - 5), (x + 16, y + 5)],
                    c.mix(FILL_ALPHA + 0.2).filled(),
                )
                .into_dyn(),
                Mark::Cross => Cross::new((x + 8, y), 5, c.stroke_width(2)).into_dyn(),
                Mark::Square => {
                    Rectangle::new([(x + 4, y - 4), (x + 12, y + 4)], c.filled()).into_dyn()
                }
                Mark::Triangle => TriangleMarker::new((x + 8, y), 6, c.filled()).into_dyn(),
                Mark::Dot => Circle::new((x + 8, y), 3, c.filled()).into_dyn(),
                Mark::Ring => Circle::new((x + 8, y), 5, c.stroke_width(2)).into_dyn(),
            });
        }
    }
    if let Some(legend_at) = legend_at
        && series.iter().any(|s| !s.0.is_empty())
    {
        chart
            .configure_series_labels()
            .position(legend_at)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}
