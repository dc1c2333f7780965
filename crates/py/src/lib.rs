//! # capsimo-py — the Python package `capsimo`
//!
//! A thin PyO3 layer over the root `capsimo` crate: wrapper classes that hold
//! Rust values, one error-mapping module, nothing else. Built by maturin.
