//! The dashboard's files, compiled into the binary: nothing to build or
//! install beside the server, and nothing fetched from elsewhere at run
//! time. The plotting library is uPlot, vendored with its licence (see
//! `server/assets/vendor/uplot/README.md` for its version and checksums).

/// One embedded file.
pub struct Asset {
    pub path: &'static str,
    pub content_type: &'static str,
    pub body: &'static [u8],
    /// Served without a session: only what the login page itself uses.
    pub public: bool,
}

macro_rules! asset {
    ($path:literal, $file:literal, $type:literal, $public:literal) => {
        Asset {
            path: $path,
            content_type: $type,
            body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/", $file)),
            public: $public,
        }
    };
}

pub const ASSETS: &[Asset] = &[
    asset!("/assets/style.css", "style.css", "text/css; charset=utf-8", true),
    asset!("/assets/common.js", "common.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/chart.js", "chart.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/queue.js", "queue.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/summary.js", "summary.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/precise.js", "precise.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/study.js", "study.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/compare.js", "compare.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/app.js", "app.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/uPlot.iife.min.js", "vendor/uplot/uPlot.iife.min.js", "text/javascript; charset=utf-8", false),
    asset!("/assets/uPlot.min.css", "vendor/uplot/uPlot.min.css", "text/css; charset=utf-8", false),
    asset!("/assets/uPlot.LICENSE.txt", "vendor/uplot/LICENSE", "text/plain; charset=utf-8", false),
];

/// The page every signed-in view loads; its script draws the view the path names.
pub const APP: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/app.html"));
/// The login page, with `{message}` where a refusal is shown.
pub const LOGIN: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/login.html"));

pub fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

/// The login page with `message` (escaped) shown above the form.
pub fn login_page(message: &str) -> String {
    LOGIN.replace("{message}", &code_spans(&escape(message)))
}

/// `` `rmuq ui` `` as `<code>rmuq ui</code>`: the server's messages quote
/// commands in backticks, as a terminal shows them, and a page should show
/// the command, not the quotes. An unpaired backtick stays as it is.
fn code_spans(escaped: &str) -> String {
    let parts: Vec<&str> = escaped.split('`').collect();
    let paired = parts.len() - 1 - (parts.len() - 1) % 2;
    let mut out = String::with_capacity(escaped.len() + 8 * paired);
    for (i, part) in parts.iter().enumerate() {
        match i {
            0 => {}
            i if i > paired => out.push('`'),
            i if i % 2 == 1 => out.push_str("<code>"),
            _ => out.push_str("</code>"),
        }
        out.push_str(part);
    }
    out
}

/// `text` safe inside HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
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

#[cfg(test)]
mod tests {
    use sha2::{Digest, Sha256};

    use super::*;

    #[test]
    fn the_vendored_files_are_the_ones_their_readme_names() {
        let readme = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/vendor/uplot/README.md"));
        for (file, body) in [
            ("uPlot.iife.min.js", find("/assets/uPlot.iife.min.js").unwrap().body),
            ("uPlot.min.css", find("/assets/uPlot.min.css").unwrap().body),
            ("LICENSE", find("/assets/uPlot.LICENSE.txt").unwrap().body),
        ] {
            let sum: String = Sha256::digest(body).iter().map(|b| format!("{b:02x}")).collect();
            assert!(readme.contains(&format!("| `{file}` | `{sum}` |")), "{file}: sha256 {sum} is not in the README");
        }
        assert!(String::from_utf8_lossy(find("/assets/uPlot.LICENSE.txt").unwrap().body).contains("MIT"));
    }

    #[test]
    fn every_asset_is_embedded_and_the_login_page_escapes() {
        for asset in ASSETS {
            assert!(!asset.body.is_empty(), "{}", asset.path);
        }
        assert!(find("/assets/app.js").is_some_and(|a| !a.public));
        assert!(find("/assets/style.css").is_some_and(|a| a.public));
        assert!(find("/etc/passwd").is_none());
        let page = login_page("<script>x</script>");
        assert!(page.contains("&lt;script&gt;x&lt;/script&gt;") && !page.contains("<script>x"));
        let page = login_page("run `rmuq ui` again, or `<b>`; one ` left");
        assert!(page.contains("run <code>rmuq ui</code> again, or <code>&lt;b&gt;</code>; one ` left"), "{page}");
        assert!(APP.contains("/assets/uPlot.iife.min.js"));
        for asset in ASSETS.iter().filter(|a| a.path.ends_with(".js") && !a.path.contains("uPlot")) {
            assert!(APP.contains(&format!("src=\"{}\"", asset.path)), "the page loads {}", asset.path);
        }
    }
}
