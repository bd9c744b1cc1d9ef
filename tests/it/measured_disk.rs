//! Measured disks (docs/model.md §7): a track profile is its Fourier series,
//! so a pure sine is the harmonic disk; a measured spectrum gives random
//! tracks of its rms; bad files are refused with their file and line.

use std::path::{Path, PathBuf};
use std::process::Command;

use cfp_mc::study::{read_study, Sampler};

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

const HEAD: &str = "[study]\nname = \"m\"\nintegrator = \"rk4\"\nruns = 16\nduration_ms = 0.2\nsettle_ms = 0.1\n\
                    [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\nbias_v = { dist = \"uniform\", lo = 0.0, hi = 1.0 }\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// 2 nm peak to peak at λ 0.2 mm, 400 samples over 2 mm (10 whole periods).
fn sine_track() -> String {
    let mut csv = String::from("position_mm,height_nm\n");
    for i in 0..400 {
        let x = i as f64 * 0.005;
        csv.push_str(&format!("{x},{:.15e}\n", (2.0 * std::f64::consts::PI * x / 0.2).sin()));
    }
    csv
}

fn run(dir: &Path, spec: &Path, out: &str) -> Vec<Vec<String>> {
    let o = Command::new(BIN)
        .current_dir(dir)
        .args(["run", spec.to_str().unwrap(), "--out", out, "--quiet", "--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    crate::common::rows(&dir.join(out))
}

/// A value of [`crate::common::rows`]: an f64 by its bits, or anything else as written.
fn value(cell: &str) -> Option<f64> {
    (cell.len() == 16).then(|| u64::from_str_radix(cell, 16).ok().map(f64::from_bits)).flatten()
}

#[test]
fn a_profile_that_holds_a_sine_is_the_harmonic_disk() {
    let dir = crate::common::temp_dir("profile-sine");
    std::fs::create_dir_all(dir.join("data")).unwrap();
    write(&dir.join("data"), "track.csv", &sine_track());
    let harmonic = write(
        &dir,
        "h.toml",
        &format!("{HEAD}[[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = 0.2\nphase_rad = 0.0\n"),
    );
    let profile = write(&dir, "p.toml", &format!("{HEAD}[disk.profile]\nfile = \"data/track.csv\"\noffset = 0\n"));
    let (a, b) = (run(&dir, &harmonic, "h"), run(&dir, &profile, "p"));
    assert_eq!(a.len(), 16);
    let mut compared = 0;
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra.len(), rb.len());
        for (x, y) in ra.iter().zip(rb) {
            match (value(x), value(y)) {
                (Some(x), Some(y)) if x.is_finite() => {
                    assert!((x - y).abs() <= 1e-6 * x.abs().max(1e-6), "{x} against {y}");
                    compared += 1;
                }
                _ => assert_eq!(x, y),
            }
        }
    }
    assert!(compared > 16 * 10, "{compared} values compared");
    // With offset = "random" each run flies over its own stretch of the track.
    let random = write(&dir, "r.toml", &format!("{HEAD}[disk.profile]\nfile = \"data/track.csv\"\n"));
    let st = read_study(&random).unwrap();
    let sampler = Sampler::new(&st).unwrap();
    let phases: Vec<f64> = (0..4).map(|i| sampler.prepare(i, true).unwrap().model.disk.tones[0].phase).collect();
    assert!(phases.windows(2).all(|w| w[0] != w[1]), "{phases:?}");
}

/// The one-sided spectrum of today's random waviness (0.3 nm rms, amplitudes
/// ∝ λ^0.5 on log-uniform wavelengths from 0.1 to 2 mm): S ∝ λ^2.
fn power_law_psd() -> String {
    // ∫ c λ² df over f = 1/λ is c (λ_max - λ_min): 0.09 nm² for c = 0.09/1.9 nm²/mm.
    let c = 0.09 / (2.0 - 0.1);
    let mut csv = String::from("# an example: today's power law\nwavelength_mm,psd_nm2_mm\n");
    for i in 0..=30 {
        let lambda = 2.0 * (0.1f64 / 2.0).powf(i as f64 / 30.0);
        csv.push_str(&format!("{lambda:.15e},{:.15e}\n", c * lambda * lambda));
    }
    csv
}

#[test]
fn a_spectrum_of_todays_power_law_gives_todays_rms() {
    let dir = crate::common::temp_dir("psd-rms");
    write(&dir, "psd.csv", &power_law_psd());
    let psd = write(&dir, "s.toml", &format!("{HEAD}[disk.psd]\nfile = \"psd.csv\"\n"));
    let random = write(&dir, "r.toml", &format!("{HEAD}[disk.random]\nwaviness_rms_nm = 0.3\n"));
    let rms = |spec: &Path, run: u64| {
        let st = read_study(spec).unwrap_or_else(|e| panic!("{e}"));
        let tones = Sampler::new(&st).unwrap().prepare(run, true).unwrap().model.disk.tones;
        (tones.iter().map(|t| t.amplitude * t.amplitude / 2.0).sum::<f64>().sqrt(), tones)
    };
    for run in 0..8 {
        let (a, tones) = rms(&psd, run);
        let (b, _) = rms(&random, run);
        assert!((a / 0.3e-9 - 1.0).abs() < 1e-9 && (b / 0.3e-9 - 1.0).abs() < 1e-12, "run {run}: {a} and {b}");
        for t in &tones {
            let lambda = 2.0 * std::f64::consts::PI / t.wavenumber;
            assert!((0.1e-3 * (1.0 - 1e-9)..=2e-3 * (1.0 + 1e-9)).contains(&lambda), "{lambda}");
        }
    }
    // The engine flies both; the two disks are alike in the rows' FHM.
    let fhm = |rows: &[Vec<String>], col: usize| rows.iter().map(|r| value(&r[col]).unwrap()).sum::<f64>();
    let (a, b) = (run(&dir, &psd, "s"), run(&dir, &random, "r"));
    let names = column_names(&dir.join("s"));
    let col = names.iter().position(|n| n == "fhm_rms_nm").unwrap();
    let ratio = fhm(&a, col) / fhm(&b, col);
    assert!((0.5..2.0).contains(&ratio), "mean FHM rms: PSD disk / random disk = {ratio}");
}

fn column_names(dir: &Path) -> Vec<String> {
    let f = std::fs::File::open(dir.join("parts/part-00000.parquet")).unwrap();
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    b.schema().fields().iter().map(|f| f.name().clone()).collect()
}

/// What `check` (exit 2) says about a study of `section` on `csv`.
fn refusal(dir: &Path, section: &str, csv: &str) -> String {
    write(dir, "bad.csv", csv);
    let spec = write(dir, "bad.toml", &format!("{HEAD}[{section}]\nfile = \"bad.csv\"\n"));
    let o = Command::new(BIN).args(["check", spec.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{section}: {}", String::from_utf8_lossy(&o.stdout));
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn bad_track_and_spectrum_files_are_refused_with_their_file_and_line() {
    let dir = crate::common::temp_dir("disk-data-errors");
    // Non-uniform spacing: line 7 (header on 1) steps by 0.01 mm among 0.005s.
    let mut track: Vec<String> = sine_track().lines().map(str::to_string).collect();
    track[6] = format!("0.035,{}", track[6].split(',').nth(1).unwrap());
    let e = refusal(&dir, "disk.profile", &(track.join("\n") + "\n"));
    assert!(e.contains("bad.csv:7:") && e.contains("uniform spacing"), "{e}");
    let e = refusal(&dir, "disk.profile", "position_mm,height\n0,1\n");
    assert!(e.contains("no column `height_nm`"), "{e}");
    let e = refusal(&dir, "disk.profile", "position_mm,height_nm\n0,1\n0.1,2\n");
    assert!(e.contains("has 2 samples; give at least 16"), "{e}");
    let mut bad: Vec<String> = sine_track().lines().map(str::to_string).collect();
    bad[3] = "0.01,NaN".to_string();
    let e = refusal(&dir, "disk.profile", &(bad.join("\n") + "\n"));
    assert!(e.contains("bad.csv:4:") && e.contains("not a finite number"), "{e}");
    // A negative density on line 5.
    let mut psd: Vec<String> = power_law_psd().lines().map(str::to_string).collect();
    psd[4] = format!("{},-1e-3", psd[4].split(',').next().unwrap());
    let e = refusal(&dir, "disk.psd", &(psd.join("\n") + "\n"));
    assert!(e.contains("bad.csv:5:") && e.contains("≥ 0"), "{e}");
    let e = refusal(&dir, "disk.psd", "wavelength_mm,psd_nm2_mm\n0.5,1\n0,1\n");
    assert!(e.contains("bad.csv:3:") && e.contains("wavelength"), "{e}");
    let e = refusal(&dir, "disk.psd", "wavelength_mm,psd_nm2_mm\n0.5,1\n0.2,x\n");
    assert!(e.contains("bad.csv:3:") && e.contains("not a number"), "{e}");
    std::fs::remove_file(dir.join("bad.csv")).unwrap();
    let spec = write(&dir, "gone.toml", &format!("{HEAD}[disk.psd]\nfile = \"missing.csv\"\n"));
    let o = Command::new(BIN).args(["check", spec.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.csv: cannot read it"));
}

#[test]
fn check_says_what_it_read_of_the_disk() {
    let dir = crate::common::temp_dir("disk-data-check");
    write(&dir, "track.csv", &sine_track());
    write(&dir, "psd.csv", &power_law_psd());
    let spec = write(
        &dir,
        "c.toml",
        &format!("{HEAD}[disk.profile]\nfile = \"track.csv\"\n[disk.psd]\nfile = \"psd.csv\"\ntones_per_octave = 2\n"),
    );
    let o = Command::new(BIN).args(["check", spec.to_str().unwrap(), "--no-calibrate"]).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("profile    400 samples at 5 µm (2 mm of track, periodic): 1 tone of"), "{out}");
    assert!(out.contains("offset random"), "{out}");
    assert!(
        out.contains("psd        31 points, wavelengths 0.1 to 2 mm, rms 0.3 nm: each run a random track of 9 tones"),
        "{out}"
    );
    assert_eq!(out.matches("read       ").count(), 2, "{out}");
}

/// The shipped example's data are what its script writes (so the files can
/// be remade and say what they are), and the example, with the track or
/// with the spectrum, is a valid study.
#[test]
fn the_shipped_example_is_its_scripts_data_and_reads() {
    let dir = crate::common::temp_dir("example-data");
    match Command::new("python3").arg("specs/data/make-example-data.py").arg(&dir).output() {
        Ok(o) if o.status.success() => {
            for f in ["sliders.csv", "track.csv", "psd.csv"] {
                let (ours, shipped) =
                    (std::fs::read(dir.join(f)).unwrap(), std::fs::read(Path::new("specs/data").join(f)).unwrap());
                assert!(ours == shipped, "specs/data/{f} is not what specs/data/make-example-data.py writes");
                assert!(String::from_utf8(shipped).unwrap().starts_with("# example data made by"));
            }
        }
        other => {
            assert!(std::env::var_os("CI").is_none(), "CI must remake the example data: {other:?}");
            eprintln!("python3 is not here; the example data are not remade ({other:?})");
        }
    }
    let o = Command::new(BIN).args(["check", "specs/yield-measured.toml", "--no-calibrate"]).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("measured   400 sliders") && out.contains("profile    9425 samples"), "{out}");
    let text = std::fs::read_to_string("specs/yield-measured.toml").unwrap();
    let psd = Path::new("specs/data/psd.csv").canonicalize().unwrap();
    let start = text.find("[disk.profile]").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let variant = text.replace(&text[start..end], &format!("[disk.psd]\nfile = {:?}", psd.display().to_string()));
    let variant = variant.replace(
        "\"data/sliders.csv\"",
        &format!("{:?}", Path::new("specs/data/sliders.csv").canonicalize().unwrap().display().to_string()),
    );
    let spec = write(&dir, "psd-variant.toml", &variant);
    let o = Command::new(BIN).args(["check", spec.to_str().unwrap(), "--no-calibrate"]).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("psd        25 points, wavelengths 0.1 to 2 mm"), "{out}");
}
