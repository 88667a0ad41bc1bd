//! Multibody tests, one binary: the analytic validation cases and the fault handling.

mod faults;
mod projection;
mod validation;
