//! The cdpr firmware application: runs `cdpr_core::cycle` (single precision) on a board's servo bus,
//! driven by the host over the host link (`cdpr-link`). Board-agnostic: a board implements [`Board`].
#![no_std]

pub mod app;
pub mod board;
pub mod bus;
pub mod convert;
pub mod plan;

pub use app::App;
pub use board::Board;

/// Runs the firmware on `board`, forever.
pub fn run<B: Board>(board: &mut B) -> ! {
    let mut app = App::new(B::NAME);
    app.run(board)
}
