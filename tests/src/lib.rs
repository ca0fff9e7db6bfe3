//! Shared helpers for the end-to-end tests that cross crates (the tests live in `tests/tests/`).
