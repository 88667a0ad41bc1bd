//! Multibody tests, one binary: the analytic validation cases, the fault handling and the
//! loop projection on a light mechanism.

mod alpha;
mod benchmarks;
mod convergence;
mod faults;
mod projection;
mod validation;
mod work;
