//! `calibrate sheet`: a 1:1 printable SVG of targets over the wrench-feasible workspace, with a centre
//! mark and a 100 mm scale bar, and the targets' coordinates as CSV for `calibrate geometry --sheet`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

use super::targets;
use crate::args::robot as robot_arg;

/// `calibrate sheet` options.
#[derive(Args, Debug)]
pub struct SheetArgs {
    /// Write the sheet here (SVG in millimetres: print it at 100 %, no fitting to the page).
    #[arg(long, value_name = "FILE.svg")]
    pub svg: PathBuf,
    /// Targets as columns x rows.
    #[arg(long, default_value = "3x3", value_parser = targets::parse_grid)]
    pub points: (usize, usize),
    /// Where to write the targets' coordinates (default: beside the SVG, `.csv`).
    #[arg(long, value_name = "FILE.csv")]
    pub targets: Option<PathBuf>,
    /// Robot: `seed` (default), `seed-literal` or a description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
}

/// Runs `calibrate sheet`.
pub fn run(a: &SheetArgs) -> anyhow::Result<u8> {
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let pts = targets::grid(&loaded.robot, a.points)?;
    let centre = loaded.robot.centre_pose();
    let svg = render(&pts, [centre[0], centre[1]], &loaded.name);
    std::fs::write(&a.svg, svg).with_context(|| format!("writing {}", a.svg.display()))?;
    let csv_path = a.targets.clone().unwrap_or_else(|| a.svg.with_extension("csv"));
    std::fs::write(&csv_path, targets::to_csv(&pts)).with_context(|| format!("writing {}", csv_path.display()))?;
    outln!("{}", targets::to_csv(&pts).trim_end());
    eprintln!(
        "cdpr-cli: {} targets over {:.0} mm in {} (print at 100 %, then measure the 100 mm bar with a rule: \
         the print's scale becomes the robot's); coordinates in {}",
        pts.len(),
        (pts[pts.len() - 1][0] - pts[0][0]) * 1e3,
        a.svg.display(),
        csv_path.display()
    );
    Ok(crate::exit::OK)
}

/// The sheet as SVG, in mm with the robot's y axis up. `centre` is the frame's centre (m).
pub fn render(pts: &[[f64; 2]], centre: [f64; 2], robot: &str) -> String {
    let mm = |v: f64| v * 1e3;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts.iter().chain(std::iter::once(&centre)) {
        x0 = x0.min(mm(p[0]));
        x1 = x1.max(mm(p[0]));
        y0 = y0.min(mm(p[1]));
        y1 = y1.max(mm(p[1]));
    }
    // 60 mm margins; 70 mm more at the bottom for the scale bar and the instructions.
    let (left, right, top, bottom) = (x0 - 60.0, x1 + 60.0, y1 + 60.0, y0 - 130.0);
    let (w, h) = (right - left, top - bottom);
    // Sheet coordinates: X = x - left, Y = top - y (SVG's y points down).
    let sx = |x: f64| x - left;
    let sy = |y: f64| top - y;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}mm" height="{h:.1}mm" viewBox="0 0 {w:.1} {h:.1}" font-family="sans-serif">"#
    );
    let _ = writeln!(s, r#"<title>cdpr calibration sheet ({robot}, {} targets)</title>"#, pts.len());
    let _ = writeln!(s, r#"<rect width="{w:.1}" height="{h:.1}" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="10" y="14" font-size="8">cdpr calibration sheet, robot {robot}: {} targets, coordinates in mm in the robot's frame</text>"#,
        pts.len()
    );
    // Frame axes through the centre.
    let (cx, cy) = (mm(centre[0]), mm(centre[1]));
    let _ = writeln!(
        s,
        r#"<g stroke="black" stroke-width="0.4"><line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}"/><line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}"/></g>"#,
        sx(cx),
        sy(cy),
        sx(cx + 60.0),
        sy(cy),
        sx(cx),
        sy(cy),
        sx(cx),
        sy(cy + 60.0)
    );
    let _ = writeln!(s, r#"<text x="{:.2}" y="{:.2}" font-size="6">+x</text>"#, sx(cx + 62.0), sy(cy) + 2.0);
    let _ = writeln!(s, r#"<text x="{:.2}" y="{:.2}" font-size="6">+y</text>"#, sx(cx) - 3.0, sy(cy + 63.0));
    // The centre mark: two rings.
    let _ = writeln!(
        s,
        r#"<g fill="none" stroke="black" stroke-width="0.3"><circle cx="{:.2}" cy="{:.2}" r="3"/><circle cx="{:.2}" cy="{:.2}" r="6"/></g>"#,
        sx(cx),
        sy(cy),
        sx(cx),
        sy(cy)
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}" font-size="5">centre ({cx:.1}, {cy:.1})</text>"#,
        sx(cx) + 7.0,
        sy(cy) + 10.0
    );
    // Targets: a crosshair with a 10 mm circle, numbered.
    for (k, p) in pts.iter().enumerate() {
        let (x, y) = (sx(mm(p[0])), sy(mm(p[1])));
        let _ = writeln!(
            s,
            r#"<g class="target" stroke="black" stroke-width="0.25" fill="none"><circle cx="{x:.2}" cy="{y:.2}" r="5"/><line x1="{:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}"/><line x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}"/></g>"#,
            x - 15.0,
            x + 15.0,
            y - 15.0,
            y + 15.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{:.2}" font-size="5">{} ({:.1}, {:.1})</text>"#,
            x + 6.0,
            y - 6.0,
            k + 1,
            mm(p[0]),
            mm(p[1])
        );
    }
    // The 100 mm scale bar with 10 mm ticks.
    let (bx, by) = (20.0, h - 45.0);
    let _ = writeln!(
        s,
        r#"<g stroke="black" stroke-width="0.4"><line x1="{bx}" y1="{by}" x2="{:.1}" y2="{by}"/>"#,
        bx + 100.0
    );
    for t in 0..=10 {
        let len = if t % 5 == 0 { 6.0 } else { 3.0 };
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{by}" x2="{:.1}" y2="{:.1}"/>"#,
            bx + 10.0 * t as f64,
            bx + 10.0 * t as f64,
            by - len
        );
    }
    s.push_str("</g>\n");
    let _ = writeln!(s, r#"<text x="{bx}" y="{:.1}" font-size="5">0</text>"#, by + 7.0);
    let _ = writeln!(s, r#"<text x="{:.1}" y="{:.1}" font-size="5">100 mm</text>"#, bx + 92.0, by + 7.0);
    let lines = [
        "Print at 100 % (no fit to page) and check the bar with a rule: the print's scale becomes the robot's.",
        "Fix the sheet under the robot with its centre mark on the frame's centre and +x along the frame's x axis.",
        "Then: cdpr-cli calibrate geometry --sheet ... places the platform on each target in turn.",
    ];
    for (k, l) in lines.iter().enumerate() {
        let _ = writeln!(s, r#"<text x="{bx}" y="{:.1}" font-size="5">{l}</text>"#, by + 17.0 + 7.0 * k as f64);
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sheet_is_in_millimetres_with_every_target_a_scale_bar_and_the_centre() {
        let robot = cdpr_core::seed::robot();
        let pts = targets::grid(&robot, (3, 3)).unwrap();
        let c = robot.centre_pose();
        let svg = render(&pts, [c[0], c[1]], "seed");
        // 1:1: width and height in mm, the viewBox in the same numbers (user unit = 1 mm).
        let w = svg.split("width=\"").nth(1).unwrap().split("mm\"").next().unwrap().parse::<f64>().unwrap();
        assert!(svg.contains(&format!("viewBox=\"0 0 {w:.1} ")), "{}", &svg[..200]);
        // 640 mm of targets plus 2 x 60 mm margins.
        assert!((w - 760.0).abs() < 0.2, "{w}");
        assert_eq!(svg.matches("class=\"target\"").count(), 9);
        assert!(svg.contains(">100 mm<") && svg.contains("check the bar with a rule") && svg.contains("centre ("));
        // The scale bar is 100 user units (= 100 mm) long: 20 to 120.
        assert!(svg.contains(r#"<line x1="20" y1="#) && svg.contains(r#"x2="120.0""#));
    }
}
