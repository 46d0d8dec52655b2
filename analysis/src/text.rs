//! Plain tables rendered as Markdown or CSV.
use std::path::Path;

use crate::{Error, Result};

/// A table of strings with a header row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TextTable {
    /// Column titles.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<String>>,
}

impl TextTable {
    /// An empty table with these column titles.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        TextTable { header: header.into_iter().map(Into::into).collect(), rows: Vec::new() }
    }

    /// Append a row (padded with empty cells or cut to the header's width).
    pub fn push<S: Into<String>>(&mut self, row: impl IntoIterator<Item = S>) {
        let mut row: Vec<String> = row.into_iter().map(Into::into).collect();
        row.resize(self.header.len(), String::new());
        self.rows.push(row);
    }

    /// The table as GitHub-flavoured Markdown (`|` in cells escaped).
    pub fn to_markdown(&self) -> String {
        let line = |cells: &[String]| {
            let cells: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|")).collect();
            format!("| {} |\n", cells.join(" | "))
        };
        let mut out = line(&self.header);
        out.push_str(&format!("|{}\n", "---|".repeat(self.header.len())));
        for row in &self.rows {
            out.push_str(&line(row));
        }
        out
    }

    /// The table as CSV (RFC 4180 quoting where a cell needs it).
    pub fn to_csv(&self) -> String {
        let cell = |c: &String| {
            if c.contains([',', '"', '\n']) { format!("\"{}\"", c.replace('"', "\"\"")) } else { c.clone() }
        };
        let line = |cells: &[String]| format!("{}\n", cells.iter().map(cell).collect::<Vec<_>>().join(","));
        let mut out = line(&self.header);
        for row in &self.rows {
            out.push_str(&line(row));
        }
        out
    }

    /// Write the CSV form to `path`.
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.to_csv()).map_err(|e| Error::io(path, e))
    }
}

/// A number with `digits` decimals, or "—" for none.
pub fn num(value: Option<f64>, digits: usize) -> String {
    match value {
        Some(v) if v.is_finite() => format!("{v:.digits$}"),
        Some(v) => format!("{v}"),
        None => "—".to_string(),
    }
}

/// Env steps in a short human form: 1500 → "1.5k", 2000000 → "2M".
pub fn steps(value: f64) -> String {
    let trim = |s: String| {
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    };
    if value >= 1e6 {
        format!("{}M", trim(format!("{:.2}", value / 1e6)))
    } else if value >= 1e3 {
        format!("{}k", trim(format!("{:.1}", value / 1e3)))
    } else {
        format!("{value:.0}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_and_csv() {
        let mut t = TextTable::new(["a", "b"]);
        t.push(["1", "x|y"]);
        t.push(["2"]);
        assert_eq!(t.to_markdown(), "| a | b |\n|---|---|\n| 1 | x\\|y |\n| 2 |  |\n");
        let mut c = TextTable::new(["a"]);
        c.push(["p,q"]);
        assert_eq!(c.to_csv(), "a\n\"p,q\"\n");
    }

    #[test]
    fn short_numbers() {
        assert_eq!(num(None, 2), "—");
        assert_eq!(num(Some(0.456), 2), "0.46");
        assert_eq!(steps(2_000_000.0), "2M");
        assert_eq!(steps(750_000.0), "750k");
        assert_eq!(steps(1_250_000.0), "1.25M");
        assert_eq!(steps(42.0), "42");
    }
}
