//! What a board does when its firmware fails: reports the panic or fault on its host link, halts.
//!
//! The board keeps the handlers (`#[panic_handler]`, cortex-m-rt's `#[exception]`s), each a call to
//! this module's `panic`, `hard_fault` or `unexpected_exception` with its `Link`.

use core::fmt::{self, Write};
use core::panic::PanicInfo;

use cortex_m::peripheral::{NVIC, SYST};
use cortex_m_rt::ExceptionFrame;

/// The board's host link as the fault reporter drives it: polled, independent of the board's state
/// (the failure may be in it), with interrupts off.
pub trait Link {
    /// Runs first, whether or not the report can be sent: what must not wait for it (releasing a bus
    /// that a transceiver left driving would jam the devices' replies for whoever takes over).
    /// Nothing by default.
    fn release(&mut self) {}
    /// Makes the transmitter ready to send, whatever state it is in; `false` if it cannot (the link
    /// not brought up yet), which skips the report.
    fn ready(&mut self) -> bool;
    /// Sends one byte, waiting for room.
    fn write_byte(&mut self, b: u8);
    /// Waits until the last byte is out.
    fn flush(&mut self);
}

/// `fmt::Write` onto a `Link`.
struct Report<'a, L>(&'a mut L);

impl<L: Link> Write for Report<'_, L> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for b in s.bytes() {
            self.0.write_byte(b);
        }
        Ok(())
    }
}

/// Interrupts off, the link's `release`, then `args` on a line of its own (the host may be
/// mid-frame) if the link is `ready`.
pub fn report(link: &mut impl Link, args: fmt::Arguments) {
    cortex_m::interrupt::disable();
    link.release();
    if link.ready() {
        let _ = Report(link).write_fmt(format_args!("\r\n{args}\r\n"));
        link.flush();
    }
}

/// Stops for good, sleeping: every interrupt source disabled (SysTick too, though no board enables
/// it today), so WFI never wakes (and an emulator idles instead of spinning).
pub fn halt() -> ! {
    cortex_m::interrupt::disable();
    // SAFETY: we never return to code that owns these peripherals.
    unsafe {
        (*SYST::PTR).csr.write(0);
        for icer in &(*NVIC::PTR).icer {
            icer.write(u32::MAX);
        }
    }
    loop {
        cortex_m::asm::wfi();
    }
}

/// The panic handler's body: reports `<board> PANIC: <info>`, halts.
pub fn panic(link: &mut impl Link, board: &str, info: &PanicInfo) -> ! {
    report(link, format_args!("{board} PANIC: {info}"));
    halt()
}

/// The HardFault handler's body: reports where it happened (the stacked PC and LR) and why (the
/// fault status registers), halts.
pub fn hard_fault(link: &mut impl Link, board: &str, frame: &ExceptionFrame) -> ! {
    // SAFETY: reading the fault status registers (SCB CFSR, HFSR) has no side effect.
    let (cfsr, hfsr) =
        unsafe { ((0xE000_ED28 as *const u32).read_volatile(), (0xE000_ED2C as *const u32).read_volatile()) };
    report(
        link,
        format_args!(
            "{board} HARDFAULT: pc={:#010x} lr={:#010x} cfsr={cfsr:#010x} hfsr={hfsr:#010x}",
            frame.pc(),
            frame.lr()
        ),
    );
    halt()
}

/// The DefaultHandler's body, for an exception or IRQ nothing enabled on purpose: reports it rather
/// than return into a storm, halts. `irqn` is the IRQ number, negative for a core exception (e.g.
/// -10 UsageFault).
pub fn unexpected_exception(link: &mut impl Link, board: &str, irqn: i16) -> ! {
    report(link, format_args!("{board} UNEXPECTED EXCEPTION: irqn={irqn}"));
    halt()
}
