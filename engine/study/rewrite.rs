//! A study file with some design keys' values written in: how `optimize`
//! turns a candidate design into a study of its own. The candidate is the
//! file itself with those lines changed (or added to their section), read and
//! validated again like any study, so every check applies to it, a `[vary]`
//! distribution given about the nominal follows the new nominal (`rel`,
//! `rel_sd`, a default `mean` or `median`), and the candidate's folder can be
//! reproduced from the text in its manifest.

use super::error::StudyError;
use super::keys::{Key, Section, WordKey};
use super::validated::Study;

/// The section a design key is written in.
fn section_of(key: Key) -> Option<&'static str> {
    match key {
        Key::Param(p) => Some(p.def().section.name()),
        Key::Word(WordKey::Law | WordKey::Design) => Some(Section::Controller.name()),
        Key::Harmonic(..) => None,
    }
}

/// `value` of `key` as a TOML value: a quoted word, or the shortest decimal
/// that reads back as the same `f64`.
fn toml_value(key: Key, value: f64) -> String {
    match key {
        Key::Word(w) => format!("\"{}\"", w.word(value)),
        _ => format!("{value:?}"),
    }
}

/// The table a line opens (`[controller]` → `controller`), if it is a header.
fn header(line: &str) -> Option<&str> {
    let code = line.split('#').next().unwrap_or("").trim();
    let inner = code.strip_prefix('[')?.strip_suffix(']')?;
    (!inner.starts_with('[')).then(|| inner.trim())
}

/// Whether `line` sets `name` (`name = …`, `name=…`).
fn sets(line: &str, name: &str) -> bool {
    line.trim_start().strip_prefix(name).is_some_and(|rest| rest.trim_start().starts_with('='))
}

/// `text` with `key = value` written into its section: the line that sets it
/// replaced (its comment kept), else a line added under the section's header,
/// else the section added at the end.
pub fn write_key(text: &str, key: Key, value: f64) -> Option<String> {
    let section = section_of(key)?;
    let name = key.name();
    let line_of = format!("{name} = {}", toml_value(key, value));
    let lines: Vec<&str> = text.lines().collect();
    let mut current: Option<&str> = None;
    let mut header_at = None;
    for (i, l) in lines.iter().enumerate() {
        if let Some(h) = header(l) {
            current = Some(h);
            if h == section && header_at.is_none() {
                header_at = Some(i);
            }
            continue;
        }
        if current == Some(section) && sets(l, &name) {
            let comment = l.find('#').filter(|_| !matches!(key, Key::Word(_))).map_or("", |c| &l[c..]);
            let indent = &l[..l.len() - l.trim_start().len()];
            let new =
                if comment.is_empty() { format!("{indent}{line_of}") } else { format!("{indent}{line_of}  {comment}") };
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            out[i] = new;
            return Some(out.join("\n") + "\n");
        }
    }
    let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    match header_at {
        Some(i) => out.insert(i + 1, line_of),
        None => {
            out.push(String::new());
            out.push(format!("[{section}]"));
            out.push(line_of);
        }
    }
    Some(out.join("\n") + "\n")
}

impl Study {
    /// This study with each `(key, value)` of `design` written into its file
    /// and the file read again ([`write_key`]); `label` names the result in
    /// errors. Fails when a key cannot be written where it is read (its
    /// value does not come back), or the candidate is not a valid study.
    pub fn with_design(&self, design: &[(Key, f64)], label: &str) -> Result<Study, StudyError> {
        let mut text = self.text.clone();
        for &(k, v) in design {
            text = write_key(&text, k, v).ok_or_else(|| StudyError::Override {
                flag: "[optimize]".into(),
                message: format!("{} cannot be set by optimize", k.name()),
            })?;
        }
        let mut study = super::build::parse_study_in(&text, label, self.base_dir.as_deref())?;
        for &(k, v) in design {
            let got = study.base.get(k);
            // The file's units go through SI and back: equal to rounding.
            if !((got - v).abs() <= 1e-12 * v.abs()) {
                return Err(StudyError::Override {
                    flag: "[optimize]".into(),
                    message: format!(
                        "{} = {} was written into the study file, but it reads back as {}: set it in its \
                         section as `{} = …` (not as a dotted key) so that optimize can change it",
                        k.name(),
                        k.format(v),
                        k.format(got),
                        k.name()
                    ),
                });
            }
        }
        study.seed = self.seed;
        study.runs = self.runs;
        study.output = self.output.clone();
        Ok(study)
    }
}

#[cfg(test)]
mod tests {
    use super::super::keys::ParamKey;
    use super::*;

    const FILE: &str = "[study]\nname = \"t\"\n\n[controller]\nobserver_kappa = 3.0   # chosen\nlaw = \"boundary_layer\"\n\n[cantilever]\n";

    #[test]
    fn a_key_set_in_the_file_is_replaced_and_keeps_its_comment() {
        let t = write_key(FILE, Key::Param(ParamKey::observer_kappa), 6.5).unwrap();
        assert!(t.contains("observer_kappa = 6.5  # chosen\n"), "{t}");
        assert!(!t.contains("3.0"));
    }

    #[test]
    fn a_key_not_in_the_file_goes_under_its_header_or_into_a_new_section() {
        let t = write_key(FILE, Key::Param(ParamKey::lambda_khz), 67.0).unwrap();
        assert!(t.contains("[controller]\nlambda_khz = 67.0\n"), "{t}");
        let t = write_key(FILE, Key::Param(ParamKey::t_pzt_um), 1.25).unwrap();
        assert!(t.contains("[cantilever]\nt_pzt_um = 1.25\n"), "{t}");
        let t = write_key(FILE, Key::Param(ParamKey::bias_v), 0.5).unwrap();
        assert!(t.ends_with("\n[forces]\nbias_v = 0.5\n"), "{t}");
    }

    #[test]
    fn words_are_quoted_and_the_study_reads_back_the_design() {
        let t = write_key(FILE, Key::Word(WordKey::Law), 0.0).unwrap();
        assert!(t.contains(&format!("law = \"{}\"\n", WordKey::Law.word(0.0))), "{t}");
        let s = super::super::build::parse_study(FILE, "t").unwrap();
        let c = s.with_design(&[(Key::Param(ParamKey::observer_kappa), 6.5)], "c").unwrap();
        assert_eq!(c.base().get(Key::Param(ParamKey::observer_kappa)), 6.5);
        assert_eq!(c.seed(), s.seed());
    }
}
