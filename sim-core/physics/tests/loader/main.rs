//! Model loader tests, one binary: load errors (with property tests) and the examples of
//! docs/model-format.md.

mod model_errors;
mod model_format_doc;
