//! Model loading: XML model tree -> validated description -> compiled [`Model`].
//!
//! A machine is a folder. `machine.xml` names the machine, its solver settings, its
//! environment, fixed components and variant slots; each component is a subfolder with a
//! `component.xml` of bodies, markers, joints and force elements. [`parse`] reads each file
//! into [`spec`] items and checks every element and attribute; [`compile`] resolves names,
//! orders the tree, checks the topology and produces the flat, indexed `Model` that the
//! solver steps. The format is documented in `docs/model-format.md`. Hydraulic circuits
//! (`<hydraulics>` blocks in any file) are checked element by element in [`parse`] and
//! resolved into a [`crate::hydraulics::Circuit`] (nodes from the `<connect>`s, ports
//! and kinds checked) in [`compile`]. Collision meshes are read by [`mesh`] (OBJ, glTF).
//!
//! The loader sits above the engine: it may call [`crate::step`] to assemble the initial
//! configuration; nothing below it imports it.
//!
//! The typed pass reads quick-xml's positioned event stream instead of going through serde:
//! serde's derive loses the line and column of the element it rejects, and every load
//! error here must name file, line, column and element.

pub mod compile;
pub mod error;
pub mod file;
pub mod limits;
pub mod mesh;
pub mod parse;
pub mod spec;
pub mod xml;

pub use error::{ErrorKind, LoadError, Location};

use crate::model::Model;
use std::path::{Path, PathBuf};

impl Model {
    /// Loads a machine folder (or a machine file) with every slot at its default variant.
    pub fn load(path: impl AsRef<Path>) -> Result<Model, LoadError> {
        Loader::new(path).load()
    }

    /// Loads a single-file machine from text; `path` names it in messages and anchors
    /// relative component paths.
    pub fn from_xml_str(path: impl AsRef<Path>, text: &str) -> Result<Model, LoadError> {
        let spec = parse::read_machine_str(path.as_ref(), text, &[])?;
        compile::compile(&spec, path.as_ref())
    }
}

/// The machine the binaries load when no `--model` is given: `models/excavator` in the
/// working directory, else the one of this workspace.
pub fn default_model() -> PathBuf {
    let local = PathBuf::from("models/excavator");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/excavator")
}

/// A [`Loader::variant_arg`] argument that is not `slot=variant`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VariantArgError {
    pub arg: String,
}

impl std::fmt::Display for VariantArgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "'{}' is not slot=variant", self.arg)
    }
}

impl std::error::Error for VariantArgError {}

/// Loads a machine with variant choices.
#[derive(Debug, Clone)]
pub struct Loader {
    path: PathBuf,
    choices: Vec<(String, String)>,
}

impl Loader {
    pub fn new(path: impl AsRef<Path>) -> Loader {
        Loader {
            path: path.as_ref().to_path_buf(),
            choices: Vec::new(),
        }
    }

    /// Chooses `variant` for `slot` (as `--variant slot=variant` does).
    pub fn variant(mut self, slot: &str, variant: &str) -> Loader {
        self.choices.push((slot.to_string(), variant.to_string()));
        self
    }

    /// Parses `slot=variant`.
    pub fn variant_arg(self, arg: &str) -> Result<Loader, VariantArgError> {
        match arg.split_once('=') {
            Some((s, v)) if !s.trim().is_empty() && !v.trim().is_empty() => {
                Ok(self.variant(s.trim(), v.trim()))
            }
            _ => Err(VariantArgError {
                arg: arg.to_owned(),
            }),
        }
    }

    /// Reads every file and returns the validated description.
    pub fn load_spec(&self) -> Result<spec::MachineSpec, LoadError> {
        parse::read_machine(&self.path, &self.choices)
    }

    /// Reads, validates and compiles.
    pub fn load(&self) -> Result<Model, LoadError> {
        let spec = self.load_spec()?;
        compile::compile(&spec, &self.path)
    }
}
