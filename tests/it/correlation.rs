//! `[correlation]` (docs/model.md §15): a Gaussian copula realises each
//! requested Spearman ρ over any continuous marginals and leaves every
//! marginal as it was; bad matrices are refused with their line; the rare
//! methods see the same population through the same map.

use cfp_mc::study::{parse_study, Sampler};

/// Ranks of `x` (0-based; no ties in continuous draws).
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    for (k, &i) in idx.iter().enumerate() {
        r[i] = k as f64;
    }
    r
}

/// Spearman's ρ of `x` and `y`.
fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let m = (n - 1.0) / 2.0;
    let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - m) * (b - m)).sum();
    let var: f64 = rx.iter().map(|a| (a - m) * (a - m)).sum();
    cov / var
}

/// The two-sample Kolmogorov–Smirnov statistic of `a` and `b`.
fn ks(a: &[f64], b: &[f64]) -> f64 {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0usize, 0usize, 0.0f64);
    while i < a.len() && j < b.len() {
        if a[i] <= b[j] {
            i += 1;
        } else {
            j += 1;
        }
        d = d.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    d
}

const VARY: &str = "[vary]\n\
    k_t_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\n\
    k_l_n_per_m = { dist = \"uniform\", rel = 0.05 }\n\
    length_mm = { dist = \"lognormal\", median = 0.5, sigma = 0.02 }\n\
    t_pzt_um = { dist = \"normal\", mean = 80.0, sd = 2.0, clip = [76.0, 84.0] }\n";

/// Every draw of `keys` in `n` runs of `text`.
fn draws(text: &str, n: u64, keys: &[&str]) -> Vec<Vec<f64>> {
    let st = parse_study(text, "<test>").unwrap_or_else(|e| panic!("{e}"));
    let sampler = Sampler::new(&st).unwrap();
    let cols: Vec<usize> =
        keys.iter().map(|k| st.input_columns().iter().position(|c| c.name() == *k).expect("a column")).collect();
    let mut out = vec![Vec::with_capacity(n as usize); keys.len()];
    for id in 0..n {
        let run = sampler.prepare(id, false).unwrap();
        for (o, &c) in out.iter_mut().zip(&cols) {
            o.push(run.inputs[c]);
        }
    }
    out
}

/// 100,000 draws realise each Spearman ρ within ±0.01 and leave each
/// marginal (normal, uniform, lognormal, clipped normal) as it was: a
/// two-sample KS test against the independent draws at 1 %.
#[test]
fn the_copula_realises_spearman_and_keeps_the_marginals() {
    let head =
        "[study]\nname = \"c\"\nruns = 100000\nduration_ms = 0.05\nsettle_ms = 0.02\n[controller]\nenabled = false\n";
    let corr =
        "[correlation]\nspearman = [[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.8], [\"length_mm\", \"t_pzt_um\", -0.3], \
                [\"k_t_n_per_m\", \"length_mm\", 0.2]]\n";
    let keys = ["k_t_n_per_m", "k_l_n_per_m", "length_mm", "t_pzt_um"];
    let n = 100_000;
    let with = draws(&format!("{head}{VARY}{corr}"), n, &keys);
    let without = draws(&format!("{head}{VARY}").replace("runs =", "seed = 9\nruns ="), n, &keys);
    for (a, b, rho) in [(0, 1, 0.8), (2, 3, -0.3), (0, 2, 0.2), (1, 3, 0.0)] {
        let got = spearman(&with[a], &with[b]);
        // (1, 3) is not requested: the copula implies it, near 0 here.
        let tol = if rho == 0.0 { 0.05 } else { 0.01 };
        assert!((got - rho).abs() < tol, "{} – {}: {got} against {rho}", keys[a], keys[b]);
    }
    // The KS critical value at 1 % for two samples of n: 1.628 sqrt(2/n).
    let critical = 1.628 * (2.0 / n as f64).sqrt();
    for (k, name) in keys.iter().enumerate() {
        let d = ks(&with[k], &without[k]);
        assert!(d < critical, "{name}: KS {d} ≥ {critical}");
    }
}

/// The copula's draws are keyed by run, not by thread: a study's rows are
/// the same on one and two threads.
#[test]
fn correlated_rows_are_the_same_on_any_thread_count() {
    let dir = crate::common::temp_dir("correlation-threads");
    let spec = format!(
        "[study]\nname = \"c\"\nruns = 40\nduration_ms = 0.05\nsettle_ms = 0.02\n{VARY}\
         [correlation]\nspearman = [[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.8]]\n"
    );
    std::fs::write(dir.join("c.toml"), spec).unwrap();
    let bin = env!("CARGO_BIN_EXE_cfp-mc");
    for t in ["1", "2"] {
        let o = std::process::Command::new(bin)
            .current_dir(&dir)
            .args(["run", "c.toml", "--out", &format!("t{t}"), "--threads", t, "--quiet"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(crate::common::rows(&dir.join("t1")), crate::common::rows(&dir.join("t2")));
    // The summary shows the inputs as drawn: requested against realised ρ.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("t1/summary.json")).unwrap()).unwrap();
    let c = &v["correlations"][0];
    assert_eq!(c["keys"], serde_json::json!(["k_t_n_per_m", "k_l_n_per_m"]), "{v}");
    assert_eq!(c["requested"], 0.8, "{v}");
    // 40 runs: Spearman's ρ to about ±0.1.
    assert!((c["realised"].as_f64().unwrap() - 0.8).abs() < 0.15, "{c}");
}

/// A matrix that is not positive definite is refused with the smallest
/// eigenvalue and the pairs; keys not in `[vary]`, a key with itself,
/// |ρ| ≥ 1, a choice and a pair given twice are refused with their line.
#[test]
fn bad_correlations_are_refused_with_their_line() {
    let head = "[study]\nname = \"c\"\nruns = 10\n";
    let vary = "[vary]\na_eq_m2 = { dist = \"uniform\", rel = 0.1 }\nk_t_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\n\
                k_l_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\nbias_v = { dist = \"choice\", values = [0.0, 1.0] }\n";
    for (pairs, needle) in [
        (
            "[\"a_eq_m2\", \"k_t_n_per_m\", -0.9], [\"a_eq_m2\", \"k_l_n_per_m\", -0.9], [\"k_t_n_per_m\", \"k_l_n_per_m\", -0.9]",
            "smallest eigenvalue",
        ),
        ("[\"k_t_n_per_m\", \"fh0_nm\", 0.5]", "fh0_nm is not drawn per run"),
        ("[\"k_t_n_per_m\", \"k_t_n_per_m\", 0.5]", "itself"),
        ("[\"k_t_n_per_m\", \"k_l_n_per_m\", 1.0]", "strictly between -1 and 1"),
        ("[\"k_t_n_per_m\", \"bias_v\", 0.5]", "choice"),
        ("[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.5], [\"k_l_n_per_m\", \"k_t_n_per_m\", 0.4]", "twice"),
    ] {
        let text = format!("{head}{vary}[correlation]\nspearman = [{pairs}]\n");
        let e = parse_study(&text, "c.toml").expect_err(pairs).to_string();
        assert!(e.contains(needle) && e.contains("c.toml:10:"), "{pairs}: {e}");
    }
}

/// The Sobol design treats correlated keys as one group: its block moves
/// both keys together, and no other.
#[test]
fn sobol_joins_correlated_keys_in_one_group() {
    let text = format!(
        "[study]\nname = \"s\"\nmethod = \"sobol\"\nruns = 20\nduration_ms = 0.05\nsettle_ms = 0.02\n{VARY}\
         [correlation]\nspearman = [[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.8]]\n"
    );
    let st = parse_study(&text, "<test>").unwrap_or_else(|e| panic!("{e}"));
    let d = st.sobol().unwrap();
    assert_eq!(d.groups, ["k_t_n_per_m+k_l_n_per_m", "length_mm", "t_pzt_um", "disk"].map(String::from));
    // Run 1 of a base sample is block AB of the joined group: both keys move.
    let sampler = Sampler::new(&st).unwrap();
    let cols: Vec<usize> = ["k_t_n_per_m", "k_l_n_per_m", "length_mm"]
        .iter()
        .map(|k| st.input_columns().iter().position(|c| c.name() == *k).unwrap())
        .collect();
    let (a, ab) = (sampler.prepare(0, true).unwrap(), sampler.prepare(1, true).unwrap());
    assert!(a.inputs[cols[0]] != ab.inputs[cols[0]] && a.inputs[cols[1]] != ab.inputs[cols[1]]);
    assert_eq!(a.inputs[cols[2]], ab.inputs[cols[2]]);
}

/// `k_t/k̄_t + k_l/k̄_l ≤ 2 - c` for two normal marginals of 5 % sd joined at
/// Spearman 0.8, on the engine's own path from standard normal space (the
/// copula, then the marginals: `Draws::Normal`), in units of 5 % so that the
/// failure is at badness ≥ 0.
struct LowPads<'a> {
    sampler: Sampler<'a>,
    cols: (usize, usize),
    nominal: (f64, f64),
    c: f64,
}

impl cfp_mc::rare::LimitState for LowPads<'_> {
    type Error = std::convert::Infallible;
    fn dim(&self) -> usize {
        self.sampler.normal_dim()
    }
    fn badness(&mut self, points: &[Vec<f64>], _: cfp_mc::rare::Stage) -> Result<Vec<f64>, Self::Error> {
        Ok(points
            .iter()
            .enumerate()
            .map(|(i, u)| {
                let draws = cfp_mc::study::Draws::Normal { u, index: i as u64 };
                let x = self.sampler.prepare_with(i as u64, false, draws).unwrap().inputs;
                let sum = x[self.cols.0] / self.nominal.0 + x[self.cols.1] / self.nominal.1;
                (2.0 - self.c - sum) / 0.05
            })
            .collect())
    }
}

/// Importance sampling through the copula meets the known probability of a
/// correlated 2-D limit state: with Pearson r = 2 sin(π 0.8/6) between the
/// copula's normals, `0.05 (z₁ + z₂) ≤ -c` has P = Φ(-c / (0.05 sqrt(2 + 2r))).
/// At β = 4 (3.2e-5) the independent answer would be Φ(-4 sqrt(1 + r)) =
/// 3.6e-8, 900 times smaller: the test cannot pass without the correlation.
#[test]
fn importance_sampling_meets_a_correlated_limit_state() {
    let text = "[study]\nname = \"c\"\nmethod = \"importance\"\n[controller]\nenabled = false\n\
                [vary]\nk_t_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\nk_l_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\n\
                [correlation]\nspearman = [[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.8]]\n";
    let st = parse_study(text, "<test>").unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = st.input_columns().iter().map(|k| k.name()).collect();
    let col = |n: &str| names.iter().position(|x| x == n).unwrap();
    let base = &st.base().params.slider;
    let r = 2.0 * (std::f64::consts::PI * 0.8 / 6.0).sin();
    let beta = 4.0;
    let want = cfp_mc::rare::normal_tail(beta);
    let make = || LowPads {
        sampler: Sampler::new(&st).unwrap(),
        cols: (col("k_t_n_per_m"), col("k_l_n_per_m")),
        nominal: (base.k_t, base.k_l),
        c: beta * 0.05 * (2.0 + 2.0 * r).sqrt(),
    };
    let mut covered = 0;
    for seed in 0..40 {
        let s = cfp_mc::rare::importance::ImportanceSettings { budget: 3000, seed, ..Default::default() };
        let e = cfp_mc::rare::importance::estimate(&mut make(), &s).unwrap();
        covered += (e.ci95[0] <= want && want <= e.ci95[1]) as u32;
        assert!((e.probability / want - 1.0).abs() < 0.3, "seed {seed}: {:e} against {want:e}", e.probability);
    }
    // A true 95 % interval covers in 35 or more of 40 with probability 0.98.
    assert!(covered >= 35, "{covered}/40 intervals cover {want:e}");
}
