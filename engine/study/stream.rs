//! Random streams keyed by what is drawn (docs/reference.md "Reproducibility"):
//! a generator per purpose, stream index and master seed, never per thread,
//! batch or shard; and the text hash that keys them.

use rand::SeedableRng;
use rand_chacha::ChaCha12Rng;

/// FNV-1a 64-bit hash of `text` as 16 hex digits (identifies a spec in manifests).
pub fn spec_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// SplitMix64 step: a well-mixed 64-bit function of its input.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// The generator for draws of `purpose` in stream `index` of master `seed`.
pub fn stream(seed: u64, purpose: &str, index: u64) -> ChaCha12Rng {
    let p = u64::from_str_radix(&spec_hash(purpose), 16).expect("hex");
    let mut bytes = [0u8; 32];
    let mut z = splitmix(seed ^ splitmix(p));
    for chunk in bytes.chunks_mut(8) {
        z = splitmix(z);
        chunk.copy_from_slice(&z.to_le_bytes());
    }
    let mut rng = ChaCha12Rng::from_seed(bytes);
    rng.set_stream(index);
    rng
}
