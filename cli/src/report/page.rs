//! `index.html`: one self-contained page (images inlined, no network) with the summary table,
//! every figure and the animation.

use base64::Engine;
use base64::engine::general_purpose::STANDARD;

/// An image on the page.
pub(crate) struct PageImage<'a> {
    /// The file it was written to (shown under it).
    pub(crate) file: &'a str,
    /// MIME type.
    pub(crate) mime: &'a str,
    /// Caption.
    pub(crate) caption: &'a str,
    /// The encoded bytes.
    pub(crate) bytes: &'a [u8],
}

/// Escapes text for HTML.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page: a title, a verdict, a table of `(quantity, value)` rows and the images.
pub(crate) fn index_html(title: &str, verdict: &str, table: &[(String, String)], images: &[PageImage<'_>]) -> String {
    let mut html = String::new();
    html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    html += &format!("<title>{}</title>\n", escape(title));
    html += "<style>\n\
             body { font-family: sans-serif; max-width: 1160px; margin: 2em auto; padding: 0 1em; color: #222; }\n\
             table { border-collapse: collapse; margin: 1em 0; }\n\
             td, th { border-bottom: 1px solid #ddd; padding: 0.3em 1em 0.3em 0; text-align: left; vertical-align: top; }\n\
             figure { margin: 2em 0; } img { max-width: 100%; border: 1px solid #eee; }\n\
             figcaption { color: #555; } .verdict { font-weight: bold; }\n\
             </style>\n</head>\n<body>\n";
    html += &format!("<h1>{}</h1>\n<p class=\"verdict\">{}</p>\n<table>\n", escape(title), escape(verdict));
    for (name, value) in table {
        html += &format!("<tr><th>{}</th><td>{}</td></tr>\n", escape(name), escape(value));
    }
    html += "</table>\n";
    for image in images {
        html += &format!(
            "<figure>\n<img src=\"data:{};base64,{}\" alt=\"{}\">\n<figcaption>{} <code>{}</code></figcaption>\n</figure>\n",
            image.mime,
            STANDARD.encode(image.bytes),
            escape(image.caption),
            escape(image.caption),
            escape(image.file)
        );
    }
    html += "</body>\n</html>\n";
    html
}
