//! Rendering a [`Report`] as self-contained HTML (inline CSS, figures inlined as SVG) or as
//! Markdown (figures referenced as files beside it).

use std::fmt::Write;

use super::{Block, Report};

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{font-size:1.7em;border-bottom:2px solid #333;padding-bottom:.2em}\
h2{font-size:1.35em;margin-top:1.8em;border-bottom:1px solid #bbb}\
h3{font-size:1.05em;margin-bottom:.3em}\
table{border-collapse:collapse;margin:.5em 0 1em;font-size:.85em}\
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right;white-space:nowrap}\
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}\
tr:nth-child(even) td{background:#fafafa}\
.detail{font-size:.85em;color:#666}\
table.facts th{text-align:left;font-weight:normal;background:#f6f6f6}table.facts td{text-align:left}\
.wide{overflow-x:auto}\
pre{background:#f6f6f6;border:1px solid #ddd;padding:.8em;font-size:.85em;overflow-x:auto}\
figure{margin:1em 0 2em}figcaption{font-size:.9em;color:#555}\
svg{max-width:100%;height:auto;border:1px solid #ddd}";

/// The report as one HTML file: inline CSS, figures inlined as SVG, no external resources.
pub fn to_html(report: &Report) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&report.title),
        escape(&report.title)
    );
    for b in &report.blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(s, "<h{level}>{}</h{level}>", escape(text));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(s, "<p>{}</p>", escape(text));
            }
            Block::Table(header, rows) => html_table(&mut s, header, rows),
            Block::Facts(rows) => {
                s.push_str("<table class=\"facts\">\n");
                for (k, v) in rows {
                    let _ = writeln!(s, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
                }
                s.push_str("</table>\n");
            }
            Block::Preformatted(text) => {
                let _ = writeln!(s, "<pre>{}</pre>", escape(text));
            }
            Block::Figure { stem, svg, .. } => {
                // plotters' SVG has no XML prolog: it can be inlined as it is. The title is
                // drawn in the figure; the caption names the figure's file of `fogcal plot`.
                let _ = writeln!(
                    s,
                    "<figure>\n{svg}\n<figcaption>{}.svg</figcaption>\n</figure>",
                    escape(stem)
                );
            }
        }
    }
    s.push_str("</body>\n</html>\n");
    s
}

/// A table in HTML, in a box that scrolls sideways when it is wide.
fn html_table(s: &mut String, header: &[String], rows: &[Vec<String>]) {
    s.push_str("<div class=\"wide\"><table>\n<tr>");
    for h in header {
        let _ = write!(s, "<th>{}</th>", html_lines(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", html_lines(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table></div>\n");
}

/// A cell's text in HTML: the first line as it is, the others as smaller detail lines.
fn html_lines(text: &str) -> String {
    let mut lines = text.split('\n');
    let mut out = escape(lines.next().unwrap_or(""));
    for l in lines {
        let _ = write!(out, "<br><span class=\"detail\">{}</span>", escape(l));
    }
    out
}

/// A cell's text in Markdown, on one line: `first (second third; fourth)`: the detail lines in
/// parentheses, a `± std` line joined to the line before it by a space, any other by `; `
/// (`3.77e0 (+2.7e-1 ± 5.3e0; filter ± 4.1e0)`).
fn md_cell(s: &str) -> String {
    let mut lines = s.split('\n');
    let first = lines.next().unwrap_or("").to_string();
    let mut detail = String::new();
    for l in lines {
        if !detail.is_empty() {
            detail.push_str(if l.starts_with('±') { " " } else { "; " });
        }
        detail.push_str(l);
    }
    let text = if detail.is_empty() {
        first
    } else {
        format!("{first} ({detail})")
    };
    text.replace('|', "\\|")
}

/// One Markdown table row of `cells`.
fn md_row(cells: &[String]) -> String {
    let cells: Vec<String> = cells.iter().map(|c| md_cell(c)).collect();
    format!("| {} |", cells.join(" | "))
}

/// A table in Markdown: the first column left-aligned, the others right-aligned.
fn md_table(s: &mut String, header: &[String], rows: &[Vec<String>]) {
    let _ = writeln!(s, "{}", md_row(header));
    let align: Vec<&str> = (0..header.len())
        .map(|i| if i == 0 { "---" } else { "---:" })
        .collect();
    let _ = writeln!(s, "|{}|", align.join("|"));
    for r in rows {
        let _ = writeln!(s, "{}", md_row(r));
    }
    s.push('\n');
}

/// The report as Markdown; each figure is referenced as `<stem>.<extension>`, a file the
/// caller writes beside the report.
pub fn to_markdown(report: &Report, figure_extension: &str) -> String {
    let mut s = format!("# {}\n\n", report.title);
    for b in &report.blocks {
        match b {
            Block::Heading(level, text) => {
                let _ = writeln!(s, "{} {text}\n", "#".repeat(usize::from(*level)));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(s, "{text}\n");
            }
            Block::Table(header, rows) => md_table(&mut s, header, rows),
            Block::Facts(rows) => {
                s.push_str("| | |\n|---|---|\n");
                for (k, v) in rows {
                    let _ = writeln!(s, "| {} | {} |", md_cell(k), md_cell(v));
                }
                s.push('\n');
            }
            Block::Preformatted(text) => {
                let _ = writeln!(s, "```toml\n{}\n```\n", text.trim_end());
            }
            Block::Figure { stem, title, .. } => {
                let _ = writeln!(s, "![{title}]({stem}.{figure_extension})\n");
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Report {
        Report {
            title: "t <1>".into(),
            blocks: vec![
                Block::Heading(2, "H & h".into()),
                Block::Table(
                    vec!["a".into(), "b|c".into()],
                    vec![vec!["1\n+2\n± 3".into(), "<2>".into()]],
                ),
                Block::Figure {
                    stem: "fig2".into(),
                    title: "F".into(),
                    svg: "<svg></svg>".into(),
                },
            ],
        }
    }

    #[test]
    fn html_escapes_text_and_inlines_svg() {
        let h = to_html(&sample());
        assert!(h.contains("<title>t &lt;1&gt;</title>"));
        assert!(h.contains("<h2>H &amp; h</h2>"));
        assert!(h.contains("<td>&lt;2&gt;</td>"));
        assert!(h.contains(
            "<td>1<br><span class=\"detail\">+2</span><br><span class=\"detail\">± 3</span></td>"
        ));
        assert!(h.contains("<figure>\n<svg></svg>"));
        assert!(!h.contains("src="), "no external resources");
    }

    #[test]
    fn markdown_references_figure_files_and_escapes_pipes() {
        let m = to_markdown(&sample(), "png");
        assert!(m.contains("![F](fig2.png)"));
        assert!(m.contains("| a | b\\|c |"));
        assert!(m.contains("| 1 (+2 ± 3) | <2> |"));
        // The Kalman filter's fourth line is set apart from the mean ± std.
        assert_eq!(
            md_cell("3.77e0\n+2.7e-1\n± 5.3e0\nfilter ± 4.1e0"),
            "3.77e0 (+2.7e-1 ± 5.3e0; filter ± 4.1e0)"
        );
    }
}
