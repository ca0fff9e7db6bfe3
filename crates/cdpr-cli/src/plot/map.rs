//! The workspace map of `workspace --svg` and `check --svg`.
//!
//! Capacity margin over the frame (mm axes, equal scale) with a colour bar in N, the infeasible region
//! in grey, the anchors, and a planned trajectory with its infeasible samples in red.

use plotters::prelude::*;

use super::{err, tick};

/// Grey of grid points whose margin is negative (the required wrench box cannot be balanced).
pub const INFEASIBLE: RGBColor = RGBColor(190, 190, 190);
/// Grey of grid points with no margin at all (singular structure matrix, or outside the frame).
pub const SINGULAR: RGBColor = RGBColor(235, 235, 235);
/// Colour of the trajectory where it is feasible.
pub const PATH_OK: RGBColor = RGBColor(255, 255, 255);
/// Colour of the trajectory's infeasible samples.
pub const PATH_BAD: RGBColor = RGBColor(230, 20, 20);

/// A trajectory drawn over the map.
#[derive(Clone, Debug)]
pub struct Overlay {
    /// Legend text (`circle`, the path file's name).
    pub name: String,
    /// Points (x, y), m.
    pub points: Vec<[f64; 2]>,
    /// Whether each point is wrench-feasible.
    pub feasible: Vec<bool>,
    /// A point to point out (the first failing sample of `check`) and its label.
    pub mark: Option<([f64; 2], String)>,
}

/// What the map shows. Lengths in m (drawn in mm), margins in N.
#[derive(Clone, Debug)]
pub struct Map<'a> {
    /// Title.
    pub title: String,
    /// Grid columns' x, m.
    pub xs: &'a [f64],
    /// Grid rows' y, m.
    pub ys: &'a [f64],
    /// Capacity margin, N, row-major (`iy * xs.len() + ix`); negative infeasible, `-inf` singular.
    pub margin: &'a [f64],
    /// Cable anchors A1-Am (x, y), m.
    pub anchors: Vec<[f64; 2]>,
    /// A planned trajectory, if any.
    pub overlay: Option<Overlay>,
}

/// Width of the colour bar and legend column, px.
const SIDE_W: u32 = 230;
/// Width of the map's plot area, px (the height follows from the frame at equal scale).
const PLOT_W: f64 = 620.0;

impl Map<'_> {
    /// The largest finite margin, N (the top of the colour bar); 1 N when no point is feasible, so that
    /// the empty map's bar still reads in newtons.
    pub fn best(&self) -> f64 {
        let best = self.margin.iter().copied().filter(|m| m.is_finite()).fold(0.0f64, f64::max);
        if best > 0.0 { best } else { 1.0 }
    }

    /// The map as an SVG document.
    pub fn svg(&self) -> anyhow::Result<String> {
        let (nx, ny) = (self.xs.len(), self.ys.len());
        anyhow::ensure!(nx >= 2 && ny >= 2 && self.margin.len() == nx * ny, "the grid needs at least 2 x 2 points");
        let mm = |v: f64| v * 1e3;
        let (dx, dy) = ((self.xs[1] - self.xs[0]) * 1e3, (self.ys[1] - self.ys[0]) * 1e3);
        let (x0, x1) = (mm(self.xs[0]) - dx, mm(self.xs[nx - 1]) + dx);
        let (y0, y1) = (mm(self.ys[0]) - dy, mm(self.ys[ny - 1]) + dy);
        // Equal scale: the plot area's height follows from its width.
        let plot_h = PLOT_W * (y1 - y0) / (x1 - x0);
        let (left, bottom, top, margin) = (70u32, 50u32, 40u32, 10u32);
        let map_w = PLOT_W as u32 + left + 2 * margin;
        let h = plot_h as u32 + bottom + top + 2 * margin;
        let best = self.best();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (map_w + SIDE_W, h.max(420))).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let (area, side) = root.split_horizontally(map_w);
            let mut chart = ChartBuilder::on(&area)
                .caption(&self.title, ("sans-serif", 17))
                .margin(margin)
                .x_label_area_size(bottom)
                .y_label_area_size(left)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x [mm]")
                .y_desc("y [mm]")
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(self.ys.iter().enumerate().flat_map(|(iy, &y)| {
                    self.xs.iter().enumerate().map(move |(ix, &x)| {
                        let m = self.margin[iy * nx + ix];
                        let fill = colour(m, best);
                        let (cx, cy) = (x * 1e3, y * 1e3);
                        Rectangle::new(
                            [(cx - dx / 2.0, cy - dy / 2.0), (cx + dx / 2.0, cy + dy / 2.0)],
                            ShapeStyle::from(fill).filled(),
                        )
                    })
                }))
                .map_err(err)?;
            // The frame: the anchors joined in order.
            let mut outline: Vec<(f64, f64)> = self.anchors.iter().map(|a| (mm(a[0]), mm(a[1]))).collect();
            if let Some(&first) = outline.first() {
                outline.push(first);
            }
            chart.draw_series(LineSeries::new(outline, ShapeStyle::from(BLACK).stroke_width(1))).map_err(err)?;
            if let Some(o) = &self.overlay {
                let pts: Vec<(f64, f64)> = o.points.iter().map(|p| (mm(p[0]), mm(p[1]))).collect();
                // A black casing under the white line keeps it visible on the yellow end of the scale.
                chart
                    .draw_series(LineSeries::new(pts.clone(), ShapeStyle::from(BLACK).stroke_width(4)))
                    .map_err(err)?;
                chart
                    .draw_series(LineSeries::new(pts.clone(), ShapeStyle::from(PATH_OK).stroke_width(2)))
                    .map_err(err)?;
                for run in bad_runs(&o.feasible) {
                    let seg: Vec<(f64, f64)> = pts[run].to_vec();
                    if seg.len() == 1 {
                        chart.draw_series([Circle::new(seg[0], 3, PATH_BAD.filled())]).map_err(err)?;
                    } else {
                        chart
                            .draw_series(LineSeries::new(seg, ShapeStyle::from(PATH_BAD).stroke_width(4)))
                            .map_err(err)?;
                    }
                }
            }
            if let Some((p, label)) = self.overlay.as_ref().and_then(|o| o.mark.as_ref()) {
                let p = (mm(p[0]), mm(p[1]));
                chart
                    .draw_series([EmptyElement::at(p)
                        + Circle::new((0, 0), 6, ShapeStyle::from(PATH_BAD).stroke_width(2))
                        + Text::new(label.clone(), (9, -7), ("sans-serif", 14))])
                    .map_err(err)?;
            }
            for (i, a) in self.anchors.iter().enumerate() {
                // A spatial robot's anchors above one another share a point of the map: one label
                // names them all, at the first.
                let same = |b: &[f64; 2]| (b[0] - a[0]).abs() < 1e-9 && (b[1] - a[1]).abs() < 1e-9;
                if self.anchors[..i].iter().any(same) {
                    continue;
                }
                let names: Vec<String> = self
                    .anchors
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| same(b))
                    .map(|(k, _)| format!("A{}", k + 1))
                    .collect();
                let label = names.join("/");
                let p = (mm(a[0]), mm(a[1]));
                chart.draw_series([Circle::new(p, 5, BLACK.filled())]).map_err(err)?;
                // Labels inside the frame, towards the map's centre, so that they stay on the map.
                let width = 10 * label.len() as i32;
                let (cx, cy) = (mid(self.xs), mid(self.ys));
                let (hx, vy) = (if a[0] > cx { -8 - width } else { 8 }, if a[1] > cy { 6 } else { -20 });
                chart
                    .draw_series([EmptyElement::at(p) + Text::new(label, (hx, vy), ("sans-serif", 16))])
                    .map_err(err)?;
            }
            self.side(&side, best)?;
            root.present().map_err(err)?;
        }
        Ok(out)
    }

    /// The colour bar (margin, N) above the legend.
    fn side(&self, side: &DrawingArea<SVGBackend, plotters::coord::Shift>, best: f64) -> anyhow::Result<()> {
        let mut entries = vec![(Swatch::Square(INFEASIBLE), "infeasible (margin < 0)".to_string())];
        if self.margin.iter().any(|m| !m.is_finite()) {
            entries.push((Swatch::Square(SINGULAR), "singular / outside".to_string()));
        }
        entries.push((Swatch::Dot, format!("anchors A1-A{}", self.anchors.len())));
        if let Some(o) = &self.overlay {
            let bad = o.feasible.iter().filter(|f| !**f).count();
            entries.push((Swatch::Line(PATH_OK, 2), format!("{} (planned)", o.name)));
            entries.push((Swatch::Line(PATH_BAD, 4), format!("infeasible: {bad} of {} points", o.feasible.len())));
        }
        let legend_h = 22 * entries.len() as u32 + 30;
        let h = side.dim_in_pixel().1;
        let (bar_area, legend) = side.split_vertically(h.saturating_sub(legend_h));
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_top(40)
            .margin_bottom(10)
            .margin_right(150)
            .margin_left(10)
            .y_label_area_size(50)
            // The bar starts a little right of the axis so that the tick labels keep clear of it.
            .build_cartesian_2d(-0.2..1.0, 0.0..best)
            .map_err(err)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("capacity margin [N]")
            .y_labels(8)
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let steps = 100;
        bar.draw_series((0..steps).map(|k| {
            let (a, b) = (best * k as f64 / steps as f64, best * (k + 1) as f64 / steps as f64);
            Rectangle::new([(0.0, a), (1.0, b)], ShapeStyle::from(colour((a + b) / 2.0, best)).filled())
        }))
        .map_err(err)?;
        for (k, (swatch, text)) in entries.iter().enumerate() {
            let y = 24 + 22 * k as i32;
            match *swatch {
                Swatch::Square(c) => legend
                    .draw(&Rectangle::new([(12, y - 7), (30, y + 7)], ShapeStyle::from(c).filled()))
                    .map_err(err)?,
                Swatch::Dot => legend.draw(&Circle::new((21, y), 5, BLACK.filled())).map_err(err)?,
                Swatch::Line(c, w) => {
                    let line = vec![(10, y), (32, y)];
                    legend
                        .draw(&PathElement::new(line.clone(), ShapeStyle::from(BLACK).stroke_width(w + 2)))
                        .map_err(err)?;
                    legend.draw(&PathElement::new(line, ShapeStyle::from(c).stroke_width(w))).map_err(err)?;
                }
            }
            legend.draw(&Text::new(text.clone(), (40, y - 7), ("sans-serif", 14))).map_err(err)?;
        }
        Ok(())
    }
}

/// A legend entry's mark.
enum Swatch {
    Square(RGBColor),
    Dot,
    Line(RGBColor, u32),
}

/// The middle of a grid's coordinates (0 for an empty one).
fn mid(v: &[f64]) -> f64 {
    match (v.first(), v.last()) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        _ => 0.0,
    }
}

/// Viridis by margin for feasible points (0 dark, `best` yellow), grey otherwise.
fn colour(m: f64, best: f64) -> RGBColor {
    if m >= 0.0 {
        ViridisRGB::get_color_normalized(m.min(best), 0.0, best)
    } else if m.is_finite() {
        INFEASIBLE
    } else {
        SINGULAR
    }
}

/// Index ranges of consecutive infeasible samples, each widened by one sample on either side so that
/// a short arc is drawn as a line from its feasible neighbours.
fn bad_runs(feasible: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < feasible.len() {
        if feasible[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < feasible.len() && !feasible[k] {
            k += 1;
        }
        out.push(start.saturating_sub(1)..(k + 1).min(feasible.len()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_e2e::svg::{parse, round_ticks};

    #[test]
    fn the_map_has_axes_in_mm_a_colour_bar_the_anchors_and_the_infeasible_arc() {
        let xs: Vec<f64> = (0..11).map(|i| -0.5 + 0.1 * i as f64).collect();
        let ys = xs.clone();
        let margin: Vec<f64> = ys.iter().flat_map(|&y| xs.iter().map(move |&x| 3.0 - 10.0 * (x * x + y * y))).collect();
        let pts: Vec<[f64; 2]> =
            (0..=100).map(|k| [0.45 * (k as f64 / 16.0).cos(), 0.45 * (k as f64 / 16.0).sin()]).collect();
        let feasible: Vec<bool> = (0..=100).map(|k| !(40..50).contains(&k)).collect();
        let map = Map {
            title: "workspace".into(),
            xs: &xs,
            ys: &ys,
            margin: &margin,
            anchors: vec![[0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]],
            overlay: Some(Overlay {
                name: "circle".into(),
                points: pts,
                feasible,
                mark: Some(([0.1, 0.2], "here".into())),
            }),
        };
        let p = parse(&map.svg().unwrap());
        for t in [
            "x [mm]",
            "y [mm]",
            "capacity margin [N]",
            "A1",
            "A4",
            "infeasible (margin < 0)",
            "circle (planned)",
            "here",
        ] {
            assert!(p.texts.iter().any(|x| x == t), "{t} missing in {:?}", p.texts);
        }
        assert!(p.texts.iter().any(|x| x == "infeasible: 10 of 101 points"), "{:?}", p.texts);
        // The map's x ticks and the colour bar's and map's y ticks are round (the bar reaches 3 N).
        assert!(round_ticks(&p.x_ticks), "{:?}", p.x_ticks);
        assert!(p.y_ticks.iter().any(|&v| v == 3.0 || v == 2.5), "{:?}", p.y_ticks);
        // 121 cells and 100 colour-bar steps, plus backgrounds and legend squares.
        assert!(p.rects >= 221, "{}", p.rects);
        // The path (casing, line) and one red arc of 10 samples plus its two neighbours.
        assert_eq!(p.lines.iter().filter(|l| l.1 == 101).count(), 2, "{:?}", p.lines);
        assert_eq!(p.lines.iter().filter(|l| l.1 == 12).count(), 1, "{:?}", p.lines);
    }

    #[test]
    fn runs_of_infeasible_samples_take_their_neighbours() {
        let f = [true, false, false, true, true, false];
        assert_eq!(bad_runs(&f), vec![0..4, 4..6]);
        assert!(bad_runs(&[true; 4]).is_empty());
    }
}
