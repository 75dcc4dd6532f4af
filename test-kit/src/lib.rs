//! What the workspace's tests share. A dev-dependency only: no normal dependency may reach
//! this crate (ARCHITECTURE.md; `tests/architecture.rs` checks it).
//!
//! - [`prerequisite`]: the one rule for a test that needs something optional (measured data,
//!   packaged FMUs, the venv's Python tools, a cross compiler or wine): under CI it fails
//!   naming what is missing and how to get it, elsewhere it prints a `SKIP` line and the test
//!   returns.
//! - [`paths`]: where the repository, the packaged FMUs, the measured data and a test's
//!   scratch folder are.
//! - [`master`]: what the master's and the experiments' tests share: the Python reference
//!   tools, the pythonfmu test FMUs, SSP archives, the `cosim` binary, CSV results.
//! - [`fmi`]: a hostile FMI 2.0 host over the FMU library's C ABI (fuzzed call sequences, a
//!   plain host, serialized states).
//! - `readers` (feature `readers`): arbitrary bytes into the master's readers, for its
//!   robustness test and the fuzz targets.

pub mod fmi;
pub mod master;
pub mod paths;
pub mod prerequisite;
#[cfg(feature = "readers")]
pub mod readers;
