//! The validation page: `DIR/index.html`, self-contained (the SVG figures
//! inlined; each also written beside it), with a summary table at the top.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{Mark, ValidateError, Validation};
use crate::report::html::esc;

fn mark_cell(m: Mark) -> &'static str {
    match m {
        Mark::Pass => "<td class=\"pass\">✔ pass</td>",
        Mark::Fail => "<td class=\"fail\">✘ FAIL</td>",
        Mark::PaperInconsistency => "<td class=\"paper\">◆ paper inconsistency</td>",
    }
}

/// The page's HTML.
pub fn page(v: &Validation) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>cfp-mc validation</title>\n\
         <style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse;font-size:13px;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 6px;vertical-align:top}}\
         th{{background:#f3f3f3;text-align:left}}td.pass{{color:#176b2c;white-space:nowrap}}td.fail{{color:#fff;background:#b3261e;white-space:nowrap}}\
         td.paper{{color:#8a5a00;white-space:nowrap}}td.note{{color:#555;font-size:12px}}figure{{margin:1.5em 0}}\
         figcaption{{font-weight:bold}}</style></head><body>\n\
         <h1>cfp-mc validation: the paper's tables and figures, regenerated</h1>\n\
         <p>Engine {ver}. Every row compares a value of the engine with its reference (the paper, quoted with its \
         section, or docs/model.md where the paper states no number), with the tolerance applied. \
         <b>{n} checks: {pass} pass, {paper} documented paper inconsistencies, {fail} fail.</b> \
         A paper inconsistency is a place where the paper disagrees with itself; the note gives both readings \
         and the one the engine takes. The same checks run in the test suite (<code>tests/it/validate.rs</code>).</p>\n",
        ver = env!("CARGO_PKG_VERSION"),
        n = v.checks().count(),
        pass = v.count(Mark::Pass),
        paper = v.count(Mark::PaperInconsistency),
        fail = v.count(Mark::Fail),
    );
    h.push_str("<h2>Sections</h2>\n<table><tr><th>section</th><th>checks</th><th>pass</th><th>paper inconsistency</th><th>fail</th></tr>\n");
    for (i, s) in v.sections.iter().enumerate() {
        let count = |m: Mark| s.checks.iter().filter(|c| c.mark == m).count();
        let _ = writeln!(
            h,
            "<tr><td><a href=\"#s{i}\">{}</a></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&s.title),
            s.checks.len(),
            count(Mark::Pass),
            count(Mark::PaperInconsistency),
            count(Mark::Fail)
        );
    }
    h.push_str("</table>\n");
    for (i, s) in v.sections.iter().enumerate() {
        let _ = write!(h, "<h2 id=\"s{i}\">{}</h2>\n<p>{}</p>\n", esc(&s.title), esc(&s.intro));
        if !s.checks.is_empty() {
            h.push_str(
                "<table><tr><th>item</th><th>reference</th><th>source</th><th>engine</th><th>tolerance</th><th>mark</th></tr>\n",
            );
            for c in &s.checks {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>{}</tr>",
                    esc(&c.item),
                    esc(&c.reference),
                    esc(&c.source),
                    esc(&c.engine),
                    esc(&c.tolerance),
                    mark_cell(c.mark)
                );
                if !c.note.is_empty() {
                    let _ = writeln!(h, "<tr><td></td><td class=\"note\" colspan=\"5\">{}</td></tr>", esc(&c.note));
                }
            }
            h.push_str("</table>\n");
        }
        for f in &s.figures {
            let body = f.svg.find("<svg").map_or(f.svg.as_str(), |i| &f.svg[i..]);
            let _ =
                writeln!(h, "<figure id=\"{}\"><figcaption>{}</figcaption>\n{body}\n</figure>", f.file, esc(&f.title));
        }
    }
    h.push_str("</body></html>\n");
    h
}

/// Write `dir/index.html` and every figure beside it; returns the index.
/// Only into a new or empty folder, or one of an earlier validation
/// ([`crate::store::folder::OwnedFiles`]), and never a system folder.
pub fn write(v: &Validation, dir: &Path) -> Result<PathBuf, ValidateError> {
    crate::runner::folder::check_out_dir(dir)?;
    let out = crate::store::folder::OwnedFiles::claim(dir)?;
    let mut written = Vec::new();
    for f in v.sections.iter().flat_map(|s| &s.figures) {
        crate::store::file::write_atomic(&out.path(&f.file), f.svg.as_bytes())?;
        written.push(f.file.clone());
    }
    let index = out.path("index.html");
    crate::store::file::write_atomic(&index, page(v).as_bytes())?;
    written.push("index.html".to_string());
    out.finish(&written)?;
    Ok(index)
}
