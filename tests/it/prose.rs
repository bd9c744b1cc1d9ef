//! The numbers in the prose come from the engine. A generated block of
//! `README.md` or `engine/*/README.md`, between `<!-- generated: NAME … -->`
//! and `<!-- end: NAME -->`, is what its command prints now; the defaults a
//! README quotes are the key table's; the performance table is the bench's
//! (its form and its ratios: the figures themselves are one machine's).
//!
//! After a change that is meant to change what a block shows, re-record
//! with `CFP_MC_RECORD_PROSE=1 cargo test --release --test it prose::` and
//! say why in the commit.

use std::path::Path;
use std::process::Command;

use cfp_mc::analysis::format::significant;
use cfp_mc::analysis::Summary;
use cfp_mc::stats::FHM_BUDGET;
use cfp_mc::study::keys::Key;
use cfp_mc::study::settings::RunSettings;

const RECORD_ENV: &str = "CFP_MC_RECORD_PROSE";

/// The text between block `name`'s markers in `text` (the marker lines
/// excluded), and where it lies.
fn block<'t>(text: &'t str, name: &str) -> (usize, usize, &'t str) {
    let begin = format!("<!-- generated: {name}");
    let end = format!("<!-- end: {name} -->");
    let a = text.find(&begin).unwrap_or_else(|| panic!("no block {name}"));
    let a = a + text[a..].find('\n').expect("a marker line") + 1;
    let b = text[a..].find(&end).unwrap_or_else(|| panic!("block {name} has no end")) + a;
    (a, b, &text[a..b])
}

/// Compare block `name` of `file` with `want`, or write `want` there when
/// recording.
fn check_block(file: &str, name: &str, want: &str) {
    let text = std::fs::read_to_string(file).unwrap();
    let (a, b, got) = block(&text, name);
    if std::env::var_os(RECORD_ENV).is_some() {
        std::fs::write(file, format!("{}{want}{}", &text[..a], &text[b..])).unwrap();
        return;
    }
    assert!(
        got == want,
        "{file}, block {name}, is not what its command prints now (re-record with {RECORD_ENV}=1 if that is \
         meant):\n--- in the file\n{got}--- now\n{want}"
    );
}

/// `cfp-mc run ARGS --out DIR`: its standard output.
fn run(args: &[&str], dir: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_cfp-mc"))
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(dir)
        .args(["--force", "--threads", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "cfp-mc run {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_readme_shows_what_the_default_study_prints() {
    let dir = crate::common::temp_dir("prose-default");
    let out = run(&[], &dir);
    // From the table on: the lines before it name the folder and the time.
    let from = out.find("point  runs").expect("the summary table");
    let want = format!("```text\n{}\n```\n", out[from..].trim_end());
    check_block("README.md", "default-run", &want);
}

#[test]
fn the_rare_readme_shows_what_each_method_answers() {
    let spec = std::fs::read_to_string("specs/rare-failure.toml").unwrap();
    assert!(spec.contains("method = \"importance\""), "the shipped method");
    let dir = crate::common::temp_dir("prose-rare");
    let mut rows =
        String::from("| method | P(fail) | 95 % interval | runs | where the failures lie |\n|---|---|---|---|---|\n");
    for method in ["importance", "form", "subset"] {
        let file = dir.join(format!("{method}.toml"));
        std::fs::write(&file, spec.replace("method = \"importance\"", &format!("method = \"{method}\""))).unwrap();
        let out = dir.join(method);
        run(&[file.to_str().unwrap(), "--quiet"], &out);
        let s: Summary = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let e = s.estimator.as_ref().expect("a rare-event estimate");
        let mut lie = e.failures.as_ref().map(|f| f.sentence()).unwrap_or_else(|| "no failing run".into());
        if let Some(f) = &e.form {
            lie.push_str(&format!("; {}", f.sentence()));
        }
        let [lo, hi] = s.failure_probability_ci95;
        rows.push_str(&format!(
            "| {method} | {} | [{}, {}] | {} | {lie} |\n",
            significant(s.failure_probability, 3),
            significant(lo, 3),
            significant(hi, 3),
            s.runs_used
        ));
    }
    check_block("engine/rare/README.md", "rare-failure", &rows);
}

#[test]
fn the_performance_table_is_the_benchs() {
    let text = std::fs::read_to_string("README.md").unwrap();
    let (_, _, table) = block(&text, "performance");
    let mut lines = table.lines();
    assert_eq!(lines.next(), Some("| scenario | runs | RK4 at 10 ns, runs/s | default, runs/s | ratio |"));
    assert_eq!(lines.next(), Some("|---|---|---|---|---|"));
    let mut rows = 0;
    for line in lines.by_ref().take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(cells.len(), 5, "{line}");
        let num = |i: usize| -> f64 { cells[i].parse().unwrap_or_else(|_| panic!("{line}: cell {i}")) };
        let (rk4, def, ratio) = (num(2), num(3), num(4));
        // runs/s are printed whole, the ratio to 2 decimals.
        let slack = 0.005 + 0.5 * (1.0 / rk4 + def / (rk4 * rk4)) + 1e-9;
        assert!((ratio - def / rk4).abs() <= slack, "{line}: {ratio} is not {def} / {rk4}");
        rows += 1;
    }
    assert!(rows >= 1, "the performance table has no rows");
    let last = table.lines().rev().find(|l| !l.trim().is_empty()).unwrap();
    assert!(last.starts_with("Measured on 20") && last.contains(" with "), "the date and machine: {last}");
}

#[test]
fn the_numbers_a_readme_quotes_are_the_engines() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let s = RunSettings::default();
    let fh0 = s.get(Key::parse("fh0_nm", 0).unwrap());
    assert!(readme.contains(&format!("held at about {fh0} nm")), "README's gap is not {fh0} nm");
    let budget = format!("±{} %", FHM_BUDGET * 100.0);
    assert!(readme.contains(&format!("within {budget} of the gap")), "README's FHM budget is not {budget}");
    let golden = std::fs::read_dir("tests/golden").unwrap().filter(|e| e.as_ref().unwrap().path().is_file()).count();
    let words = ["no", "one", "two", "three", "four", "five"];
    let n = words.get(golden).copied().unwrap_or("many");
    assert!(readme.contains(&format!("{n} golden runs")), "tests/golden holds {golden} runs");

    // engine/control/README.md: the laws' keys with their defaults, "`key` … (value)".
    let control = std::fs::read_to_string("engine/control/README.md").unwrap();
    let mut quoted = 0;
    for row in control.lines().filter(|l| l.starts_with("| `\"")) {
        let cell = row.split('|').nth(3).expect("the keys column");
        for part in cell.split(',') {
            let Some(name) = part.split('`').nth(1) else { continue };
            let Some(value) = part.rsplit('(').next().and_then(|v| v.trim().trim_end_matches(')').parse::<f64>().ok())
            else {
                continue;
            };
            let key = Key::parse(name, 0).unwrap_or_else(|e| panic!("engine/control/README.md: {e}"));
            assert_eq!(s.get(key), value, "engine/control/README.md quotes {name} = {value}");
            quoted += 1;
        }
    }
    assert!(quoted >= 6, "read only {quoted} defaults from engine/control/README.md");
}
