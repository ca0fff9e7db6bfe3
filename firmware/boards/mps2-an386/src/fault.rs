//! What the board does when the firmware fails: reports a panic or fault on the host UART, halts.

use core::fmt::Write;
use core::panic::PanicInfo;

use cortex_m::peripheral::{NVIC, SYST};
use cortex_m_rt::{ExceptionFrame, exception};

use crate::SYSCLK_HZ;
use crate::board::{HOST_BAUD, HOST_UART};

/// Polled writes to UART0, independent of the board's state (the failure may be in it).
struct Report;

impl Write for Report {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for b in s.bytes() {
            HOST_UART.write_byte(b);
        }
        Ok(())
    }
}

/// Interrupts off, then reports `args` on a line of its own (the host may be mid-frame).
fn report(args: core::fmt::Arguments) {
    cortex_m::interrupt::disable();
    HOST_UART.ensure_tx(SYSCLK_HZ, HOST_BAUD);
    let _ = Report.write_fmt(format_args!("\r\n{args}\r\n"));
    HOST_UART.flush();
}

/// Stops for good, sleeping: every interrupt source disabled, so WFI never wakes (and an
/// emulator idles instead of spinning).
fn halt() -> ! {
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

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    report(format_args!("cdpr-fw-mps2 PANIC: {info}"));
    halt()
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    // SAFETY: reading the fault status registers (SCB CFSR, HFSR) has no side effect.
    let (cfsr, hfsr) =
        unsafe { ((0xE000_ED28 as *const u32).read_volatile(), (0xE000_ED2C as *const u32).read_volatile()) };
    report(format_args!(
        "cdpr-fw-mps2 HARDFAULT: pc={:#010x} lr={:#010x} cfsr={cfsr:#010x} hfsr={hfsr:#010x}",
        frame.pc(),
        frame.lr()
    ));
    halt()
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    // An exception or IRQ nothing enabled on purpose: report it rather than return into a storm.
    // `irqn` is the IRQ number, negative for a core exception (e.g. -10 UsageFault).
    report(format_args!("cdpr-fw-mps2 UNEXPECTED EXCEPTION: irqn={irqn}"));
    halt()
}
