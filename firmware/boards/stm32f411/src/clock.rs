//! The clock tree: SYSCLK 100 MHz from the internal 16 MHz RC oscillator through the PLL.
//!
//! HSI rather than a crystal because the boards differ (the Black Pill has 25 MHz, the Nucleo-F411RE
//! either none or the ST-Link's 8 MHz): HSI runs every F411 the same. It is trimmed to 1 % at 25 °C
//! (datasheet DS10314, table 39); a UART tolerates about 3 % between both ends at 16x
//! oversampling (RM0383 section 19.3.5), so the servos' 1 Mbit/s link still holds with margin.

use crate::pac;

/// SYSCLK = HCLK: the core, the DWT cycle counter, AHB.
pub const SYSCLK_HZ: u32 = 100_000_000;
/// APB1 (USART2, TIM2) at HCLK / 2: its limit is 50 MHz (datasheet, table 14).
pub const PCLK1_HZ: u32 = SYSCLK_HZ / 2;
/// APB2 (USART1) at HCLK.
pub const PCLK2_HZ: u32 = SYSCLK_HZ;
/// TIM2's clock: twice PCLK1 when the APB1 prescaler is not 1 (RM0383 section 6.2).
pub const TIM2_HZ: u32 = 2 * PCLK1_HZ;

/// Switches SYSCLK to the PLL at 100 MHz: HSI / M 8 = 2 MHz into the VCO, × N 100 = 200 MHz,
/// / P 2 = 100 MHz; / Q 5 = 40 MHz for the (unused) 48 MHz domain, within its limit.
pub fn start(rcc: &pac::RCC, pwr: &pac::PWR, flash: &pac::FLASH) {
    // Voltage scale 1 (above 84 MHz, RM0383 section 5.1.3), set before the PLL starts.
    rcc.apb1enr().modify(|_, w| w.pwren().set_bit());
    pwr.cr().modify(|_, w| unsafe { w.vos().bits(0b11) });
    // 3 wait states from 90 to 100 MHz at 2.7-3.6 V (RM0383 table 5); prefetch and caches on.
    flash.acr().modify(|_, w| w.latency().ws3().prften().set_bit().icen().set_bit().dcen().set_bit());
    while !flash.acr().read().latency().is_ws3() {}
    rcc.pllcfgr().write(|w| unsafe { w.pllsrc().hsi().pllm().bits(8).plln().bits(100).pllp().div2().pllq().bits(5) });
    rcc.cr().modify(|_, w| w.pllon().set_bit());
    while rcc.cr().read().pllrdy().bit_is_clear() {}
    rcc.cfgr().modify(|_, w| w.hpre().div1().ppre1().div2().ppre2().div1());
    rcc.cfgr().modify(|_, w| w.sw().pll());
    while !rcc.cfgr().read().sws().is_pll() {}
}
