#!/usr/bin/env python3
"""Writes the synthetic "measured" curves of docs/compare-example/.

They are NOT measurements: the paper's measured curves (Fig. 18-22) are not
published as numbers. Each curve is a formula with a seeded noise, shaped
like the paper's records of the ramp tip's deflection while the rocket
travels (growing towards the exit, with an irregular harmonic change of
small amplitude), sampled at its own rate over its own time span:

    u(t) = A U (t / T)^2 + B (t / T) sin(2 pi f t + phi) + e(t)   [mm]

with U = -24 mm and T = 0.115 s (about the default launch's deflection and
exit time), e(t) Gaussian with sigma 0.25 mm. `launcher compare` reads them:

    cargo run --release -- compare docs/compare-example/shot_*.csv --out docs/compare

Run from the repository's root: python3 scripts/synthetic_shots.py
"""

import math
import random

U, T, NOISE, SEED = -24.0, 0.115, 0.25, 2024
SHOTS = [
    # name, A, B [mm], f [Hz], phi [rad], rate [Hz], t_first [s], t_last [s]
    ("shot_1", 0.92, 1.2, 31.0, 0.3, 500.0, 0.0, 0.130),
    ("shot_2", 1.05, 1.6, 26.0, 1.9, 400.0, 0.0025, 0.125),
    ("shot_3", 1.10, 0.9, 35.0, 4.0, 1000.0, 0.0, 0.120),
]


def main():
    rng = random.Random(SEED)
    for name, a, b, f, phi, rate, t_first, t_last in SHOTS:
        n = int(round((t_last - t_first) * rate)) + 1
        lines = [
            "# SYNTHETIC data, not a measurement: written by scripts/synthetic_shots.py",
            f"# u = {a} * ({U}) * (t/{T})^2 + {b} * (t/{T}) * sin(2 pi {f} t + {phi})"
            f" + noise (sigma {NOISE} mm, seed {SEED}); {rate:g} samples per second",
            "t [s],tip_deflection [mm]",
        ]
        for k in range(n):
            t = t_first + k / rate
            u = a * U * (t / T) ** 2 + b * (t / T) * math.sin(2 * math.pi * f * t + phi)
            u += rng.gauss(0.0, NOISE)
            lines.append(f"{t:.4f},{u:.3f}")
        with open(f"docs/compare-example/{name}.csv", "w") as out:
            out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
