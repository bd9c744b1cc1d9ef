//! Build facts for provenance: the git commit of the source and the CPU
//! features the build targets, written beside the engine version into every
//! manifest and Parquet file (`cfp_mc.git_commit`, `cfp_mc.target_features`).

use std::path::Path;
use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=CFP_MC_GIT_COMMIT={commit}");
    // The vector and FMA features the kernel is compiled for.
    let wanted = ["sse2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl", "neon"];
    let features: Vec<String> = std::env::var("CARGO_CFG_TARGET_FEATURE")
        .unwrap_or_default()
        .split(',')
        .filter(|f| wanted.contains(f))
        .map(str::to_string)
        .collect();
    println!("cargo:rustc-env=CFP_MC_TARGET_FEATURES={}", features.join(","));
    // Rebuild when the commit moves; a missing path would rebuild every time.
    let mut watched = false;
    for p in [".git/HEAD", ".git/refs/heads", ".git/packed-refs"] {
        if Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
            watched = true;
        }
    }
    if !watched {
        println!("cargo:rerun-if-changed=engine/build.rs");
    }
}
