//! What the board does when the firmware fails: releases the servo bus, reports the panic or fault
//! on the host link, halts.

use core::fmt::Write;
use core::panic::PanicInfo;

use cortex_m::peripheral::NVIC;
use cortex_m_rt::{ExceptionFrame, exception};

use crate::board::{bus_drive, host_uart};
use crate::uart;

/// Polled writes to USART2, independent of the board's state (the failure may be in it).
struct Report;

impl Write for Report {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        for b in s.bytes() {
            uart::write_byte(host_uart(), b);
        }
        Ok(())
    }
}

/// Interrupts off, the bus released (a transceiver left driving would jam the servos' replies for
/// whoever takes over), then `args` on a line of its own (the host may be mid-frame) if the host
/// link is up.
fn report(args: core::fmt::Arguments) {
    cortex_m::interrupt::disable();
    bus_drive(false);
    if uart::tx_enabled(host_uart()) {
        let _ = Report.write_fmt(format_args!("\r\n{args}\r\n"));
        uart::flush(host_uart());
    }
}

/// Stops for good, sleeping: every interrupt disabled, so WFI never wakes.
fn halt() -> ! {
    cortex_m::interrupt::disable();
    // SAFETY: we never return to code that owns the NVIC.
    unsafe {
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
    report(format_args!("cdpr-fw-stm32f411 PANIC: {info}"));
    halt()
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    // SAFETY: reading the fault status registers (SCB CFSR, HFSR) has no side effect.
    let (cfsr, hfsr) =
        unsafe { ((0xE000_ED28 as *const u32).read_volatile(), (0xE000_ED2C as *const u32).read_volatile()) };
    report(format_args!(
        "cdpr-fw-stm32f411 HARDFAULT: pc={:#010x} lr={:#010x} cfsr={cfsr:#010x} hfsr={hfsr:#010x}",
        frame.pc(),
        frame.lr()
    ));
    halt()
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    // An exception or IRQ nothing enabled on purpose: report it rather than return into a storm.
    report(format_args!("cdpr-fw-stm32f411 UNEXPECTED EXCEPTION: irqn={irqn}"));
    halt()
}
