//! Arguments and input files that several subcommands share (no subcommand of its own): where the
//! servos are, the robot, the simulated plant, shapes and their limits, pose parsing and path files.

pub mod bus;
pub mod ids;
pub mod limits;
pub mod parse;
pub mod robot;
pub mod shape;
pub mod sim;
