//! `Mps2`: the `Board` of the AN386 — host link on UART0, servo bus on UART1, tick, clocks, stack.

use cdpr_firmware::{Board, LossCount, Lost};
use cortex_m::peripheral::NVIC;

use crate::ring::Ring;
use crate::tick::Tick;
use crate::uart::Uart;
use crate::vectors::Irq;
use crate::{SYSCLK_HZ, clock, heartbeat, stack};

/// UART0 (hw/arm/mps2.c: 0x40004000, RX IRQ 0): the host link, QEMU's first `-serial`.
pub const HOST_UART: Uart = Uart::at(0x4000_4000);
/// UART1 (0x40005000, RX IRQ 2): the servo bus, QEMU's second `-serial`.
const BUS_UART: Uart = Uart::at(0x4000_5000);

/// Host link rate, bit/s. QEMU's pty ignores it; a real board's USB-serial bridge would not.
pub const HOST_BAUD: u32 = 1_000_000;
/// Servo bus rate, bit/s: the servos' 1 Mbit/s (cdpr-cli `--baud` default).
const BUS_BAUD: u32 = 1_000_000;

/// What the RX interrupts have received and the application not yet read. 1 KiB holds 10 ms
/// of the host link at 1 Mbit/s; 512 B holds the longest servo reply burst several times over.
static HOST_RX: Ring<1024> = Ring::new();
static BUS_RX: Ring<512> = Ring::new();

/// The AN386 board. Only one exists (`take`): the rings have one consumer.
pub struct Mps2 {
    tick: Tick,
    /// PCLK cycles per bit on the bus (UART1's BAUDDIV).
    bus_bit_cycles: u32,
    /// What the rings' loss counts (overruns of the ring and of the UART) were last reported at.
    host_losses: LossCount,
    bus_losses: LossCount,
}

impl Mps2 {
    /// Brings the board up: the time base, both UARTs with their RX interrupts, the tick timer
    /// stopped. `None` if called twice.
    pub fn take() -> Option<Self> {
        let mut core = cortex_m::Peripherals::take()?;
        clock::start();
        HOST_UART.init(SYSCLK_HZ, HOST_BAUD);
        let bus_bit_cycles = BUS_UART.init(SYSCLK_HZ, BUS_BAUD);
        heartbeat::start();
        // RX first: a byte waits in the one-byte UART buffer only as long as the handler takes to
        // run, and the tick or wrap handler must not delay it (both are a few instructions).
        // SAFETY: setting priorities before unmasking; no priority-based critical sections exist.
        unsafe {
            core.NVIC.set_priority(Irq::Uart0Rx, 0x00);
            core.NVIC.set_priority(Irq::Uart1Rx, 0x00);
            core.NVIC.set_priority(Irq::Timer0, 0x40);
            core.NVIC.set_priority(Irq::DualTimer, 0x40);
            NVIC::unmask(Irq::Uart0Rx);
            NVIC::unmask(Irq::Uart1Rx);
            NVIC::unmask(Irq::Timer0);
            NVIC::unmask(Irq::DualTimer);
        }
        Some(Mps2 { tick: Tick::new(), bus_bit_cycles, host_losses: LossCount::new(), bus_losses: LossCount::new() })
    }

    /// Sleeps (WFI) until an interrupt (a received byte, a tick), unless a
    /// byte is already waiting in either ring or a tick is due. Under QEMU this frees the host core
    /// that a polling loop would spin on (`Board::idle` calls it; so do the checks).
    pub fn idle(&self) {
        // Masked between the check and WFI, so that an interrupt in between still wakes it (it is
        // then taken when unmasked).
        cortex_m::interrupt::disable();
        if HOST_RX.is_empty() && BUS_RX.is_empty() && !self.tick.due() {
            cortex_m::asm::wfi();
        }
        // SAFETY: undoes the disable above; the caller runs with interrupts enabled.
        unsafe { cortex_m::interrupt::enable() };
    }

    /// Bytes lost on the host link since boot (RX ring full or UART overrun). Board-specific: the
    /// `Board` trait has no place for it yet.
    #[cfg_attr(not(feature = "tick-check"), expect(dead_code, reason = "read by tick-check only"))]
    pub fn host_rx_lost(&self) -> u32 {
        HOST_RX.dropped()
    }

    /// Bytes lost on the servo bus since boot (RX ring full or UART overrun).
    #[cfg_attr(not(feature = "tick-check"), expect(dead_code, reason = "read by tick-check only"))]
    pub fn bus_rx_lost(&self) -> u32 {
        BUS_RX.dropped()
    }
}

/// The RS485 driver-enable (DE) of the bus transceiver. The AN386 has none: QEMU's UART1 is a
/// plain byte pipe, so this is a no-op hook where a real board drives its DE (and /RE) pin.
fn bus_drive(_transmit: bool) {}

impl Board for Mps2 {
    const NAME: &'static str = "mps2-an386";
    // QEMU's UART hands received bytes over at its main loop's pace: 84 reply bytes take 1.9 ms
    // (worst 3.9 ms) with the core idling between polls, against 0.84 ms on a 1 Mbit/s wire.
    const REPLY_MARGIN_US: u32 = 30_000;

    fn idle(&mut self) {
        Mps2::idle(self);
    }

    fn host_read(&mut self) -> Result<Option<u8>, Lost> {
        self.host_losses.check(HOST_RX.dropped(), 32)?;
        Ok(HOST_RX.pop())
    }

    fn host_write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            HOST_UART.write_byte(b);
        }
    }

    fn bus_send(&mut self, bytes: &[u8]) {
        // Stale bytes (a late reply, line noise) must not be taken for the reply to this frame.
        BUS_RX.clear();
        bus_drive(true);
        for &b in bytes {
            BUS_UART.write_byte(b);
        }
        BUS_UART.flush();
        // The last byte is in the shift register now: hold the bus for its 10 bit times
        // (start, 8 data, stop) before releasing it, or the stop bit would be cut off.
        clock::delay_cycles(10 * self.bus_bit_cycles);
        bus_drive(false);
        // Not cleared again here: QEMU's UART sends at once, so the emulated servos' reply may already
        // be arriving; a transceiver with its receiver off while driving (MAX485, /RE tied to DE)
        // returns no echo to drop.
    }

    fn bus_read(&mut self) -> Result<Option<u8>, Lost> {
        self.bus_losses.check(BUS_RX.dropped(), 32)?;
        Ok(BUS_RX.pop())
    }

    fn micros(&self) -> u32 {
        clock::micros()
    }

    fn set_period_us(&mut self, period_us: u32) {
        self.tick.set_period_us(period_us, SYSCLK_HZ);
    }

    fn poll_tick(&mut self) -> Option<u32> {
        self.tick.poll()
    }

    fn cycles(&self) -> u32 {
        clock::cycles()
    }

    fn cpu_hz(&self) -> u32 {
        SYSCLK_HZ
    }

    fn stack_free(&self) -> Option<u32> {
        Some(stack::free_bytes())
    }
}

/// UART0's RX interrupt handler (the vector table's entry 0).
pub extern "C" fn on_uart0_rx() {
    HOST_UART.on_rx_interrupt(&HOST_RX);
}

/// UART1's RX interrupt handler (entry 2).
pub extern "C" fn on_uart1_rx() {
    BUS_UART.on_rx_interrupt(&BUS_RX);
}
