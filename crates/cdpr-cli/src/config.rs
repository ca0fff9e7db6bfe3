//! `config`: prints a built-in robot as a TOML description, the starting point for `--robot FILE`.

use cdpr_core::description::Description;
use clap::Args;

use crate::args::robot as robot_arg;
use crate::exit;

/// `config` options.
#[derive(Args, Debug)]
pub struct ConfigArgs {
    /// Robot to print: `seed` (default), `seed-literal`, or a description file (normalised).
    #[arg(long, value_name = "NAME|FILE")]
    pub robot: Option<String>,
}

/// Runs `config`.
pub fn run(a: &ConfigArgs) -> anyhow::Result<u8> {
    let loaded = robot_arg::load(a.robot.as_deref())?;
    out!("{}", Description::of(&loaded.robot, &loaded.name).to_toml());
    Ok(exit::OK)
}
