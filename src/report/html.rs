//! A small self-contained HTML document model: sections of paragraphs, tables, inline SVG
//! figures and embedded PNG pictures (base64 `data:` URIs), rendered to one file that needs
//! nothing else to be read offline.

/// A block of content.
#[derive(Debug, Clone)]
pub enum Block {
    /// A paragraph of text (escaped on rendering).
    Paragraph(String),
    /// A table: header row, then rows (all text, escaped on rendering).
    Table {
        /// Caption above the table ("" for none).
        caption: String,
        /// Column headings.
        headers: Vec<String>,
        /// The rows, one string per column.
        rows: Vec<Vec<String>>,
    },
    /// An inline SVG figure (trusted: produced by our own plotting code) with a caption.
    Figure {
        /// The SVG document (its XML declaration is dropped when inlined).
        svg: String,
        /// Caption under the figure.
        caption: String,
    },
    /// A raster picture embedded as a PNG `data:` URI, for pictures whose SVG would be megabytes
    /// (every triangle of a mesh), with a caption and optionally the relative path of the
    /// full vector version written beside the report (linked; the report reads without it).
    Image {
        /// The PNG file's bytes.
        png: Vec<u8>,
        /// Caption under the picture.
        caption: String,
        /// Path of the SVG version relative to the report, linked from the caption.
        vector: Option<String>,
    },
    /// Pre-formatted text (escaped).
    Pre(String),
}

/// A titled section.
#[derive(Debug, Clone)]
pub struct Section {
    /// Heading of the section (also its entry in the table of contents).
    pub heading: String,
    /// The section's content, in order.
    pub blocks: Vec<Block>,
}

/// The document.
#[derive(Debug, Clone)]
pub struct HtmlReport {
    /// Title of the document (`<title>` and the first heading).
    pub title: String,
    /// The sections, in order.
    pub sections: Vec<Section>,
}

/// A table block: caption, column headings and rows of text.
pub(crate) fn table(caption: &str, headers: &[&str], rows: Vec<Vec<String>>) -> Block {
    Block::Table {
        caption: caption.into(),
        headers: headers.iter().map(|s| s.to_string()).collect(),
        rows,
    }
}

/// A two-column "quantity, value" table block.
pub(crate) fn kv(caption: &str, rows: Vec<(&str, String)>) -> Block {
    table(
        caption,
        &["quantity", "value"],
        rows.into_iter()
            .map(|(k, v)| vec![k.to_string(), v])
            .collect(),
    )
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Strips an XML declaration so the SVG can be inlined in HTML.
fn inline_svg(svg: &str) -> &str {
    let s = svg.trim_start();
    if s.starts_with("<?xml") {
        if let Some(end) = s.find("?>") {
            return s[end + 2..].trim_start();
        }
    }
    s
}

/// Width and height of a PNG image from its header, if it is one.
pub fn png_size(png: &[u8]) -> Option<(u32, u32)> {
    if png.len() < 24 || &png[..8] != super::png::SIGNATURE || &png[12..16] != b"IHDR" {
        return None;
    }
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    Some((be(&png[16..20]), be(&png[20..24])))
}

fn image_html(png: &[u8], caption: &str, vector: Option<&str>) -> String {
    let size = png_size(png)
        .map(|(w, h)| format!(" width=\"{w}\" height=\"{h}\""))
        .unwrap_or_default();
    let img = format!(
        "<img src=\"data:image/png;base64,{}\"{size} alt=\"{}\">",
        super::png::base64(png),
        escape(caption)
    );
    match vector {
        Some(v) => {
            let v = escape(v);
            format!(
                "<figure><a href=\"{v}\">{img}</a><figcaption>{} Vector version with every \
                 element: <a href=\"{v}\">{v}</a> beside this report.</figcaption></figure>\n",
                escape(caption)
            )
        }
        None => format!(
            "<figure>{img}<figcaption>{}</figcaption></figure>\n",
            escape(caption)
        ),
    }
}

const STYLE: &str = "body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;\
padding:0 1em;color:#222}h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #aaa;margin-top:2em}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}\
th{background:#eee}td:first-child,th:first-child{text-align:left}figure{margin:1em 0}figure svg,figure img{max-width:100%;height:auto}\
figcaption{font-size:90%;color:#444}.pass{color:#060;font-weight:bold}.fail{color:#a00;font-weight:bold}\
pre{background:#f6f6f6;padding:0.5em;overflow-x:auto}nav a{margin-right:1em}";

impl HtmlReport {
    /// An empty document titled `title`.
    pub fn new(title: &str) -> Self {
        HtmlReport {
            title: title.to_string(),
            sections: Vec::new(),
        }
    }

    /// Appends a section with `heading` and `blocks`.
    pub fn section(&mut self, heading: &str, blocks: Vec<Block>) {
        self.sections.push(Section {
            heading: heading.to_string(),
            blocks,
        });
    }

    /// Renders the whole document.
    pub fn render(&self) -> String {
        let mut h = String::new();
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
        h.push_str(&format!(
            "<title>{}</title><style>{STYLE}</style></head><body>\n",
            escape(&self.title)
        ));
        h.push_str(&format!("<h1>{}</h1>\n<nav>", escape(&self.title)));
        for (i, s) in self.sections.iter().enumerate() {
            h.push_str(&format!("<a href=\"#s{i}\">{}</a>", escape(&s.heading)));
        }
        h.push_str("</nav>\n");
        for (i, s) in self.sections.iter().enumerate() {
            h.push_str(&format!("<h2 id=\"s{i}\">{}</h2>\n", escape(&s.heading)));
            for b in &s.blocks {
                match b {
                    Block::Paragraph(t) => h.push_str(&format!("<p>{}</p>\n", escape(t))),
                    Block::Pre(t) => h.push_str(&format!("<pre>{}</pre>\n", escape(t))),
                    Block::Figure { svg, caption } => h.push_str(&format!(
                        "<figure>{}<figcaption>{}</figcaption></figure>\n",
                        inline_svg(svg),
                        escape(caption)
                    )),
                    Block::Image {
                        png,
                        caption,
                        vector,
                    } => h.push_str(&image_html(png, caption, vector.as_deref())),
                    Block::Table {
                        caption,
                        headers,
                        rows,
                    } => {
                        h.push_str("<table>");
                        if !caption.is_empty() {
                            h.push_str(&format!("<caption>{}</caption>", escape(caption)));
                        }
                        h.push_str("<tr>");
                        for c in headers {
                            h.push_str(&format!("<th>{}</th>", escape(c)));
                        }
                        h.push_str("</tr>");
                        for r in rows {
                            h.push_str("<tr>");
                            for c in r {
                                let class = match c.as_str() {
                                    "pass" => " class=\"pass\"",
                                    "FAIL" => " class=\"fail\"",
                                    _ => "",
                                };
                                h.push_str(&format!("<td{class}>{}</td>", escape(c)));
                            }
                            h.push_str("</tr>");
                        }
                        h.push_str("</table>\n");
                    }
                }
            }
        }
        h.push_str("</body></html>\n");
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_svg_is_inlined_without_xml_declaration() {
        let mut r = HtmlReport::new("a <b> & c");
        r.section(
            "S",
            vec![
                Block::Paragraph("x < y".into()),
                Block::Figure {
                    svg: "<?xml version=\"1.0\"?>\n<svg></svg>".into(),
                    caption: "cap".into(),
                },
                Block::Table {
                    caption: String::new(),
                    headers: vec!["h".into()],
                    rows: vec![vec!["pass".into()]],
                },
            ],
        );
        let html = r.render();
        assert!(html.contains("a &lt;b&gt; &amp; c"));
        assert!(html.contains("x &lt; y"));
        assert!(html.contains("<figure><svg></svg>"));
        assert!(!html.contains("<?xml"));
        assert!(html.contains("class=\"pass\""));
    }

    #[test]
    fn png_image_is_embedded_as_a_data_uri_with_its_size_and_vector_link() {
        let (w, h) = (3u32, 2u32);
        let png = crate::report::png::encode_rgb(&[10; 18], w, h).unwrap();
        assert_eq!(png_size(&png), Some((w, h)));
        assert_eq!(png_size(b"not a png at all, no header"), None);
        let mut r = HtmlReport::new("t");
        r.section(
            "S",
            vec![Block::Image {
                png: png.clone(),
                caption: "mesh <zoom>".into(),
                vector: Some("plots/mesh.svg".into()),
            }],
        );
        let html = r.render();
        let uri = format!(
            "src=\"data:image/png;base64,{}\" width=\"3\" height=\"2\" alt=\"mesh &lt;zoom&gt;\">",
            crate::report::png::base64(&png)
        );
        assert!(html.contains(&uri), "{html}");
        assert!(html.contains("<a href=\"plots/mesh.svg\"><img "));
        assert!(!html.contains("<svg"));
    }
}
