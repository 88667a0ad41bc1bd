//! A positioned XML element tree read with quick-xml's pull parser.
//!
//! Every element and attribute keeps its byte offset (and every element its line and
//! column), so that the typed pass in [`super::parse`] can report file, line and column for
//! anything it rejects.
//!
//! Reading is bounded and linear in the file (issue 18): a file is read through
//! [`file::read_bounded`] (a regular file of at most [`MAX_XML_BYTES`]), must start like
//! XML, and holds at most [`MAX_ELEMENTS`] elements, [`MAX_ATTRIBUTES`] attributes per
//! element and [`MAX_FILE_ATTRIBUTES`] in all. Messages name the file, line, column and
//! reason, with at most an element or attribute name that is a valid name: never text of
//! the file.

use super::error::{ErrorKind, LoadError, Location};
use super::file;
use super::limits::{
    MAX_ATTRIBUTES, MAX_DEPTH, MAX_ELEMENTS, MAX_FILE_ATTRIBUTES, MAX_NAME_LEN, MAX_XML_BYTES,
};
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
    /// Line and column (from 1, the column in characters) of `offset`.
    pub line: usize,
    pub column: usize,
}

/// A parsed file: its root element and its text (to turn other offsets into lines).
#[derive(Debug, Clone)]
pub struct Document {
    pub file: Arc<Path>,
    pub root: Element,
    text: Arc<str>,
}

/// Elements and attributes read so far in one file.
#[derive(Default)]
struct Counts {
    elements: usize,
    attributes: usize,
}

/// A name as messages may show it: letters, digits, `_`, `-` and `.`, starting with a
/// letter or `_`, at most [`MAX_NAME_LEN`] characters (XML names without namespace
/// prefixes: this format has none). Anything else is not quoted: messages never echo the
/// bytes of a file that is not this format's XML (issue 18).
pub fn is_safe_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars().count() <= MAX_NAME_LEN
        && s.starts_with(|c: char| c.is_alphabetic() || c == '_')
        && s.chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// `s` if [`is_safe_name`], else a placeholder.
fn safe_name(s: &str) -> &str {
    if is_safe_name(s) { s } else { "(not a name)" }
}

/// A `name` attribute value as a path segment shows it: letters, digits, `_` and `-`, at
/// most [`MAX_NAME_LEN`] characters (what [`crate::load::parse`] accepts as a name).
fn safe_ident(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= MAX_NAME_LEN
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// One segment of an element path: `body[arm]`, or `body` when the element has no `name`
/// or one that is not a valid name.
pub fn path_segment(el: &Element) -> String {
    match el.attrs.iter().find(|a| a.name == "name") {
        Some(a) if safe_ident(&a.value) => format!("{}[{}]", el.name, a.value),
        _ => el.name.clone(),
    }
}

/// The element path of the open elements, as the typed pass writes it
/// (`machine[m]/body[a]/inertial`).
fn open_path(stack: &[Element]) -> String {
    stack.iter().map(path_segment).collect::<Vec<_>>().join("/")
}

/// quick-xml's error in words of our own: fixed texts, with at most a tag name that is a
/// valid name. (quick-xml's own messages quote entity names and declaration text.)
fn describe(e: &quick_xml::Error) -> String {
    use quick_xml::Error as E;
    use quick_xml::errors::IllFormedError as I;
    match e {
        E::Syntax(s) => s.to_string(),
        E::IllFormed(i) => match i {
            I::MissingDeclVersion(_) => "the XML declaration does not start with 'version'".into(),
            I::UnknownVersion => "unknown XML version (1.0 or 1.1 expected)".into(),
            I::MissingDoctypeName => "a <!DOCTYPE> without a name".into(),
            I::MissingEndTag(t) => format!(
                "start tag not closed: </{}> not found before the end of the file",
                safe_name(t)
            ),
            I::UnmatchedEndTag(t) => {
                format!("close tag </{}> does not match any open tag", safe_name(t))
            }
            I::MismatchedEndTag { expected, found } => format!(
                "expected </{}>, but </{}> was found",
                safe_name(expected),
                safe_name(found)
            ),
            I::DoubleHyphenInComment => "'--' inside a comment".into(),
            I::UnclosedReference => "an entity or character reference not closed by ';'".into(),
        },
        E::InvalidAttr(a) => format!("bad attribute: {a}"),
        E::Encoding(_) => "the text is not valid UTF-8".into(),
        E::Escape(x) => describe_escape(x),
        E::Namespace(_) => "a bad namespace prefix".into(),
        E::Io(_) => "the text could not be read".into(),
    }
}

fn describe_escape(e: &quick_xml::escape::EscapeError) -> String {
    use quick_xml::escape::EscapeError as X;
    match e {
        X::UnrecognizedEntity(..) => {
            "an unknown entity (only &lt; &gt; &amp; &apos; &quot; and character references)".into()
        }
        X::UnterminatedEntity(_) => "'&' without a closing ';'".into(),
        X::InvalidCharRef(_) => "an invalid character reference".into(),
        X::TooManyNestedEntities => "too many nested entities".into(),
    }
}

/// Where the element starts are, advanced in file order: line and column (in characters)
/// of each start in time linear in the file, whatever its line lengths.
struct Cursor {
    pos: usize,
    line: usize,
    column: usize,
}

impl Cursor {
    fn advance(&mut self, text: &str, to: usize) -> (usize, usize) {
        if to > self.pos
            && let Some(seg) = text.get(self.pos..to)
        {
            match seg.rfind('\n') {
                Some(nl) => {
                    self.line += seg.bytes().filter(|&b| b == b'\n').count();
                    self.column = seg[nl + 1..].chars().count();
                }
                None => self.column += seg.chars().count(),
            }
            self.pos = to;
        }
        (self.line + 1, self.column + 1)
    }
}

/// What the first bytes of a file say it is, before anything is parsed: this format's files
/// are UTF-8 XML, optionally with a byte-order mark, starting (after white space) with `<`.
fn check_start(text_start: &[u8]) -> Result<(), String> {
    let b = text_start
        .strip_prefix(b"\xef\xbb\xbf")
        .unwrap_or(text_start);
    if b.starts_with(b"\xff\xfe") || b.starts_with(b"\xfe\xff") {
        return Err("the file is UTF-16; this format reads UTF-8".into());
    }
    match b.iter().find(|c| !c.is_ascii_whitespace()) {
        None | Some(b'<') => Ok(()),
        Some(_) => Err("not an XML file (the first bytes are not '<' or a byte-order mark)".into()),
    }
}

impl Document {
    /// Reads and parses a file: a regular file of at most [`MAX_XML_BYTES`] bytes
    /// ([`file::read_bounded`]).
    pub fn load(path: &Path) -> Result<Document, LoadError> {
        let io = |reason: String| LoadError {
            location: Location::file_only(path),
            element: String::new(),
            kind: ErrorKind::Io(reason),
        };
        let bytes =
            file::read_bounded(path, MAX_XML_BYTES, "XML file").map_err(|e| io(e.reason))?;
        let syntax = |reason: String| LoadError {
            location: Location {
                file: path.to_path_buf(),
                line: 1,
                column: 1,
            },
            element: String::new(),
            kind: ErrorKind::Syntax(reason),
        };
        check_start(&bytes).map_err(syntax)?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let line = e.as_bytes()[..at].iter().filter(|&&c| c == b'\n').count() + 1;
            syntax(format!(
                "the file is not UTF-8 text (an invalid byte on line {line})"
            ))
        })?;
        Document::parse(path, &text)
    }

    /// Parses text that claims to come from `path` (the path is used for messages).
    pub fn parse(path: &Path, text: &str) -> Result<Document, LoadError> {
        let file: Arc<Path> = Arc::from(path);
        let mut doc = Document {
            file,
            root: Element {
                name: String::new(),
                attrs: Vec::new(),
                children: Vec::new(),
                offset: 0,
                line: 1,
                column: 1,
            },
            text: Arc::from(""),
        };
        if text.len() as u64 > MAX_XML_BYTES {
            return Err(doc.error_at(
                0,
                "",
                ErrorKind::Invalid(format!(
                    "the text is larger than the limit of {MAX_XML_BYTES} bytes"
                )),
            ));
        }
        doc.text = Arc::from(text);
        if let Err(reason) = check_start(text.as_bytes()) {
            return Err(doc.error_at(0, "", ErrorKind::Syntax(reason)));
        }
        let mut reader = quick_xml::Reader::from_str(text);
        reader.config_mut().check_end_names = true;
        let mut stack: Vec<Element> = Vec::new();
        let mut root: Option<Element> = None;
        let mut cursor = Cursor {
            pos: 0,
            line: 0,
            column: 0,
        };
        let mut counts = Counts::default();
        loop {
            let before = reader.buffer_position() as usize;
            let event = reader.read_event().map_err(|e| {
                let at = reader.error_position() as usize;
                doc.error_at(at, &open_path(&stack), ErrorKind::Syntax(describe(&e)))
            })?;
            match event {
                Event::Start(e) => {
                    let el = doc.element(&e, before, text, &stack, &mut cursor, &mut counts)?;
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
                    let el = doc.element(&e, before, text, &stack, &mut cursor, &mut counts)?;
                    doc.attach(&mut stack, &mut root, el)?;
                }
                Event::End(_) => {
                    if let Some(el) = stack.pop() {
                        doc.attach(&mut stack, &mut root, el)?;
                    }
                }
                Event::Text(t) => {
                    // Never quoted: the text of a file that is not this format's (issue 18).
                    let raw = AsRef::<str>::as_ref(&t).as_bytes();
                    if !raw.iter().all(u8::is_ascii_whitespace) {
                        let lead = raw.iter().take_while(|c| c.is_ascii_whitespace()).count();
                        return Err(doc.error_at(
                            before + lead,
                            &open_path(&stack),
                            ErrorKind::Invalid(
                                "unexpected text between elements: values go in attributes".into(),
                            ),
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
        cursor: &mut Cursor,
        counts: &mut Counts,
    ) -> Result<Element, LoadError> {
        let parent_path = open_path(open);
        let name = AsRef::<str>::as_ref(&e.name()).to_string();
        if !is_safe_name(&name) {
            return Err(self.error_at(
                offset,
                &parent_path,
                ErrorKind::Syntax(format!(
                    "an element name that is not a name (letters, digits, '_', '-', '.', at most {MAX_NAME_LEN} characters)"
                )),
            ));
        }
        counts.elements += 1;
        if counts.elements > MAX_ELEMENTS {
            return Err(self.error_at(
                offset,
                &parent_path,
                ErrorKind::Invalid(format!(
                    "more than {MAX_ELEMENTS} elements in one file (the loader's limit)"
                )),
            ));
        }
        let (line, column) = cursor.advance(text, offset);
        // Errors in the tag name the element by its path (its own name attribute may be
        // the one that is wrong).
        let path = match parent_path {
            p if p.is_empty() => name.clone(),
            p => format!("{p}/{name}"),
        };
        // The raw tag text lets us find where each attribute name sits.
        let raw_start = offset + 1;
        let raw_tag: &str = text.get(raw_start..raw_start + e.len()).unwrap_or("");
        let mut attrs: Vec<Attr> = Vec::new();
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
            if !is_safe_name(&key) {
                return Err(self.error_at(
                    offset,
                    &path,
                    ErrorKind::Syntax(format!(
                        "an attribute name that is not a name (letters, digits, '_', '-', '.', at most {MAX_NAME_LEN} characters)"
                    )),
                ));
            }
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| {
                    self.error_at(
                        offset,
                        &path,
                        ErrorKind::Syntax(format!(
                            "bad value of attribute '{key}': {}",
                            describe(&err)
                        )),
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
            if attrs.len() >= MAX_ATTRIBUTES {
                return Err(self.error_at(
                    attr_offset,
                    &path,
                    ErrorKind::Invalid(format!(
                        "more than {MAX_ATTRIBUTES} attributes on one element (the loader's limit)"
                    )),
                ));
            }
            counts.attributes += 1;
            if counts.attributes > MAX_FILE_ATTRIBUTES {
                return Err(self.error_at(
                    attr_offset,
                    &path,
                    ErrorKind::Invalid(format!(
                        "more than {MAX_FILE_ATTRIBUTES} attributes in one file (the loader's limit)"
                    )),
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
            line,
            column,
        })
    }

    /// The length of the text, bytes.
    pub fn len_bytes(&self) -> usize {
        self.text.len()
    }

    /// Line and column (both from 1, the column in characters) of a byte offset. Scans the
    /// text up to it: for errors, once; elements carry theirs.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let b = self.text.as_bytes();
        let end = offset.min(b.len());
        let head = &b[..end];
        let line_start = head.iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
        let line = head.iter().filter(|&&c| c == b'\n').count();
        // Characters: bytes that do not continue a UTF-8 sequence.
        let column = head[line_start..]
            .iter()
            .filter(|&&c| c & 0xc0 != 0x80)
            .count();
        (line + 1, column + 1)
    }

    /// An error at an element of this file.
    pub fn error_at_element(&self, el: &Element, element: &str, kind: ErrorKind) -> LoadError {
        LoadError {
            location: Location {
                file: self.file.to_path_buf(),
                line: el.line,
                column: el.column,
            },
            element: element.to_string(),
            kind,
        }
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
