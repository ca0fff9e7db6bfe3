//! Trajectories sampled at the control period: the seed circle (eq. 7), polylines from CSV or SVG path
//! data, and the straight ramp from the current pose to a start. Kept behind [`shape_samples`] and
//! [`ramp`] so that switching to `cdpr_core::trajectory` (being written) is one edit here.
//!
//! Timing is a rest-to-rest trapezoid along the path's arc length (speed and acceleration limits, m/s
//! and m/s^2); velocities and accelerations of the samples are finite differences of the sampled poses.
//! Rotations count in the arc length as `phi * ROTATION_LENGTH`.

use std::path::Path;

use anyhow::{Context as _, bail};
use cdpr_core::nalgebra::{SVector, Vector3};

use crate::exit;

/// Length, m, that turns a rotation into an arc length for timing (the platform's half-diagonal scale).
pub const ROTATION_LENGTH: f64 = 0.1;

/// A pose-space sample: time from the plan's start, pose (x, y, phi), its rate and second rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// s.
    pub t: f64,
    /// x, y in m; phi in rad.
    pub pose: Vector3<f64>,
    /// m/s, rad/s.
    pub vel: Vector3<f64>,
    /// m/s^2, rad/s^2.
    pub acc: Vector3<f64>,
}

/// A geometric shape to follow.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A circle (seed eq. 7): `X = R cos(s) + x'`, `Y = R sin(s) + y'`, starting at `start` rad, turning
    /// counter-clockwise unless `clockwise`, for `laps` turns, at orientation `phi`.
    Circle { centre: [f64; 2], radius: f64, laps: f64, start: f64, clockwise: bool, phi: f64 },
    /// Straight segments through poses (x, y, phi).
    Polyline(Vec<Vector3<f64>>),
}

impl Shape {
    /// Name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Circle { .. } => "circle",
            Shape::Polyline(_) => "path",
        }
    }

    /// The first pose.
    pub fn start(&self) -> Vector3<f64> {
        self.at(0.0)
    }

    /// Arc length, m (rotations weighted by [`ROTATION_LENGTH`]).
    pub fn length(&self) -> f64 {
        match self {
            Shape::Circle { radius, laps, .. } => 2.0 * std::f64::consts::PI * radius * laps,
            Shape::Polyline(p) => p.windows(2).map(|w| metric(&(w[1] - w[0]))).sum(),
        }
    }

    /// Pose at arc length `s` (clamped to the shape).
    pub fn at(&self, s: f64) -> Vector3<f64> {
        match self {
            Shape::Circle { centre, radius, start, clockwise, phi, .. } => {
                let sign = if *clockwise { -1.0 } else { 1.0 };
                let a = start + sign * s / radius;
                Vector3::new(radius * a.cos() + centre[0], radius * a.sin() + centre[1], *phi)
            }
            Shape::Polyline(p) => {
                let mut left = s.max(0.0);
                for w in p.windows(2) {
                    let d = metric(&(w[1] - w[0]));
                    if left <= d && d > 0.0 {
                        return w[0] + (w[1] - w[0]) * (left / d);
                    }
                    left -= d;
                }
                *p.last().expect("a polyline has points")
            }
        }
    }
}

fn metric(d: &Vector3<f64>) -> f64 {
    (d[0] * d[0] + d[1] * d[1] + (d[2] * ROTATION_LENGTH).powi(2)).sqrt()
}

/// Speed and acceleration limits along the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// m/s.
    pub speed: f64,
    /// m/s^2.
    pub accel: f64,
}

/// Rest-to-rest trapezoid over `distance`: arc length at time `t`, and the duration.
#[derive(Clone, Copy, Debug)]
struct Trapezoid {
    v: f64,
    a: f64,
    ta: f64,
    tc: f64,
    d: f64,
}

impl Trapezoid {
    fn new(d: f64, timing: Timing) -> Trapezoid {
        let (mut v, a) = (timing.speed, timing.accel);
        if d < v * v / a {
            v = (d * a).sqrt();
        }
        let ta = if a > 0.0 { v / a } else { 0.0 };
        let tc = if v > 0.0 { (d - v * ta) / v } else { 0.0 };
        Trapezoid { v, a, ta, tc: tc.max(0.0), d }
    }
    fn duration(&self) -> f64 {
        2.0 * self.ta + self.tc
    }
    fn s(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration());
        if t < self.ta {
            0.5 * self.a * t * t
        } else if t < self.ta + self.tc {
            0.5 * self.a * self.ta * self.ta + self.v * (t - self.ta)
        } else {
            let r = self.duration() - t;
            self.d - 0.5 * self.a * r * r
        }
    }
}

/// Samples of `shape` under `timing` every `period` s, from rest to rest (t from 0).
pub fn shape_samples(shape: &Shape, timing: Timing, period: f64) -> Vec<Sample> {
    let tr = Trapezoid::new(shape.length(), timing);
    let n = (tr.duration() / period).ceil() as usize + 1;
    let poses: Vec<Vector3<f64>> = (0..n).map(|k| shape.at(tr.s(k as f64 * period))).collect();
    differentiate(&poses, period)
}

/// A straight move from `from` to `to` (the ramp to a trajectory's start, and `goto`).
pub fn ramp(from: &Vector3<f64>, to: &Vector3<f64>, timing: Timing, period: f64) -> Vec<Sample> {
    if metric(&(to - from)) < 1e-6 {
        return Vec::new();
    }
    shape_samples(&Shape::Polyline(vec![*from, *to]), timing, period)
}

/// Velocities and accelerations by central differences (one-sided at the ends, where the plan is at rest).
fn differentiate(poses: &[Vector3<f64>], period: f64) -> Vec<Sample> {
    let n = poses.len();
    let vel: Vec<Vector3<f64>> = (0..n)
        .map(|k| {
            if n < 2 || k == 0 || k == n - 1 {
                Vector3::zeros()
            } else {
                (poses[k + 1] - poses[k - 1]) / (2.0 * period)
            }
        })
        .collect();
    (0..n)
        .map(|k| {
            let acc = if n < 3 || k == 0 || k == n - 1 {
                Vector3::zeros()
            } else {
                (poses[k + 1] - 2.0 * poses[k] + poses[k - 1]) / (period * period)
            };
            Sample { t: k as f64 * period, pose: poses[k], vel: vel[k], acc }
        })
        .collect()
}

/// One named part of a plan (e.g. `ramp`, `circle`).
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Name.
    pub name: &'static str,
    /// Index of its first sample in the plan.
    pub first: usize,
}

/// The samples a run follows, at one period, with named segments.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// Control period, s.
    pub period: f64,
    /// Samples, `t = k * period`.
    pub samples: Vec<Sample>,
    /// Segments in order.
    pub segments: Vec<Segment>,
}

impl Plan {
    /// An empty plan at `period`.
    pub fn new(period: f64) -> Plan {
        Plan { period, samples: Vec::new(), segments: Vec::new() }
    }

    /// Appends samples as a segment, re-timing them to follow the previous ones.
    pub fn push(&mut self, name: &'static str, samples: Vec<Sample>) {
        if samples.is_empty() {
            return;
        }
        self.segments.push(Segment { name, first: self.samples.len() });
        let k0 = self.samples.len();
        for (j, mut s) in samples.into_iter().enumerate() {
            s.t = (k0 + j) as f64 * self.period;
            self.samples.push(s);
        }
    }

    /// The segment sample `k` belongs to.
    pub fn segment_of(&self, k: usize) -> &'static str {
        self.segments.iter().rev().find(|s| s.first <= k).map_or("", |s| s.name)
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.samples.len().saturating_sub(1) as f64 * self.period
    }

    /// The plan at fractional sample index `u` (linear interpolation; clamped to the ends).
    pub fn at(&self, u: f64) -> Sample {
        let last = self.samples.len() - 1;
        let u = u.clamp(0.0, last as f64);
        let k = (u.floor() as usize).min(last);
        let f = u - k as f64;
        if k == last || f == 0.0 {
            return self.samples[k];
        }
        let (a, b) = (&self.samples[k], &self.samples[k + 1]);
        Sample { t: a.t + f * (b.t - a.t), pose: a.pose.lerp(&b.pose, f), vel: a.vel.lerp(&b.vel, f), acc: a.acc.lerp(&b.acc, f) }
    }
}

/// Reads a path file: CSV (`.csv`, rows `x,y[,phi]` in m, `#` comments and a header line allowed) or SVG
/// path data (anything else: the `d` attribute's text, or an SVG file whose first `d="..."` is taken),
/// scaled by `svg_scale` (m per SVG unit) with the SVG y axis flipped and the first point moved to
/// `origin`. Errors name the file and the line or command. Bad files exit with [`exit::USAGE`].
pub fn read_path(path: &Path, svg_scale: f64, origin: Option<[f64; 2]>) -> anyhow::Result<Vec<Vector3<f64>>> {
    let text = std::fs::read_to_string(path).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))?;
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let r = if is_csv { parse_csv(&text) } else { parse_svg(&text, svg_scale, origin) };
    let pts = r.map_err(|e| exit::coded(exit::USAGE, format!("{}: {e:#}", path.display())))?;
    if pts.len() < 2 {
        return Err(exit::coded(exit::USAGE, format!("{}: a path needs at least two points", path.display())));
    }
    Ok(pts)
}

fn parse_csv(text: &str) -> anyhow::Result<Vec<Vector3<f64>>> {
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split([',', ';', '\t']).map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        match nums {
            Ok(v) if (2..=3).contains(&v.len()) && v.iter().all(|x| x.is_finite()) => {
                pts.push(Vector3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0)))
            }
            // A header line before any data.
            Err(_) if pts.is_empty() && fields.iter().any(|f| f.parse::<f64>().is_err()) && i == first_line(text) => {}
            _ => bail!("line {}: expected `x,y` or `x,y,phi` (m, rad), found `{line}`", i + 1),
        }
    }
    Ok(pts)
}

fn first_line(text: &str) -> usize {
    text.lines().position(|l| !l.trim().is_empty() && !l.trim().starts_with('#')).unwrap_or(0)
}

/// SVG path data: M, L, H, V, Z (absolute and relative); curves C, S, Q, T are flattened into 16
/// straight pieces each; A (arcs) is refused.
fn parse_svg(text: &str, scale: f64, origin: Option<[f64; 2]>) -> anyhow::Result<Vec<Vector3<f64>>> {
    let d = match text.find(" d=\"").or_else(|| text.find("\nd=\"")).or_else(|| text.find("\td=\"")) {
        Some(i) => {
            let rest = &text[i + 4..];
            &rest[..rest.find('"').context("unterminated d attribute")?]
        }
        None => text,
    };
    let tokens = tokenize(d)?;
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let (mut cur, mut start) = ([0.0f64, 0.0], [0.0f64, 0.0]);
    let mut last_ctrl: Option<[f64; 2]> = None;
    let mut i = 0;
    let mut cmd = ' ';
    let num = |i: &mut usize, c: char| -> anyhow::Result<f64> {
        match tokens.get(*i) {
            Some(Tok::Num(x)) => {
                *i += 1;
                Ok(*x)
            }
            _ => bail!("command `{c}`: expected a number at token {}", *i + 1),
        }
    };
    while i < tokens.len() {
        if let Tok::Cmd(c) = tokens[i] {
            cmd = c;
            i += 1;
            if c == 'Z' || c == 'z' {
                cur = start;
                pts.push(cur);
                continue;
            }
        } else if cmd == ' ' {
            bail!("path data must start with a command (M)");
        }
        let rel = cmd.is_ascii_lowercase();
        let base = if rel { cur } else { [0.0, 0.0] };
        match cmd.to_ascii_uppercase() {
            'M' | 'L' => {
                let p = [base[0] + num(&mut i, cmd)?, base[1] + num(&mut i, cmd)?];
                if cmd.eq_ignore_ascii_case(&'M') {
                    start = p;
                    // Later pairs after M are line-tos.
                    cmd = if rel { 'l' } else { 'L' };
                }
                cur = p;
                pts.push(cur);
                last_ctrl = None;
            }
            'H' => {
                cur = [if rel { cur[0] } else { 0.0 } + num(&mut i, cmd)?, cur[1]];
                pts.push(cur);
                last_ctrl = None;
            }
            'V' => {
                cur = [cur[0], if rel { cur[1] } else { 0.0 } + num(&mut i, cmd)?];
                pts.push(cur);
                last_ctrl = None;
            }
            c @ ('C' | 'S' | 'Q' | 'T') => {
                let reflect = |lc: Option<[f64; 2]>| lc.map_or(cur, |q| [2.0 * cur[0] - q[0], 2.0 * cur[1] - q[1]]);
                let read = |i: &mut usize| -> anyhow::Result<[f64; 2]> { Ok([base[0] + num(i, cmd)?, base[1] + num(i, cmd)?]) };
                let (c1, c2, end, quad) = match c {
                    'C' => (read(&mut i)?, read(&mut i)?, read(&mut i)?, false),
                    'S' => {
                        let c1 = reflect(last_ctrl);
                        let c2 = read(&mut i)?;
                        (c1, c2, read(&mut i)?, false)
                    }
                    'Q' => {
                        let q = read(&mut i)?;
                        (q, q, read(&mut i)?, true)
                    }
                    _ => {
                        let q = reflect(last_ctrl);
                        (q, q, read(&mut i)?, true)
                    }
                };
                for k in 1..=16 {
                    let t = k as f64 / 16.0;
                    let u = 1.0 - t;
                    let p = if quad {
                        [u * u * cur[0] + 2.0 * u * t * c1[0] + t * t * end[0], u * u * cur[1] + 2.0 * u * t * c1[1] + t * t * end[1]]
                    } else {
                        let (a, b, cc, dd) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
                        [a * cur[0] + b * c1[0] + cc * c2[0] + dd * end[0], a * cur[1] + b * c1[1] + cc * c2[1] + dd * end[1]]
                    };
                    pts.push(p);
                }
                last_ctrl = Some(c2);
                cur = end;
            }
            other => bail!("SVG command `{other}` is not supported (use M, L, H, V, C, S, Q, T, Z)"),
        }
    }
    pts.dedup();
    let first = *pts.first().context("no points in the path data")?;
    let o = origin.unwrap_or([0.0, 0.0]);
    let offset = if origin.is_some() { first } else { [0.0, 0.0] };
    Ok(pts.iter().map(|p| Vector3::new(o[0] + (p[0] - offset[0]) * scale, o[1] - (p[1] - offset[1]) * scale, 0.0)).collect())
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Tok {
    Cmd(char),
    Num(f64),
}

fn tokenize(d: &str) -> anyhow::Result<Vec<Tok>> {
    let mut out = Vec::new();
    let b = d.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let c = b[i] as char;
        if c.is_ascii_whitespace() || c == ',' {
            i += 1;
        } else if c.is_ascii_alphabetic() && c != 'e' && c != 'E' {
            out.push(Tok::Cmd(c));
            i += 1;
        } else {
            let s = i;
            i += 1;
            while i < b.len() {
                let ch = b[i] as char;
                let prev = b[i - 1] as char;
                if ch.is_ascii_digit() || ch == '.' && !d[s..i].contains('.') || ch == 'e' || ch == 'E' || (ch == '-' || ch == '+') && (prev == 'e' || prev == 'E') {
                    i += 1;
                } else {
                    break;
                }
            }
            let x: f64 = d[s..i].parse().with_context(|| format!("bad number `{}` in path data", &d[s..i]))?;
            out.push(Tok::Num(x));
        }
    }
    Ok(out)
}

/// Parses `X,Y` (m).
pub fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != 2 {
        return Err(format!("expected X,Y in m, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok([p(v[0])?, p(v[1])?])
}

/// Parses `X,Y[,PHI]` (m, m, rad).
pub fn parse_pose(s: &str) -> Result<SVector<f64, 3>, String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if !(2..=3).contains(&v.len()) {
        return Err(format!("expected X,Y[,PHI] in m and rad, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok(SVector::from([p(v[0])?, p(v[1])?, if v.len() == 3 { p(v[2])? } else { 0.0 }]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_is_timed_rest_to_rest_within_limits() {
        let shape = Shape::Circle { centre: [-0.125, -0.11], radius: 0.35, laps: 1.0, start: 0.0, clockwise: false, phi: 0.0 };
        let s = shape_samples(&shape, Timing { speed: 0.1, accel: 0.5 }, 0.01);
        let last = s.last().unwrap();
        assert!((last.pose - shape.start()).norm() < 1e-9);
        assert!(s.iter().all(|x| x.vel.norm() <= 0.1 + 1e-6));
        assert!((s[0].pose - Vector3::new(0.225, -0.11, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn svg_and_csv_paths_parse() {
        let p = parse_svg("M 0 0 L 100 0 l 0 100 H 0 Z", 0.001, Some([0.1, 0.2])).unwrap();
        assert_eq!(p.len(), 5);
        assert!((p[1] - Vector3::new(0.2, 0.2, 0.0)).norm() < 1e-12);
        assert!((p[2] - Vector3::new(0.2, 0.1, 0.0)).norm() < 1e-12); // y flipped
        let c = parse_csv("x,y\n0,0\n0.1,0.0,0.05\n").unwrap();
        assert_eq!(c.len(), 2);
        assert!(parse_csv("0,0\n1,x\n").unwrap_err().to_string().contains("line 2"));
        assert!(parse_svg("M 0 0 A 1 1 0 0 0 1 1", 1.0, None).is_err());
    }
}
