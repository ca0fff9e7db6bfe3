//! What the board does when the firmware fails: reports a panic or fault on the host UART, halts
//! (`cdpr_fw_cortex_m::fault`).

use core::panic::PanicInfo;

use cdpr_fw_cortex_m::fault::{self, Link};
use cortex_m_rt::{ExceptionFrame, exception};

use crate::SYSCLK_HZ;
use crate::board::{HOST_BAUD, HOST_UART};

/// How the reports begin.
const NAME: &str = "cdpr-fw-mps2";

/// Polled writes to UART0, independent of the board's state (the failure may be in it).
struct Host;

impl Link for Host {
    fn ready(&mut self) -> bool {
        HOST_UART.ensure_tx(SYSCLK_HZ, HOST_BAUD);
        true
    }

    fn write_byte(&mut self, b: u8) {
        HOST_UART.write_byte(b);
    }

    fn flush(&mut self) {
        HOST_UART.flush();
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
