//! The Arduino Mega 2560 board (ATmega2560, 16 MHz): host link, RS485 servo bus, tick and clocks.
#![no_std]
#![feature(abi_avr_interrupt, asm_experimental_arch)]

mod ring;
pub mod stack;
pub mod timers;
pub mod uart;

use avr_device::atmega2560 as pac;
use cdpr_firmware::{Board, LossCount, Lost};

pub use uart::{BUS_DIR_ARDUINO_PIN, BUS_DIR_PORT_BIT, BUS_RX_SIZE, HOST_RX_SIZE};

/// The Mega's crystal.
pub const CPU_HZ: u32 = 16_000_000;

/// Sent on the host link by the panic handler before it halts, so a host can tell a dead board
/// from a silent one (the firmware has no room for panic messages).
pub const PANIC_MARKER: &[u8] = b"\n!PANIC\n";

/// Peripheral usage (Arduino Mega 2560 header):
/// - USART0 (pins 0/1, wired to the 16U2 USB bridge): host link, 500 000 baud 8N1, U2X, UBRR0 = 3.
/// - USART1 (pins 18 TX1 / 19 RX1): servo bus through a MAX485, 1 Mbit/s 8N1, U2X, UBRR1 = 1;
///   DE and /RE tied to pin 22 (PA0).
/// - Timer1: the tick (CTC on OCR1A). Timer3: clk/1 free-running clock for `cycles`/`micros`.
///   Timer0/2/4/5 and USART2/3 are left for the application.
pub struct Mega {
    usart0: pac::USART0,
    usart1: pac::USART1,
    tc1: pac::TC1,
    tc3: pac::TC3,
    /// Tick count seen by the last `poll_tick`/`wait_tick` (or `set_period_us`).
    last_tick: u32,
    /// The stack's high-water scan, a step per `stack_free` call.
    stack: stack::Sweep,
    /// What the receivers' loss counts (ring overruns plus hardware errors) were last reported at.
    host_losses: LossCount,
    bus_losses: LossCount,
}

impl Mega {
    /// Paints the stack, sets up the USARTs and timers and enables interrupts. Call once at the
    /// top of `main`; panics if the peripherals were already taken.
    pub fn take() -> Self {
        stack::paint();
        let dp = pac::Peripherals::take().unwrap();
        uart::init(&dp.USART0, &dp.USART1, &dp.PORTD);
        timers::init(&dp.TC3, &dp.CPU);
        let mut board = Mega {
            usart0: dp.USART0,
            usart1: dp.USART1,
            tc1: dp.TC1,
            tc3: dp.TC3,
            last_tick: 0,
            stack: stack::Sweep::new(),
            host_losses: LossCount::new(),
            bus_losses: LossCount::new(),
        };
        // a tick exists from boot (the app's `run` sets its own period first thing anyway)
        board.set_period_us(1_000);
        unsafe { avr_device::interrupt::enable() };
        board
    }

    /// Like [`Board::poll_tick`] but sleeps in idle mode (USARTs and timers keep running, any
    /// interrupt wakes) until the tick, for loops with nothing else to do; returns the ticks missed.
    /// Wakes about 70 cycles after the Timer1 match (measured in simavr).
    pub fn wait_tick(&mut self) -> u32 {
        let now = timers::wait_tick_after(self.last_tick);
        let missed = now.wrapping_sub(self.last_tick).wrapping_sub(1);
        self.last_tick = now;
        missed
    }

    /// Bytes lost because the host ring was full (wraps at 256).
    pub fn host_rx_overruns(&self) -> u8 {
        uart::HOST_RX.overruns()
    }

    /// Bytes lost because the bus ring was full (wraps at 256).
    pub fn bus_rx_overruns(&self) -> u8 {
        uart::BUS_RX.overruns()
    }

    /// Bytes received on the bus with a framing error or after a hardware overrun (wraps at 256).
    pub fn bus_rx_errors(&self) -> u8 {
        unsafe { (&raw const uart::BUS_RX_ERRORS).read_volatile() }
    }

    /// Bytes received from the host with a framing error or after a hardware overrun (wraps at 256).
    pub fn host_rx_errors(&self) -> u8 {
        unsafe { (&raw const uart::HOST_RX_ERRORS).read_volatile() }
    }
}

impl Board for Mega {
    const NAME: &'static str = "arduino-mega";
    // A real bus answers within 1 ms; simavr's pty bridge and the simulated bus's wire pacing add a few
    // more. A longer wait only costs time when a servo is silent, and then the run stops anyway.
    const REPLY_MARGIN_US: u32 = 8_000;

    fn host_read(&mut self) -> Result<Option<u8>, Lost> {
        // Two wrapping byte counts summed wrap at 256 too.
        self.host_losses.check(u32::from(self.host_rx_overruns().wrapping_add(self.host_rx_errors())), 8)?;
        Ok(uart::HOST_RX.pop())
    }

    fn host_write(&mut self, bytes: &[u8]) {
        uart::host_write(&self.usart0, bytes);
    }

    fn bus_send(&mut self, bytes: &[u8]) {
        uart::bus_send(&self.usart1, bytes);
    }

    fn bus_read(&mut self) -> Result<Option<u8>, Lost> {
        self.bus_losses.check(u32::from(self.bus_rx_overruns().wrapping_add(self.bus_rx_errors())), 8)?;
        Ok(uart::BUS_RX.pop())
    }

    fn micros(&self) -> u32 {
        timers::micros(&self.tc3)
    }

    /// Clamped to [`timers::MIN_PERIOD_US`], [`timers::MAX_PERIOD_US`]; see [`timers::set_period`]
    /// for when the period is exact. Restarts the tick: the next one comes a full period later.
    fn set_period_us(&mut self, period_us: u32) {
        self.last_tick = timers::set_period(&self.tc1, period_us);
    }

    fn poll_tick(&mut self) -> Option<u32> {
        let now = timers::ticks();
        if now == self.last_tick {
            return None;
        }
        let missed = now.wrapping_sub(self.last_tick).wrapping_sub(1);
        self.last_tick = now;
        Some(missed)
    }

    fn cycles(&self) -> u32 {
        timers::cycles(&self.tc3)
    }

    fn cpu_hz(&self) -> u32 {
        CPU_HZ
    }

    /// Lags the stack by up to one sweep (see [`stack::Sweep`]).
    fn stack_free(&self) -> Option<u32> {
        Some(self.stack.step())
    }
}

/// Halts: interrupts off, bus released, [`PANIC_MARKER`] on the host link, then sleep with
/// interrupts disabled, which only a reset ends (simavr reports it as the firmware halting).
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    avr_device::interrupt::disable();
    // SAFETY: nothing else runs any more; the handler owns the hardware from here on.
    let dp = unsafe { pac::Peripherals::steal() };
    uart::bus_release();
    if uart::host_tx_enabled(&dp.USART0) {
        uart::host_write_blocking(&dp.USART0, PANIC_MARKER);
        // let the last byte leave before the clock stops
        while dp.USART0.ucsr0a().read().txc0().bit_is_clear() {}
    }
    dp.CPU.smcr().write(|w| unsafe { w.bits(timers::SMCR_IDLE) });
    loop {
        unsafe { core::arch::asm!("sleep") };
    }
}
