//! The registry of numeric parameter keys (STUDY-SPEC "Sections and keys"):
//! each key's section, unit, SI factor and valid range. Keys are globally
//! unique, so `[vary]` and `[sweep]` name them bare and each becomes a Parquet
//! column of the same name.

/// Where a key lives and what values it takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyDef {
    /// Key name with its unit, e.g. `k_t_n_per_m`.
    pub name: &'static str,
    /// Study-file section, e.g. `slider`.
    pub section: &'static str,
    /// Multiply by this to get SI.
    pub to_si: f64,
    /// Smallest valid value (file units).
    pub min: f64,
    /// Largest valid value (file units).
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Whether only whole numbers are valid.
    pub integer: bool,
    /// Whether a `[vary]` entry is drawn per bump rather than per run.
    pub per_bump: bool,
}

const INF: f64 = f64::INFINITY;

const fn pos(name: &'static str, section: &'static str, to_si: f64) -> KeyDef {
    KeyDef { name, section, to_si, min: 0.0, max: INF, min_open: true, integer: false, per_bump: false }
}
const fn nonneg(name: &'static str, section: &'static str, to_si: f64) -> KeyDef {
    KeyDef { name, section, to_si, min: 0.0, max: INF, min_open: false, integer: false, per_bump: false }
}
const fn range(name: &'static str, section: &'static str, to_si: f64, min: f64, max: f64) -> KeyDef {
    KeyDef { name, section, to_si, min, max, min_open: false, integer: false, per_bump: false }
}

/// Every numeric per-run parameter, in column order. Indexes into this table are [`KeyId`]s.
pub const KEYS: &[KeyDef] = &[
    range("fh0_nm", "slider", 1e-9, 0.6, 50.0),
    pos("mass_kg", "slider", 1.0),
    pos("inertia_kg_m2", "slider", 1.0),
    pos("k_t_n_per_m", "slider", 1.0),
    nonneg("c_t_ns_per_m", "slider", 1.0),
    pos("k_l_n_per_m", "slider", 1.0),
    nonneg("c_l_ns_per_m", "slider", 1.0),
    pos("d_l_mm", "slider", 1e-3),
    pos("d_t_mm", "slider", 1e-3),
    pos("l_mm", "slider", 1e-3),
    range("beta_k_n_per_m", "air_bearing", 1.0, -INF, 0.0),
    pos("alpha_k_n_per_m", "air_bearing", 1.0),
    pos("k_floor_n_per_m", "air_bearing", 1.0),
    nonneg("beta_c_ns_per_m", "air_bearing", 1.0),
    nonneg("alpha_c_ns_per_m", "air_bearing", 1.0),
    pos("c_knee_nm", "air_bearing", 1.0),
    nonneg("a_prime_n_m", "forces", 1.0),
    nonneg("b_prime_n_m7", "forces", 1.0),
    nonneg("a_eq_m2", "forces", 1.0),
    pos("k_e", "forces", 1.0),
    range("bias_v", "forces", 1.0, -100.0, 100.0),
    pos("h_contact_nm", "contact", 1e-9),
    pos("k_contact_n_per_m", "contact", 1.0),
    nonneg("zeta_contact", "contact", 1.0),
    pos("length_mm", "cantilever", 1e-3),
    pos("width_mm", "cantilever", 1e-3),
    pos("t_pzt_um", "cantilever", 1e-6),
    pos("t_slider_um", "cantilever", 1e-6),
    pos("e_pzt_gpa", "cantilever", 1e9),
    pos("e_slider_gpa", "cantilever", 1e9),
    range("d31_pm_per_v", "cantilever", 1e-12, -INF, INF),
    pos("f_n_khz", "cantilever", 1e3),
    nonneg("c_c_ns_per_m", "cantilever", 1.0),
    nonneg("noise_rms_nm", "sensor", 1e-9),
    pos("velocity_m_s", "disk", 1.0),
    nonneg("waviness_rms_nm", "disk.random", 1e-9),
    KeyDef {
        name: "waviness_tones",
        section: "disk.random",
        to_si: 1.0,
        min: 1.0,
        max: 4096.0,
        min_open: false,
        integer: true,
        per_bump: false,
    },
    pos("waviness_lambda_min_mm", "disk.random", 1e-3),
    pos("waviness_lambda_max_mm", "disk.random", 1e-3),
    range("waviness_slope", "disk.random", 1.0, -4.0, 4.0),
    range("bumps_per_mm", "disk.bumps", 1e3, 0.0, 1e4),
    KeyDef {
        name: "bump_height_nm",
        section: "disk.bumps",
        to_si: 1e-9,
        min: -1e3,
        max: 1e3,
        min_open: false,
        integer: false,
        per_bump: true,
    },
    KeyDef {
        name: "bump_sigma_um",
        section: "disk.bumps",
        to_si: 1e-6,
        min: 0.0,
        max: 1e4,
        min_open: true,
        integer: false,
        per_bump: true,
    },
    pos("observer_kappa", "controller", 1.0),
    KeyDef {
        name: "observer_zeta",
        section: "controller",
        to_si: 1.0,
        min: 0.0,
        max: 1.0,
        min_open: true,
        integer: false,
        per_bump: false,
    },
    pos("lambda_khz", "controller", 2.0 * std::f64::consts::PI * 1e3),
    pos("eta_khz", "controller", 2.0 * std::f64::consts::PI * 1e3),
    pos("v_max_v", "controller", 1.0),
    range("assumed_bias_v", "controller", 1.0, -100.0, 100.0),
];

/// Index of a key in [`KEYS`].
pub type KeyId = usize;

/// Field of a `[[disk.harmonic]]` entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum HarmonicField {
    /// `amplitude_pkpk_nm`.
    AmplitudePkpk,
    /// `wavelength_mm`.
    Wavelength,
    /// `phase_rad`.
    Phase,
}

impl HarmonicField {
    /// All fields in file order.
    pub const ALL: [HarmonicField; 3] = [HarmonicField::AmplitudePkpk, HarmonicField::Wavelength, HarmonicField::Phase];

    /// Key suffix.
    pub fn suffix(self) -> &'static str {
        match self {
            HarmonicField::AmplitudePkpk => "amplitude_pkpk_nm",
            HarmonicField::Wavelength => "wavelength_mm",
            HarmonicField::Phase => "phase_rad",
        }
    }

    /// Valid range `(min, max, min_open)`.
    pub fn range(self) -> (f64, f64, bool) {
        match self {
            HarmonicField::AmplitudePkpk => (0.0, 1e4, false),
            HarmonicField::Wavelength => (0.0, 1e4, true),
            HarmonicField::Phase => (-1e3, 1e3, false),
        }
    }
}

/// A key that `[vary]` and `[sweep]` may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Key {
    /// A registry parameter.
    Param(KeyId),
    /// Field of harmonic number `i` (`harmonic<i>_*`).
    Harmonic(usize, HarmonicField),
}

impl Key {
    /// The key's name as written in files and columns.
    pub fn name(&self) -> String {
        match *self {
            Key::Param(id) => KEYS[id].name.to_string(),
            Key::Harmonic(i, f) => format!("harmonic{i}_{}", f.suffix()),
        }
    }

    /// Valid range `(min, max, min_open)` in file units.
    pub fn range(&self) -> (f64, f64, bool) {
        match *self {
            Key::Param(id) => (KEYS[id].min, KEYS[id].max, KEYS[id].min_open),
            Key::Harmonic(_, f) => f.range(),
        }
    }

    /// Resolve `name` against the registry and `harmonics` entries.
    pub fn parse(name: &str, harmonics: usize) -> Result<Key, String> {
        if let Some(id) = key_id(name) {
            return Ok(Key::Param(id));
        }
        if let Some(rest) = name.strip_prefix("harmonic") {
            let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            if let (Ok(i), Some(field)) = (digits.parse::<usize>(), rest[digits.len()..].strip_prefix('_')) {
                if let Some(f) = HarmonicField::ALL.into_iter().find(|f| f.suffix() == field) {
                    if i < harmonics {
                        return Ok(Key::Harmonic(i, f));
                    }
                    return Err(match harmonics {
                        0 => format!("`{name}` names harmonic {i}, but the study has no [[disk.harmonic]] entries"),
                        n => format!("`{name}` names harmonic {i}, but the study has {n} [[disk.harmonic]] entries (harmonic0 to harmonic{})", n - 1),
                    });
                }
            }
        }
        let mut msg = format!("unknown parameter key `{name}`");
        if let Some(s) = suggest(name, all_names(harmonics).iter().map(String::as_str)) {
            msg.push_str(&format!("; did you mean `{s}`?"));
        }
        Err(msg)
    }

    /// Whether `v` (file units) is valid for this key; the message states the range.
    pub fn check(&self, v: f64) -> Result<(), String> {
        let (min, max, open) = self.range();
        let integer = matches!(self, Key::Param(id) if KEYS[*id].integer);
        let ok = v.is_finite() && (if open { v > min } else { v >= min }) && v <= max && (!integer || v.fract() == 0.0);
        if ok {
            Ok(())
        } else {
            Err(format!("{} = {v} is out of range: valid is {}", self.name(), describe_range(min, max, open, integer)))
        }
    }
}

/// Human-readable interval.
pub fn describe_range(min: f64, max: f64, open: bool, integer: bool) -> String {
    let lo =
        if min == f64::NEG_INFINITY { "(-∞".to_string() } else { format!("{}{min}", if open { "(" } else { "[" }) };
    let hi = if max == f64::INFINITY { "∞)".to_string() } else { format!("{max}]") };
    format!("{lo}, {hi}{}", if integer { ", whole numbers" } else { "" })
}

/// Registry index of `name`.
pub fn key_id(name: &str) -> Option<KeyId> {
    KEYS.iter().position(|k| k.name == name)
}

fn all_names(harmonics: usize) -> Vec<String> {
    let mut v: Vec<String> = KEYS.iter().map(|k| k.name.to_string()).collect();
    for i in 0..harmonics.max(1) {
        for f in HarmonicField::ALL {
            v.push(Key::Harmonic(i, f).name());
        }
    }
    v
}

/// Levenshtein distance.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + (ca != *cb) as usize).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest candidate to `name` if it is a near miss (a third of its length or less).
pub fn suggest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .map(|c| (distance(name, c), c))
        .filter(|(d, c)| *d <= (name.len().max(c.len()) / 3).max(1))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_resolve() {
        for (i, k) in KEYS.iter().enumerate() {
            assert_eq!(key_id(k.name), Some(i));
        }
        assert_eq!(Key::parse("harmonic0_wavelength_mm", 1), Ok(Key::Harmonic(0, HarmonicField::Wavelength)));
        assert!(Key::parse("harmonic1_wavelength_mm", 1).unwrap_err().contains("harmonic 1, but the study has 1"));
        assert!(Key::parse("k_t_n_per_mm", 0).unwrap_err().contains("did you mean `k_t_n_per_m`"));
        assert!(Key::parse("zzz", 0).unwrap_err().starts_with("unknown parameter key `zzz`"));
    }

    #[test]
    fn range_check_names_the_range() {
        let k = Key::Param(key_id("mass_kg").unwrap());
        assert!(k.check(1e-6).is_ok());
        let e = k.check(-1.0).unwrap_err();
        assert!(e.contains("(0, ∞)"), "{e}");
    }
}
