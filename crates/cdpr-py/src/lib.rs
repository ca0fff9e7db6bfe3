//! Python bindings for cdpr: an empty crate until issue 6 adds the pyo3 module.
