//! `config`: prints a robot description: a built-in robot, a file normalised, or a template for any
//! supported robot type, the starting point for `--robot FILE`.

use std::path::Path;

use cdpr_core::any_robot::{self, AnyRobot, check_type};
use cdpr_core::description::{self, Description};
use clap::Args;

use crate::args::robot as robot_arg;
use crate::exit;

/// `config` options.
#[derive(Args, Debug)]
pub struct ConfigArgs {
    /// Robot to print: `seed` (default), `seed-literal`, or a description file (normalised).
    #[arg(long, value_name = "NAME|FILE", conflicts_with_all = ["pattern", "cables"])]
    pub robot: Option<String>,
    /// Print a template for this motion pattern instead: planar-point, planar-pose, spatial-point or
    /// spatial-pose (with --cables).
    #[arg(long, value_name = "PATTERN", requires = "cables")]
    pub pattern: Option<String>,
    /// The template's cable count: from the pattern's degrees of freedom n (suspended, with gravity)
    /// to 8.
    #[arg(long, value_name = "M", requires = "pattern")]
    pub cables: Option<usize>,
}

/// Runs `config`.
pub fn run(a: &ConfigArgs) -> anyhow::Result<u8> {
    if let (Some(pattern), Some(cables)) = (&a.pattern, a.cables) {
        // A template may be suspended (n cables need gravity): check the type as its file will be.
        let n = any_robot::PATTERNS.iter().find(|(p, _)| p == pattern).map(|(_, n)| *n);
        let t = check_type(pattern, cables, n == Some(cables))
            .map_err(|e| exit::coded(exit::USAGE, format!("--pattern {pattern} --cables {cables}: {e}")))?;
        let template = any_robot::template(t);
        outln!(
            "# {} with {} cables: a template from `cdpr-cli config`. Edit the anchors, attachments,",
            t.pattern,
            t.cables
        );
        outln!("# winches and [platform] to your robot's; lengths in mm, as the keys say.");
        if t.needs_gravity() {
            outln!(
                "# {} cables hold {} degrees of freedom only with the platform's weight pulling against",
                t.cables,
                t.dof
            );
            outln!("# them: [platform] gravity_m_s2 is required, and [frame] bounds where the platform works.");
        }
        out!("{}", template.to_toml());
        return Ok(exit::OK);
    }
    let spec = a.robot.as_deref().unwrap_or("seed");
    if description::builtin(spec).is_some() {
        let loaded = robot_arg::load(Some(spec))?;
        out!("{}", Description::of(&loaded.robot, &loaded.name).to_toml());
        return Ok(exit::OK);
    }
    // A file of any supported type, normalised: the robot as the core reads it, with what the model
    // does not hold (platform, frame, load calibrations, records) carried over.
    let (file, robot) =
        AnyRobot::load(Path::new(spec)).map_err(|e| exit::coded(exit::USAGE, format!("robot description: {e}")))?;
    let mut d = robot.describe(file.name.as_deref().unwrap_or(spec));
    d.platform = file.platform.clone();
    d.calibration = file.calibration.clone();
    for (c, f) in d.cables.iter_mut().zip(&file.cables) {
        c.load = f.load.clone().or_else(|| file.defaults.load.clone());
    }
    out!("{}", d.to_toml());
    Ok(exit::OK)
}
