//! Multibody tests, one binary: the analytic validation cases, the fault handling and the
//! loop projection on a light mechanism.

mod faults;
mod projection;
mod validation;
