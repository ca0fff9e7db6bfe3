//! CMSDK APB UART (ARM DDI0479C, QEMU hw/char/cmsdk-apb-uart.c): 8N1, one-byte TX and RX buffers.

use crate::mmio::Block;
use crate::ring::Ring;

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
/// INTSTATUS on read, INTCLEAR (write 1 to clear) on write.
const INTSTATUS: usize = 0x0C;
const BAUDDIV: usize = 0x10;

const STATE_TXFULL: u32 = 1 << 0;
const STATE_RXFULL: u32 = 1 << 1;
const STATE_RXOVERRUN: u32 = 1 << 3;

const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
const CTRL_RX_INTEN: u32 = 1 << 3;

const INT_RX: u32 = 1 << 1;

/// The smallest divider the UART accepts (QEMU ignores smaller ones, as after reset).
const MIN_BAUDDIV: u32 = 16;

/// One UART of the APB subsystem, clocked by PCLK.
#[derive(Clone, Copy)]
pub struct Uart {
    regs: Block,
}

impl Uart {
    /// The UART at `base`.
    pub const fn at(base: usize) -> Self {
        Uart { regs: Block::at(base) }
    }

    /// Sets `baud` (from `pclk_hz`), enables TX and RX, and the RX interrupt. Returns the divider,
    /// i.e. the PCLK cycles per bit.
    pub fn init(self, pclk_hz: u32, baud: u32) -> u32 {
        let div = (pclk_hz / baud).max(MIN_BAUDDIV);
        self.regs.write(CTRL, 0);
        self.regs.write(BAUDDIV, div);
        // A stale interrupt or overrun from before a warm restart would otherwise fire at once.
        self.regs.write(INTSTATUS, 0xF);
        self.regs.write(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN);
        div
    }

    /// Makes sure the transmitter can send, whatever state the UART is in (for fault reports, which
    /// may come before `init`); leaves the receiver as it is.
    pub fn ensure_tx(self, pclk_hz: u32, baud: u32) {
        if self.regs.read(BAUDDIV) < MIN_BAUDDIV {
            self.regs.write(BAUDDIV, (pclk_hz / baud).max(MIN_BAUDDIV));
        }
        self.regs.write(CTRL, self.regs.read(CTRL) | CTRL_TX_EN);
    }

    /// Waits until the TX buffer is free, then puts `b` in it.
    pub fn write_byte(self, b: u8) {
        while self.regs.read(STATE) & STATE_TXFULL != 0 {}
        self.regs.write(DATA, u32::from(b));
    }

    /// Waits until the TX buffer is empty, i.e. the last byte has moved to the shift register. The
    /// CMSDK UART has no "shift register empty" flag: its last bits are still on the wire then.
    pub fn flush(self) {
        while self.regs.read(STATE) & STATE_TXFULL != 0 {}
    }

    /// The RX interrupt handler's body: moves every received byte to `ring`; returns how many.
    /// Counts an RX overrun (a byte lost in the UART itself) as a dropped byte.
    pub fn on_rx_interrupt<const N: usize>(self, ring: &Ring<N>) -> u32 {
        // Cleared first, so that a byte arriving while we drain raises the interrupt again
        // rather than waiting unseen in the buffer.
        self.regs.write(INTSTATUS, INT_RX);
        let mut n = 0;
        loop {
            let state = self.regs.read(STATE);
            if state & STATE_RXOVERRUN != 0 {
                self.regs.write(STATE, STATE_RXOVERRUN);
                ring.push_lost();
            }
            if state & STATE_RXFULL == 0 {
                return n;
            }
            ring.push(self.regs.read(DATA) as u8);
            n += 1;
        }
    }
}
