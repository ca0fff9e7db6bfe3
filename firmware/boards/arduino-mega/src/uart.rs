//! USART0 (host link, 500 kbaud) and USART1 (RS485 servo bus, 1 Mbit/s): setup, receive interrupts, sending.

use avr_device::atmega2560 as pac;

use crate::ring::Ring;

/// Host-link receive ring, bytes (holds one less): a whole frame of the host (at most 126 bytes) plus
/// a heartbeat, because one arrives while the control cycle computes (tens of ms) without draining it.
pub const HOST_RX_SIZE: usize = 256;
/// Servo-bus receive ring, bytes (holds one less): several SM30 status replies (6 + n bytes each),
/// 127 × 10 µs ≈ 1.27 ms of continuous traffic at 1 Mbit/s.
pub const BUS_RX_SIZE: usize = 128;

/// Host-link transmit ring, bytes (holds one less): the largest frame (150 bytes) and a reply, so
/// that a telemetry frame goes out while the next cycle computes instead of holding the loop for its
/// 20 µs a byte.
pub const HOST_TX_SIZE: usize = 256;

pub static HOST_RX: Ring<HOST_RX_SIZE> = Ring::new();
/// Filled by `host_write`, drained by the USART0 data-register-empty interrupt.
pub static HOST_TX: Ring<HOST_TX_SIZE> = Ring::new();
pub static BUS_RX: Ring<BUS_RX_SIZE> = Ring::new();

/// USART0 baud divisor with U2X0: 16 MHz / (8 × (3 + 1)) = 500 000 baud, 0 % error; the Mega's
/// 16U2 USB bridge, also clocked at 16 MHz, produces the same rate exactly.
pub const UBRR0_500K: u16 = 3;
/// USART1 baud divisor with U2X1: 16 MHz / (8 × (1 + 1)) = 1 000 000 baud, 0 % error (the servos'
/// 1 Mbit/s). U2X halves the receiver's oversampling (8 samples a bit instead of 16), which an
/// exact divisor makes harmless.
pub const UBRR1_1M: u16 = 1;

// UCSRnA/B/C bit positions, the same for all four USARTs (datasheet, USART register description).
const TXC: u8 = 1 << 6;
const UDRE: u8 = 1 << 5;
const FE: u8 = 1 << 4;
const DOR: u8 = 1 << 3;
const U2X: u8 = 1 << 1;
const RXCIE: u8 = 1 << 7;
const UDRIE: u8 = 1 << 5;
const RXEN: u8 = 1 << 4;
const TXEN: u8 = 1 << 3;
/// UCSZn1:0 = 3 with UCSZn2 = 0: 8 data bits; no parity, 1 stop bit, asynchronous (8N1, as SM30s use).
const FRAME_8N1: u8 = 0b0000_0110;

/// The RS485 transceiver's DE and /RE, tied together (high = drive the bus, low = listen): Arduino
/// digital pin 22 = PA0, on the Mega's double-row header. PA0's only alternate function is the
/// external-memory bus (AD0), which the Mega does not use. Pins 2/3 (PE4/PE5) were avoided: they
/// carry INT4/INT5, the only external interrupts not shared with USART1 (INT2/3) or I2C (INT0/1),
/// and timer outputs OC3B/OC3C. (simavr also polls a low INTn pin every cycle; see the harness.)
/// Hardware should pull DE//RE low (e.g. 10 kΩ) so the transceiver listens while the MCU is in reset.
pub const BUS_DIR_ARDUINO_PIN: u8 = 22;
/// The pin's port bit (PA0).
pub const BUS_DIR_PORT_BIT: u8 = 0;
/// Data-space address of PORTA; DDRA is the byte below it (each port's PINx, DDRx, PORTx are
/// consecutive in the register map). Moving the pin means changing this and the bit only (keep
/// it a port in the low I/O space, PORTA..PORTG, so that sbi/cbi still apply).
const BUS_DIR_PORT: *mut u8 = 0x22 as *mut u8;

#[inline(always)]
fn bus_dir_set(drive: bool) {
    // volatile read-modify-write of one bit at a constant low I/O address: LLVM emits a single
    // sbi/cbi (checked in the disassembly), atomic against interrupts touching the same port
    unsafe {
        let v = BUS_DIR_PORT.read_volatile();
        let bit = 1 << BUS_DIR_PORT_BIT;
        BUS_DIR_PORT.write_volatile(if drive { v | bit } else { v & !bit });
    }
}

/// Releases the bus (listen). Also used by the panic handler.
#[inline(always)]
pub fn bus_release() {
    bus_dir_set(false);
}

/// PD2 = RXD1 (Arduino pin 19): pulled up because the MAX485 floats its RO output while /RE is high.
const RXD1_PORTD_BIT: u8 = 2;

/// Receive errors flagged by the USART hardware (framing error or hardware overrun), wrapping at 256.
/// Written only by the RX interrupts; bytes with errors are still queued (the frame checksum
/// decides); the board reports what these gained (`Board::host_read`, `bus_read`).
pub static mut HOST_RX_ERRORS: u8 = 0;
pub static mut BUS_RX_ERRORS: u8 = 0;

/// Sets both USARTs to 8N1 with U2X, enables transmitter, receiver and receive interrupt, and puts
/// the bus transceiver in listen mode. Interrupts must be enabled afterwards by the caller.
pub fn init(u0: &pac::USART0, u1: &pac::USART1, portd: &pac::PORTD) {
    // direction pin first: listening (low) before USART1 can see any byte
    bus_dir_set(false);
    unsafe {
        let ddr = BUS_DIR_PORT.sub(1);
        ddr.write_volatile(ddr.read_volatile() | 1 << BUS_DIR_PORT_BIT);
    }
    portd.portd().modify(|r, w| unsafe { w.bits(r.bits() | (1 << RXD1_PORTD_BIT)) });

    // U2X before UBRR, frame format before UBRR too: the chip does not care about the order, but
    // simavr (1.6 and later) computes its UART's frame time only when UBRRnL is written, from the
    // U2Xn and UCSZn bits of that moment; written after, U2X would leave its UART at half the baud
    // rate (22 µs a byte on the bus, 44 µs on the host link, checked with the harness).
    u0.ucsr0a().write(|w| unsafe { w.bits(U2X) });
    u0.ucsr0c().write(|w| unsafe { w.bits(FRAME_8N1) });
    u0.ubrr0().write(|w| unsafe { w.bits(UBRR0_500K) });
    u0.ucsr0b().write(|w| unsafe { w.bits(RXCIE | RXEN | TXEN) });

    u1.ucsr1a().write(|w| unsafe { w.bits(U2X) });
    u1.ucsr1c().write(|w| unsafe { w.bits(FRAME_8N1) });
    u1.ubrr1().write(|w| unsafe { w.bits(UBRR1_1M) });
    u1.ucsr1b().write(|w| unsafe { w.bits(RXCIE | RXEN | TXEN) });
}

/// Queues bytes for the host: the USART0 data-register-empty interrupt sends them (20 µs a byte at
/// 500 kbaud) while the caller goes on. Waits only while the ring is full.
pub fn host_write(u0: &pac::USART0, bytes: &[u8]) {
    for &b in bytes {
        // SAFETY: the main loop is HOST_TX's only producer (the panic handler writes directly).
        while !unsafe { HOST_TX.try_push(b) } {
            host_tx_start(u0);
        }
    }
    host_tx_start(u0);
}

/// Lets the data-register-empty interrupt run (it turns itself off when the ring is empty). The
/// read-modify-write of UCSR0B runs with interrupts off, so that it cannot undo the interrupt's.
#[inline(always)]
fn host_tx_start(u0: &pac::USART0) {
    avr_device::interrupt::free(|_| u0.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() | UDRIE) }));
}

/// Writes bytes to the host by polling, for the panic handler (interrupts off): first what
/// `HOST_TX` still holds, then `bytes`.
pub fn host_write_blocking(u0: &pac::USART0, bytes: &[u8]) {
    u0.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() & !UDRIE) });
    let queued = core::iter::from_fn(|| HOST_TX.pop());
    for b in queued.chain(bytes.iter().copied()) {
        while u0.ucsr0a().read().bits() & UDRE == 0 {}
        u0.udr0().write(|w| unsafe { w.bits(b) });
    }
}

/// Sends one frame on the RS485 bus and returns when its last stop bit has left (10 µs per byte).
/// Drops whatever the bus ring held before the frame (see below); bytes received from the moment
/// the frame starts are kept for the caller.
pub fn bus_send(u1: &pac::USART1, bytes: &[u8]) {
    if bytes.is_empty() {
        return;
    }
    // Stale bytes go *before* sending, never after: the late end of an earlier transaction's replies
    // or noise while nobody was listening is no answer to this frame. Clearing once the last stop
    // bit has left (to drop a glitch at the DE edge) would race the answer itself: a servo with
    // return delay 0 starts its reply right after that stop bit, the emulated bus (simavr's pty
    // bridge) can have it queued already, and one interrupt delaying the clear by more than a byte
    // time (10 µs) would throw the reply's first bytes away. A glitch byte at the DE edge is instead
    // garbage in front of the reply, which the status decoder skips (it resynchronises on FF FF and
    // checks the checksum). While DE is high /RE is too, so nothing is received during the frame.
    BUS_RX.clear();
    bus_dir_set(true);
    for &b in bytes {
        while u1.ucsr1a().read().bits() & UDRE == 0 {}
        // Clear TXC right after loading UDR, with interrupts off between the two: TXC can then only
        // rise once this byte (the last one, eventually) has left. Cleared before the write instead,
        // an interrupt delaying the next write could let TXC rise mid-frame and release the bus
        // early. Writing UCSR1A also rewrites U2X1 (kept set) and MPCM1 (0).
        avr_device::interrupt::free(|_| {
            u1.udr1().write(|w| unsafe { w.bits(b) });
            u1.ucsr1a().write(|w| unsafe { w.bits(U2X | TXC) });
        });
    }
    while u1.ucsr1a().read().bits() & TXC == 0 {}
    // listen at once: the reply may start right after the last stop bit (return delay 0)
    bus_dir_set(false);
}

/// True once USART0's transmitter is on, i.e. after `init`: the panic handler may then use it.
pub fn host_tx_enabled(u0: &pac::USART0) -> bool {
    u0.ucsr0b().read().bits() & TXEN != 0
}

#[inline(always)]
fn count_error(status: u8, counter: *mut u8) {
    if status & (FE | DOR) != 0 {
        unsafe { counter.write_volatile(counter.read_volatile().wrapping_add(1)) }
    }
}

#[avr_device::interrupt(atmega2560)]
fn USART0_RX() {
    let u0 = unsafe { &*pac::USART0::ptr() };
    // status before data: reading UDR0 pops the hardware FIFO and with it FE0/DOR0
    let status = u0.ucsr0a().read().bits();
    let byte = u0.udr0().read().bits();
    count_error(status, &raw mut HOST_RX_ERRORS);
    // SAFETY: this interrupt is HOST_RX's only producer
    unsafe { HOST_RX.push(byte) };
}

#[avr_device::interrupt(atmega2560)]
fn USART0_UDRE() {
    let u0 = unsafe { &*pac::USART0::ptr() };
    // This interrupt is HOST_TX's only consumer (but for the panic handler, which runs with
    // interrupts off).
    match HOST_TX.pop() {
        Some(b) => {
            u0.udr0().write(|w| unsafe { w.bits(b) });
        }
        None => {
            u0.ucsr0b().modify(|r, w| unsafe { w.bits(r.bits() & !UDRIE) });
        }
    }
}

#[avr_device::interrupt(atmega2560)]
fn USART1_RX() {
    let u1 = unsafe { &*pac::USART1::ptr() };
    let status = u1.ucsr1a().read().bits();
    let byte = u1.udr1().read().bits();
    count_error(status, &raw mut BUS_RX_ERRORS);
    // SAFETY: this interrupt is BUS_RX's only producer
    unsafe { BUS_RX.push(byte) };
}
