#!/usr/bin/env python3
"""Writes BENCHMARKS.md from the JSON the two sides and the scaling study printed.

    python peers/compose_benchmarks.py --rust rust.json --peers peers.json \
        --scaling scaling.json --run-info run.json --out BENCHMARKS.md

Every number in the file comes from those JSON files; nothing is typed in here
except the project's speed targets (the constants below).
"""

import argparse
import json
import os
import platform
import subprocess

# (label, our learner, peer learner, peer's name). The speed targets compare
# fits "with the same data and hyperparameters"; a pair listed in
# OTHER_HYPERPARAMETERS does not (our library default against the peer's), so
# its fit ratio is shown for information, as the GMM default's is below.
PAIRS = [
    ("KNN regression", "knn", "knn_sklearn", "sklearn KNeighborsRegressor(n_neighbors=2, weights=\"distance\", algorithm=\"kd_tree\")"),
    ("GMR, EM fit by sklearn, conditioned by gmr", "gmr_restarts1", "gmr_sklearn_em",
     "sklearn GaussianMixture(n_components=9, covariance_type=\"full\") + gmr.GMM(...).predict"),
    ("GMR, EM fit by gmr itself", "gmr_restarts1", "gmr_from_samples", "gmr GMM(9).from_samples + predict"),
    ("ELM, hpelm's solve and hyperparameters", "elm_normal_equations", "elm_hpelm",
     "hpelm ELM(3, 2) with 45 \"sigm\" neurons; ours solves as hpelm does: the normal equations with hpelm's "
     "default ridge of 50 eps, by Cholesky, in one pass over H"),
    ("ELM, our default least squares", "elm", "elm_hpelm",
     "the same hpelm run; ours is the library default: no ridge, the normal equations refined with residuals "
     "computed from H (a second pass), which brings beta from about 1e-5 to within 1e-9 of the least-squares solution"),
]
OTHER_HYPERPARAMETERS = {
    "ELM, our default least squares":
        "information: not hpelm's hyperparameters (no ridge, and a second pass over H for 9 digits); "
        "the fit target applies to the same-hyperparameters row above",
}
FIT_TARGET, BATCH_TARGET, QUERY_TARGET, SWEEP_TARGET, RMSE_SLACK = 5.0, 2.0, 100.0, 10.0, 1.05


def fmt_time(s):
    if s is None:
        return "-"
    if s >= 1.0:
        return f"{s:.2f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.2f} ms"
    if s >= 1e-6:
        return f"{s * 1e6:.2f} µs"
    return f"{s * 1e9:.0f} ns"


def fmt_ratio(r):
    if r >= 100:
        return f"{r:.0f}x"
    if r >= 10:
        return f"{r:.1f}x"
    return f"{r:.2f}x"


MARGIN = 0.2


def verdict(ok, ratio=None, target=None):
    """Pass or fail; a time ratio within MARGIN of its target is flagged, since
    runs on this shared machine vary by about that much."""
    word = "**pass**" if ok else "**FAIL**"
    if ratio is not None and abs(ratio / target - 1.0) <= MARGIN:
        word += " (marginal)"
    return word


def machine():
    model, cores = "unknown", 0
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name") and model == "unknown":
                model = line.split(":", 1)[1].strip()
            if line.startswith("processor"):
                cores += 1
    mem_gib = 0.0
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal"):
                mem_gib = int(line.split()[1]) / 1024 / 1024
    flags = ""
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("flags"):
                have = set(line.split(":", 1)[1].split())
                flags = ", ".join(x for x in ("avx2", "fma", "avx512f") if x in have)
                break

    def version(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "unknown"

    return {
        "cpu": model,
        "cores": cores,
        "memory_gib": mem_gib,
        "simd": flags,
        "kernel": platform.release(),
        "rustc": version(["rustc", "--version"]),
    }


def by_name(side):
    return {l["name"]: l for l in side["learners"]}


def pair_table(ours, peer, fit_information=None, ours_single=None):
    """The pair's table rows and its checks `(row, ok, measured, ratio, target)`;
    with `fit_information` (why the fit target does not apply) the fit row is
    shown for information and its check has `ok` None. `ours_single` is the
    same learner run with one rayon thread (RAYON_NUM_THREADS=1), compared
    with the same peer fit (which ran on the BLAS threads listed above)."""
    rows = []
    fit_ratio = peer["fit_s"] / ours["fit_s"]
    batch_ratio = peer["batch_s"] / ours["batch_s"]
    query_ratio = peer["single_query_s"] / ours["single_query_s"]
    checks = []
    if fit_information:
        fit_ok, fit_target, fit_verdict = None, "(information)", ""
    else:
        fit_ok = fit_ratio >= FIT_TARGET
        fit_target, fit_verdict = f"≥ {FIT_TARGET:g}x", verdict(fit_ok, fit_ratio, FIT_TARGET)
    rows.append(f"| fit (18,000 rows) | {fmt_time(ours['fit_s'])} | {fmt_time(peer['fit_s'])} | "
                f"{fmt_ratio(fit_ratio)} | {fit_target} | {fit_verdict} |")
    checks.append(("fit", fit_ok, fmt_ratio(fit_ratio), fit_ratio, FIT_TARGET))
    if ours_single:
        single_ratio = peer["fit_s"] / ours_single["fit_s"]
        single_ok = None if fit_information else single_ratio >= FIT_TARGET
        single_verdict = "" if fit_information else verdict(single_ok, single_ratio, FIT_TARGET)
        rows.append(f"| fit, ours on one thread | {fmt_time(ours_single['fit_s'])} | {fmt_time(peer['fit_s'])} | "
                    f"{fmt_ratio(single_ratio)} | {fit_target} | {single_verdict} |")
        checks.append(("fit, ours on one thread", single_ok, fmt_ratio(single_ratio), single_ratio, FIT_TARGET))
    rows.append(f"| batch predict (2,000 queries) | {fmt_time(ours['batch_s'])} | {fmt_time(peer['batch_s'])} | "
                f"{fmt_ratio(batch_ratio)} | ≥ {BATCH_TARGET:g}x | {verdict(batch_ratio >= BATCH_TARGET, batch_ratio, BATCH_TARGET)} |")
    checks.append(("batch", batch_ratio >= BATCH_TARGET, fmt_ratio(batch_ratio), batch_ratio, BATCH_TARGET))
    rows.append(f"| single query | {fmt_time(ours['single_query_s'])} | {fmt_time(peer['single_query_s'])} | "
                f"{fmt_ratio(query_ratio)} | ≥ {QUERY_TARGET:g}x | {verdict(query_ratio >= QUERY_TARGET, query_ratio, QUERY_TARGET)} |")
    checks.append(("single query", query_ratio >= QUERY_TARGET, fmt_ratio(query_ratio), query_ratio, QUERY_TARGET))
    for label, o, p in (
        ("test RMSE, right", ours["rmse"][0], peer["rmse"][0]),
        ("test RMSE, left", ours["rmse"][1], peer["rmse"][1]),
        ("test RMSE, mean", ours["rmse_mean"], peer["rmse_mean"]),
    ):
        ok = o <= RMSE_SLACK * p
        rows.append(f"| {label} (normalised units) | {o:.5f} | {p:.5f} | ours/peer {o / p:.3f} | ≤ {RMSE_SLACK:.2f} | {verdict(ok)} |")
        checks.append((label, ok, f"ours/peer {o / p:.3f}", None, None))
    # The fastest single fit of every round, beside the median the verdict is
    # on: this machine's slow phases only ever add time, so the fastest fit
    # is the closest to each side's undisturbed cost (timeit's advice).
    o_min, p_min = min(ours.get("fit_runs_all_s") or [ours["fit_s"]]), min(peer.get("fit_runs_all_s") or [peer["fit_s"]])
    rows.insert(1, f"| fastest fit of all rounds | {fmt_time(o_min)} | {fmt_time(p_min)} | "
                   f"{fmt_ratio(p_min / o_min)} | (information) | |")
    if peer.get("batch_all_cores_s"):
        p_all = peer["batch_all_cores_s"]
        at = next(i for i, r in enumerate(rows) if r.startswith("| batch predict")) + 1
        rows.insert(at, f"| batch predict, peer with n_jobs={peer['batch_all_cores_jobs']} | {fmt_time(ours['batch_s'])} | "
                        f"{fmt_time(p_all)} | {fmt_ratio(p_all / ours['batch_s'])} | (information) | |")
    oi, pi = ours.get("em_iterations") or [], peer.get("em_iterations") or []
    if oi and pi:
        o_it = sum(ours["fit_runs_s"]) / sum(oi)
        p_it = sum(peer["fit_runs_s"]) / sum(pi)
        rows.insert(1, f"| fit time per EM iteration (all fits) | {fmt_time(o_it)} | {fmt_time(p_it)} | "
                       f"{fmt_ratio(p_it / o_it)} | (information) | |")
    head = ["| | tendon-ik | peer | peer/ours | target | verdict |", "|---|---|---|---|---|---|"]
    return head + rows, checks


def scaling_section(sc):
    out = []
    curves = sc["curves"]
    sizes = sorted({p["rows"] for c in curves for p in c["points"]})
    out.append("| training rows | " + " | ".join(f"{c['learner']} fit | {c['learner']} query" for c in curves) + " |")
    out.append("|---:|" + "---:|---:|" * len(curves))
    for n in sizes:
        cells = []
        for c in curves:
            p = next((p for p in c["points"] if p["rows"] == n), None)
            if p is None:
                cells += ["not run", "not run"]
            else:
                fit = fmt_time(p["fit_s"])
                if p["em_iterations"] and any(p["em_iterations"]):
                    fit += f" ({p['em_iterations'][0]} it)"
                cells += [fit, fmt_time(p["single_query_s"])]
        out.append(f"| {n:,} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("Fitted log-log exponents (least-squares slope of ln time against ln rows):")
    out.append("")
    out.append("| learner | hyperparameters | fit exponent (all sizes) | fit exponent (≥ 10,000 rows) | query exponent | test RMSE at the largest size |")
    out.append("|---|---|---:|---:|---:|---:|")
    for c in curves:
        big = c["fit_exponent_from_10k"]
        out.append(
            f"| {c['learner']} | {c['hyperparameters']} | {c['fit_exponent']:.2f} | "
            f"{'-' if big is None else f'{big:.2f}'} | {c['query_exponent']:.2f} | {c['points'][-1]['test_rmse_mean']:.4f} |"
        )
    return out



def variant_section(title, o, peer, ratio_label, lead):
    """A short section for another configuration of one of our learners."""
    ratio = f"; {ratio_label} = {peer['fit_s'] / o['fit_s']:.2f}x" if peer else ""
    return [
        f"### {title}",
        "",
        f"{lead}Hyperparameters {json.dumps(o['hyperparameters'])}: fit {fmt_time(o['fit_s'])}{ratio}; "
        f"batch {fmt_time(o['batch_s'])}; single query {fmt_time(o['single_query_s'])}; "
        f"test RMSE right {o['rmse'][0]:.5f}, left {o['rmse'][1]:.5f}, mean {o['rmse_mean']:.5f}. {o['notes']}.",
        "",
    ]


def merge_rounds(paths):
    """One side's results from several rounds: each time is the lowest of the
    rounds' medians (the round it came from supplies the per-fit list), every
    other value comes from the first round (the runs are seeded, so RMSE, BIC
    and iteration counts repeat exactly)."""
    rounds = [json.load(open(p)) for p in paths]
    merged = rounds[0]
    for i, learner in enumerate(merged["learners"]):
        same = [r["learners"][i] for r in rounds]
        assert all(l["name"] == learner["name"] for l in same), "rounds list different learners"
        best_fit = min(same, key=lambda l: l["fit_s"])
        learner["fit_runs_all_s"] = [t for l in same for t in l["fit_runs_s"]]
        learner["fit_s"], learner["fit_runs_s"] = best_fit["fit_s"], best_fit["fit_runs_s"]
        learner["batch_s"] = min(l["batch_s"] for l in same)
        if learner.get("batch_all_cores_s"):
            learner["batch_all_cores_s"] = min(l["batch_all_cores_s"] for l in same)
        learner["single_query_s"] = min(l["single_query_s"] for l in same)
    best_sweep = min((r["bic_sweep"] for r in rounds), key=lambda b: b["time_s"])
    merged["bic_sweep"]["time_s"], merged["bic_sweep"]["runs_s"] = best_sweep["time_s"], best_sweep["runs_s"]
    merged["rounds"] = len(rounds)
    return merged


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rust", required=True, nargs="+", help="the Rust side's JSON, one per round")
    ap.add_argument("--peers", required=True, nargs="+", help="the Python side's JSON, one per round")
    ap.add_argument("--rust-single", nargs="*", default=[],
                    help="the Rust side run with RAYON_NUM_THREADS=1, one per round (optional)")
    ap.add_argument("--scaling", required=True)
    ap.add_argument("--run-info", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rust = merge_rounds(args.rust)
    peers = merge_rounds(args.peers)
    single = by_name(merge_rounds(args.rust_single)) if args.rust_single else {}
    sc = json.load(open(args.scaling))
    info = json.load(open(args.run_info))
    m = machine()
    ours, theirs = by_name(rust), by_name(peers)

    md = ["# Benchmarks: tendon-ik against scikit-learn, gmr and hpelm", ""]
    md.append(
        f"Generated by `peers/run_benchmarks.sh` on {info['date']} (wall time of the whole run "
        f"{info.get('wall_s', 0):.0f} s). Every number below comes from that one run; rerun the script to refresh it."
    )
    md.append("")
    md.append("## Machine and versions")
    md.append("")
    md.append(f"- CPU: {m['cpu']}, {m['cores']} logical cores ({m['simd']}); memory {m['memory_gib']:.1f} GiB; Linux {m['kernel']}")
    loads = "; ".join(f"round {i + 1}: Rust {lr}, Python {lp}"
                      for i, (lr, lp) in enumerate(zip(info["load_rust"], info["load_python"])))
    md.append(f"- Load average before each side ({loads}); the machine is shared, so a load above the core count slows both sides")
    md.append(f"- Rust: {m['rustc']}, tendon-ik {rust['crate_version']}, release profile; rayon threads: {rust['rayon_threads']}")
    v = peers["versions"]
    md.append(f"- Python {peers['python']}: numpy {v['numpy']}, scipy {v['scipy']}, scikit-learn {v['scikit-learn']}, "
              f"gmr {v['gmr']}, hpelm {v['hpelm']}, threadpoolctl {v['threadpoolctl']}")
    pools = "; ".join(
        f"{t['internal_api']}{' ' + t['version'] if t['version'] else ''} ({t['prefix']}): "
        f"{t['num_threads']} thread{'' if t['num_threads'] == 1 else 's'}"
        + (f", kernel {t['architecture']}" if t.get("architecture") else "")
        for t in peers["threadpools"]
    )
    md.append(f"- Python thread pools (threadpoolctl, as the peers ran): {pools}")
    b = peers.get("blas_threads", {})
    cal = b.get("calibration_s")
    if cal:
        md.append(
            f"- BLAS threads for the peers were chosen by timing one GaussianMixture(9) fit each way: "
            f"{cal['default_threads']:.2f} s with the libraries' default threads, {cal['one_thread']:.2f} s with one; "
            f"the peers ran with {'one thread' if b['limit'] else 'the default'} (the faster)."
        )
    elif b:
        md.append(f"- BLAS threads for the peers: {b['limit'] or 'library default'} (set by --blas-threads {b['choice']}).")
    md.append(
        f"- OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE in the calling environment: "
        f"{info['openblas_coretype'] or 'unset'} / {info['openblas_l2_size'] or 'unset'}; "
        f"{'unset for the Python side so that current numpy picks its own kernel (an inherited override would pin a kernel chosen for another CPU)' if info['openblas_unset'] else 'left as they were for the Python side'}; "
        f"seen by bench.py: {peers['env']['OPENBLAS_CORETYPE'] or 'unset'} / {peers['env']['OPENBLAS_L2_SIZE'] or 'unset'}"
    )
    md.append("")
    md.append("## Data and method")
    md.append("")
    md.append(
        f"`tendon-ik collect --seed {info['seed']}` (the paper's protocol on the virtual TSM, 20,000 samples), "
        f"split once by `examples/peer_bench.rs split` into {rust['train_rows']:,} training and {rust['test_rows']:,} test rows "
        "(seeded), all five columns min-max scaled to [-1, 1] on the training rows; both sides read those two CSV files "
        f"(bench.py checks that sklearn's `MinMaxScaler(feature_range=(-1, 1))` leaves the training rows unchanged: max change "
        f"{peers['normalisation_check_max_abs']:.1e}). Inputs x, y, z; outputs right, left. RMSE is in those normalised units."
    )
    md.append("")
    r, p = rust["repeats"], peers["repeats"]
    md.append(
        f"- Fit: median wall time over {r['fit']} fits (KNN, ELM) or {r['em_fit']} fits (GMM K = 9) on the Rust side; "
        f"{p['fit']} (KNN, hpelm), {p['em_fit']} (sklearn GaussianMixture) and {p['gmr_fit']} (gmr from_samples) on the Python side. "
        "ELM and GMM fits use seeds 0, 1, 2, ... (numpy's global seed for hpelm, `random_state` for sklearn and gmr) and "
        "their test RMSE is the mean over those fits. The millisecond fits (KNN, ELM) follow one untimed fit on both sides."
    )
    if "accuracy_seeds" in r and "accuracy_seeds" in p:
        md.append(
            f"- GMM accuracy: single EM fits land in local optima whose test RMSE differs by up to a third between seeds, "
            f"so the GMR test RMSE is the mean over more fits than are timed: seeds 0..{r['accuracy_seeds']} on the Rust side "
            f"and for sklearn's GaussianMixture, 0..{p['gmr_accuracy_seeds']} for gmr's own (slower) EM; "
            "the fits beyond the timed ones are untimed."
        )
    if rust["rounds"] > 1 or peers["rounds"] > 1:
        md.append(
            f"- Rounds: each side ran {rust['rounds']} times, alternating (Rust, Python, Rust, ...), and every time "
            "below (fit, batch, single query, BIC sweep) is the lower of the rounds' medians, so a slow phase of this "
            "shared machine lands on one round of one side rather than on the verdict; the fit runs listed are those of "
            "the round reported. Each fit table also lists the fastest single fit of all rounds on each side, for "
            "information: slow phases only ever add time, so it is the closest to each side's undisturbed cost, but "
            "the verdicts stay on the medians."
        )
    md.append("- Batch: median over repeated predictions of all 2,000 test rows in one call (`Regressor::predict_batch`; `predict(X)` in Python).")
    md.append(
        "- Threads: ours spreads the ELM fit, the EM and every batch prediction over rayon's pool (one thread per core); "
        "a single query is one thread. The peers run with their defaults and the BLAS threads chosen above, so "
        "scikit-learn's KNN queries run on one thread (`n_jobs=None`); the KNN table also shows its batch with "
        "`n_jobs` set to the core count, for information."
        + (" Each round also ran the Rust side with `RAYON_NUM_THREADS=1`: the \"fit, ours on one thread\" rows "
           "compare that fit with the same peer fit, since a shared host slows a two-thread fit more than a "
           "one-thread one." if args.rust_single else "")
    )
    md.append(
        f"- Single query: Rust, the median over at least {r['query_passes']} passes of the mean time of one `Regressor::predict_into` call "
        f"over the 2,000 test rows called one at a time (clock read per pass, not per call, because a read costs as much as a KNN query); "
        f"Python, the median of at least {p['single_calls']} single-row `predict` calls, each timed alone. Both sides go on until "
        "0.3 s have passed, so the median spans this machine's slow and fast phases (which last tens of milliseconds) instead of "
        "falling inside one."
    )
    md.append(
        "- Same hyperparameters: the head-to-head GMM uses one EM start (sklearn's default `n_init=1`), max 100 iterations, "
        "tol 1e-3 on the mean log-likelihood, reg_covar 1e-6, k-means initialisation; our library default of 3 restarts is shown beside it. "
        "ELM: 45 sigmoid neurons, compared twice: with hpelm's own solve and ridge (the same algorithm and "
        "hyperparameters, the row the fit target applies to), and with our default, plain least squares to 9 digits, "
        "which costs a second pass over H (its fit ratio for information, like the GMM default's)."
    )
    md.append("")

    md.append("## Summary against the project's speed targets")
    md.append("")
    summary = ["| comparison | row | measured | verdict |", "|---|---|---|---|"]
    sections = []
    for label, o, pname, peer_desc in PAIRS:
        if o not in ours or pname not in theirs:
            continue
        information = OTHER_HYPERPARAMETERS.get(label)
        table, checks = pair_table(ours[o], theirs[pname], information, single.get(o))
        for what, ok, measured, ratio, target in checks:
            shown = information if ok is None else verdict(ok, ratio, target)
            summary.append(f"| {label} | {what} | {measured} | {shown} |")
        sections.append((label, peer_desc, ours[o], theirs[pname], table))
    rs, ps = rust["bic_sweep"], peers["bic_sweep"]
    sweep_ratio = ps["time_s"] / rs["time_s"]
    summary.append(f"| BIC sweep 1..15 | whole sweep | {fmt_ratio(sweep_ratio)} | {verdict(sweep_ratio >= SWEEP_TARGET, sweep_ratio, SWEEP_TARGET)} |")
    md += summary
    md.append("")
    md.append("Ratios are peer time / our time (higher is better for us), and our RMSE / the peer's RMSE (target ≤ 1.05). "
              f"\"marginal\" marks a time ratio within {MARGIN:.0%} of its target: on this shared 2-core machine "
              "while this harness was developed, the same ratio differed between runs by 20% up to 3x "
              "(other jobs share the cores; see the load averages above), so such a verdict can flip on a rerun.")
    md.append("")

    for label, peer_desc, o, pe, table in sections:
        md.append(f"## {label}")
        md.append("")
        md.append(f"Peer: {peer_desc}. Ours: `{o['name']}` with {json.dumps(o['hyperparameters'])}.")
        md.append("")
        md += table
        md.append("")
        md.append(f"- ours: {o['notes']}; fit runs {', '.join(fmt_time(t) for t in o['fit_runs_s'])}")
        md.append(f"- peer: {pe['notes']}; fit runs {', '.join(fmt_time(t) for t in pe['fit_runs_s'])}")
        md.append("")
    variants = [
        ("gmr_restarts3", "gmr_sklearn_em", "Our library default: GMM with 3 EM restarts (best of 3 kept)",
         "sklearn (1 start) / ours (3 restarts)", ""),
    ]
    for key, peer_key, title, ratio_label, lead in variants:
        if key in ours:
            md += variant_section(title, ours[key], theirs.get(peer_key), ratio_label, lead)

    md.append("## BIC sweep over 1 to 15 components")
    md.append("")
    md.append("| | tendon-ik (`sweep_components`, in parallel over k) | sklearn GaussianMixture, k = 1..15 in a loop | peer/ours | target | verdict |")
    md.append("|---|---|---|---|---|---|")
    md.append(f"| whole sweep (fit + BIC on the training rows) | {fmt_time(rs['time_s'])} | {fmt_time(ps['time_s'])} | "
              f"{fmt_ratio(sweep_ratio)} | ≥ {SWEEP_TARGET:g}x | {verdict(sweep_ratio >= SWEEP_TARGET, sweep_ratio, SWEEP_TARGET)} |")
    md.append(f"| component count with the lowest BIC | {rs['best_k']} | {ps['best_k']} | | | |")
    md.append("")
    md.append("| k | " + " | ".join(str(k) for k in range(1, 16)) + " |")
    md.append("|---|" + "---:|" * 15)
    md.append("| BIC, tendon-ik | " + " | ".join(f"{b:.0f}" for b in rs["bic"]) + " |")
    md.append("| BIC, sklearn | " + " | ".join(f"{b:.0f}" for b in ps["bic"]) + " |")
    md.append("| EM iterations, tendon-ik | " + " | ".join(str(i) for i in rs["n_iter"]) + " |")
    md.append("| EM iterations, sklearn | " + " | ".join(str(i) for i in ps["n_iter"]) + " |")
    md.append("")
    md.append(f"Runs: ours {', '.join(fmt_time(t) for t in rs['runs_s'])}; sklearn {', '.join(fmt_time(t) for t in ps['runs_s'])}. "
              "One EM start per k on both sides.")
    md.append("")

    md.append("## Scaling with the training rows")
    md.append("")
    md.append(
        f"`examples/scaling.rs`: one collection of {sc['collected_rows']:,} samples with the paper's protocol on the virtual TSM "
        f"(seed {sc['seed']}, {sc['collect_s']:.0f} s to simulate), {sc['test_rows']:,} rows held out for the queries, each size "
        f"training on the first n rows of the seeded shuffle of the rest. Fit: median of {sc['repeats_up_to_100k']} fits up to "
        f"100,000 rows, one fit above. Query: one `predict_into` call, median over at least {sc['query_passes']} passes of the 2,000 held-out rows (spanning at least 0.3 s). "
        "GMR uses one EM start at every size (\"it\" = EM iterations of that fit, which vary with the data, so its fit time is not a pure function of n)."
    )
    md.append("")
    md += scaling_section(sc)
    md.append("")
    mem = sc["elm_memory"]
    ok = mem["peak_rss_during_fit_mib"] <= mem["limit_mib"]
    md.append(
        f"ELM memory on {mem['rows']:,} training rows (45 neurons): peak resident set during the fit "
        f"{mem['peak_rss_during_fit_mib']:.1f} MiB (VmHWM, reset just before the fit), of which "
        f"{mem['rss_before_fit_mib']:.1f} MiB was already resident (the normalised data); so the fit itself added "
        f"{mem['peak_above_resident_data_mib']:.1f} MiB, where holding H alone would take {mem['h_matrix_if_held_mib']:.0f} MiB. "
        f"Limit 1 GiB: {verdict(ok)}. Fit time {fmt_time(mem['fit_s'])}."
    )
    md.append("")
    md.append("![fit and query time against training rows](docs/figures/scaling.svg)")
    md.append("")
    md += foreign_sections(args.out, md)
    with open(args.out + ".tmp", "w") as f:
        f.write("\n".join(md))
    os.replace(args.out + ".tmp", args.out)


def foreign_sections(path, md):
    """The `## ` sections of the file at `path` that this script does not
    write (another workflow's, such as the measured robots' accuracy), as
    they stand, so that regenerating the speed sections keeps them."""
    if not os.path.exists(path):
        return []
    ours = {line for line in md if line.startswith("## ")}
    kept, keep = [], False
    for line in open(path).read().split("\n"):
        if line.startswith("## "):
            keep = line not in ours
        if keep:
            kept.append(line)
    if kept and kept[-1] != "":
        kept.append("")
    return kept


if __name__ == "__main__":
    main()
