//! `ports`: serial ports with their USB ids. Enumeration scans /sys/class/tty (serialport without
//! libudev), and panics where that folder is missing (containers, ref §9), so it is checked first
//! and the call is isolated.

use clap::Args;
use serialport::SerialPortType;

use crate::exit;

/// `ports` options.
#[derive(Args, Debug)]
pub struct PortsArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ports`.
pub fn run(a: &PortsArgs) -> anyhow::Result<u8> {
    if !std::path::Path::new("/sys/class/tty").is_dir() {
        eprintln!(
            "cdpr-cli: /sys/class/tty is missing (a container?): cannot list serial ports; pass --port PATH directly"
        );
        if a.json {
            outln!("[]");
        }
        return Ok(exit::OK);
    }
    let ports = match std::panic::catch_unwind(serialport::available_ports) {
        Ok(Ok(p)) => p,
        Ok(Err(e)) => return Err(exit::coded(exit::ERROR, format!("cannot list serial ports: {e}"))),
        Err(_) => {
            return Err(exit::coded(
                exit::ERROR,
                "listing serial ports failed (serialport panicked); pass --port PATH directly",
            ));
        }
    };
    let rows: Vec<serde_json::Value> = ports
        .iter()
        .map(|p| match &p.port_type {
            SerialPortType::UsbPort(u) => serde_json::json!({
                "path": p.port_name, "type": "usb", "vid": format!("{:04x}", u.vid), "pid": format!("{:04x}", u.pid),
                "serial": u.serial_number, "manufacturer": u.manufacturer, "product": u.product,
                "adapter": adapter(u.vid, u.pid),
            }),
            SerialPortType::PciPort => serde_json::json!({ "path": p.port_name, "type": "pci" }),
            SerialPortType::BluetoothPort => serde_json::json!({ "path": p.port_name, "type": "bluetooth" }),
            SerialPortType::Unknown => serde_json::json!({ "path": p.port_name, "type": "unknown" }),
        })
        .collect();
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(exit::OK);
    }
    if rows.is_empty() {
        eprintln!("cdpr-cli: no serial ports found (is the USB-RS485 adapter plugged in?)");
    }
    for r in &rows {
        let s = |k: &str| r[k].as_str().unwrap_or("").to_string();
        if s("type") == "usb" {
            outln!(
                "{}\tusb {}:{}\t{} {}\t{}",
                s("path"),
                s("vid"),
                s("pid"),
                s("manufacturer"),
                s("product"),
                s("adapter")
            );
        } else {
            outln!("{}\t{}", s("path"), s("type"));
        }
    }
    Ok(exit::OK)
}

/// Common USB-serial chips (ref §9).
fn adapter(vid: u16, pid: u16) -> &'static str {
    match (vid, pid) {
        (0x1a86, 0x7523) => "CH340",
        (0x1a86, 0x55d3) => "CH343",
        (0x0403, 0x6001) => "FTDI FT232R (set the latency timer to 1 ms)",
        (0x0403, 0x6014) => "FTDI FT232H (set the latency timer to 1 ms)",
        (0x0403, 0x6015) => "FTDI FT-X (set the latency timer to 1 ms)",
        (0x10c4, 0xea60) => "CP210x",
        _ => "",
    }
}
