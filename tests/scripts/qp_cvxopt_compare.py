#!/usr/bin/python3
"""Compare tcss's QP solver (tcss-tool qp-batch) with cvxopt.solvers.qp on seeded random
instances: feasible ones of every size up to the maxima (14 variables, 14 equality rows, 64
inequality rows plus bounds), degenerate ones (redundant equalities, bounds active at the
optimum, weakly active rows) and infeasible ones.

Checks per instance:
  feasible:   tcss status optimal; tcss's x meets every constraint within 1e-9; tcss's KKT
              residuals (stationarity, complementarity, dual feasibility) small; objective
              within 1e-6 relative (absolute floor 1e-6) of cvxopt's.
  infeasible: tcss status infeasible (and cvxopt does not call it optimal).

Run with /usr/bin/python3 (Debian's python3-cvxopt and numpy):
  qp_cvxopt_compare.py TCSS_TOOL [--count N] [--seed S] [--jobs J]
"""
import argparse
import json
import multiprocessing
import subprocess
import sys
import time

import numpy as np

MAX_N, MAX_EQ, MAX_INEQ = 14, 14, 64
FEAS_TOL = 1e-9
OBJ_REL, OBJ_ABS = 1e-6, 1e-6
KKT_TOL = 1e-7


def random_spd(rng, n):
    kind = rng.integers(3)
    if kind == 0:  # identity-weighted, like the firmware's cost
        return np.diag(rng.uniform(0.5, 2.0, n))
    m = rng.standard_normal((n, n))
    q = m @ m.T / n + rng.uniform(0.05, 1.0) * np.eye(n)
    return 0.5 * (q + q.T)


def well_conditioned_rows(rng, m, n):
    """m independent random rows with condition number ≤ 1e4. An ill-conditioned equality set
    moves its solution by cond·eps, which makes a constraint built tight at x_f violated by
    more than the 1e-9 the comparison demands: such instances are ill-posed, not hard."""
    while True:
        a = rng.standard_normal((m, n))
        if m == 0 or np.linalg.cond(a) <= 1e4:
            return a


def feasible_instance(rng, kind):
    """A feasible, bounded instance built around a strictly feasible point x_f."""
    n = int(rng.integers(1, MAX_N + 1))
    meq = int(rng.integers(0, n + 1)) if rng.random() < 0.7 else 0
    mi = int(rng.integers(0, MAX_INEQ + 1))
    q = random_spd(rng, n)
    x_f = rng.standard_normal(n)
    a = well_conditioned_rows(rng, meq, n)
    b = a @ x_f
    c = rng.standard_normal((mi, n))
    d = c @ x_f + rng.uniform(0.0, 1.0, mi)
    lb = x_f - rng.uniform(0.05, 1.5, n)
    ub = x_f + rng.uniform(0.05, 1.5, n)
    free = rng.random(n) < 0.15
    lb[free] = -np.inf
    ub[rng.random(n) < 0.15] = np.inf
    f = 3.0 * rng.standard_normal(n)
    a_ref, b_ref = a, b  # what cvxopt gets (full row rank)
    if kind == "redundant" and meq >= 1 and meq < MAX_EQ:
        extra = int(rng.integers(1, MAX_EQ - meq + 1))
        w = rng.standard_normal((extra, meq))
        a = np.vstack([a, w @ a_ref])
        b = np.concatenate([b, w @ b_ref])
        perm = rng.permutation(a.shape[0])
        a, b = a[perm], b[perm]
    if kind == "active":
        # Choose f from the KKT conditions so that a chosen set of bounds and rows is active
        # at a known optimum x* (some with zero multiplier: weakly active, degenerate).
        x_s = x_f.copy()
        grad = np.zeros(n)
        fixed = rng.random(n) < 0.5
        for j in np.flatnonzero(fixed):
            mu = rng.uniform(0.0, 2.0) if rng.random() < 0.8 else 0.0
            if rng.random() < 0.5:
                lb[j] = x_s[j]
                grad[j] += mu  # -mu_lb in the gradient of L → f gets +mu
            else:
                ub[j] = x_s[j]
                grad[j] -= mu
        if mi > 0:
            act = rng.random(mi) < 0.2
            d[act] = c[act] @ x_s
            mus = rng.uniform(0.0, 2.0, mi) * act
            grad -= c.T @ mus
        if meq > 0:
            grad -= a_ref.T @ rng.standard_normal(meq)
        # Qx* + f + Aᵀλ + Cᵀμ + μ_ub − μ_lb = 0  →  f = −Qx* + grad.
        f = -q @ x_s + grad
        # Activity must be consistent with the reduced problem: with equalities, a bound
        # active at x* stays feasible because x* satisfies them.
    return dict(Q=q, f=f, A=a, b=b, C=c, d=d, lb=lb, ub=ub, A_ref=a_ref, b_ref=b_ref,
                feasible=True, kind=kind)


def infeasible_instance(rng):
    n = int(rng.integers(1, MAX_N + 1))
    q = random_spd(rng, n)
    f = rng.standard_normal(n)
    lb = -rng.uniform(0.5, 2.0, n)
    ub = rng.uniform(0.5, 2.0, n)
    meq = int(rng.integers(0, n)) if n > 1 else 0
    x_f = rng.uniform(0.8 * lb, 0.8 * ub)
    a = well_conditioned_rows(rng, meq, n)
    b = a @ x_f
    mi = int(rng.integers(0, MAX_INEQ - 1))
    c = rng.standard_normal((mi, n))
    d = c @ x_f + rng.uniform(0.0, 1.0, mi)
    kind = int(rng.integers(4))
    ref = True
    if kind == 0:  # a half-plane that misses the box
        row = rng.standard_normal(n)
        box_min = np.sum(np.minimum(row * lb, row * ub))
        c = np.vstack([c, row])
        d = np.concatenate([d, [box_min - rng.uniform(0.05, 1.0)]])
    elif kind == 1:  # two opposite half-planes with a gap
        row = rng.standard_normal(n)
        lvl = row @ x_f
        c = np.vstack([c, row, -row])
        d = np.concatenate([d, [lvl - 0.1], [-(lvl + rng.uniform(0.05, 1.0))]])
    elif kind == 2:  # an equality that the box cannot meet
        row = rng.standard_normal(n)
        box_max = np.sum(np.maximum(row * lb, row * ub))
        a = np.vstack([a, row])
        b = np.concatenate([b, [box_max + rng.uniform(0.05, 1.0)]])
    else:  # inconsistent redundant equalities (cvxopt cannot take rank-deficient A)
        if meq == 0:
            a = rng.standard_normal((1, n))
            b = a @ x_f
        w = rng.standard_normal(a.shape[0])
        a = np.vstack([a, w @ a])
        b = np.concatenate([b, [w @ b + rng.choice([-1, 1]) * rng.uniform(0.05, 1.0)]])
        ref = False
    return dict(Q=q, f=f, A=a, b=b, C=c, d=d, lb=lb, ub=ub, A_ref=a if ref else None,
                b_ref=b if ref else None, feasible=False, kind="infeasible%d" % kind)


def generate(count, seed):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        u = rng.random()
        if u < 0.12:
            out.append(infeasible_instance(rng))
        elif u < 0.35:
            out.append(feasible_instance(rng, "redundant"))
        elif u < 0.60:
            out.append(feasible_instance(rng, "active"))
        else:
            out.append(feasible_instance(rng, "plain"))
    return out


def to_json(p):
    def bound(v):
        return [None if not np.isfinite(x) else float(x) for x in v]
    doc = {"Q": p["Q"].tolist(), "f": p["f"].tolist(), "lb": bound(p["lb"]), "ub": bound(p["ub"])}
    if p["A"].shape[0] > 0:
        doc["A"], doc["b"] = p["A"].tolist(), p["b"].tolist()
    if p["C"].shape[0] > 0:
        doc["C"], doc["d"] = p["C"].tolist(), p["d"].tolist()
    return doc


def run_tcss(tool, problems, chunk=1000):
    results = []
    for k in range(0, len(problems), chunk):
        doc = {"problems": [to_json(p) for p in problems[k:k + chunk]]}
        out = subprocess.run([tool, "qp-batch"], input=json.dumps(doc).encode(),
                             capture_output=True, check=False)
        if out.returncode != 0:
            sys.exit("tcss-tool qp-batch failed (%d): %s" % (out.returncode, out.stdout[:500]))
        results.extend(json.loads(out.stdout)["results"])
    return results


def cvxopt_solve(p):
    from cvxopt import matrix, solvers
    solvers.options["show_progress"] = False
    solvers.options.update(abstol=1e-11, reltol=1e-11, feastol=1e-11, maxiters=200)
    if p["A_ref"] is None:
        return None
    n = p["Q"].shape[0]
    rows, rhs = [p["C"]], [p["d"]]
    fl, fu = np.isfinite(p["lb"]), np.isfinite(p["ub"])
    rows += [-np.eye(n)[fl], np.eye(n)[fu]]
    rhs += [-p["lb"][fl], p["ub"][fu]]
    g, h = np.vstack(rows), np.concatenate(rhs)
    args = [matrix(p["Q"]), matrix(p["f"])]
    if g.shape[0] > 0:
        args += [matrix(g), matrix(h)]
    else:
        args += [None, None]
    if p["A_ref"].shape[0] > 0:
        args += [matrix(p["A_ref"]), matrix(p["b_ref"])]
    try:
        s = solvers.qp(*args)
    except (ValueError, ArithmeticError) as e:
        return {"status": "error: %s" % e}
    x = np.array(s["x"]).ravel() if s["x"] is not None else None
    return {"status": s["status"], "x": x,
            "objective": None if x is None else float(0.5 * x @ p["Q"] @ x + p["f"] @ x)}


def violation(p, x):
    v = 0.0
    if p["A"].shape[0]:
        v = max(v, np.max(np.abs(p["A"] @ x - p["b"])))
    if p["C"].shape[0]:
        v = max(v, np.max(p["C"] @ x - p["d"]))
    fl, fu = np.isfinite(p["lb"]), np.isfinite(p["ub"])
    if fl.any():
        v = max(v, np.max(p["lb"][fl] - x[fl]))
    if fu.any():
        v = max(v, np.max(x[fu] - p["ub"][fu]))
    return v


def kkt(p, r):
    """Largest scaled KKT residual of tcss's answer (x and its multipliers)."""
    x = np.array(r["x"])
    m = r["multipliers"]
    lam, mu = np.array(m["eq"]), np.array(m["ineq"])
    mlb, mub = np.array(m["lb"]), np.array(m["ub"])
    g = p["Q"] @ x + p["f"]
    scale = 1.0 + np.max(np.abs(p["f"])) + np.max(np.abs(p["Q"] @ x))
    if lam.size:
        g = g + p["A"].T @ lam
    res_c = 0.0
    res_d = 0.0
    if mu.size:
        g = g + p["C"].T @ mu
        res_d = max(res_d, -np.min(mu))
        res_c = max(res_c, np.max(np.abs(mu * (p["C"] @ x - p["d"]))))
    for mult, bnd, sgn in ((mlb, p["lb"], -1.0), (mub, p["ub"], 1.0)):
        if mult.size:
            g = g + sgn * mult
            res_d = max(res_d, -np.min(mult))
            fin = np.isfinite(bnd)
            if np.any(mult[~fin] != 0.0):
                res_c = np.inf
            res_c = max(res_c, np.max(np.abs(mult[fin] * (x[fin] - bnd[fin])), initial=0.0))
    return max(np.max(np.abs(g)) / scale, res_c / scale, res_d / scale)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tool")
    ap.add_argument("--count", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()

    t0 = time.time()
    problems = generate(args.count, args.seed)
    t1 = time.time()
    ours = run_tcss(args.tool, problems)
    t2 = time.time()
    with multiprocessing.Pool(args.jobs) as pool:
        refs = pool.map(cvxopt_solve, problems, chunksize=64)
    t3 = time.time()

    failures = []
    counts = {}
    worst = {"viol": 0.0, "obj": 0.0, "kkt": 0.0}
    iters = []
    for i, (p, r, ref) in enumerate(zip(problems, ours, refs)):
        counts[p["kind"]] = counts.get(p["kind"], 0) + 1
        tag = "seed %d instance %d (%s)" % (args.seed, i, p["kind"])
        if "error" in r:
            failures.append("%s: tcss error %s" % (tag, r["error"]))
            continue
        iters.append(r["iterations"])
        if not p["feasible"]:
            if r["status"] != "infeasible":
                failures.append("%s: tcss says %s, expected infeasible" % (tag, r["status"]))
            if ref is not None and ref["status"] == "optimal" and \
                    violation(p, ref["x"]) <= 1e-7:
                failures.append("%s: cvxopt found a feasible point" % tag)
            continue
        if r["status"] != "optimal":
            failures.append("%s: tcss says %s, expected optimal" % (tag, r["status"]))
            continue
        x = np.array(r["x"])
        v = violation(p, x)
        worst["viol"] = max(worst["viol"], v)
        if v > FEAS_TOL:
            failures.append("%s: tcss x violates a constraint by %.3g" % (tag, v))
        k = kkt(p, r)
        worst["kkt"] = max(worst["kkt"], k)
        if k > KKT_TOL:
            failures.append("%s: tcss KKT residual %.3g" % (tag, k))
        if ref is None or ref["x"] is None or ref["status"] not in ("optimal", "unknown") or \
                violation(p, ref["x"]) > 1e-6:
            failures.append("%s: cvxopt failed (%s)" % (tag, None if ref is None else ref["status"]))
            continue
        diff = abs(r["objective"] - ref["objective"]) / max(abs(ref["objective"]), 1.0)
        worst["obj"] = max(worst["obj"], diff)
        if abs(r["objective"] - ref["objective"]) > max(OBJ_REL * abs(ref["objective"]), OBJ_ABS):
            failures.append("%s: objective %.12g vs cvxopt %.12g" % (tag, r["objective"],
                                                                     ref["objective"]))

    print("instances: %d %s" % (len(problems), json.dumps(counts, sort_keys=True)))
    print("time: generate %.1f s, tcss %.2f s, cvxopt %.1f s (jobs %d)" %
          (t1 - t0, t2 - t1, t3 - t2, args.jobs))
    print("worst: violation %.3g, objective rel. diff %.3g, KKT %.3g; tcss iterations "
          "mean %.2f max %d" % (worst["viol"], worst["obj"], worst["kkt"],
                                np.mean(iters), np.max(iters)))
    if failures:
        print("%d failures:" % len(failures))
        for line in failures[:40]:
            print("  " + line)
        return 1
    print("qp_cvxopt_compare: all %d instances agree" % len(problems))
    return 0


if __name__ == "__main__":
    sys.exit(main())
