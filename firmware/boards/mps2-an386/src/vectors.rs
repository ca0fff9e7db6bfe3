//! The AN386's interrupt vector table (cortex-m-rt `device` feature) and its IRQ numbers.
//!
//! IRQ numbers are QEMU's hw/arm/mps2.c for AN385/AN386/AN500: UARTn RX = 2n, TX = 2n + 1 for
//! UART0..2 (UART3 18/19, UART4 20/21), timer 0 = 8, timer 1 = 9, dual timer = 10, UART0-2
//! overrun (ORed) = 12, Ethernet = 13; 32 IRQs in all.

use cortex_m::interrupt::InterruptNumber;

use crate::{board, clock, tick};

/// The interrupts this board enables.
#[derive(Clone, Copy)]
#[repr(u16)]
pub enum Irq {
    /// UART0 (host link) received a byte.
    Uart0Rx = 0,
    /// UART1 (servo bus) received a byte.
    Uart1Rx = 2,
    /// CMSDK timer 0 (the tick) reached zero.
    Timer0 = 8,
    /// The dual timer (the time base) wrapped.
    DualTimer = 10,
}

// SAFETY: every variant is an IRQ number below the 32 the AN386's NVIC has.
unsafe impl InterruptNumber for Irq {
    fn number(self) -> u16 {
        self as u16
    }
}

/// A vector table slot: a handler, or 0.
pub union Vector {
    handler: unsafe extern "C" fn(),
    _reserved: u32,
}

unsafe extern "C" {
    /// cortex-m-rt's default handler (overridden in fault.rs to report and halt).
    fn DefaultHandler();
}

const NUM_IRQS: usize = 32;

/// IRQ 0..31, right after cortex-m-rt's 16 exception vectors (at 0x40).
#[unsafe(link_section = ".vector_table.interrupts")]
#[unsafe(no_mangle)]
pub static __INTERRUPTS: [Vector; NUM_IRQS] = {
    let mut v = [const { Vector { handler: DefaultHandler } }; NUM_IRQS];
    v[Irq::Uart0Rx as usize] = Vector { handler: board::on_uart0_rx };
    v[Irq::Uart1Rx as usize] = Vector { handler: board::on_uart1_rx };
    v[Irq::Timer0 as usize] = Vector { handler: tick::on_timer0 };
    v[Irq::DualTimer as usize] = Vector { handler: clock::on_wrap };
    v
};
