//! A positioned XML element tree read with quick-xml's pull parser.
//!
//! Every element and attribute keeps its byte offset, so that the typed pass in
//! [`super::parse`] can report file, line and column for anything it rejects.

use super::error::{ErrorKind, LoadError, Location};
use quick_xml::events::{BytesStart, Event};
use std::path::Path;
use std::sync::Arc;

/// One attribute with the offset of its name in the file.
#[derive(Debug, Clone)]
pub struct Attr {
    pub name: String,
    pub value: String,
    pub offset: usize,
}

/// One element: name, attributes, children and where it starts in the file.
#[derive(Debug, Clone)]
pub struct Element {
    pub name: String,
    pub attrs: Vec<Attr>,
    pub children: Vec<Element>,
    pub offset: usize,
}

/// A parsed file: its root element and what is needed to turn offsets into lines.
#[derive(Debug, Clone)]
pub struct Document {
    pub file: Arc<Path>,
    pub root: Element,
    line_starts: Vec<usize>,
    /// The text, to count columns in characters rather than bytes.
    text: Arc<str>,
}

/// Deeper nesting than any model needs; the limit keeps a hostile file from exhausting the
/// stack when the element tree is dropped.
const MAX_DEPTH: usize = 64;

/// The element path of the open elements, as the typed pass writes it
/// (`machine[m]/body[a]/inertial`).
fn open_path(stack: &[Element]) -> String {
    stack
        .iter()
        .map(|e| match e.attrs.iter().find(|a| a.name == "name") {
            Some(a) => format!("{}[{}]", e.name, a.value),
            None => e.name.clone(),
        })
        .collect::<Vec<_>>()
        .join("/")
}

impl Document {
    /// Reads and parses a file.
    pub fn load(path: &Path) -> Result<Document, LoadError> {
        let text = std::fs::read_to_string(path).map_err(|e| LoadError {
            location: Location::file_only(path),
            element: String::new(),
            kind: ErrorKind::Io(e.to_string()),
        })?;
        Document::parse(path, &text)
    }

    /// Parses text that claims to come from `path` (the path is used for messages).
    pub fn parse(path: &Path, text: &str) -> Result<Document, LoadError> {
        let file: Arc<Path> = Arc::from(path);
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        let mut doc = Document {
            file,
            root: Element {
                name: String::new(),
                attrs: Vec::new(),
                children: Vec::new(),
                offset: 0,
            },
            line_starts,
            text: Arc::from(text),
        };
        let mut reader = quick_xml::Reader::from_str(text);
        reader.config_mut().check_end_names = true;
        let mut stack: Vec<Element> = Vec::new();
        let mut root: Option<Element> = None;
        loop {
            let before = reader.buffer_position() as usize;
            let event = reader.read_event().map_err(|e| {
                let at = reader.error_position() as usize;
                doc.error_at(at, &open_path(&stack), ErrorKind::Syntax(e.to_string()))
            })?;
            match event {
                Event::Start(e) => {
                    let el = doc.element(&e, before, text, &stack)?;
                    if stack.len() >= MAX_DEPTH {
                        return Err(doc.error_at(
                            before,
                            &open_path(&stack),
                            ErrorKind::Syntax(format!(
                                "elements nested deeper than {MAX_DEPTH} levels"
                            )),
                        ));
                    }
                    stack.push(el);
                }
                Event::Empty(e) => {
                    let el = doc.element(&e, before, text, &stack)?;
                    doc.attach(&mut stack, &mut root, el)?;
                }
                Event::End(_) => {
                    if let Some(el) = stack.pop() {
                        doc.attach(&mut stack, &mut root, el)?;
                    }
                }
                Event::Text(t) => {
                    let raw = AsRef::<str>::as_ref(&t).to_string();
                    if !raw.trim().is_empty() {
                        return Err(doc.error_at(
                            before,
                            &open_path(&stack),
                            ErrorKind::Invalid(format!(
                                "unexpected text {:?}: values go in attributes",
                                raw.trim()
                            )),
                        ));
                    }
                }
                Event::CData(_) => {
                    return Err(doc.error_at(
                        before,
                        &open_path(&stack),
                        ErrorKind::Invalid("CDATA is not used by this format".into()),
                    ));
                }
                Event::Eof => break,
                Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
                Event::GeneralRef(_) => {
                    return Err(doc.error_at(
                        before,
                        &open_path(&stack),
                        ErrorKind::Invalid("entity reference outside an attribute".into()),
                    ));
                }
            }
        }
        if let Some(open) = stack.last() {
            return Err(doc.error_at(
                open.offset,
                &open_path(&stack),
                ErrorKind::Syntax(format!("element <{}> is never closed", open.name)),
            ));
        }
        match root {
            Some(r) => {
                doc.root = r;
                Ok(doc)
            }
            None => Err(doc.error_at(
                0,
                "",
                ErrorKind::Syntax("the file has no root element".into()),
            )),
        }
    }

    fn attach(
        &self,
        stack: &mut [Element],
        root: &mut Option<Element>,
        el: Element,
    ) -> Result<(), LoadError> {
        match stack.last_mut() {
            Some(parent) => {
                parent.children.push(el);
                Ok(())
            }
            None if root.is_none() => {
                *root = Some(el);
                Ok(())
            }
            None => Err(self.error_at(
                el.offset,
                &el.name,
                ErrorKind::Syntax("a second root element".into()),
            )),
        }
    }

    fn element(
        &self,
        e: &BytesStart<'_>,
        offset: usize,
        text: &str,
        open: &[Element],
    ) -> Result<Element, LoadError> {
        let name = AsRef::<str>::as_ref(&e.name()).to_string();
        // Errors in the tag name the element by its path (its own name attribute may be
        // the one that is wrong).
        let path = match open_path(open) {
            p if p.is_empty() => name.clone(),
            p => format!("{p}/{name}"),
        };
        // The raw tag text lets us find where each attribute name sits.
        let raw_start = offset + 1;
        let raw_tag: &str = text.get(raw_start..raw_start + e.len()).unwrap_or("");
        let mut attrs = Vec::new();
        let mut search_from = name.len();
        for a in e.attributes() {
            let a = a.map_err(|err| {
                // The positions quick-xml reports count from the tag's name.
                use quick_xml::events::attributes::AttrError as E;
                let at = match err {
                    E::ExpectedEq(p)
                    | E::ExpectedValue(p)
                    | E::UnquotedValue(p)
                    | E::ExpectedQuote(p, _)
                    | E::Duplicated(p, _) => raw_start + p,
                };
                self.error_at(
                    at,
                    &path,
                    ErrorKind::Syntax(format!("bad attribute: {err}")),
                )
            })?;
            let key = AsRef::<str>::as_ref(&a.key).to_string();
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| {
                    self.error_at(
                        offset,
                        &path,
                        ErrorKind::Syntax(format!("bad value of attribute '{key}': {err}")),
                    )
                })?
                .into_owned();
            let rel = raw_tag
                .get(search_from..)
                .and_then(|s| s.find(key.as_str()))
                .map(|i| i + search_from);
            let attr_offset = match rel {
                Some(i) => {
                    search_from = i + key.len();
                    raw_start + i
                }
                None => offset,
            };
            if attrs.iter().any(|x: &Attr| x.name == key) {
                return Err(self.error_at(
                    attr_offset,
                    &path,
                    ErrorKind::Invalid(format!("attribute '{key}' given twice")),
                ));
            }
            attrs.push(Attr {
                name: key,
                value,
                offset: attr_offset,
            });
        }
        Ok(Element {
            name,
            attrs,
            children: Vec::new(),
            offset,
        })
    }

    /// Line and column (both from 1, the column in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let line = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i.saturating_sub(1),
        };
        let start = self.line_starts.get(line).copied().unwrap_or(0);
        let end = offset.max(start).min(self.text.len());
        let column = match self.text.get(start..end) {
            Some(s) => s.chars().count(),
            None => end - start,
        };
        (line + 1, column + 1)
    }

    /// An error at a byte offset of this file.
    pub fn error_at(&self, offset: usize, element: &str, kind: ErrorKind) -> LoadError {
        let (line, column) = self.line_col(offset);
        LoadError {
            location: Location {
                file: self.file.to_path_buf(),
                line,
                column,
            },
            element: element.to_string(),
            kind,
        }
    }
}
