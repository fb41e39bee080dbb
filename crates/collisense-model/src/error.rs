//! Load errors that name the file, the element and what is wrong.

use std::fmt;

/// Why a URDF or a robot profile could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadError {
    /// The file (or `<string>` when loading from text).
    pub file: String,
    /// 1-based line of the offending element, when known.
    pub line: Option<u32>,
    /// The element, e.g. `<joint name="elbow">` or `[joints.elbow]`.
    pub element: String,
    /// What is wrong.
    pub message: String,
}

impl LoadError {
    /// An error in `file` (at `line`, in `element`).
    pub fn new(
        file: &str,
        line: Option<u32>,
        element: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        LoadError {
            file: file.to_owned(),
            line,
            element: element.into(),
            message: message.into(),
        }
    }
}

impl LoadError {
    /// A TOML parse or schema error in `text` (the contents of `file`): the 1-based line
    /// where the error's span starts, and as the element the section header (`[controller]`,
    /// `[[monitor]]`) it lies under, if any. Keys of an inline table or a dotted key at the
    /// top (`controller.kind = ...`) are named by the section they are written in.
    pub fn from_toml(file: &str, text: &str, e: &toml::de::Error) -> Self {
        let start = e.span().map(|s| s.start.min(text.len()));
        // A span at the very end (after the last newline) names the last line.
        let lines = text.lines().count().max(1);
        let line = start.map(|s| (text[..s].matches('\n').count() + 1).min(lines));
        let element = line
            .and_then(|l| {
                table_headers(text)
                    .into_iter()
                    .take_while(|(at, _)| *at <= l)
                    .last()
            })
            .map(|(_, h)| h.to_owned())
            .unwrap_or_default();
        LoadError::new(
            file,
            line.map(|l| l as u32),
            element,
            e.message().to_owned(),
        )
    }
}

/// The table headers of a TOML text (`[a.b]`, `[[a]]`, with bare, `"basic"` or `'literal'`
/// keys), each with its 1-based line. A small lexer: it skips strings (single- and
/// multi-line), comments and the brackets of values (multi-line arrays, inline tables), so
/// that only a `[` that opens a line outside all of those starts a header.
fn table_headers(text: &str) -> Vec<(usize, &str)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    // A byte-order mark (the parser skips it) does not end the first line's start.
    let bom = if text.starts_with('\u{feff}') { 3 } else { 0 };
    let (mut i, mut line, mut depth) = (bom, 1usize, 0usize);
    let mut line_start = true;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            line += 1;
            line_start = true;
            i += 1;
            continue;
        }
        if line_start && (c == b' ' || c == b'\t' || c == b'\r') {
            i += 1;
            continue;
        }
        if line_start && depth == 0 && c == b'[' {
            let start = i;
            let double = b.get(i + 1) == Some(&b'[');
            i += if double { 2 } else { 1 };
            // The key path up to the closing bracket, skipping quoted keys.
            while i < b.len() && b[i] != b']' && b[i] != b'\n' {
                if b[i] == b'"' || b[i] == b'\'' {
                    i = skip_string(b, i);
                } else {
                    i += 1;
                }
            }
            // Only a header that closes on its line counts (`]`, or `]]` after `[[`).
            let closed = b.get(i) == Some(&b']') && (!double || b.get(i + 1) == Some(&b']'));
            if closed {
                let end = if double { i + 2 } else { i + 1 };
                out.push((line, &text[start..end]));
            }
            // The rest of the line is a comment at most.
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        line_start = false;
        match c {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' | b'\'' => {
                let next = skip_string(b, i);
                line += b[i..next].iter().filter(|&&x| x == b'\n').count();
                i = next;
            }
            b'[' | b'{' => {
                depth += 1;
                i += 1;
            }
            b']' | b'}' => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            _ => i += 1,
        }
    }
    out
}

/// The index just past the string that opens at `b[i]` (`"`, `'`, `"""` or `'''`); for
/// one that does not close, the end of its line (single-line) or of the text (multi-line).
fn skip_string(b: &[u8], i: usize) -> usize {
    let q = b[i];
    let triple = b.len() >= i + 3 && b[i + 1] == q && b[i + 2] == q;
    let mut k = i + if triple { 3 } else { 1 };
    while k < b.len() {
        if q == b'"' && b[k] == b'\\' {
            k += 2;
            continue;
        }
        if !triple && b[k] == b'\n' {
            return k;
        }
        if b[k] == q && (!triple || (b.len() >= k + 3 && b[k + 1] == q && b[k + 2] == q)) {
            // A closing triple may be followed by up to two more quotes that belong to the
            // string's content.
            let mut end = k + if triple { 3 } else { 1 };
            while triple && end < b.len() && b[end] == q && end < k + 5 {
                end += 1;
            }
            return end;
        }
        k += 1;
    }
    b.len()
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: ", self.file, l)?,
            None => write!(f, "{}: ", self.file)?,
        }
        if self.element.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.element, self.message)
        }
    }
}

impl std::error::Error for LoadError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        name: String,
        points: Option<Vec<Vec<f64>>>,
        controller: Option<Table>,
        monitor: Option<Vec<Table>>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Table {
        kind: String,
    }

    fn error(text: &str) -> LoadError {
        let e = toml::from_str::<Doc>(text).expect_err("invalid");
        LoadError::from_toml("f.toml", text, &e)
    }

    /// The line is that of the error's first character, also when it is the first of its
    /// line, and the element is the table that holds it.
    #[test]
    fn toml_errors_name_their_line_and_table() {
        let e = error("name = \"a\"\n[controller]\nkind = \"pd\"\ngain = 1.0\n");
        assert_eq!(
            (e.line, e.element.as_str()),
            (Some(4), "[controller]"),
            "{e}"
        );
        let e = error("name = \"a\"\n\n[controller]\n");
        assert_eq!(
            (e.line, e.element.as_str()),
            (Some(3), "[controller]"),
            "{e}"
        );
        assert!(e.message.contains("kind"), "{e}");
        let e = error("name = \"a\"\n[[monitor]]\nkind = \"m\"\n[[monitor]] # two\nkinds = 1\n");
        assert_eq!(
            (e.line, e.element.as_str()),
            (Some(5), "[[monitor]]"),
            "{e}"
        );
        let e = error("bogus = 1\nname = \"a\"\n");
        assert_eq!((e.line, e.element.as_str()), (Some(1), ""), "{e}");
    }

    /// Rows of a multi-line array are not table headers.
    #[test]
    fn array_rows_are_not_tables() {
        let e = error("[controller]\nkind = \"pd\"\n\n\n[x]\n");
        assert_eq!(e.element, "[x]");
        let text = "name = \"a\"\npoints = [\n  [1.0, 2.0],\n  [3.0]\n]\nbogus = 2\n";
        let e = error(text);
        assert_eq!((e.line, e.element.as_str()), (Some(6), ""), "{e}");
        fn heads(t: &str) -> Vec<&str> {
            table_headers(t).into_iter().map(|h| h.1).collect()
        }
        assert!(heads("a = [\n[inf],\n[true],\n[\"x\"]\n]\n").is_empty());
        assert_eq!(heads("[joints.\"elbow\"] # c\n"), ["[joints.\"elbow\"]"]);
    }

    /// Strings are skipped, whatever they hold, and keys may be quoted either way, hold `#`
    /// or `]`, or start with a digit; CRLF line ends count as one line.
    #[test]
    fn headers_are_found_past_strings_and_quoted_keys() {
        fn heads(t: &str) -> Vec<(usize, &str)> {
            table_headers(t)
        }
        let text = "s = \"\"\"\n[not]\n\"\"\"\nt = \'\'\'\n[nor]\'\'\'\n['a']\n[\"a#b\"]\n[1x]\r\n[\"x]y\"]\n";
        assert_eq!(
            heads(text),
            [
                (6, "['a']"),
                (7, "[\"a#b\"]"),
                (8, "[1x]"),
                (9, "[\"x]y\"]")
            ]
        );
        let e = error("name = \"a\"\n[controller]\r\nkind = \"pd\"\r\ngain = 1\r\n");
        assert_eq!(
            (e.line, e.element.as_str()),
            (Some(4), "[controller]"),
            "{e}"
        );
    }

    /// Escapes in basic strings, backslashes in literal strings, brackets in comments, a
    /// byte-order mark and an unclosed header.
    #[test]
    fn headers_past_escapes_comments_and_a_bom() {
        fn heads(t: &str) -> Vec<(usize, &str)> {
            table_headers(t)
        }
        let text = "a = \"x\\\"[y]\"\nb = 'C:\\'\n[c] # [d]\nd = \"\"\"\"q\"\"\"\"\n[e]\n# [f]\n";
        assert_eq!(heads(text), [(3, "[c]"), (5, "[e]")]);
        assert_eq!(heads("\u{feff}[g]\nx = 1\n"), [(1, "[g]")]);
        assert_eq!(heads("[h\nk = 1\n[[i]\n[j]\n"), [(4, "[j]")]);
    }

    /// An error at the very end of the text names its last line.
    #[test]
    fn an_error_at_the_end_names_the_last_line() {
        let e = error("name = \"a\"\n[controller]\n");
        assert_eq!(e.line, Some(2), "{e}");
    }
}
