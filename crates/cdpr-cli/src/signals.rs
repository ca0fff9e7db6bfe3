//! SIGINT and SIGTERM as counters the control loop polls (no work in the signal handler itself).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// What arrived so far.
#[derive(Default)]
pub struct Interrupts {
    ints: AtomicUsize,
    term: AtomicBool,
}

impl Interrupts {
    /// Number of SIGINTs (Ctrl-C).
    pub fn ints(&self) -> usize {
        self.ints.load(Ordering::SeqCst)
    }
    /// True once SIGTERM arrived.
    pub fn terminated(&self) -> bool {
        self.term.load(Ordering::SeqCst)
    }
}

/// Installs the handlers; a thread counts the signals.
pub fn install() -> anyhow::Result<Arc<Interrupts>> {
    let state = Arc::new(Interrupts::default());
    let mut signals = Signals::new([SIGINT, SIGTERM])?;
    let s = state.clone();
    std::thread::Builder::new().name("cdpr-signals".into()).spawn(move || {
        for sig in signals.forever() {
            if sig == SIGINT {
                s.ints.fetch_add(1, Ordering::SeqCst);
            } else {
                s.term.store(true, Ordering::SeqCst);
            }
        }
    })?;
    Ok(state)
}

/// The session's requests from the signals so far, one per new signal: the first Ctrl-C asks for a
/// stop, a second for the torque's release, SIGTERM for a stop that ends the run. `notify` is told
/// what each means (for stderr and the log).
pub fn requests<'a>(
    interrupts: &'a Interrupts,
    notify: &'a dyn Fn(&str),
) -> impl FnMut() -> Option<cdpr_core::session::Interrupt> + 'a {
    use cdpr_core::session::Interrupt;
    let (mut ints, mut term) = (0usize, false);
    move || {
        let now = interrupts.ints();
        if now > ints {
            ints = now;
            return Some(if now >= 2 {
                notify("second Ctrl-C: torque released");
                Interrupt::Release
            } else {
                notify("Ctrl-C: decelerating to a stop (a second Ctrl-C releases the torque)");
                Interrupt::Request
            });
        }
        if interrupts.terminated() && !term {
            term = true;
            notify("SIGTERM: decelerating to a stop, then ending the run");
            return Some(Interrupt::Terminate);
        }
        None
    }
}
