//! Serves four virtual servos (IDs 1–4) on a pseudo-terminal until Enter is pressed, like the CLI's
//! `mock-bus` will: `cargo run -p cdpr-servo --example mock_bus -- [--wire] [--link PATH]`.

use std::io::BufRead;
use std::path::PathBuf;

use cdpr_servo::{PtyOptions, PtyServer, ServoId, VirtualBus};

fn main() -> std::io::Result<()> {
    let mut options = PtyOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--wire" => options.emulate_wire = true,
            "--link" => options.link = args.next().map(PathBuf::from),
            other => eprintln!("ignoring unknown argument {other}"),
        }
    }
    let ids: Vec<ServoId> = (1..=4).filter_map(ServoId::new).collect();
    let server = PtyServer::start(VirtualBus::new(&ids), options)?;
    println!("{}", server.link().unwrap_or(server.path()).display());
    eprintln!("serving servos 1-4 at {}; press Enter to stop", server.path().display());
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    eprintln!("{:?}", server.stats());
    server.stop()
}
