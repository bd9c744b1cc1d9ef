//! The instruction-set level the lane kernel runs at, chosen at run time.
//!
//! The binary is built for the baseline of its target (x86-64: SSE2, no FMA),
//! so it runs on any machine of the cluster. The kernel ([`super::lanes`]) is
//! compiled three times — baseline, x86-64-v3 (AVX2 + FMA) and x86-64-v4
//! (AVX-512) — and [`Isa::active`] picks the best level this CPU has, or the
//! one named by the environment variable [`ISA_ENV`].
//!
//! Rows do not depend on the level. The kernel has no reassociation and no
//! contraction: every fused multiply-add is an explicit `mul_add`, which the
//! v3 and v4 copies execute as `vfmadd` and the baseline as a call to the C
//! library's correctly rounded `fma`; both round once, so the bits agree
//! (tested across every level this machine has).

use std::sync::OnceLock;

/// Environment variable that forces a level: `baseline`, `x86-64-v3`,
/// `x86-64-v4` (or `v3`, `v4`), or `auto` (the default: the best available).
pub const ISA_ENV: &str = "CFP_MC_ISA";

/// An instruction-set level of the lane kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    /// The build target's baseline (x86-64: SSE2; `mul_add` via libm `fma`).
    Baseline,
    /// x86-64-v3: AVX, AVX2, FMA, BMI1/2, LZCNT, MOVBE, F16C.
    V3,
    /// x86-64-v4: v3 plus AVX-512 F, BW, CD, DQ, VL.
    V4,
}

/// Why [`ISA_ENV`] cannot be honoured.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum IsaError {
    /// Not a level name.
    #[error("{ISA_ENV}={given:?} is not a kernel level; use auto, baseline, x86-64-v3 or x86-64-v4")]
    Unknown {
        /// The variable's value.
        given: String,
    },
    /// A level this CPU lacks.
    #[error("{ISA_ENV} asks for {wanted}, but this CPU offers at most {best}")]
    Unsupported {
        /// The level asked for.
        wanted: Isa,
        /// The best level this CPU has.
        best: Isa,
    },
}

impl Isa {
    /// Every level, lowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::V3, Isa::V4];

    /// The level's name, as in the run line and the manifest.
    pub const fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::V3 => "x86-64-v3",
            Isa::V4 => "x86-64-v4",
        }
    }

    /// Whether this CPU can run the level.
    pub fn supported(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::V3 => {
                std::arch::is_x86_feature_detected!("avx")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("bmi1")
                    && std::arch::is_x86_feature_detected!("bmi2")
                    && std::arch::is_x86_feature_detected!("lzcnt")
                    && std::arch::is_x86_feature_detected!("movbe")
                    && std::arch::is_x86_feature_detected!("f16c")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::V4 => {
                Isa::V3.supported()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512cd")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The best level this CPU runs.
    pub fn best() -> Isa {
        Isa::ALL.into_iter().rev().find(|i| i.supported()).unwrap_or(Isa::Baseline)
    }

    /// Every level this CPU runs, lowest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL.into_iter().filter(|i| i.supported()).collect()
    }

    /// The level `value` of [`ISA_ENV`] asks for (`None` or `auto`: the best).
    pub fn from_setting(value: Option<&str>) -> Result<Isa, IsaError> {
        let wanted = match value.map(|v| v.trim().to_ascii_lowercase()).as_deref() {
            None | Some("") | Some("auto") => return Ok(Isa::best()),
            Some("baseline") | Some("x86-64") | Some("scalar") => Isa::Baseline,
            Some("x86-64-v3") | Some("v3") | Some("avx2") => Isa::V3,
            Some("x86-64-v4") | Some("v4") | Some("avx512") => Isa::V4,
            Some(_) => return Err(IsaError::Unknown { given: value.unwrap_or_default().to_string() }),
        };
        if wanted.supported() {
            Ok(wanted)
        } else {
            Err(IsaError::Unsupported { wanted, best: Isa::best() })
        }
    }

    /// The level from the environment ([`ISA_ENV`]).
    pub fn from_env() -> Result<Isa, IsaError> {
        Isa::from_setting(std::env::var(ISA_ENV).ok().as_deref())
    }

    /// The level the kernel runs at in this process: [`Isa::from_env`], read
    /// once (the CLI reports a bad value before any run; here it falls back to
    /// the best level).
    pub fn active() -> Isa {
        static ACTIVE: OnceLock<Isa> = OnceLock::new();
        *ACTIVE.get_or_init(|| Isa::from_env().unwrap_or_else(|_| Isa::best()))
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_and_refuse() {
        assert_eq!(Isa::from_setting(None), Ok(Isa::best()));
        assert_eq!(Isa::from_setting(Some("auto")), Ok(Isa::best()));
        assert_eq!(Isa::from_setting(Some("Baseline")), Ok(Isa::Baseline));
        assert!(matches!(Isa::from_setting(Some("sse9")), Err(IsaError::Unknown { .. })));
        for isa in Isa::ALL {
            let got = Isa::from_setting(Some(isa.name()));
            if isa.supported() {
                assert_eq!(got, Ok(isa));
            } else {
                assert_eq!(got, Err(IsaError::Unsupported { wanted: isa, best: Isa::best() }));
            }
        }
        assert!(Isa::available().contains(&Isa::Baseline));
        assert!(Isa::best().supported());
    }
}
