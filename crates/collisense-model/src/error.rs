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
    /// where the error's span starts, and as the element the table (`[controller]`,
    /// `[[monitor]]`) that holds it, if any.
    pub fn from_toml(file: &str, text: &str, e: &toml::de::Error) -> Self {
        let start = e.span().map(|s| s.start.min(text.len()));
        let line = start.map(|s| text[..s].matches('\n').count() + 1);
        let element = line
            .and_then(|l| {
                text.lines()
                    .take(l)
                    .filter_map(table_header)
                    .last()
                    .map(str::to_owned)
            })
            .unwrap_or_default();
        LoadError::new(
            file,
            line.map(|l| l as u32),
            element,
            e.message().to_owned(),
        )
    }
}

/// The table header on `line` (`[a.b]` or `[[a]]`, without a trailing comment), or `None`
/// for any other line, including the rows of a multi-line array.
fn table_header(line: &str) -> Option<&str> {
    let head = line.split('#').next().unwrap_or("").trim();
    let inner = head.strip_prefix('[')?.strip_suffix(']')?;
    let inner = inner
        .strip_prefix('[')
        .and_then(|i| i.strip_suffix(']'))
        .unwrap_or(inner)
        .trim();
    let first = inner.chars().next()?;
    let key_path = inner
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "_-.\" ".contains(c));
    ((first.is_ascii_alphabetic() || first == '_' || first == '"') && key_path).then_some(head)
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
        assert_eq!(table_header("  [1.0, 2.0],"), None);
        assert_eq!(table_header("[3.0]"), None);
        assert_eq!(
            table_header("[joints.\"elbow\"] # c"),
            Some("[joints.\"elbow\"]")
        );
    }
}
