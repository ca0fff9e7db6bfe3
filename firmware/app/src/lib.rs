//! The cdpr firmware application: runs `cdpr_core::cycle` (single precision) on a board's servo bus,
//! driven by the host over the host link (`cdpr-link`). Board-agnostic: a board implements [`Board`].
#![no_std]
// The firmware is built for speed (the control cycle); the host-message handling, which runs a few
// times a run, is built for size (`#[optimize(size)]`) so that the Mega's flash keeps its margin.
#![feature(optimize_attribute)]

pub mod app;
pub mod board;
pub mod bus;
pub mod plan;
#[cfg(test)]
mod tests;

pub use app::App;
pub use board::{Board, LossCount, Lost};

/// Runs the firmware on `board`, forever.
pub fn run<B: Board>(board: &mut B) -> ! {
    let mut app = App::new(B::NAME);
    app.run(board)
}
