//! What the look loop reports as wrong: a shader that does not compile (one problem per
//! diagnostic, with its line, column and the same source picture `shadecut check` prints), a
//! scene that does not load, a pass that could not render. Problems are data; the command
//! line prints their text and the page shows it.

use serde::Serialize;

use crate::compile::CompileError;
use crate::lang::diagnostic;

/// One error, located where its input allows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Problem {
    /// The file at fault (a shader, a texture's shader, the scene).
    pub file: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// The one-line message.
    pub message: String,
    /// The full text: for a shader, `shadecut check`'s rendering with the source line and
    /// caret; otherwise the message as `shadecut render` prints it.
    pub text: String,
}

impl Problem {
    /// One problem per diagnostic (at most [`crate::compile::MAX_SHOWN_DIAGNOSTICS`]).
    pub fn from_compile(e: &CompileError) -> Vec<Problem> {
        let shown = e.diagnostics.iter().take(crate::compile::MAX_SHOWN_DIAGNOSTICS);
        let mut list: Vec<Problem> = shown
            .map(|d| {
                let (line, column) = diagnostic::line_col(&e.source, d.span.start);
                Problem { file: e.file.clone(), line: Some(line), column: Some(column), message: d.message.clone(), text: diagnostic::render(&e.file, &e.source, d, false) }
            })
            .collect();
        if list.is_empty() {
            list.push(Problem::whole(&e.file, e.render(false)));
        }
        list
    }

    /// A problem without a place of its own: `text` is the whole message (whose first line
    /// may still name `FILE:LINE:COL`, as scene errors do).
    pub fn whole(file: &str, text: impl Into<String>) -> Problem {
        let text = text.into();
        let message = text.lines().next().unwrap_or_default().to_string();
        let (line, column) = located(file, &message);
        Problem { file: file.to_string(), line, column, message, text }
    }
}

/// The line and column of a message that starts `FILE:LINE:COL:`.
fn located(file: &str, message: &str) -> (Option<usize>, Option<usize>) {
    let Some(rest) = message.strip_prefix(file).and_then(|r| r.strip_prefix(':')) else { return (None, None) };
    let mut parts = rest.splitn(3, ':');
    match (parts.next().and_then(|l| l.parse().ok()), parts.next().and_then(|c| c.parse().ok())) {
        (Some(l), Some(c)) => (Some(l), Some(c)),
        _ => (None, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_compile_error_keeps_its_place_and_check_text() {
        let e = crate::compile::compile_source("a.sl", "color f() {\n  return x;\n}\n", None).expect_err("x is unknown");
        let problems = Problem::from_compile(&e);
        assert_eq!((problems[0].line, problems[0].column), (Some(2), Some(10)), "{problems:?}");
        assert!(problems[0].text.contains("return x;"), "{}", problems[0].text);
    }

    #[test]
    fn a_located_scene_message_gives_its_line_and_column() {
        let p = Problem::whole("s.toml", "s.toml:3:7: error: bad\n  x = 1\n      ^");
        assert_eq!((p.line, p.column, p.message.as_str()), (Some(3), Some(7), "s.toml:3:7: error: bad"));
        assert_eq!((Problem::whole("s.toml", "s.toml: error: no shape").line), None);
    }
}
