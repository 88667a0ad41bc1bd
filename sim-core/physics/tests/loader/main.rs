//! Model loader tests, one binary: load errors (with property tests) and the examples of
//! docs/model-format.md, and the limits on what a file may ask for (issue 18).

mod model_errors;
mod model_format_doc;
mod robust_load;
