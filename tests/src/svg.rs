//! Reads back the SVG plots of `cdpr-cli` for tests.
//!
//! Texts, tick values, polylines and rectangles of plotters' SVG backend.

/// What a test reads back from an SVG plot.
#[derive(Debug, Default)]
pub struct Parsed {
    /// Every text element's content.
    pub texts: Vec<String>,
    /// Numeric right-aligned texts (y ticks).
    pub y_ticks: Vec<f64>,
    /// Numeric centred texts (x ticks).
    pub x_ticks: Vec<f64>,
    /// Every polyline: its stroke colour and its number of points.
    pub lines: Vec<(String, usize)>,
    /// Number of rect elements.
    pub rects: usize,
}

/// Parses an SVG document (it must be well-formed XML).
pub fn parse(svg: &str) -> Parsed {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    let mut p = Parsed::default();
    for n in doc.descendants() {
        match n.tag_name().name() {
            "text" => {
                let t: String = n.descendants().filter(|c| c.is_text()).filter_map(|c| c.text()).collect();
                let t = t.trim().to_string();
                if let Ok(v) = t.parse::<f64>() {
                    match n.attribute("text-anchor") {
                        Some("end") => p.y_ticks.push(v),
                        Some("middle") => p.x_ticks.push(v),
                        _ => {}
                    }
                }
                p.texts.push(t);
            }
            "polyline" => {
                let pts = n.attribute("points").unwrap_or("").split_whitespace().count();
                p.lines.push((n.attribute("stroke").unwrap_or("").to_string(), pts));
            }
            "rect" => p.rects += 1,
            _ => {}
        }
    }
    p
}

/// True when the values are equally spaced by 1, 2, 2.5 or 5 times a power of ten, each a
/// multiple of that step (to 1e-9 of the step: the labels are printed with six decimals).
pub fn round_ticks(v: &[f64]) -> bool {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup();
    if v.len() < 3 {
        return false;
    }
    let step = v[1] - v[0];
    let mantissa = step / 10f64.powf(step.log10().floor());
    let nice = [1.0, 2.0, 2.5, 5.0, 10.0].iter().any(|m| (mantissa - m).abs() < 1e-6);
    let even = v.windows(2).all(|w| ((w[1] - w[0]) - step).abs() < 1e-6 * step.max(1e-12));
    let on_grid = v.iter().all(|x| ((x / step) - (x / step).round()).abs() < 1e-6);
    nice && even && on_grid
}

impl Parsed {
    /// Whether some text element reads exactly `t`.
    pub fn has(&self, t: &str) -> bool {
        self.texts.iter().any(|x| x == t)
    }

    /// Polylines with at least `n` points (data series; axis and legend marks have two).
    pub fn long_lines(&self, n: usize) -> usize {
        self.lines.iter().filter(|l| l.1 >= n).count()
    }
}

/// Reads and parses an SVG file.
pub fn read(path: &std::path::Path) -> Parsed {
    parse(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_ticks_are_steps_of_one_two_or_five_on_their_grid() {
        assert!(round_ticks(&[0.0, 0.5, 1.0, 1.5]));
        assert!(round_ticks(&[-20.0, 0.0, 20.0, 40.0]));
        assert!(round_ticks(&[250.0, 500.0, 750.0]));
        // The old hand-written axes: five equal parts of the data range.
        assert!(!round_ticks(&[-18.0, -3.3966, 11.2068, 25.8102]));
        assert!(!round_ticks(&[0.3, 0.6, 0.9, 1.3]));
        assert!(!round_ticks(&[1.0, 2.0]));
    }
}
