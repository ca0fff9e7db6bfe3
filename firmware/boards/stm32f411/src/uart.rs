//! The two USARTs: 8N1, 16x oversampling, polled sends, received bytes moved to a ring by the RX
//! interrupt.

use crate::pac;
use crate::ring::Ring;

/// USART1 and USART2 share a register layout (the PAC's `usart1::RegisterBlock`).
pub type Regs = pac::usart1::RegisterBlock;

/// Sets `baud` from the USART's bus clock, enables TX, RX and the RX interrupt. At 16x
/// oversampling BRR is the clock over the baud rate (RM0383 section 19.3.4): 100 for both links
/// here (50 MHz / 500 kbit/s, 100 MHz / 1 Mbit/s), exact.
pub fn init(u: &Regs, pclk_hz: u32, baud: u32) {
    u.cr1().write(|w| w);
    // BRR is 16 bits: a divider above 65 535 (below 763 baud at 50 MHz) is cut to that.
    let div = ((pclk_hz + baud / 2) / baud).min(u32::from(u16::MAX)) as u16;
    u.brr().write(|w| unsafe { w.bits(div) });
    u.cr1().write(|w| w.ue().set_bit().te().set_bit().re().set_bit().rxneie().set_bit());
}

/// Whether the transmitter is on (a fault report may come before `init`).
pub fn tx_enabled(u: &Regs) -> bool {
    let cr1 = u.cr1().read();
    cr1.ue().bit_is_set() && cr1.te().bit_is_set()
}

/// Waits until the data register is free, then puts `b` in it.
pub fn write_byte(u: &Regs, b: u8) {
    while u.sr().read().txe().bit_is_clear() {}
    u.dr().write(|w| unsafe { w.bits(u16::from(b)) });
}

/// Waits until the last byte has left the shift register, stop bit included (TC).
pub fn flush(u: &Regs) {
    while u.sr().read().tc().bit_is_clear() {}
}

/// The RX interrupt handler's body: moves the received byte to `ring`. A byte with a framing or
/// noise error is counted lost rather than passed on, and so is one the USART overran: reading SR
/// then DR clears all three flags (RM0383 section 19.6.1).
pub fn on_rx_interrupt<const N: usize>(u: &Regs, ring: &Ring<N>) {
    let sr = u.sr().read();
    if sr.rxne().bit_is_clear() && sr.ore().bit_is_clear() {
        return;
    }
    let b = u.dr().read().bits() as u8;
    if sr.ore().bit_is_set() {
        ring.push_lost();
    }
    if sr.fe().bit_is_set() || sr.nf().bit_is_set() {
        ring.push_lost();
    } else {
        ring.push(b);
    }
}
