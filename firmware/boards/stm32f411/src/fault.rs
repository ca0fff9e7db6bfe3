//! What the board does when the firmware fails: releases the servo bus, reports the panic or fault
//! on the host link, halts (`cdpr_fw_cortex_m::fault`).

use core::panic::PanicInfo;

use cdpr_fw_cortex_m::fault::{self, Link};
use cortex_m_rt::{ExceptionFrame, exception};

use crate::board::{bus_drive, host_uart};
use crate::uart;

/// How the reports begin.
const NAME: &str = "cdpr-fw-stm32f411";

/// Polled writes to USART2, independent of the board's state (the failure may be in it).
struct Host;

impl Link for Host {
    fn release(&mut self) {
        // A transceiver left driving would jam the servos' replies for whoever takes over.
        bus_drive(false);
    }

    fn ready(&mut self) -> bool {
        // Not before `uart::init`: a fault at boot goes unreported.
        uart::tx_enabled(host_uart())
    }

    fn write_byte(&mut self, b: u8) {
        uart::write_byte(host_uart(), b);
    }

    fn flush(&mut self) {
        uart::flush(host_uart());
    }
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    fault::panic(&mut Host, NAME, info)
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    fault::hard_fault(&mut Host, NAME, frame)
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    fault::unexpected_exception(&mut Host, NAME, irqn)
}
