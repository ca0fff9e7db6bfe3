//! Plots shared by `simulate`, `workspace` and `report`, drawn with `plotters` into SVG strings.
//!
//! A [`Figure`] is a grid of line-chart [`Panel`]s under one title; every panel has axis labels with
//! units, ticks on round values (plotters' tick choice, printed without float noise), a legend beside
//! the plot area and its limits ([`Limit`]) drawn as dashed lines. The workspace map is in [`map`].

pub mod map;

use plotters::coord::Shift;
use plotters::prelude::*;

/// Colours of cables 1-4 (and of other series, in order): the tab10 palette.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Width of the legend column to the right of each panel, px.
const LEGEND_W: u32 = 170;
/// Height of the figure's title band, px.
const TITLE_H: u32 = 36;

/// One line of a panel.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) in the panel's units; non-finite points break the line.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub colour: RGBColor,
    /// Stroke width, px.
    pub width: u32,
}

impl Series {
    /// A line of width 1 px.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, colour: RGBColor) -> Series {
        Series { name: name.into(), points, colour, width: 1 }
    }

    /// The same line, `width` px wide.
    pub fn width(mut self, width: u32) -> Series {
        self.width = width;
        self
    }
}

/// A horizontal reference line (a limit, or zero on an error plot), drawn dashed across the panel.
#[derive(Clone, Debug)]
pub struct Limit {
    /// Legend text, with the value and unit (`f_max = 20 N`).
    pub name: String,
    /// y value in the panel's units.
    pub value: f64,
    /// Line colour.
    pub colour: RGBColor,
}

/// One chart of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Caption above the plot area (may be empty when the figure has one panel).
    pub caption: String,
    /// x-axis label with its unit.
    pub x_label: String,
    /// y-axis label with its unit.
    pub y_label: String,
    /// The data lines.
    pub series: Vec<Series>,
    /// The reference lines (always inside the y range).
    pub limits: Vec<Limit>,
}

/// Panels in a grid under one title.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Title of the whole figure.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel (plot plus legend), px.
    pub panel_size: (u32, u32),
}

impl Figure {
    /// A figure of one panel, 760 x 420 px.
    pub fn single(title: impl Into<String>, panel: Panel) -> Figure {
        Figure { title: title.into(), panels: vec![panel], columns: 1, panel_size: (760, 420) }
    }

    /// The figure as an SVG document.
    pub fn svg(&self) -> anyhow::Result<String> {
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns).max(1);
        let size = (self.panel_size.0 * columns as u32, self.panel_size.1 * rows as u32 + TITLE_H);
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let (top, body) = root.split_vertically(TITLE_H);
            top.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
            let cells = body.split_evenly((rows, columns));
            for (panel, area) in self.panels.iter().zip(cells.iter()) {
                draw_panel(area, panel)?;
            }
            root.present().map_err(err)?;
        }
        Ok(out)
    }
}

/// Error of a plotters drawing (it holds no reference to the backend once formatted).
fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing the plot: {e:?}")
}

/// Tick text of a round value: no float noise (`0.30000000000000004` is `0.3`), no `-0`.
pub fn tick(v: f64) -> String {
    let s = format!("{:.6}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// Limit lines for a per-cable limit (`values` in the panel's units): one line when the cables share
/// it (`f_max = 20 N`), else one per cable in the cable's colour (`f_max 2 = 18 N`).
pub fn cable_limits(name: &str, unit: &str, values: &[f64], colour: RGBColor) -> Vec<Limit> {
    let same = values.windows(2).all(|w| (w[0] - w[1]).abs() <= 1e-9 * w[0].abs().max(1.0));
    if same {
        values
            .first()
            .map(|&v| Limit { name: format!("{name} = {} {unit}", tick(v)), value: v, colour })
            .into_iter()
            .collect()
    } else {
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| Limit {
                name: format!("{name} {} = {} {unit}", i + 1, tick(v)),
                value: v,
                colour: PALETTE[i % 8],
            })
            .collect()
    }
}

/// The range of `values` and `extra` with a 5 % margin each side; a constant set gets 10 % of its
/// value each side (one unit about 0), an empty one 0..1.
pub fn range(values: impl Iterator<Item = f64>, extra: &[f64]) -> (f64, f64) {
    let (lo, hi) = values
        .chain(extra.iter().copied())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // A series that is constant up to float noise (a simulated clock's period) gets a range of 10 %
    // about its value, so that the ticks stay distinct at six decimals.
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= 1e-6 * scale || hi <= lo {
        let c = (lo + hi) / 2.0;
        let half = if c.abs() > 0.0 { 0.1 * c.abs() } else { 0.5 };
        return (c - half, c + half);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The runs of finite points of a series (a NaN or infinity ends a run).
fn runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            out.last_mut().expect("never empty").push((x, y));
        } else if !out.last().expect("never empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// Every `step`-th index of `0..n` so that about `max` remain, and the last one.
pub fn decimate(n: usize, max: usize) -> Vec<usize> {
    let step = (n / max.max(1)).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

fn draw_panel(area: &DrawingArea<SVGBackend, Shift>, p: &Panel) -> anyhow::Result<()> {
    let (w, _) = area.dim_in_pixel();
    let (plot, legend) = area.split_horizontally(w.saturating_sub(LEGEND_W));
    let (x0, x1) = {
        let (lo, hi) = range(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)), &[]);
        // x is a sweep (angle, time): no margin, the data reach the frame.
        let pad = (hi - lo) / 1.1 * 0.05;
        (lo + pad, hi - pad)
    };
    let limits: Vec<f64> = p.limits.iter().map(|l| l.value).collect();
    let (y0, y1) = range(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)), &limits);
    let mut builder = ChartBuilder::on(&plot);
    if !p.caption.is_empty() {
        builder.caption(&p.caption, ("sans-serif", 15));
    }
    let mut chart = builder
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .x_labels(10)
        .y_labels(10)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    for l in &p.limits {
        let style = ShapeStyle::from(l.colour).stroke_width(1);
        chart.draw_series(DashedLineSeries::new([(x0, l.value), (x1, l.value)], 6, 4, style)).map_err(err)?;
    }
    for s in &p.series {
        let style = ShapeStyle::from(s.colour).stroke_width(s.width);
        for run in runs(&s.points) {
            chart.draw_series(LineSeries::new(run, style)).map_err(err)?;
        }
    }
    // The legend beside the plot, so that it never hides data.
    let entries = p
        .series
        .iter()
        .map(|s| (s.name.as_str(), s.colour, s.width, false))
        .chain(p.limits.iter().map(|l| (l.name.as_str(), l.colour, 1, true)));
    for (k, (name, colour, width, dashed)) in entries.enumerate() {
        let y = 40 + 20 * k as i32;
        let style = ShapeStyle::from(colour).stroke_width(width.max(2));
        if dashed {
            legend.draw(&PathElement::new(vec![(4, y), (11, y)], style)).map_err(err)?;
            legend.draw(&PathElement::new(vec![(17, y), (24, y)], style)).map_err(err)?;
        } else {
            legend.draw(&PathElement::new(vec![(4, y), (24, y)], style)).map_err(err)?;
        }
        legend.draw(&Text::new(name.to_string(), (30, y - 7), ("sans-serif", 14))).map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_e2e::svg::{parse, round_ticks};

    fn panel() -> Panel {
        let xs: Vec<f64> = (0..=360).map(f64::from).collect();
        Panel {
            caption: String::new(),
            x_label: "s [deg]".into(),
            y_label: "F [N]".into(),
            series: vec![
                Series::new("cable 1", xs.iter().map(|&x| (x, 14.6034 + x.to_radians().sin())).collect(), PALETTE[0]),
                Series::new("cable 2", xs.iter().map(|&x| (x, 3.0 + 0.01 * x)).collect(), PALETTE[1]),
            ],
            limits: vec![
                Limit { name: "f_min = 1 N".into(), value: 1.0, colour: BLACK },
                Limit { name: "f_max = 20 N".into(), value: 20.0, colour: BLACK },
            ],
        }
    }

    #[test]
    fn a_line_chart_has_its_title_labels_round_ticks_legend_and_limits() {
        let svg = Figure::single("Fig. 6: tensions", panel()).svg().unwrap();
        let p = parse(&svg);
        for t in ["Fig. 6: tensions", "s [deg]", "F [N]", "cable 1", "cable 2", "f_min = 1 N", "f_max = 20 N"] {
            assert!(p.texts.iter().any(|x| x == t), "{t} missing in {:?}", p.texts);
        }
        assert!(round_ticks(&p.y_ticks), "y ticks {:?}", p.y_ticks);
        assert!(round_ticks(&p.x_ticks), "x ticks {:?}", p.x_ticks);
        // The y range holds the limit at 20 N (the data reach 15.6 N only).
        assert!(p.y_ticks.iter().any(|&v| v >= 20.0), "{:?}", p.y_ticks);
        // One polyline of 361 points per series.
        assert_eq!(p.lines.iter().filter(|l| l.1 == 361).count(), 2, "{:?}", p.lines);
    }

    #[test]
    fn a_nan_breaks_a_line_into_two() {
        let mut pl = panel();
        pl.series[1].points[100].1 = f64::NAN;
        let p = parse(&Figure::single("t", pl).svg().unwrap());
        assert!(p.lines.iter().any(|l| l.1 == 100) && p.lines.iter().any(|l| l.1 == 260), "{:?}", p.lines);
    }

    #[test]
    fn ticks_print_without_float_noise() {
        assert_eq!(tick(0.1 + 0.2), "0.3");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(-18.0), "-18");
        assert_eq!(tick(2.5), "2.5");
    }

    #[test]
    fn shared_limits_make_one_line_and_distinct_ones_one_per_cable() {
        let one = cable_limits("f_max", "N", &[20.0; 4], BLACK);
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].name, "f_max = 20 N");
        let four = cable_limits("L_max", "mm", &[1850.0, 1850.0, 1800.0, 1850.0], BLACK);
        assert_eq!(four.len(), 4);
        assert_eq!(four[2].name, "L_max 3 = 1800 mm");
    }

    #[test]
    fn a_constant_series_gets_a_range_of_ten_percent() {
        let (lo, hi) = range([5.0, 5.0 + 1e-12, 5.0 - 1e-12].into_iter(), &[]);
        assert!((lo - 4.5).abs() < 1e-9 && (hi - 5.5).abs() < 1e-9, "{lo} {hi}");
        assert_eq!(range([0.0].into_iter(), &[]), (-0.5, 0.5));
        assert_eq!(range(std::iter::empty(), &[]), (0.0, 1.0));
        let (lo, hi) = range([1.0, 3.0].into_iter(), &[0.0]);
        assert!((lo + 0.15).abs() < 1e-12 && (hi - 3.15).abs() < 1e-12);
    }

    #[test]
    fn decimation_keeps_the_last_sample() {
        let d = decimate(10_001, 2000);
        assert_eq!(d.first(), Some(&0));
        assert_eq!(d.last(), Some(&10_000));
        assert!(d.len() <= 2002);
    }
}
