#!/usr/bin/env python3
"""`fogcal allan --input` against allantools (issue 19), as an independent implementation.

Usage: python3 tests/python/check_allan.py FOGCAL WORKDIR

FOGCAL is the fogcal binary, WORKDIR an empty or new folder for the records and outputs.

1. A three-axis record (white noise, a random walk and an offset per axis; numpy, fixed seed)
   is written as CSV (with t_s) and as Parquet (without t_s, so --rate-hz); fogcal analyses both.
   The overlapping Allan deviation of every axis at every tau of allan.parquet must equal
   allantools' oadev (data_type="freq", the same taus) to 1e-10 relative, and the two files
   must give the same numbers bit for bit.
2. The equivalent degrees of freedom of every point must equal allantools' edf_simple (NIST SP
   1065 table 5) for the noise type fogcal reports (alpha from noise_x), to 1e-9 relative;
   except flicker FM at m = 1, where fogcal uses SP 1065's 2 (N-2)^2 / (2.3 N - 4.9) and
   allantools 2024.06 drops the square (checked against the squared formula instead). The 68 %
   interval must equal allantools' confidence_interval(adev, edf) to 1e-8 relative.
3. A record of 2.6 million samples has averaging times beyond 2^20 samples, computed with a
   stride (column `stride`): each must equal allantools' own estimator with that stride
   (allantools.allantools.calc_adev_phase(phase, rate, m, stride)) to 1e-10 relative.

Prints lines starting with "OK" and exits 0, or prints every failure and exits 1. Needs numpy,
pyarrow and allantools (pip install pyarrow allantools): a missing one is an error, never a skip.
"""

import math
import subprocess
import sys
from pathlib import Path

import allantools
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

AXES = ("x", "y", "z")
ALPHA = {"white_pm": 2, "white_fm": 0, "flicker_fm": -1, "random_walk_fm": -2}
RATE_HZ = 100.0
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL", msg)


def verdict(before):
    """"OK" when no check failed since `before` failures, else "FAILED"."""
    return "OK" if len(failures) == before else "FAILED"


def record(n, seed):
    """Rates, rad/s, one array per axis: offset + white + random walk (every noise type's phase grows)."""
    rng = np.random.default_rng(seed)
    out = []
    for a in range(3):
        white = 1e-5 * (1 + a) * rng.standard_normal(n)
        walk = np.cumsum(3e-8 * rng.standard_normal(n))
        out.append(7.3e-5 * (a - 1) + white + walk)
    return out


def run(fogcal, args):
    p = subprocess.run([fogcal, "allan", *args], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"fogcal allan {' '.join(args)} failed ({p.returncode}):\n{p.stderr}")
    return p


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def check_oadev(rows, y, what):
    worst = 0.0
    for i, axis in enumerate(AXES):
        taus = np.array(rows["tau_s"])
        m = np.array(rows["m"])
        # allantools rounds tau * rate to the cluster size: give it exactly ours.
        t2, ad, _, _ = allantools.oadev(y[i], rate=RATE_HZ, data_type="freq", taus=m / RATE_HZ)
        if len(t2) != len(taus):
            fail(f"{what} {axis}: allantools used {len(t2)} taus, fogcal has {len(taus)}")
            continue
        for k, ours in enumerate(rows[f"adev_{axis}_rad_s"]):
            r = rel(ours, ad[k])
            worst = max(worst, r)
            if r > 1e-10:
                fail(f"{what} {axis} tau {taus[k]}: fogcal {ours!r}, allantools {ad[k]!r} ({r:.2e})")
        if any(s != 1 for s in rows["stride"]):
            fail(f"{what}: a stride other than 1 in a record of {len(y[0])} samples")
    return worst


def edf_sp1065(n_phase, m, alpha):
    if alpha == -1 and m == 1:
        N = float(n_phase)
        return 2 * (N - 2) ** 2 / (2.3 * N - 4.9)
    return allantools.edf_simple(n_phase, m, alpha)


def check_edf(rows, n, what):
    worst_edf = worst_ci = 0.0
    count = 0
    for axis in AXES:
        for k in range(len(rows["tau_s"])):
            m = rows["m"][k]
            alpha = ALPHA[rows[f"noise_{axis}"][k]]
            expected = max(edf_sp1065(n + 1, m, alpha), 1.0)
            ours = rows[f"edf_{axis}"][k]
            r = rel(ours, expected)
            worst_edf = max(worst_edf, r)
            if r > 1e-9:
                fail(f"{what} {axis} m {m} alpha {alpha}: edf {ours!r}, SP 1065 {expected!r}")
            adev = rows[f"adev_{axis}_rad_s"][k]
            lo, hi = allantools.confidence_interval(adev, ours)
            for name, a, b in (("lo", rows[f"adev_lo_{axis}_rad_s"][k], lo), ("hi", rows[f"adev_hi_{axis}_rad_s"][k], hi)):
                r = rel(a, b)
                worst_ci = max(worst_ci, r)
                if r > 1e-8:
                    fail(f"{what} {axis} m {m}: {name} {a!r}, allantools {b!r} ({r:.2e})")
            count += 1
    return count, worst_edf, worst_ci


def read_rows(out):
    t = pq.read_table(out / "allan.parquet")
    return {c: t.column(c).to_pylist() for c in t.column_names}


def part_one_and_two(fogcal, work):
    n = 100_000
    y = record(n, 19)
    t = np.arange(n) / RATE_HZ
    csv = work / "rec.csv"
    # repr of a Python float is the shortest text that reads back to the same double.
    columns = [t.tolist(), y[0].tolist(), y[1].tolist(), y[2].tolist()]
    with open(csv, "w") as f:
        f.write("t_s,gx_rad_s,gy_rad_s,gz_rad_s\n")
        for row in zip(*columns):
            f.write(",".join(repr(v) for v in row) + "\n")
    parquet = work / "rec.parquet"
    pq.write_table(pa.table({"gx_rad_s": y[0], "gy_rad_s": y[1], "gz_rad_s": y[2]}), parquet)
    run(fogcal, ["--input", str(csv), "--out", str(work / "csv")])
    run(fogcal, ["--input", str(parquet), "--rate-hz", str(RATE_HZ), "--out", str(work / "parquet")])
    a, b = read_rows(work / "csv"), read_rows(work / "parquet")
    for axis in AXES:
        col = f"adev_{axis}_rad_s"
        if a[col] != b[col]:
            fail(f"CSV with t_s and Parquet with --rate-hz differ in {col}")
    before = len(failures)
    worst = max(check_oadev(a, y, "csv"), check_oadev(b, y, "parquet"))
    print(f"{verdict(before)} oadev: {len(a['tau_s'])} taus x 3 axes x 2 files equal allantools {allantools.__version__} to {worst:.1e} relative at most")
    before = len(failures)
    count, we, wc = check_edf(a, n, "csv")
    print(f"{verdict(before)} edf and 68 % intervals: {count} points agree with edf_simple to {we:.1e} and confidence_interval to {wc:.1e} relative")


def part_three(fogcal, work):
    n = 2_600_000
    y = record(n, 20)
    parquet = work / "long.parquet"
    pq.write_table(pa.table({"gx_rad_s": y[0], "gy_rad_s": y[1], "gz_rad_s": y[2]}), parquet)
    run(fogcal, ["--input", str(parquet), "--rate-hz", str(RATE_HZ), "--out", str(work / "long")])
    rows = read_rows(work / "long")
    before = len(failures)
    strided = [k for k, s in enumerate(rows["stride"]) if s > 1]
    if not strided:
        fail("the long record has no strided averaging time")
    worst = 0.0
    for i, axis in enumerate(AXES):
        phase = allantools.frequency2phase(y[i], RATE_HZ)
        for k in strided:
            m, s = rows["m"][k], rows["stride"][k]
            dev, _, _ = allantools.allantools.calc_adev_phase(phase, RATE_HZ, m, s)
            r = rel(rows[f"adev_{axis}_rad_s"][k], dev)
            worst = max(worst, r)
            if r > 1e-10:
                fail(f"long {axis} m {m} stride {s}: fogcal {rows[f'adev_{axis}_rad_s'][k]!r}, allantools {dev!r} ({r:.2e})")
        # And the fully overlapping points of the same record.
        exact = [k for k, s in enumerate(rows["stride"]) if s == 1][-3:]
        for k in exact:
            dev, _, _ = allantools.allantools.calc_adev_phase(phase, RATE_HZ, rows["m"][k], 1)
            worst = max(worst, rel(rows[f"adev_{axis}_rad_s"][k], dev))
    print(f"{verdict(before)} strided: {len(strided)} taus beyond 2^20 samples (strides {sorted({rows['stride'][k] for k in strided})}) equal allantools' estimator with that stride to {worst:.1e} relative at most")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    fogcal, work = sys.argv[1], Path(sys.argv[2])
    work.mkdir(parents=True, exist_ok=True)
    if any(work.iterdir()):
        raise SystemExit(f"{work} is not empty")
    part_one_and_two(fogcal, work)
    part_three(fogcal, work)
    if failures:
        print(f"{len(failures)} failures")
        sys.exit(1)


if __name__ == "__main__":
    main()
