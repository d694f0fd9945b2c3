//! Compile errors as data, and their one rendering: `file:line:col`, the source line, a caret,
//! and what was expected. Every stage of the front end returns `Diagnostic`s; only the CLI prints
//! them (through [`render`]).

use super::ast::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// One line: what is wrong, e.g. "expected `;`, found `}`".
    pub message: String,
    /// The offending source text (byte offsets).
    pub span: Span,
    /// What the caret says, e.g. "expected `;` here".
    pub label: String,
    /// Extra lines, e.g. "note: `f` calls itself through `g`".
    pub notes: Vec<String>,
}

impl Diagnostic {
    pub fn new(span: Span, message: impl Into<String>) -> Self {
        let message = message.into();
        Diagnostic { label: message.clone(), message, span, notes: Vec::new() }
    }

    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(source.len());
    let mut offset = offset;
    while !source.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &source[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = source[line_start..offset].chars().count() + 1;
    (line, col)
}

/// The first line of a diagnostic as tools read it: `file:line:col: error: message`.
pub fn headline(file: &str, source: &str, d: &Diagnostic) -> String {
    let (line, col) = line_col(source, d.span.start);
    format!("{file}:{line}:{col}: error: {}", d.message)
}

/// Full text of a diagnostic: the headline, then ariadne's picture of the source line and caret
/// (its box, which names `file:line:col` again, as rustc's `-->` line does). The message is said
/// once: ariadne's own first line (`Error: message`) repeated the headline and is left out.
/// Colour only when asked (a terminal); golden files use plain text.
pub fn render(file: &str, source: &str, d: &Diagnostic, color: bool) -> String {
    use ariadne::{Config, IndexType, Label, Report, ReportKind, Source};
    let start = d.span.start.min(source.len());
    let end = d.span.end.clamp(start, source.len());
    let mut report = Report::build(ReportKind::Error, (file, start..end))
        .with_config(Config::new().with_index_type(IndexType::Byte).with_color(color))
        .with_message(&d.message)
        .with_label(Label::new((file, start..end)).with_message(&d.label));
    for note in &d.notes {
        report = report.with_note(note);
    }
    let mut out = Vec::new();
    let written = report.finish().write((file, Source::from(source)), &mut out);
    let picture = match written {
        Ok(()) => String::from_utf8_lossy(&out).into_owned(),
        Err(_) => String::new(),
    };
    let picture = picture.split_once('\n').map_or(String::new(), |(_, box_lines)| box_lines.to_string());
    format!("{}\n{picture}", headline(file, source, d))
}
