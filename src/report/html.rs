//! The HTML document of the report: escaping, number formatting, tables and the page frame.
//!
//! The page is written as XHTML-compatible markup (every element closed, attributes quoted, no
//! named entities besides the five of XML) so that an XML parser reads it, and it is
//! self-contained: the style sheet is inline and the figures are inline SVG.

/// Escape text for an HTML/SVG text node or a double-quoted attribute value.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            // Control characters other than tab and newline are not allowed in XML.
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A number to `digits` significant digits (trailing zeros dropped), plain or in e-notation by
/// magnitude; "-" for a value that is not finite (a report never prints NaN or inf).
pub fn num(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "-".to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let digits = digits.max(1);
    let mag = v.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let decimals = (digits as i32 - 1 - mag).max(0) as usize;
        trim_zeros(&format!("{v:.decimals$}"))
    } else {
        let text = format!("{v:.prec$e}", prec = digits - 1);
        match text.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
            None => text,
        }
    }
}

/// Drop trailing zeros of a decimal fraction ("50.00" -> "50", "0.0100" -> "0.01").
fn trim_zeros(text: &str) -> String {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text.to_string()
    }
}

/// A length given in metres, written in millimetres (4 significant digits).
pub fn mm(v_m: f64) -> String {
    num(v_m * 1e3, 4)
}

/// A table with a caption, a header row and text rows (cells are escaped here).
#[derive(Debug, Clone, Default)]
pub struct HtmlTable {
    caption: String,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl HtmlTable {
    /// A table with a caption and column headers (which carry the units).
    pub fn new<S: Into<String>>(
        caption: impl Into<String>,
        header: impl IntoIterator<Item = S>,
    ) -> Self {
        HtmlTable {
            caption: caption.into(),
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Add a row of cells.
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// Whether the table has no data row.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The markup of the table.
    pub fn render(&self) -> String {
        let mut s = String::from("<table>\n");
        if !self.caption.is_empty() {
            s += &format!("<caption>{}</caption>\n", escape(&self.caption));
        }
        s += "<thead><tr>";
        for h in &self.header {
            s += &format!("<th>{}</th>", escape(h));
        }
        s += "</tr></thead>\n<tbody>\n";
        for r in &self.rows {
            s += "<tr>";
            for c in r {
                s += &format!("<td>{}</td>", escape(c));
            }
            s += "</tr>\n";
        }
        s += "</tbody>\n</table>\n";
        s
    }
}

/// The document being built: sections of markup in order.
#[derive(Debug, Clone, Default)]
pub struct Document {
    title: String,
    body: String,
    contents: Vec<(String, String)>,
}

impl Document {
    /// An empty document with a page title.
    pub fn new(title: &str) -> Self {
        Document {
            title: title.to_string(),
            ..Default::default()
        }
    }

    /// Start a section (an `h2` with an anchor listed in the contents).
    pub fn section(&mut self, id: &str, heading: &str) {
        self.contents.push((id.to_string(), heading.to_string()));
        self.body += &format!("<h2 id=\"{}\">{}</h2>\n", escape(id), escape(heading));
    }

    /// A sub-heading.
    pub fn heading(&mut self, text: &str) {
        self.body += &format!("<h3>{}</h3>\n", escape(text));
    }

    /// A paragraph of plain text (escaped).
    pub fn paragraph(&mut self, text: &str) {
        self.body += &format!("<p>{}</p>\n", escape(text));
    }

    /// A table.
    pub fn table(&mut self, t: &HtmlTable) {
        if !t.is_empty() {
            self.body += &t.render();
        }
    }

    /// A figure: inline SVG markup (already well-formed) with a caption.
    pub fn figure(&mut self, svg: &str, caption: &str) {
        self.body += &format!(
            "<figure>\n{}\n<figcaption>{}</figcaption>\n</figure>\n",
            strip_xml_declaration(svg),
            escape(caption)
        );
    }

    /// A bulleted list of plain-text items.
    pub fn list(&mut self, items: &[String]) {
        if items.is_empty() {
            return;
        }
        self.body += "<ul>\n";
        for i in items {
            self.body += &format!("<li>{}</li>\n", escape(i));
        }
        self.body += "</ul>\n";
    }

    /// The whole page.
    pub fn finish(self) -> String {
        let mut toc = String::from("<nav><ul>\n");
        for (id, h) in &self.contents {
            toc += &format!("<li><a href=\"#{}\">{}</a></li>\n", escape(id), escape(h));
        }
        toc += "</ul></nav>\n";
        format!(
            "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n\
             <meta charset=\"utf-8\"/>\n<title>{title}</title>\n<style>\n{STYLE}</style>\n</head>\n\
             <body>\n<h1>{title}</h1>\n{toc}{body}</body>\n</html>\n",
            title = escape(&self.title),
            body = self.body,
        )
    }
}

/// Plotters' SVG has no XML declaration today; drop one if it ever appears, since it may
/// not stand inside a document.
fn strip_xml_declaration(svg: &str) -> &str {
    let s = svg.trim_start();
    if s.starts_with("<?xml") {
        if let Some(end) = s.find("?>") {
            return s[end + 2..].trim_start();
        }
    }
    s
}

/// The inline style sheet (no external fonts: the system's sans-serif).
const STYLE: &str = "body { font-family: sans-serif; margin: 1.5em auto; max-width: 1100px; \
color: #222; line-height: 1.35; }
h1 { font-size: 1.5em; } h2 { border-bottom: 1px solid #bbb; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
caption { text-align: left; font-weight: bold; padding: 0.3em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } figcaption { font-size: 0.85em; color: #555; }
svg { max-width: 100%; height: auto; border: 1px solid #eee; }
nav ul { columns: 2; font-size: 0.9em; }
.verdict-bad { color: #b00; font-weight: bold; }
";
