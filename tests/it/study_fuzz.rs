//! Property test of the study parser and validator: random mutations of the
//! shipped study files never panic; each gives a study or a clear error that
//! names a line and column, and a study that validates can be sampled.

use cfp_mc::study::{parse_study, Sampler, StudyError};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SPECS: [&str; 4] = [
    include_str!("../../specs/default.toml"),
    include_str!("../../specs/yield-baseline.toml"),
    include_str!("../../specs/bias-sweep.toml"),
    include_str!("../../specs/paper-fig20.toml"),
];

const PIECES: [&str; 24] = [
    "=",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "'",
    "#",
    ",",
    ".",
    "\n",
    "-",
    "e",
    "0",
    "9",
    "1e308",
    "-1",
    "nan",
    "inf",
    "true",
    " = { dist = \"normal\" }",
    "[sweep]\n",
    "x_nm = 1\n",
    "[[disk.harmonic]]\n",
];

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..4) {
        let at = rng.random_range(0..=s.len());
        match rng.random_range(0..6) {
            0 if !s.is_empty() => {
                let end = (at + rng.random_range(1..8)).min(s.len());
                s.drain(at.min(end)..end);
            }
            1 => {
                let piece = PIECES[rng.random_range(0..PIECES.len())];
                s.splice(at..at, piece.chars());
            }
            2 => {
                // Replace a number with an extreme or odd one.
                if let Some(pos) = s.iter().skip(at).position(|c| c.is_ascii_digit()) {
                    let start = at + pos;
                    let end = s[start..]
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || *c == '.'))
                        .map_or(s.len(), |e| start + e);
                    let v = ["0", "-3", "1e300", "4.0e-300", "123456789012", "0.0000001", "2"][rng.random_range(0..7)];
                    s.splice(start..end, v.chars());
                }
            }
            3 => {
                // Duplicate a line.
                let lines: Vec<String> = s.iter().collect::<String>().lines().map(String::from).collect();
                if !lines.is_empty() {
                    let i = rng.random_range(0..lines.len());
                    let mut l = lines.clone();
                    l.insert(i, lines[i].clone());
                    s = l.join("\n").chars().collect();
                }
            }
            4 => {
                // Change one letter of a key.
                if let Some(pos) = s.iter().skip(at).position(|c| c.is_ascii_lowercase()) {
                    s[at + pos] = (b'a' + rng.random_range(0..26u8)) as char;
                }
            }
            _ => {
                // Swap two lines.
                let mut lines: Vec<String> = s.iter().collect::<String>().lines().map(String::from).collect();
                if lines.len() > 1 {
                    let (i, j) = (rng.random_range(0..lines.len()), rng.random_range(0..lines.len()));
                    lines.swap(i, j);
                    s = lines.join("\n").chars().collect();
                }
            }
        }
    }
    s.into_iter().collect()
}

#[test]
fn mutated_study_files_never_panic_and_errors_are_located() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261215);
    let (mut ok, mut rejected) = (0, 0);
    for case in 0..6000 {
        let base = SPECS[case % SPECS.len()];
        let text = mutate(base, &mut rng);
        let result = std::panic::catch_unwind(|| parse_study(&text, "<fuzz>"));
        let result = result.unwrap_or_else(|_| panic!("the parser panicked on case {case}:\n{text}"));
        match result {
            Ok(study) => {
                assert!(study.total_runs() >= 1);
                // A study that validates can be sampled: its first run prepares.
                let prepared =
                    std::panic::catch_unwind(|| Sampler::new(&study).and_then(|s| s.prepare(0, true)).map(|_| ()));
                assert!(prepared.is_ok(), "sampling panicked on case {case}:\n{text}");
                ok += 1;
            }
            Err(StudyError::Invalid { errors, .. }) => {
                assert!(!errors.is_empty(), "case {case}: an Invalid error with no entries");
                for e in &errors {
                    assert!(e.line >= 1 && e.column >= 1, "case {case}: error without a position: {e:?}");
                    assert!(!e.message.is_empty(), "case {case}: empty message");
                }
                rejected += 1;
            }
            Err(other) => panic!("case {case}: unexpected error kind {other}"),
        }
    }
    // Both outcomes occur, so the mutations exercise the validator as well as the syntax.
    assert!(ok > 50 && rejected > 500, "ok {ok}, rejected {rejected}");
}
