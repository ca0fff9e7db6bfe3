//! Robot description files (TOML): being written.
