//! The pieces every page of the report shares: HTML escaping, the style
//! sheet and the colour of each run status (the same in every figure).

use crate::stats::Status;

/// `s` escaped for HTML text (`&`, `<`, `>`).
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Each status's colour, in the overview's bar and the failure maps.
pub fn status_rgb(s: Status) -> (u8, u8, u8) {
    match s {
        Status::Ok => (40, 120, 200),
        Status::FhmExceeded => (240, 160, 40),
        Status::Unstable => (150, 80, 190),
        Status::Contact => (200, 60, 40),
        Status::Diverged => (60, 60, 60),
        Status::DtUnstable => (140, 110, 80),
        Status::StepLimit => (170, 140, 120),
        Status::DesignFailed => (120, 170, 60),
    }
}

/// The overview's and the page's layout (CSS only): two or three figures a
/// row on a wide screen, one on a narrow one, one a page when printed.
pub const CSS: &str = "body{font-family:sans-serif;max-width:1400px;margin:1.5em auto;padding:0 1em;color:#222}\
    table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}\
    th{background:#f3f3f3}figure{margin:0}figcaption{font-weight:bold;font-size:14px}code{font-size:12px}\
    svg{max-width:100%;height:auto}pre{background:#f7f7f7;padding:1em;overflow-x:auto;font-size:12px}\
    .grid{display:grid;grid-template-columns:repeat(auto-fit,minmax(420px,1fr));gap:1em 1.5em}\
    .wide{display:grid;grid-template-columns:repeat(auto-fit,minmax(620px,1fr));gap:1em 1.5em}\
    .headline{font-size:28px;margin:.3em 0}.small{font-size:14px;color:#555}\
    .modes{display:flex;height:28px;width:100%;border:1px solid #999;margin:.4em 0}.modes span{display:block;height:100%}\
    .legend .key{margin-right:1.2em;white-space:nowrap}.legend i{display:inline-block;width:12px;height:12px;margin-right:4px;vertical-align:-1px}\
    .drivers{font-size:16px}@media print{.grid,.wide{display:block}figure{break-inside:avoid}}";
