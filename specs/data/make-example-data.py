#!/usr/bin/env python3
"""Writes the example data of specs/yield-measured.toml: made-up numbers in the
shape a factory's files have, not measurements.

    python3 specs/data/make-example-data.py [OUT_DIR]

- sliders.csv: 400 sliders as a production line measures them. Both side pads
  come from one etch, so k_t and k_l move together (Spearman rho about 0.8); a
  long cantilever tends to have a thin PZT layer (about -0.3).
- track.csv: one revolution of a track at 15 mm radius, every 10 um, as an
  optical surface analyser gives it: waviness plus roughness finer than the
  slider flies over.
- psd.csv: the one-sided spectrum of the disk's waviness, 0.1 to 2 mm.

The numbers are fixed by the seeds, so the files are the same on every run
(tests/it/measured_disk.rs checks that the shipped files are this script's).
"""
import math
import os
import random
import sys

HEADER = "# example data made by specs/data/make-example-data.py, not a measurement\n"


def sliders(rng):
    rows = ["serial,k_t_n_per_m,k_l_n_per_m,fh0_nm,length_mm,t_pzt_um"]
    for i in range(400):
        etch, geometry = rng.gauss(0, 1), rng.gauss(0, 1)
        k_t = 3.0e5 * (1 + 0.05 * (0.9 * etch + 0.436 * rng.gauss(0, 1)))
        k_l = 194725 * (1 + 0.05 * (0.9 * etch + 0.436 * rng.gauss(0, 1)))
        fh0 = min(max(2.35 + 0.1 * rng.gauss(0, 1), 2.0), 2.7)
        length = 0.5 * (1 + 0.01 * geometry)
        t_pzt = 80 * (1 + 0.015 * (-0.3 * geometry + 0.954 * rng.gauss(0, 1)))
        rows.append(f"SL{i:05d},{k_t:.0f},{k_l:.0f},{fh0:.3f},{length:.5f},{t_pzt:.2f}")
    return "\n".join(rows) + "\n"


def track(rng):
    radius_mm, spacing_mm = 15.0, 0.01
    n = round(2 * math.pi * radius_mm / spacing_mm)
    length = n * spacing_mm
    # Waviness: whole cycles per revolution, wavelengths 0.1 to 2 mm,
    # amplitudes rising with the wavelength; roughness below 0.03 mm.
    tones = []
    for _ in range(24):
        cycles = round(length / math.exp(rng.uniform(math.log(0.1), math.log(2.0))))
        tones.append((cycles, 0.12 * (length / cycles) ** 0.5, rng.uniform(0, 2 * math.pi)))
    rows = ["position_mm,height_nm"]
    for j in range(n):
        x = j * spacing_mm
        h = sum(a * math.sin(2 * math.pi * c * x / length + p) for c, a, p in tones)
        h += 0.01 * rng.gauss(0, 1)
        rows.append(f"{x:.2f},{h:.4f}")
    return "\n".join(rows) + "\n"


def psd(rng):
    # Today's random waviness (0.3 nm rms, amplitudes ~ lambda^0.5) is
    # S = c lambda^2 per cycle/mm; the analyser's estimate wanders about it.
    c = 0.09 / (2.0 - 0.1)
    rows = ["wavelength_mm,psd_nm2_mm"]
    for i in range(25):
        lam = 2.0 * (0.1 / 2.0) ** (i / 24)
        rows.append(f"{lam:.5f},{c * lam * lam * math.exp(0.1 * rng.gauss(0, 1)):.6e}")
    return "\n".join(rows) + "\n"


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    for name, make, seed in [("sliders.csv", sliders, 1), ("track.csv", track, 2), ("psd.csv", psd, 3)]:
        with open(os.path.join(out, name), "w", newline="\n") as f:
            f.write(HEADER + make(random.Random(seed)))


if __name__ == "__main__":
    main()
