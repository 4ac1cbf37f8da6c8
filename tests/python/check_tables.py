#!/usr/bin/env python3
"""Read the tables of a `fogcal run` folder with pyarrow, as a Python user would.

Usage: python3 tests/python/check_tables.py DIR

Checks, for runs.parquet, estimates.parquet and summary.parquet in DIR:

- the documented schema (src/tables/mod.rs): exactly the documented columns, in that order;
  UInt32 -> uint32, Float64 -> double, String -> string or large_string (not string_view:
  pyarrow cannot compare or filter view strings); nulls only in the nullable columns;
- no NaN or infinity anywhere;
- the rows are unique and sorted by the table's keys;
- estimates: rel_error is null exactly where truth == 0, filter_std exactly on the rows of
  method kalman (and > 0), abs_error == estimate - truth and
  rel_error == (estimate - truth) / truth, bit for bit (the values are computed that way in
  f64 and stored as f64);
- runs: the fit residual columns are null exactly for the traditional method (att_up also
  for the paper method, all or none);
- summary: one row per (sigma, pass, method, solver, quantity) group of estimates, n_total
  and n count its rows and non-null rel_error values, min <= p05 <= median <= p95 <= max,
  mean, min and max of abs_error agree with the estimates, filter_std_mean is the mean of the
  group's filter_std (null where it has none).

Prints one line starting with "OK" and exits 0, or lists every failure and exits 1.
Needs only pyarrow (no numpy, no pandas).
"""

import math
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

U32, F64, OPT_F64, STR = "UInt32", "Float64", "nullable Float64", "String"

KEYS = [("sigma_index", U32), ("sigma_rad_s", F64), ("arw_rad_sqrt_s", F64)]

RUNS = KEYS + [
    ("seed", U32),
    ("pass", U32),
    ("orientation", U32),
    ("method", STR),
    ("drift_n_rad_s", F64),
    ("drift_up_rad_s", F64),
    ("drift_e_rad_s", F64),
    ("s_d", F64),
] + [
    (f"fit_rms_{s}", OPT_F64)
    for s in ["dv_e_m_s", "att_n_rad", "dv_n_m_s", "att_e_rad", "dr_n_m", "dr_e_m", "att_up_rad"]
]

ESTIMATES = KEYS + [
    ("seed", U32),
    ("pass", U32),
    ("method", STR),
    ("solver", STR),
    ("quantity", STR),
    ("unit", STR),
    ("truth", F64),
    ("estimate", F64),
    ("abs_error", F64),
    ("rel_error", OPT_F64),
    ("filter_std", OPT_F64),
]

STATS = ["mean", "std", "sem", "rms", "min", "p05", "median", "p95", "max"]
SUMMARY = KEYS + [
    ("pass", U32),
    ("method", STR),
    ("solver", STR),
    ("quantity", STR),
    ("unit", STR),
    ("truth", F64),
    ("n", U32),
    ("n_total", U32),
] + [(f"{c}_{s}", OPT_F64) for c in ["rel_error", "abs_error"] for s in STATS] + [
    # the mean of the Kalman filter's own std over the group's seeds
    ("filter_std_mean", OPT_F64),
    # issue 15: the predicted spread and the Cramer-Rao bound
    ("abs_error_std_predicted", OPT_F64),
    ("rel_error_std_predicted", OPT_F64),
    ("abs_error_std_bound", OPT_F64),
    ("rel_error_std_bound", OPT_F64),
]

RUNS_KEY = ["sigma_index", "seed", "pass", "orientation", "method"]
ESTIMATES_KEY = ["sigma_index", "seed", "pass", "method", "solver", "quantity"]
SUMMARY_KEY = ["sigma_index", "sigma_rad_s", "arw_rad_sqrt_s", "pass", "method", "solver", "quantity"]

failures = []


def fail(msg):
    failures.append(msg)


def type_ok(kind, t):
    if kind == U32:
        return t == pa.uint32()
    if kind in (F64, OPT_F64):
        return t == pa.float64()
    return t in (pa.string(), pa.large_string())


def check_schema(name, table, spec):
    names = [n for n, _ in spec]
    # The sweep-axis columns (`axis_<name>`, docs/tables.md) follow the documented ones.
    axes = table.column_names[len(names):]
    if table.column_names[: len(names)] != names or not all(a.startswith("axis_") for a in axes):
        fail(f"{name}: columns {table.column_names}, documented {names} then axis_* columns")
    for a in axes:
        if table.column(a).null_count:
            fail(f"{name}.{a}: {table.column(a).null_count} nulls in a sweep-axis column")
    for col, kind in spec:
        if col not in table.column_names:
            continue
        t = table.schema.field(col).type
        if not type_ok(kind, t):
            fail(f"{name}.{col}: type {t}, documented {kind}")
        nulls = table.column(col).null_count
        if kind != OPT_F64 and nulls:
            fail(f"{name}.{col}: {nulls} nulls in a non-nullable {kind} column")
        if kind in (F64, OPT_F64):
            bad = [v for v in table.column(col).to_pylist() if v is not None and not math.isfinite(v)]
            if bad:
                fail(f"{name}.{col}: {len(bad)} non-finite values, e.g. {bad[0]}")


def rows(table):
    return table.to_pylist()


# The model's order of the quantities, in which the tables sort them (issue 13), and their units.
# The accelerometer quantities (issue 16) follow, with [truth.accelerometer] only.
QUANTITIES = ["dk_x", "dk_y", "dk_z", "w_nx", "w_ny", "w_nz", "D_xy", "D_yz", "D_xz",
              "v_xy", "v_yx", "v_xz", "v_zx", "v_yz", "v_zy",
              "acc_b_x", "acc_b_y", "acc_b_z", "acc_k_x", "acc_k_y", "acc_k_z",
              "acc_v_xy", "acc_v_yx", "acc_v_xz", "acc_v_zx", "acc_v_yz", "acc_v_zy"]


def unit_of(quantity):
    if quantity.startswith("acc_"):
        return {"b": "micro-g", "k": "ppm", "v": "arcsec"}[quantity[4]]
    return {"dk": "1", "w_": "deg/h"}.get(quantity[:2], "deg")


def check_units(name, rs):
    bad = [r for r in rs if r["unit"] != unit_of(r["quantity"])]
    if bad:
        fail(f"{name}: {len(bad)} rows whose unit is not their quantity's, e.g. {bad[0]['quantity']} in {bad[0]['unit']!r}")


def check_sorted_unique(name, rs, key):
    rank = {q: i for i, q in enumerate(QUANTITIES)}
    keys = [tuple(rank[r[k]] if k == "quantity" else r[k] for k in key) for r in rs]
    if keys != sorted(keys):
        fail(f"{name}: rows are not sorted by {key}")
    if len(set(keys)) != len(keys):
        fail(f"{name}: {len(keys) - len(set(keys))} duplicate keys {key}")


def close(a, b, scale):
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b), scale)


def main(folder):
    folder = Path(folder)
    tables = {}
    for name, spec in [("runs", RUNS), ("estimates", ESTIMATES), ("summary", SUMMARY)]:
        path = folder / f"{name}.parquet"
        try:
            tables[name] = pq.read_table(path)
        except Exception as e:  # noqa: BLE001 -- report any reader error as a failure
            fail(f"{path}: cannot read: {e}")
            continue
        check_schema(name, tables[name], spec)
    if failures:
        return
    # A filter on a string key must work (it does not on string_view columns).
    for name in ["runs", "estimates", "summary"]:
        path = folder / f"{name}.parquet"
        try:
            n = pq.read_table(path, filters=[("method", "=", "paper")]).num_rows
        except Exception as e:  # noqa: BLE001
            fail(f"{path}: filter method == 'paper' fails: {e}")
            continue
        want = sum(1 for m in tables[name].column("method").to_pylist() if m == "paper")
        if n != want:
            fail(f"{path}: filter method == 'paper' gives {n} rows, expected {want}")

    runs, est, summ = rows(tables["runs"]), rows(tables["estimates"]), rows(tables["summary"])
    for name, rs in [("runs", runs), ("estimates", est), ("summary", summ)]:
        if not rs:
            fail(f"{name}: no rows")
    check_sorted_unique("runs", runs, RUNS_KEY)
    check_sorted_unique("estimates", est, ESTIMATES_KEY)
    check_sorted_unique("summary", summ, SUMMARY_KEY)
    check_units("estimates", est)
    check_units("summary", summ)

    # estimates
    for i, r in enumerate(est):
        t, e, a, rel = r["truth"], r["estimate"], r["abs_error"], r["rel_error"]
        if (rel is None) != (t == 0.0):
            fail(f"estimates row {i}: rel_error {rel} with truth {t}")
        if a != e - t:
            fail(f"estimates row {i}: abs_error {a!r} != estimate - truth {e - t!r}")
        if rel is not None and rel != (e - t) / t:
            fail(f"estimates row {i}: rel_error {rel!r} != (estimate - truth) / truth {(e - t) / t!r}")
        s = r["filter_std"]
        if (s is not None) != (r["method"] == "kalman") or (s is not None and not s > 0.0):
            fail(f"estimates row {i}: filter_std {s!r} for method {r['method']}")
        if len(failures) > 20:
            return

    # runs
    fit = [n for n, k in RUNS if n.startswith("fit_rms_")]
    att_up_paper = set()
    for i, r in enumerate(runs):
        if r["method"] == "traditional":
            if any(r[c] is not None for c in fit):
                fail(f"runs row {i}: traditional with a fit residual")
        elif r["method"] == "paper":
            if any(r[c] is None for c in fit[:-1]):
                fail(f"runs row {i}: paper without a fit residual")
            att_up_paper.add(r["fit_rms_att_up_rad"] is None)
            for c in fit:
                if r[c] is not None and r[c] < 0:
                    fail(f"runs row {i}: {c} = {r[c]} < 0")
        else:
            fail(f"runs row {i}: unknown method {r['method']!r}")
    if len(att_up_paper) > 1:
        fail("runs: fit_rms_att_up_rad of the paper method is null in some rows only")

    # summary against estimates
    groups = {}
    for r in est:
        k = tuple(r[c] for c in SUMMARY_KEY)
        groups.setdefault(k, []).append(r)
    if len(groups) != len(summ):
        fail(f"summary: {len(summ)} rows for {len(groups)} groups of estimates")
    for s in summ:
        k = tuple(s[c] for c in SUMMARY_KEY)
        g = groups.get(k)
        if g is None:
            fail(f"summary: group {k} not in estimates")
            continue
        rel = [r["rel_error"] for r in g if r["rel_error"] is not None]
        ab = [r["abs_error"] for r in g]
        if s["n_total"] != len(g) or s["n"] != len(rel):
            fail(f"summary {k}: n {s['n']}, n_total {s['n_total']}, estimates {len(rel)}, {len(g)}")
        if s["truth"] != g[0]["truth"]:
            fail(f"summary {k}: truth {s['truth']} != {g[0]['truth']}")
        for c, xs in [("rel_error", rel), ("abs_error", ab)]:
            st = {x: s[f"{c}_{x}"] for x in STATS}
            if not xs:
                if any(v is not None for v in st.values()):
                    fail(f"summary {k}: {c} statistics of no values are not null")
                continue
            if (st["std"] is None) != (len(xs) < 2) or (st["sem"] is None) != (len(xs) < 2):
                fail(f"summary {k}: {c}_std {st['std']} for {len(xs)} values")
            q = [st[x] for x in ["min", "p05", "median", "p95", "max"]]
            if None in q or q != sorted(q):
                fail(f"summary {k}: {c} quantiles not ordered: {q}")
                continue
            scale = max(abs(x) for x in xs)
            if not close(st["mean"], math.fsum(xs) / len(xs), scale):
                fail(f"summary {k}: {c}_mean {st['mean']} != {math.fsum(xs) / len(xs)}")
            if st["min"] != min(xs) or st["max"] != max(xs):
                fail(f"summary {k}: {c} min/max {st['min']}/{st['max']} != {min(xs)}/{max(xs)}")
        stds = [r["filter_std"] for r in g if r["filter_std"] is not None]
        if not stds:
            if s["filter_std_mean"] is not None:
                fail(f"summary {k}: filter_std_mean {s['filter_std_mean']} of no filter_std")
        elif s["filter_std_mean"] is None or not close(
            s["filter_std_mean"], math.fsum(stds) / len(stds), max(stds)
        ):
            fail(f"summary {k}: filter_std_mean {s['filter_std_mean']} != {math.fsum(stds) / len(stds)}")
        if len(failures) > 20:
            return

    sigmas = sorted({r["sigma_index"] for r in est})
    if failures:
        return
    print(
        f"OK {folder}: runs {len(runs)} rows, estimates {len(est)} rows, summary {len(summ)} rows, "
        f"{len(sigmas)} noise levels, pyarrow {pa.__version__}"
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__.strip().splitlines()[2])
    main(sys.argv[1])
    if failures:
        for f in failures:
            print(f"FAIL {f}", file=sys.stderr)
        print(f"check_tables.py: {len(failures)} failures in {sys.argv[1]}", file=sys.stderr)
        sys.exit(1)
