//! The mathematics under every stage: [`spatial`] algebra (6-D motion and force vectors,
//! spatial inertias, Featherstone's notation) and dense [`linalg`] (Cholesky factor and
//! solves of the leading matrix of eq. 10). Nothing here knows a model.

pub mod linalg;
pub mod spatial;
