//! (std) Paths from SVG path data (the `d` attribute), flattened to a polyline within a tolerance.
//!
//! The seed's prototype curve was drawn in CAD (section 4.2, Fig. 7); CAD tools export it as SVG.
//! All commands are read: `M L H V C S Q T A Z` and their relative forms. Curves and arcs become chords
//! whose distance from the curve is at most the tolerance. The robot draws one continuous path, so a
//! second subpath (a moveto away from the pen's position after drawing) is an error. Errors name the
//! command letter and its index, counted from 1 among the command letters of the data.

use super::error::ParseError;
use super::polyline::OwnedPolyline;
use crate::math::{acos, atan2, cos, sin, sqrt};

/// How SVG user units map to the robot's plane: `x_m = scale * x + offset[0]`,
/// `y_m = scale * (-y if flip_y else y) + offset[1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvgOptions {
    /// Metres per SVG user unit (1e-3 when the drawing is in mm).
    pub scale: f64,
    /// Offset added after scaling, m.
    pub offset: [f64; 2],
    /// Flip the y axis: SVG's y points down, the robot's up. Default true, so that the robot draws
    /// what the screen shows.
    pub flip_y: bool,
    /// Largest distance between a curve and its chords, m.
    pub tolerance: f64,
}

impl Default for SvgOptions {
    /// Millimetre drawing, no offset, y flipped, 0.05 mm tolerance (below the SM30's 0.024 mm step on
    /// a 32 mm drum times a few, and far below the seed's 0.1 mm accuracy claim).
    fn default() -> Self {
        SvgOptions { scale: 1e-3, offset: [0.0, 0.0], flip_y: true, tolerance: 5e-5 }
    }
}

/// Most chords per curve segment, so that a tiny tolerance cannot exhaust memory.
const MAX_CHORDS: usize = 100_000;

struct Lexer<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Lexer<'_> {
    fn skip_separators(&mut self) {
        while self.pos < self.b.len() && matches!(self.b[self.pos], b' ' | b'\t' | b'\n' | b'\r' | b'\x0c' | b',') {
            self.pos += 1;
        }
    }

    fn at_end(&mut self) -> bool {
        self.skip_separators();
        self.pos >= self.b.len()
    }

    /// The next command letter, if the next token is one (consumed).
    fn command(&mut self) -> Option<char> {
        self.skip_separators();
        let c = *self.b.get(self.pos)?;
        // 'e'/'E' only occur inside numbers, and numbers never start with a letter.
        if c.is_ascii_alphabetic() {
            self.pos += 1;
            Some(c as char)
        } else {
            None
        }
    }

    /// True if a number (or flag) follows.
    fn number_follows(&mut self) -> bool {
        self.skip_separators();
        matches!(self.b.get(self.pos), Some(c) if c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.'))
    }

    /// A number in SVG's grammar: sign, digits, optional fraction, optional exponent; "1.5.5" is two.
    fn number(&mut self) -> Option<f64> {
        self.skip_separators();
        let start = self.pos;
        let b = self.b;
        let mut i = self.pos;
        if i < b.len() && matches!(b[i], b'+' | b'-') {
            i += 1;
        }
        let digits = |i: &mut usize| {
            let s = *i;
            while *i < b.len() && b[*i].is_ascii_digit() {
                *i += 1;
            }
            *i > s
        };
        let int = digits(&mut i);
        let mut frac = false;
        if i < b.len() && b[i] == b'.' {
            i += 1;
            frac = digits(&mut i);
        }
        if !int && !frac {
            return None;
        }
        if i < b.len() && matches!(b[i], b'e' | b'E') {
            let mut j = i + 1;
            if j < b.len() && matches!(b[j], b'+' | b'-') {
                j += 1;
            }
            if digits(&mut j) {
                i = j;
            }
        }
        let v: f64 = core::str::from_utf8(&b[start..i]).ok()?.parse().ok()?;
        self.pos = i;
        v.is_finite().then_some(v)
    }

    /// An arc flag: a single '0' or '1', which may be followed directly by the next number.
    fn flag(&mut self) -> Option<bool> {
        self.skip_separators();
        let f = match self.b.get(self.pos)? {
            b'0' => false,
            b'1' => true,
            _ => return None,
        };
        self.pos += 1;
        Some(f)
    }
}

type P2 = [f64; 2];

fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}

fn dist(a: P2, b: P2) -> f64 {
    sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]))
}

/// Chords for a curve whose second derivative (per unit parameter) is at most `d2max`: uniform
/// subdivision into n pieces deviates at most d2max / (8 n^2) from the curve.
fn chords(d2max: f64, tol: f64) -> usize {
    ((crate::math::ceil(sqrt(d2max / (8.0 * tol)))) as usize).clamp(1, MAX_CHORDS)
}

fn cubic(out: &mut Vec<P2>, p0: P2, p1: P2, p2: P2, p3: P2, tol: f64) {
    // |B''| <= 6 max(|p0 - 2 p1 + p2|, |p1 - 2 p2 + p3|).
    let dd = |a: P2, b: P2, c: P2| sqrt((a[0] - 2.0 * b[0] + c[0]).powi(2) + (a[1] - 2.0 * b[1] + c[1]).powi(2));
    let n = chords(6.0 * dd(p0, p1, p2).max(dd(p1, p2, p3)), tol);
    for k in 1..=n {
        let t = k as f64 / n as f64;
        let u = 1.0 - t;
        let (a, b, c, d) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
        out.push(if k == n {
            p3
        } else {
            [a * p0[0] + b * p1[0] + c * p2[0] + d * p3[0], a * p0[1] + b * p1[1] + c * p2[1] + d * p3[1]]
        });
    }
}

fn quad(out: &mut Vec<P2>, p0: P2, p1: P2, p2: P2, tol: f64) {
    // B'' = 2 (p0 - 2 p1 + p2), constant.
    let dd = sqrt((p0[0] - 2.0 * p1[0] + p2[0]).powi(2) + (p0[1] - 2.0 * p1[1] + p2[1]).powi(2));
    let n = chords(2.0 * dd, tol);
    for k in 1..=n {
        let t = k as f64 / n as f64;
        let u = 1.0 - t;
        let (a, b, c) = (u * u, 2.0 * u * t, t * t);
        out.push(if k == n { p2 } else { [a * p0[0] + b * p1[0] + c * p2[0], a * p0[1] + b * p1[1] + c * p2[1]] });
    }
}

/// Elliptical arc from p1 to p2 (SVG implementation notes, endpoint to centre parameterisation).
#[allow(clippy::too_many_arguments)]
fn arc(out: &mut Vec<P2>, p1: P2, mut rx: f64, mut ry: f64, rot_deg: f64, large: bool, sweep: bool, p2: P2, tol: f64) {
    if dist(p1, p2) == 0.0 {
        return; // the spec omits an arc whose ends coincide
    }
    rx = rx.abs();
    ry = ry.abs();
    if rx == 0.0 || ry == 0.0 {
        out.push(p2); // the spec treats it as a straight line
        return;
    }
    let phi = rot_deg.to_radians();
    let (sp, cp) = (sin(phi), cos(phi));
    let (hx, hy) = ((p1[0] - p2[0]) * 0.5, (p1[1] - p2[1]) * 0.5);
    let (x1, y1) = (cp * hx + sp * hy, -sp * hx + cp * hy);
    // Radii too small to join the ends are scaled up until they just do.
    let lambda = x1 * x1 / (rx * rx) + y1 * y1 / (ry * ry);
    if lambda > 1.0 {
        let k = sqrt(lambda);
        rx *= k;
        ry *= k;
    }
    let num = rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1;
    let den = rx * rx * y1 * y1 + ry * ry * x1 * x1;
    let mut coef = sqrt((num / den).max(0.0));
    if large == sweep {
        coef = -coef;
    }
    let (cx1, cy1) = (coef * rx * y1 / ry, -coef * ry * x1 / rx);
    let (cx, cy) = (cp * cx1 - sp * cy1 + (p1[0] + p2[0]) * 0.5, sp * cx1 + cp * cy1 + (p1[1] + p2[1]) * 0.5);
    let angle = |ux: f64, uy: f64, vx: f64, vy: f64| atan2(ux * vy - uy * vx, ux * vx + uy * vy);
    let (ux, uy) = ((x1 - cx1) / rx, (y1 - cy1) / ry);
    let (vx, vy) = ((-x1 - cx1) / rx, (-y1 - cy1) / ry);
    let theta1 = angle(1.0, 0.0, ux, uy);
    let mut dtheta = angle(ux, uy, vx, vy);
    let tau = 2.0 * core::f64::consts::PI;
    if !sweep && dtheta > 0.0 {
        dtheta -= tau;
    } else if sweep && dtheta < 0.0 {
        dtheta += tau;
    }
    // A chord spanning angle d on radius r deviates r (1 - cos(d/2)); the larger radius bounds it.
    let r = rx.max(ry);
    let dmax = if tol < r { 2.0 * acos(1.0 - tol / r) } else { core::f64::consts::FRAC_PI_2 };
    let n = (crate::math::ceil(dtheta.abs() / dmax) as usize).clamp(1, MAX_CHORDS);
    for k in 1..=n {
        if k == n {
            out.push(p2);
        } else {
            let th = theta1 + dtheta * k as f64 / n as f64;
            let (st, ct) = (sin(th), cos(th));
            out.push([cx + rx * cp * ct - ry * sp * st, cy + rx * sp * ct + ry * cp * st]);
        }
    }
}

/// Parses SVG path data `data` into points in the robot's plane (m), curves flattened within
/// `options.tolerance`. Consecutive duplicates are kept (the polyline skips zero-length segments).
pub fn parse_path(data: &str, options: &SvgOptions) -> Result<Vec<[f64; 2]>, ParseError> {
    let bad = |index: usize, command: char, reason: &str| ParseError::Svg { index, command, reason: reason.into() };
    if !(options.scale.is_finite() && options.scale > 0.0) {
        return Err(bad(0, '?', "the scale must be a positive number of metres per user unit"));
    }
    let offset_ok = options.offset.iter().all(|v| v.is_finite());
    if !(options.tolerance.is_finite() && options.tolerance > 0.0 && offset_ok) {
        return Err(bad(0, '?', "the tolerance must be positive and the offset finite"));
    }
    let tol = options.tolerance / options.scale;
    let mut lx = Lexer { b: data.as_bytes(), pos: 0 };
    let mut pts: Vec<P2> = Vec::new();
    let (mut cur, mut start) = ([0.0, 0.0], [0.0, 0.0]);
    // The previous segment's second control point, for the reflections of S/s and T/t.
    let (mut last_cubic, mut last_quad): (Option<P2>, Option<P2>) = (None, None);
    let (mut index, mut cmd) = (0usize, '?');
    while !lx.at_end() {
        if let Some(c) = lx.command() {
            index += 1;
            cmd = c;
        } else if cmd == '?' {
            return Err(bad(0, '?', "path data must start with a command (M or m)"));
        } else if matches!(cmd, 'Z' | 'z') {
            return Err(bad(index, cmd, "numbers after a closepath"));
        }
        if pts.is_empty() && !matches!(cmd, 'M' | 'm') {
            return Err(bad(index, cmd, "path data must start with a moveto (M or m)"));
        }
        let rel = cmd.is_ascii_lowercase();
        let base = if rel { cur } else { [0.0, 0.0] };
        let mut num = |what: &str| lx.number().ok_or_else(|| bad(index, cmd, &format!("expected a number ({what})")));
        let (mut cubic_ctrl, mut quad_ctrl) = (None, None);
        match cmd.to_ascii_uppercase() {
            'M' => {
                let p = add(base, [num("x")?, num("y")?]);
                if pts.len() > 1 && dist(p, cur) > 0.0 {
                    return Err(bad(
                        index,
                        cmd,
                        "a second subpath starts here; the robot draws one continuous path, so join or split the subpaths",
                    ));
                }
                if pts.len() <= 1 {
                    pts.clear();
                    pts.push(p);
                }
                cur = p;
                start = p;
                // Further pairs after a moveto are lineto's of the same kind (SVG 1.1, 8.3.2).
                cmd = if rel { 'l' } else { 'L' };
            }
            'L' => {
                cur = add(base, [num("x")?, num("y")?]);
                pts.push(cur);
            }
            'H' => {
                cur = [num("x")? + base[0], cur[1]];
                pts.push(cur);
            }
            'V' => {
                cur = [cur[0], num("y")? + base[1]];
                pts.push(cur);
            }
            'C' | 'S' => {
                let c1 = if cmd.eq_ignore_ascii_case(&'C') {
                    add(base, [num("x1")?, num("y1")?])
                } else {
                    // Reflection of the previous cubic's second control point, or the current point.
                    last_cubic.map_or(cur, |c: P2| [2.0 * cur[0] - c[0], 2.0 * cur[1] - c[1]])
                };
                let c2 = add(base, [num("x2")?, num("y2")?]);
                let p = add(base, [num("x")?, num("y")?]);
                cubic(&mut pts, cur, c1, c2, p, tol);
                cubic_ctrl = Some(c2);
                cur = p;
            }
            'Q' | 'T' => {
                let c1 = if cmd.eq_ignore_ascii_case(&'Q') {
                    add(base, [num("x1")?, num("y1")?])
                } else {
                    last_quad.map_or(cur, |c: P2| [2.0 * cur[0] - c[0], 2.0 * cur[1] - c[1]])
                };
                let p = add(base, [num("x")?, num("y")?]);
                quad(&mut pts, cur, c1, p, tol);
                quad_ctrl = Some(c1);
                cur = p;
            }
            'A' => {
                let (rx, ry, rot) = (num("rx")?, num("ry")?, num("x-axis-rotation")?);
                let large = lx.flag().ok_or_else(|| bad(index, cmd, "expected a flag 0 or 1 (large-arc-flag)"))?;
                let sweep = lx.flag().ok_or_else(|| bad(index, cmd, "expected a flag 0 or 1 (sweep-flag)"))?;
                let mut num =
                    |what: &str| lx.number().ok_or_else(|| bad(index, cmd, &format!("expected a number ({what})")));
                let p = add(base, [num("x")?, num("y")?]);
                arc(&mut pts, cur, rx, ry, rot, large, sweep, p, tol);
                cur = p;
            }
            'Z' => {
                if dist(cur, start) > 0.0 {
                    pts.push(start);
                }
                cur = start;
            }
            _ => return Err(bad(index, cmd, "unknown path command")),
        }
        last_cubic = cubic_ctrl;
        last_quad = quad_ctrl;
        // After a command's arguments, anything but a number or a new command is an error.
        if !lx.at_end() && !lx.number_follows() && lx.b.get(lx.pos).is_some_and(|c| !c.is_ascii_alphabetic()) {
            return Err(bad(index, cmd, "unexpected character after the arguments"));
        }
    }
    let sy = if options.flip_y { -options.scale } else { options.scale };
    Ok(pts.iter().map(|p| [options.scale * p[0] + options.offset[0], sy * p[1] + options.offset[1]]).collect())
}

/// The path data (`d` attribute) of the first `<path>` element of an SVG document, or `None` if it has
/// none. Text that does not look like a document (no `<`) is returned as it is, taken to be path data.
pub fn path_data(document: &str) -> Option<&str> {
    if !document.contains('<') {
        return Some(document);
    }
    let mut rest = document;
    while let Some(i) = rest.find("<path") {
        let tag = &rest[i + 5..];
        let end = tag.find('>').unwrap_or(tag.len());
        let attrs = &tag[..end];
        // `d=` preceded by whitespace (so that `id=` does not match), then a quoted value.
        let mut search = 0;
        while let Some(j) = attrs[search..].find("d=") {
            let at = search + j;
            let before = attrs[..at].chars().next_back();
            let value = &attrs[at + 2..];
            if before.is_some_and(char::is_whitespace) {
                if let Some(q) = value.chars().next().filter(|c| *c == '"' || *c == '\'') {
                    let body = &value[1..];
                    return body.find(q).map(|k| &body[..k]);
                }
            }
            search = at + 2;
        }
        rest = &tag[end..];
    }
    None
}

/// Reads a planar-pose polyline (N = 3) at constant orientation `phi` (rad) from SVG path data.
pub fn read_planar_pose(data: &str, options: &SvgOptions, phi: f64) -> Result<OwnedPolyline<3>, ParseError> {
    Ok(OwnedPolyline::planar_pose(&parse_path(data, options)?, phi)?)
}

/// Reads a planar-point polyline (N = 2) from SVG path data.
pub fn read_planar_point(data: &str, options: &SvgOptions) -> Result<OwnedPolyline<2>, ParseError> {
    Ok(OwnedPolyline::planar_point(&parse_path(data, options)?)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::Path;
    use core::f64::consts::PI;

    fn raw() -> SvgOptions {
        SvgOptions { scale: 1.0, offset: [0.0, 0.0], flip_y: false, tolerance: 1e-4 }
    }

    #[test]
    fn lines_and_implicit_repetition() {
        let p = parse_path("M10,20 30 40 h5 v-5 l1-1 1.5.5 H0 V0 z", &raw()).unwrap();
        let expect = [
            [10.0, 20.0],
            [30.0, 40.0],
            [35.0, 40.0],
            [35.0, 35.0],
            [36.0, 34.0],
            [37.5, 34.5],
            [0.0, 34.5],
            [0.0, 0.0],
            [10.0, 20.0],
        ];
        assert_eq!(p, expect); // all steps exact in binary
        let m = SvgOptions { offset: [1.0, 2.0], ..SvgOptions::default() };
        let q = parse_path("m 100 200 l 10 0", &m).unwrap();
        // mm to m, y flipped, offset: rounding of 1e-3 only.
        assert!((q[1][0] - 1.11).abs() < 1e-12 && (q[1][1] - 1.8).abs() < 1e-12);
    }

    #[test]
    fn arcs_and_curves_stay_within_the_tolerance() {
        let o = raw();
        // Half circle of radius 50 about (50, 0), then a quarter with a rotated ellipse (a circle still).
        let p = parse_path("M0 0 A50 50 0 0 1 100 0 a 50 50 30 0 1 -50 50", &o).unwrap();
        let half = p.iter().take_while(|q| q[0] < 100.0 - 1e-9 || q[1] != 0.0).count();
        for q in &p[..=half] {
            // Vertices lie on the circle: rounding only.
            assert!((dist(*q, [50.0, 0.0]) - 50.0).abs() < 1e-9, "{q:?}");
        }
        for w in p[..=half].windows(2) {
            // A chord's sagitta: r (1 - cos(d/2)) <= tolerance (plus rounding).
            let d = 2.0 * (dist(w[0], w[1]) / 100.0).asin();
            assert!(50.0 * (1.0 - (d / 2.0).cos()) <= o.tolerance * (1.0 + 1e-9));
        }
        // sweep = 1 turns through increasing angles: from pi via 3 pi / 2, i.e. through (50, -50).
        assert!(p[half / 2][1] < -49.0, "{:?}", p[half / 2]); // through (50, -50), within a chord
        assert_eq!(p[half], [100.0, 0.0]);
        let end = p[p.len() - 1];
        assert!(dist(end, [50.0, 50.0]) < 1e-12);
        for q in &p[half..] {
            assert!((dist(*q, [50.0, 0.0]) - 50.0).abs() < 1e-9, "second arc {q:?}");
        }
        // A cubic approximating a quarter circle (k = 0.5523) and its chords: all vertices within
        // the circle's 0.03 % error band of the Bezier itself plus the tolerance.
        let k = 0.552_284_75 * 10.0;
        let c = parse_path(&format!("M10 0 C10 {k} {k} 10 0 10 S-10 {k} -10 0 Q-10 -10 0 -10 T10 0"), &o).unwrap();
        assert!(c.len() > 20);
        for q in &c[..c.len() / 2] {
            assert!((dist(*q, [0.0, 0.0]) - 10.0).abs() < 10.0 * 3e-4 + o.tolerance, "{q:?}");
        }
        assert_eq!(c[c.len() - 1], [10.0, 0.0]);
        // The smooth cubic reflected the control point: the curve passes (-10, 0) through the left half.
        assert!(c.iter().any(|q| (q[0] + 10.0).abs() < 1e-12 && q[1].abs() < 1e-12));
        let pl =
            read_planar_pose("M0 0 A50 50 0 0 1 100 0", &SvgOptions { tolerance: 1e-6, ..SvgOptions::default() }, 0.0)
                .unwrap();
        // Half circumference 50 pi mm, chords shorten it by O(tolerance).
        assert!((pl.length() - 0.05 * PI).abs() < 1e-5);
    }

    #[test]
    fn path_data_is_found_in_a_document() {
        let doc = r#"<svg xmlns="http://www.w3.org/2000/svg"><g id="layer"><path id="p1" style="x"
            d='M 0 0 L 10 0'/><path d="M 5 5"/></g></svg>"#;
        assert_eq!(path_data(doc), Some("M 0 0 L 10 0"));
        assert_eq!(path_data("M 1 1 L 2 2"), Some("M 1 1 L 2 2"));
        assert_eq!(path_data("<svg><rect/></svg>"), None);
    }

    #[test]
    fn errors_name_the_command_and_its_index() {
        let o = raw();
        let e = parse_path("M0 0 L 1 1 L 2", &o).unwrap_err();
        assert_eq!(e.to_string(), "SVG path command 3 ('L'): expected a number (y)");
        let e = parse_path("M0 0 L1 1 B 2 2", &o).unwrap_err();
        assert_eq!(e.to_string(), "SVG path command 3 ('B'): unknown path command");
        let e = parse_path("M0 0 L1 1 M 5 5 L 6 6", &o).unwrap_err();
        assert!(e.to_string().starts_with("SVG path command 3 ('M'): a second subpath"), "{e}");
        let e = parse_path("M0 0 A 5 5 0 2 1 3 3", &o).unwrap_err();
        assert_eq!(e.to_string(), "SVG path command 2 ('A'): expected a flag 0 or 1 (large-arc-flag)");
        let e = parse_path("L 1 1", &o).unwrap_err();
        assert!(e.to_string().contains("must start with a moveto"), "{e}");
        let e = parse_path("1 1", &o).unwrap_err();
        assert!(e.to_string().contains("must start with a command"), "{e}");
        let e = parse_path("M0 0 Z 1", &o).unwrap_err();
        assert!(e.to_string().contains("numbers after a closepath"), "{e}");
        let e = parse_path("M0 0 L 1 1 ; L 2 2", &o).unwrap_err();
        assert!(e.to_string().contains("command 2 ('L'): unexpected character"), "{e}");
        assert!(parse_path("M0 0 L1 1", &SvgOptions { scale: -1.0, ..o }).is_err());
        assert!(read_planar_point("M 3 3", &o).is_err()); // one point: too few waypoints
        // Flags written without separators, as exporters do: "a1 1 0 00 1 1" (large = 0, sweep = 0).
        let p = parse_path("M0 0a1 1 0 00 1 1", &o).unwrap();
        assert_eq!(p[p.len() - 1], [1.0, 1.0]);
    }
}
