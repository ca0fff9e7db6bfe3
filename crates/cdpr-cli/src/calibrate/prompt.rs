//! A line typed on stdin, read off the control thread so that the station's hold stays supervised
//! meanwhile (hanging a weight, jogging onto a target).

use std::time::Duration;

/// A line typed on stdin, read off the control thread so the hold stays supervised meanwhile.
pub struct Prompt {
    rx: std::sync::mpsc::Receiver<String>,
}

impl Prompt {
    /// Starts reading lines.
    pub fn new() -> Prompt {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {
                if tx.send(std::mem::take(&mut line)).is_err() {
                    break;
                }
            }
        });
        Prompt { rx }
    }

    /// The next line, if one was typed.
    pub fn poll(&self) -> Option<String> {
        self.rx.recv_timeout(Duration::ZERO).ok()
    }
}
