//! `Stm32f411`: the `Board` of an STM32F411 — host link on USART2, servo bus on USART1 through an
//! RS485 transceiver with its direction on PA8, tick and clocks on TIM2, DWT cycle counter.

use cdpr_firmware::{Board, LossCount, Lost};
use cortex_m::peripheral::{DWT, NVIC};

use crate::clock::{self, PCLK1_HZ, PCLK2_HZ, SYSCLK_HZ};
use crate::pac::{self, Interrupt, interrupt};
use crate::ring::Ring;
use crate::tick::{self, Tick};
use crate::{stack, uart};

/// Host link rate, bit/s: what cdpr-cli's `--link-baud` assumes (the Mega's too).
pub const HOST_BAUD: u32 = 500_000;
/// Servo bus rate, bit/s: the servos' 1 Mbit/s (cdpr-cli `--baud` default).
const BUS_BAUD: u32 = 1_000_000;
/// The RS485 transceiver's DE and /RE (tied): PA8, high while sending.
const BUS_DIR_PIN: u8 = 8;

/// What the RX interrupts have received and the application not yet read: 1 KiB holds 20 ms of the
/// host link at 500 kbit/s; 512 B holds the longest servo reply burst several times over.
static HOST_RX: Ring<1024> = Ring::new();
static BUS_RX: Ring<512> = Ring::new();

/// USART2 (PA2 TX, PA3 RX): on a Nucleo-F411RE, the ST-Link's virtual COM port.
pub fn host_uart() -> &'static uart::Regs {
    // SAFETY: shared reference to memory-mapped registers; after `take` only this board and the
    // fault reporter (which runs with everything else stopped) use USART2.
    unsafe { &*pac::USART2::ptr() }
}

fn bus_uart() -> &'static uart::Regs {
    // SAFETY: as for host_uart; USART1 is the bus's alone.
    unsafe { &*pac::USART1::ptr() }
}

/// Drives (true) or releases the bus: PA8 through GPIOA's atomic set/reset register.
pub fn bus_drive(transmit: bool) {
    // SAFETY: BSRR writes touch only the named pin, so they race with nothing.
    let gpioa = unsafe { &*pac::GPIOA::ptr() };
    let bit = if transmit { BUS_DIR_PIN } else { BUS_DIR_PIN + 16 };
    gpioa.bsrr().write(|w| unsafe { w.bits(1 << bit) });
}

/// The STM32F411 board. Only one exists (`take`): the rings have one consumer.
pub struct Stm32f411 {
    tick: Tick,
    /// What the rings' loss counts (overruns of the ring and of the USART) were last reported at.
    host_losses: LossCount,
    bus_losses: LossCount,
}

impl Stm32f411 {
    /// Brings the board up: 100 MHz, the pins, both USARTs with their RX interrupts, TIM2, the
    /// cycle counter. `None` if called twice.
    pub fn take() -> Option<Self> {
        let mut core = cortex_m::Peripherals::take()?;
        // SAFETY: once only, behind cortex_m::Peripherals::take above.
        let dp = unsafe { pac::Peripherals::steal() };
        clock::start(&dp.RCC, &dp.PWR, &dp.FLASH);
        core.DCB.enable_trace();
        core.DWT.enable_cycle_counter();

        dp.RCC.ahb1enr().modify(|_, w| w.gpioaen().set_bit());
        dp.RCC.apb1enr().modify(|_, w| w.usart2en().set_bit());
        dp.RCC.apb2enr().modify(|_, w| w.usart1en().set_bit());
        let gpioa = &dp.GPIOA;
        // The bus released before PA8 becomes an output, so that it never drives the bus at boot
        // (a 10 kΩ pull-down on DE keeps it released while the pin floats in reset).
        bus_drive(false);
        gpioa.moder().modify(|_, w| {
            w.moder2().alternate().moder3().alternate().moder8().output().moder9().alternate().moder10().alternate()
        });
        // AF7 = USART1/USART2 on PA2, PA3, PA9, PA10 (datasheet DS10314, table 9).
        gpioa.afrl().modify(|_, w| w.afrl2().af7().afrl3().af7());
        gpioa.afrh().modify(|_, w| w.afrh9().af7().afrh10().af7());
        // 1 Mbit/s edges need more than the reset's low speed; RX pulled up so that the line idles
        // high while the transceiver's receiver is off (it is while driving, /RE tied to DE).
        gpioa.ospeedr().modify(|_, w| w.ospeedr9().high_speed().ospeedr8().high_speed());
        gpioa.pupdr().modify(|_, w| w.pupdr10().pull_up().pupdr3().pull_up());

        uart::init(host_uart(), PCLK1_HZ, HOST_BAUD);
        uart::init(bus_uart(), PCLK2_HZ, BUS_BAUD);
        tick::start(&dp.RCC);
        // RX first: at 1 Mbit/s a byte waits in the USART's one-byte buffer only 10 µs, and the
        // tick handler must not delay it (it is a few instructions).
        // SAFETY: setting priorities before unmasking; no priority-based critical sections exist.
        unsafe {
            core.NVIC.set_priority(Interrupt::USART1, 0x00);
            core.NVIC.set_priority(Interrupt::USART2, 0x00);
            core.NVIC.set_priority(Interrupt::TIM2, 0x40);
            NVIC::unmask(Interrupt::USART1);
            NVIC::unmask(Interrupt::USART2);
            NVIC::unmask(Interrupt::TIM2);
        }
        Some(Stm32f411 { tick: Tick::new(), host_losses: LossCount::new(), bus_losses: LossCount::new() })
    }
}

impl Board for Stm32f411 {
    const NAME: &'static str = "stm32f411";

    fn host_read(&mut self) -> Result<Option<u8>, Lost> {
        self.host_losses.check(HOST_RX.dropped(), 32)?;
        Ok(HOST_RX.pop())
    }

    fn host_write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            uart::write_byte(host_uart(), b);
        }
    }

    fn bus_send(&mut self, bytes: &[u8]) {
        // Stale bytes (a late reply, line noise) must not be taken for the reply to this frame.
        BUS_RX.clear();
        bus_drive(true);
        for &b in bytes {
            uart::write_byte(bus_uart(), b);
        }
        // Released only once the stop bit of the last byte is out, or it would be cut off.
        uart::flush(bus_uart());
        bus_drive(false);
    }

    fn bus_read(&mut self) -> Result<Option<u8>, Lost> {
        self.bus_losses.check(BUS_RX.dropped(), 32)?;
        Ok(BUS_RX.pop())
    }

    fn micros(&self) -> u32 {
        tick::micros()
    }

    fn set_period_us(&mut self, period_us: u32) {
        self.tick.set_period_us(period_us);
    }

    fn poll_tick(&mut self) -> Option<u32> {
        self.tick.poll()
    }

    fn cycles(&self) -> u32 {
        DWT::cycle_count()
    }

    fn cpu_hz(&self) -> u32 {
        SYSCLK_HZ
    }

    fn stack_free(&self) -> Option<u32> {
        Some(stack::free_bytes())
    }
}

#[interrupt]
fn USART1() {
    uart::on_rx_interrupt(bus_uart(), &BUS_RX);
}

#[interrupt]
fn USART2() {
    uart::on_rx_interrupt(host_uart(), &HOST_RX);
}
