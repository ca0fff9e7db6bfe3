//! `cdpr-cli`: drives a cable robot over the servo bus or the simulator (commands arrive with issue 5).

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!("cdpr-cli: no commands yet; `run`, `simulate` and `mock-bus` arrive with issues 4 and 5");
    ExitCode::from(2)
}
