//! A tiny SVG writer for the plots of `check` and `workspace` (world y up, metres mapped to pixels).

use std::fmt::Write as _;

/// An SVG drawing of the world box [x0, x1] x [y0, y1].
pub struct Svg {
    body: String,
    x0: f64,
    y1: f64,
    scale: f64,
    w: f64,
    h: f64,
}

impl Svg {
    /// A drawing `width` pixels wide of the box, with a margin.
    pub fn new(x: (f64, f64), y: (f64, f64), width: f64) -> Svg {
        let scale = width / (x.1 - x.0).max(1e-9);
        let h = (y.1 - y.0) * scale;
        Svg { body: String::new(), x0: x.0, y1: y.1, scale, w: width, h }
    }

    /// Pixel coordinates of a world point.
    pub fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (20.0 + (x - self.x0) * self.scale, 20.0 + (self.y1 - y) * self.scale)
    }

    /// A filled cell of world size (dx, dy) centred on (x, y).
    pub fn cell(&mut self, x: f64, y: f64, dx: f64, dy: f64, fill: &str) {
        let (px, py) = self.px(x - dx / 2.0, y + dy / 2.0);
        let _ = writeln!(
            self.body,
            r#"<rect x="{px:.2}" y="{py:.2}" width="{:.2}" height="{:.2}" fill="{fill}"/>"#,
            dx * self.scale + 0.5,
            dy * self.scale + 0.5
        );
    }

    /// A polyline through world points.
    pub fn polyline(&mut self, pts: &[[f64; 2]], stroke: &str, width: f64) {
        let mut d = String::new();
        for p in pts {
            let (x, y) = self.px(p[0], p[1]);
            let _ = write!(d, "{x:.2},{y:.2} ");
        }
        let _ = writeln!(self.body, r#"<polyline points="{d}" fill="none" stroke="{stroke}" stroke-width="{width}"/>"#);
    }

    /// A dot.
    pub fn dot(&mut self, x: f64, y: f64, r: f64, fill: &str) {
        let (px, py) = self.px(x, y);
        let _ = writeln!(self.body, r#"<circle cx="{px:.2}" cy="{py:.2}" r="{r}" fill="{fill}"/>"#);
    }

    /// A label.
    pub fn text(&mut self, x: f64, y: f64, s: &str) {
        let (px, py) = self.px(x, y);
        let _ =
            writeln!(self.body, r#"<text x="{px:.2}" y="{py:.2}" font-family="sans-serif" font-size="12">{s}</text>"#);
    }

    /// The document.
    pub fn finish(self, title: &str) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {:.0} {:.0}\">\n<title>{title}</title>\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{}</svg>\n",
            self.w + 40.0,
            self.h + 40.0,
            self.w + 40.0,
            self.h + 40.0,
            self.body
        )
    }
}
