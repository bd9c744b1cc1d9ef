//! `cfp-mc validate`: the checks of the validation page are tests. No check
//! fails, the paper inconsistencies are exactly the documented ones (a value
//! drifting out of tolerance cannot hide as one), and the page written by the
//! command is self-contained with every figure parsing as SVG.

use std::collections::BTreeSet;
use std::process::Command;

use cfp_mc::validate::{self, Mark};

/// The items marked as the paper's inconsistencies, each explained on the page.
const DOCUMENTED: [&str; 10] = [
    // Table 1's damping against Eq. 3 on Table 2, outside Table 2's rounding.
    "ζ2 at 0.7 nm",
    "ζ2 at 2.35 nm",
    "ζ2 at 3.07 nm",
    "ζ1 at 20.22 nm",
    "ζ2 at 20.22 nm",
    // Eq. 4 outside the range it was fitted for, and Eq. 5 against Table 3 at FH0.
    "k at 0.41 nm (Eq. 4)",
    "k at 5.75 nm (Eq. 4)",
    "c at FH0 = 2.35 nm: Eq. 5 against Table 3 (and Table 2's c*)",
    // Eq. 1's compliance and Eq. 2's ω_n.
    "Eq. 1 compliance: k_c = 1/a (t_p 80 µm, t_s 300 µm, L 0.5 mm, w 0.3 mm)",
    "Eq. 2 tip mass m = k_c/ω_n² with the text's ω_n",
];

#[test]
fn every_check_passes_or_is_a_documented_paper_inconsistency() {
    let v = validate::run().unwrap();
    let failed: Vec<String> = v
        .checks()
        .filter(|c| c.mark == Mark::Fail)
        .map(|c| format!("{}: {} vs {} ({})", c.item, c.engine, c.reference, c.tolerance))
        .collect();
    assert!(failed.is_empty(), "failed checks:\n{}", failed.join("\n"));
    let marked: BTreeSet<&str> =
        v.checks().filter(|c| c.mark == Mark::PaperInconsistency).map(|c| c.item.as_str()).collect();
    assert_eq!(marked, DOCUMENTED.into_iter().collect::<BTreeSet<_>>());
    for c in v.checks().filter(|c| c.mark == Mark::PaperInconsistency) {
        assert!(c.note.len() > 40, "{} is marked without an explanation", c.item);
    }
    // The items are all there: eight sections, each with checks.
    assert_eq!(v.sections.len(), 8);
    for s in &v.sections {
        assert!(!s.checks.is_empty(), "{} has no checks", s.title);
    }
    let items: Vec<&str> = v.checks().map(|c| c.item.as_str()).collect();
    for want in ["ζ1 at 2.35 nm", "optimal t_p at t_s = 0.3 mm", "Fig. 24: mean voltage shift", "touches the disk"] {
        assert!(items.iter().any(|i| i.contains(want)), "no check {want}");
    }
}

#[test]
fn the_command_writes_a_self_contained_page() {
    let dir = std::env::temp_dir().join(format!("cfp-mc-validate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_cfp-mc")).args(["validate", "--out"]).arg(&dir).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("0 FAIL"), "{stdout}");
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let svgs: Vec<&str> = html.split("<svg").skip(1).collect();
    assert_eq!(svgs.len(), 13, "figures inlined");
    for s in svgs {
        let end = s.find("</svg>").expect("a closed svg") + "</svg>".len();
        let doc = format!("<svg{}", &s[..end]);
        let xml = roxmltree::Document::parse(&doc).unwrap_or_else(|e| panic!("{e}"));
        assert!(xml.descendants().any(|n| n.has_tag_name("polyline") || n.has_tag_name("circle")), "data marks");
    }
    assert!(!html.contains("src=\"http"), "nothing loaded from elsewhere");
    for n in 1..=8 {
        assert!(html.contains(&format!("<h2 id=\"s{}\">{n}. ", n - 1)), "section {n}");
    }
    // An output folder that cannot be made is bad input (exit 2).
    let blocker = dir.join("index.html");
    let out =
        Command::new(env!("CARGO_BIN_EXE_cfp-mc")).args(["validate", "--out"]).arg(blocker.join("x")).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
