#!/usr/bin/python3
"""The jitter report of `make jitter` (docs/timing.md).

    jitter_report.py OUT            reads OUT/segments/, writes OUT/report.json, OUT/report.txt
                                    and OUT/jitter.png
    jitter_report.py --check JSON   checks a report for completeness and self-consistency
                                    (counts add up, every percentile present and ordered,
                                    ratios consistent); exit 1 with the failures listed

Latencies are binned in whole microseconds (cyclictest's resolution, the same bins for both
tools); a percentile is the nearest-rank value of those bins. No timing threshold is checked.
"""
import csv
import json
import math
import os
import sys

PERCENTILES = [("p50", 0.50), ("p99", 0.99), ("p999", 0.999)]
HIST_BINS = 20000  # µs, as cyclictest -h 20000
PHASES = ["inputs", "links", "sense", "supervise", "setpoints", "telemetry"]


def dense(h):
    """The histogram's counts as a list of h["bins"] 1-µs bins."""
    v = [0] * h["bins"]
    for k, c in h["counts"].items():
        v[int(k)] = c
    return v


def hist_percentile(counts, overflow, maximum, p):
    n = sum(counts) + overflow
    if n == 0:
        return None
    target = max(1, math.ceil(p * n))
    run = 0
    for i, c in enumerate(counts):
        run += c
        if run >= target:
            return i
    return maximum  # in the overflow bin: the largest sample is the best bound


def latency_block(counts, overflow, maximum, segments):
    n = sum(counts) + overflow
    sparse = {str(i): c for i, c in enumerate(counts) if c}
    b = {"samples": n, "max": maximum, "segments": segments,
         "histogram": {"bin_us": 1, "bins": HIST_BINS, "counts": sparse, "overflow": overflow}}
    for name, p in PERCENTILES:
        b[name] = hist_percentile(counts, overflow, maximum, p)
    return b


def sample_stats(values):
    """p50/p99/max of raw values (nearest rank), in µs with 0.01 resolution."""
    if not values:
        return {"samples": 0, "p50": None, "p99": None, "max": None}
    v = sorted(values)
    pick = lambda p: v[max(1, math.ceil(p * len(v))) - 1]
    r = lambda ns: round(ns / 1000.0, 2)
    return {"samples": len(v), "p50": r(pick(0.5)), "p99": r(pick(0.99)), "max": r(v[-1])}


def read_tcss(dirs):
    counts = [0] * HIST_BINS
    overflow = 0
    maximum = 0
    segments = []
    phases = {p: {"wall": [], "cpu": []} for p in PHASES}
    exec_ns = []
    totals = dict(deadline_misses=0, late_wakeups=0, catch_up_ticks=0, skipped_ticks=0,
                  hold_frames=0, hold_cycles=0, telemetry_drops=0, setpoints_forwarded=0)
    dropped = {}
    faults = []
    sp = dict(sent_in_window=0, matched=0, unmatched=0, hold_frames_seen=0)
    lat_total, lat_wait, lat_tick = [], [], []
    sen = dict(seen_in_window=0, matched=0, unmatched=0)
    sen_total, sen_wait, sen_tick = [], [], []
    setups = set()
    log_lost = 0
    observer_overflows = 0
    cpu_read = []
    for d in dirs:
        seg_counts = 0
        seg_vals = []
        with open(os.path.join(d, "ticks.csv")) as f:
            for row in csv.DictReader(f):
                us = int(row["latency_ns"]) // 1000
                seg_vals.append(us)
                if us < HIST_BINS:
                    counts[us] += 1
                else:
                    overflow += 1
                maximum = max(maximum, us)
                exec_ns.append(int(row["exec_ns"]))
                for p in PHASES:
                    phases[p]["wall"].append(int(row[f"wall_{p}_ns"]))
                    phases[p]["cpu"].append(int(row[f"cpu_{p}_ns"]))
                seg_counts += 1
        s = json.load(open(os.path.join(d, "summary.json")))
        seg_vals.sort()
        pick = lambda p: seg_vals[max(1, math.ceil(p * len(seg_vals))) - 1] if seg_vals else None
        segments.append({"dir": os.path.basename(d), "samples": seg_counts,
                         "p50": pick(0.5), "p99": pick(0.99),
                         "max": seg_vals[-1] if seg_vals else None,
                         "cycles_in_summary": s["cycles"]})
        for k in totals:
            totals[k] += s[k]
        for bus, c in s["frames"].items():
            e = dropped.setdefault(bus, {"dropped": 0, "transport_overflows": 0})
            e["dropped"] += c["dropped"]
            e["transport_overflows"] += c["transport_overflows"]
        faults += [dict(f, segment=os.path.basename(d)) for f in s["faults"]]
        for k in sp:
            sp[k] += s["setpoints"][k]
        observer_overflows += (s["setpoints"]["observer_overflows_controller"] +
                               s["setpoints"]["observer_overflows_axes"] +
                               s["sensor_readings"]["observer_overflows_sensor"])
        for k in sen:
            sen[k] += s["sensor_readings"][k]
        setups.add(s["firmware_setup"])
        with open(os.path.join(d, "sensor.csv")) as f:
            for row in csv.DictReader(f):
                ts, td, ta = int(row["t_sensor_ns"]), int(row["t_due_ns"]), int(row["t_axes_ns"])
                sen_total.append(ta - ts)
                sen_wait.append(td - ts)
                sen_tick.append(ta - td)
        log_lost += s["log"]["frames_lost"]
        cpu_read.append(s["cpu_clock_read_ns"])
        with open(os.path.join(d, "setpoints.csv")) as f:
            for row in csv.DictReader(f):
                tc, ta, td = int(row["t_controller_ns"]), int(row["t_axes_ns"]), int(row["t_due_ns"])
                lat_total.append(ta - tc)
                lat_wait.append(td - tc)
                lat_tick.append(ta - td)
    out = {"wakeup_latency_us": latency_block(counts, overflow, maximum, segments)}
    out["ticks"] = sum(seg["samples"] for seg in segments)
    out["exec_us"] = {"tick": {"wall": sample_stats(exec_ns)}}
    for p in PHASES:
        out["exec_us"][p] = {"wall": sample_stats(phases[p]["wall"]),
                             "cpu": sample_stats(phases[p]["cpu"])}
    # Each phase's times include part of one read of the CPU clock (a system call).
    out["exec_us"]["cpu_clock_read_us"] = round(sorted(cpu_read)[len(cpu_read) // 2] / 1000.0, 2)
    out["deadlines"] = totals
    out["faults"] = faults
    out["frames_dropped"] = {"per_bus": dropped, "frame_log_lost": log_lost,
                             "observer_overflows": observer_overflows,
                             "telemetry_drops": totals["telemetry_drops"]}
    out["setpoint_latency_us"] = {
        "definition": "controller set-point frame on the controller bus -> the firmware's "
                      "forwarded set point on the axes bus (same arm and seq), transport time "
                      "stamps; split into waiting for the consuming tick's due time and the "
                      "tick's own part (wake-up latency + work up to the send)",
        "counts": sp,
        "total": sample_stats(lat_total),
        "wait_for_tick": sample_stats(lat_wait),
        "tick": sample_stats(lat_tick),
        "sum_mismatches": sum(1 for a, b, c in zip(lat_total, lat_wait, lat_tick) if a != b + c),
    }
    out["sensor_latency_us"] = {
        "definition": "sensor board's reading frame on the sensor bus -> the first set-point "
                      "frame the firmware sent on the axes bus in the tick that consumed it "
                      "(the first tick due at or after the reading), transport time stamps; "
                      "split into waiting for that tick's due time and the tick's own part",
        "counts": sen,
        "total": sample_stats(sen_total),
        "wait_for_tick": sample_stats(sen_wait),
        "tick": sample_stats(sen_tick),
        "sum_mismatches": sum(1 for a, b, c in zip(sen_total, sen_wait, sen_tick) if a != b + c),
    }
    out["firmware"] = ", ".join(sorted(setups))
    return out


def read_cyclictest(dirs):
    counts = [0] * HIST_BINS
    maximum = 0
    cycles = 0
    segments = []
    for d in dirs:
        j = json.load(open(os.path.join(d, "cyclictest.json")))
        t = j["thread"]["0"]
        seg_hist = {int(k): v for k, v in t["histogram"].items()}
        for k, v in seg_hist.items():
            if k < HIST_BINS:
                counts[k] += v
        cycles += t["cycles"]
        maximum = max(maximum, t["max"])
        seg_counts = [0] * HIST_BINS
        for k, v in seg_hist.items():
            if k < HIST_BINS:
                seg_counts[k] = v
        seg_over = t["cycles"] - sum(seg_counts)
        segments.append({"dir": os.path.basename(d), "samples": t["cycles"],
                         "p50": hist_percentile(seg_counts, seg_over, t["max"], 0.5),
                         "p99": hist_percentile(seg_counts, seg_over, t["max"], 0.99),
                         "max": t["max"]})
        version = j.get("rt_test_version:", "?")
    overflow = cycles - sum(counts)
    return {"wakeup_latency_us": latency_block(counts, overflow, maximum, segments),
            "version": version}


def ratio(a, b):
    return None if a is None or b in (None, 0) else round(a / b, 3)


def build(out):
    segdir = os.path.join(out, "segments")
    cfg = json.load(open(os.path.join(segdir, "config.json")))
    report = {"config": cfg, "conditions": {}}
    for cond in cfg["conditions"].split():
        rounds = range(1, cfg["rounds"] + 1)
        t = read_tcss([os.path.join(segdir, f"{cond}-tcss-{r}") for r in rounds])
        c = read_cyclictest([os.path.join(segdir, f"{cond}-cyclictest-{r}") for r in rounds])
        tl, cl = t["wakeup_latency_us"], c["wakeup_latency_us"]
        rat = {name: ratio(tl[name], cl[name]) for name, _ in PERCENTILES}
        rat["max"] = ratio(tl["max"], cl["max"])
        report["conditions"][cond] = {"tcss": t, "cyclictest": c, "ratio_tcss_to_cyclictest": rat}
    json.dump(report, open(os.path.join(out, "report.json"), "w"), indent=1)
    open(os.path.join(out, "report.txt"), "w").write(text(report))
    plot(report, os.path.join(out, "jitter.png"))


def fmt(v):
    return "-" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))


def text(r):
    cfg = r["config"]
    lines = [f"tcss jitter report ({cfg['date']}, kernel {cfg['kernel']} {cfg['kernel_version']}, "
             f"{cfg['cpus']} CPUs)",
             f"period {cfg['period_us']} us, SCHED_FIFO {cfg['priority']}, mlockall; "
             f"{cfg['duration_s_per_tool_and_condition']} s per tool and condition in "
             f"{cfg['rounds']} A/B rounds of {cfg['segment_s']} s; load: {cfg['load_command']}",
             f"tcss traffic: scenario {cfg.get('scenario', '-')} (people from "
             f"{cfg.get('people_from_s', 0)} s of their script)", ""]
    for cond, c in r["conditions"].items():
        t, y = c["tcss"], c["cyclictest"]
        tl, yl = t["wakeup_latency_us"], y["wakeup_latency_us"]
        lines.append(f"== {cond}")
        lines.append(f"  firmware: {t.get('firmware', '-')}")
        lines.append(f"  wake-up latency (us)      {'samples':>8} {'p50':>7} {'p99':>7} {'p99.9':>7} {'max':>7}")
        for name, b in (("tcss control task", tl), (f"cyclictest {y['version']}", yl)):
            lines.append(f"  {name:<25} {b['samples']:>8} {fmt(b['p50']):>7} {fmt(b['p99']):>7} "
                         f"{fmt(b['p999']):>7} {fmt(b['max']):>7}")
        rt = c["ratio_tcss_to_cyclictest"]
        lines.append(f"  {'ratio tcss/cyclictest':<25} {'':>8} {fmt(rt['p50']):>7} {fmt(rt['p99']):>7} "
                     f"{fmt(rt['p999']):>7} {fmt(rt['max']):>7}")
        lines.append("  per A/B segment (samples p50/p99/max us): " + ", ".join(
            f"{s['dir']} {s['samples']} {fmt(s['p50'])}/{fmt(s['p99'])}/{fmt(s['max'])}"
            for pair in zip(tl["segments"], yl["segments"]) for s in pair))
        lines.append(f"  execution time per phase (us)   wall p50/p99/max        cpu p50/p99/max")
        lines.append(f"    (one read of the thread CPU clock takes {fmt(t['exec_us']['cpu_clock_read_us'])} "
                     f"us of wall time here; part of it lands in every phase: phases near 2 us "
                     f"are mostly that read)")
        for p in PHASES + ["tick"]:
            e = t["exec_us"][p]
            w = e["wall"]
            cpu = e.get("cpu")
            cs = f"{fmt(cpu['p50'])}/{fmt(cpu['p99'])}/{fmt(cpu['max'])}" if cpu else "-"
            lines.append(f"    {p:<12} {fmt(w['p50']):>8}/{fmt(w['p99'])}/{fmt(w['max']):<12} {cs:>24}")
        d = t["deadlines"]
        lines.append(f"  deadline misses {d['deadline_misses']} of {t['ticks']} ticks; late wake-ups "
                     f"{d['late_wakeups']}, catch-up ticks {d['catch_up_ticks']}, skipped ticks "
                     f"{d['skipped_ticks']}; hold frames {d['hold_frames']} in {d['hold_cycles']} "
                     f"ticks; faults: " + (", ".join(f"{f['fault']} ({f['segment']})" for f in t["faults"]) or "none"))
        s = t["setpoint_latency_us"]
        lines.append(f"  set point controller->axes bus (us): total p50/p99/max {fmt(s['total']['p50'])}/"
                     f"{fmt(s['total']['p99'])}/{fmt(s['total']['max'])} = waiting for the tick "
                     f"{fmt(s['wait_for_tick']['p50'])}/{fmt(s['wait_for_tick']['p99'])}/"
                     f"{fmt(s['wait_for_tick']['max'])} + the tick {fmt(s['tick']['p50'])}/"
                     f"{fmt(s['tick']['p99'])}/{fmt(s['tick']['max'])}; "
                     f"{s['counts']['matched']} of {s['counts']['sent_in_window']} set points matched")
        z = t["sensor_latency_us"]
        lines.append(f"  sensor reading->set point on the axes bus (us): total p50/p99/max "
                     f"{fmt(z['total']['p50'])}/{fmt(z['total']['p99'])}/{fmt(z['total']['max'])} = "
                     f"waiting for the tick {fmt(z['wait_for_tick']['p50'])}/"
                     f"{fmt(z['wait_for_tick']['p99'])}/{fmt(z['wait_for_tick']['max'])} + the tick "
                     f"{fmt(z['tick']['p50'])}/{fmt(z['tick']['p99'])}/{fmt(z['tick']['max'])}; "
                     f"{z['counts']['matched']} of {z['counts']['seen_in_window']} readings matched")
        fd = t["frames_dropped"]
        lines.append("  frames dropped: " + ", ".join(
            f"{b} {v['dropped']} (transport overflows {v['transport_overflows']})"
            for b, v in fd["per_bus"].items()) +
            f"; frame log lost {fd['frame_log_lost']}; telemetry drops {fd['telemetry_drops']}; "
            f"observer overflows {fd['observer_overflows']}")
        lines.append("")
    return "\n".join(lines) + "\n"


def plot(r, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    conds = list(r["conditions"])
    fig, axes = plt.subplots(len(conds), 3, figsize=(16, 4.2 * len(conds)), squeeze=False)
    for row, cond in enumerate(conds):
        c = r["conditions"][cond]
        ax = axes[row][0]
        for name, key, col in (("tcss", "tcss", "tab:blue"), ("cyclictest", "cyclictest", "tab:orange")):
            b = c[key]["wakeup_latency_us"]
            h = dense(b["histogram"])
            n = b["samples"]
            xs, ys, above = [], [], n
            for i, v in enumerate(h):
                if v:
                    above -= v
                    xs.append(i + 1)
                    ys.append(max(above, 0.5) / n)
            ax.step(xs, ys, where="post", label=f"{name} (n={n})", color=col)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wake-up latency (us)")
        ax.set_ylabel("fraction of wake-ups later than x")
        ax.set_title(f"{cond}: wake-up latency (1 us bins)")
        ax.legend()
        ax = axes[row][1]
        names = ["p50", "p99", "p999", "max"]
        x = range(len(names))
        for off, key, col in ((-0.2, "tcss", "tab:blue"), (0.2, "cyclictest", "tab:orange")):
            b = c[key]["wakeup_latency_us"]
            ax.bar([i + off for i in x], [max(b[n] or 0, 0.5) for n in names], 0.4, label=key, color=col)
        ax.set_xticks(list(x))
        ax.set_xticklabels(["p50", "p99", "p99.9", "max"])
        ax.set_yscale("log")
        ax.set_ylabel("us")
        ax.set_title(f"{cond}: percentiles")
        ax.legend()
        ax = axes[row][2]
        e = c["tcss"]["exec_us"]
        x = range(len(PHASES))
        for off, stat, col in ((-0.2, "p50", "tab:green"), (0.2, "p99", "tab:red")):
            ax.bar([i + off for i in x], [max(e[p]["cpu"][stat] or 0, 0.01) for p in PHASES], 0.4,
                   label=f"cpu {stat}", color=col)
        ax.set_xticks(list(x))
        ax.set_xticklabels(PHASES)
        ax.set_yscale("log")
        ax.set_ylabel("us")
        ax.set_title(f"{cond}: control step, thread CPU time per phase")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def check(path):
    r = json.load(open(path))
    bad = []
    need = lambda cond, what: bad.append(f"{cond}: {what}")
    rounds = r["config"]["rounds"]
    conds = r["config"]["conditions"].split()
    if set(conds) != set(r["conditions"]):
        bad.append(f"conditions {sorted(r['conditions'])} are not the configured {conds}")
    for cond, c in r["conditions"].items():
        for tool in ("tcss", "cyclictest"):
            b = c[tool]["wakeup_latency_us"]
            h = b["histogram"]
            if b["samples"] <= 0:
                need(cond, f"{tool} has no samples")
            counts = dense(h)
            if sum(counts) + h["overflow"] != b["samples"]:
                need(cond, f"{tool} histogram sums to {sum(counts)} + {h['overflow']}, "
                           f"not {b['samples']}")
            if len(b["segments"]) != rounds:
                need(cond, f"{tool} has {len(b['segments'])} segments, not {rounds}")
            if sum(s["samples"] for s in b["segments"]) != b["samples"]:
                need(cond, f"{tool} segment samples do not add up to {b['samples']}")
            vals = []
            for name, p in PERCENTILES + [("max", None)]:
                if b.get(name) is None:
                    need(cond, f"{tool} {name} missing")
                    continue
                vals.append(b[name])
                if p is not None and hist_percentile(counts, h["overflow"], b["max"], p) != b[name]:
                    need(cond, f"{tool} {name} does not follow from its histogram")
            if vals != sorted(vals):
                need(cond, f"{tool} percentiles not ordered: {vals}")
        t = c["tcss"]
        if t["ticks"] != t["wakeup_latency_us"]["samples"]:
            need(cond, "tcss ticks differ from its latency samples")
        for s in t["wakeup_latency_us"]["segments"]:
            if s["samples"] != s["cycles_in_summary"]:
                need(cond, f"{s['dir']}: {s['samples']} tick rows but {s['cycles_in_summary']} cycles in its summary")
        for p, e in t["exec_us"].items():
            if not isinstance(e, dict):
                continue
            for kind, st in e.items():
                v = [st["p50"], st["p99"], st["max"]]
                if None in v or v != sorted(v) or st["samples"] != t["ticks"]:
                    need(cond, f"exec {p} {kind}: {st}")
        if t["deadlines"]["deadline_misses"] > t["ticks"]:
            need(cond, "more deadline misses than ticks")
        sp = t["setpoint_latency_us"]
        k = sp["counts"]
        if k["matched"] + k["unmatched"] != k["sent_in_window"]:
            need(cond, f"set points: {k}")
        for part in ("total", "wait_for_tick", "tick"):
            if sp[part]["samples"] != k["matched"]:
                need(cond, f"set-point latency {part} has {sp[part]['samples']} samples, not {k['matched']}")
        if sp["sum_mismatches"] != 0:
            need(cond, "set-point latency total != wait + tick for some samples")
        sl = t["sensor_latency_us"]
        k = sl["counts"]
        if k["matched"] + k["unmatched"] != k["seen_in_window"]:
            need(cond, f"sensor readings: {k}")
        for part in ("total", "wait_for_tick", "tick"):
            if sl[part]["samples"] != k["matched"]:
                need(cond, f"sensor latency {part} has {sl[part]['samples']} samples, not {k['matched']}")
        if sl["sum_mismatches"] != 0:
            need(cond, "sensor latency total != wait + tick for some samples")
        if set(t["frames_dropped"]["per_bus"]) != {"sensor", "controller", "axes"}:
            need(cond, "frames dropped not reported for every bus")
        for name in ("p50", "p99", "p999", "max"):
            a = t["wakeup_latency_us"][name]
            y = c["cyclictest"]["wakeup_latency_us"][name]
            want = ratio(a, y)
            if c["ratio_tcss_to_cyclictest"].get(name) != want:
                need(cond, f"ratio {name} is {c['ratio_tcss_to_cyclictest'].get(name)}, {a}/{y} gives {want}")
    txt = os.path.join(os.path.dirname(path), "report.txt")
    png = os.path.join(os.path.dirname(path), "jitter.png")
    for f in (txt, png):
        if not os.path.exists(f) or os.path.getsize(f) == 0:
            bad.append(f"{f} missing or empty")
    if bad:
        print("jitter report check FAILED:\n  " + "\n  ".join(bad))
        return 1
    print(f"jitter report check: {path} complete and self-consistent "
          f"({', '.join(conds)}; {rounds} A/B rounds)")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        sys.exit(check(sys.argv[2]))
    if len(sys.argv) != 2 or sys.argv[1].startswith("-"):
        print(__doc__)
        sys.exit(0 if len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help") else 2)
    build(sys.argv[1])
