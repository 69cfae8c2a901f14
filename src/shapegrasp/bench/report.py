"""The benchmark report: methods x metrics tables and plots from ``results.jsonl``.

``write_report(records, out)`` writes ``OUT/report.md`` and, beside it,
``ratio_by_method.png`` (final / initial global MSE per method, one box per
method, log scale) and ``success_by_family.png`` (success rate per method
and target family). ``bench_command(records, out)`` is the command line
the report shows, with the settings the trials record (:func:`run_settings`),
not the last invocation's: a resumed run's report says how its trials ran.

Aggregates
----------
* ``success``: final global MSE <= 0.5 x initial (:data:`SUCCESS_RATIO`),
  over every trial (crashes and ``no_grasp`` count as failures);
* ``ratio``: median of final / initial global MSE; a ``no_grasp`` trial
  leaves the object as it was (ratio 1), a crash has none;
* IoU, Chamfer (mm), drift (px), |rotation| (deg), selection (ms): medians
  over the trials that ran the loop;
* converge time: median over the converged trials;
* ``found``: fraction of reachable-target trials whose grasp is the hidden
  one (every finger direction within :data:`FOUND_TOLERANCE_DEG`, any
  labelling).
"""

import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_path
from .trial import ERROR_WINDOW_MM, FOUND_TOLERANCE_DEG, MAX_REGRASPS, METHODS, REGRASP_ON, SUCCESS_RATIO

__all__ = ["aggregate", "write_report", "markdown_table", "run_settings", "bench_command", "RunSettings"]

COLUMNS = (
    ("trials", "trials"), ("success", "success"), ("ratio", "MSE ratio"), ("iou", "IoU"),
    ("chamfer_mm", "Chamfer mm"), ("converged", "converged"), ("converge_s", "converge s"),
    ("drift_px", "drift px"), ("rotation_deg", "rot deg"), ("selection_ms", "select ms"),
    ("found", "found (a)"), ("no_grasp", "no grasp"), ("unstable", "unstable"), ("crashed", "crashed"),
)


def _median(values):
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def aggregate(records):
    """One row of aggregates for a list of records (see the module docstring)."""
    ran = [r for r in records if r.get("stop_reason") not in ("no_grasp", "crashed")]
    reach = [r for r in records if r.get("target_family") == "reachable"]
    n = len(records)

    def frac(pred, rows):
        return sum(1 for r in rows if pred(r)) / len(rows) if rows else None

    return {
        "trials": n,
        "success": frac(lambda r: r.get("success"), records),
        "ratio": _median([r.get("mse_ratio") for r in records]),
        "iou": _median([r.get("final_iou") for r in ran]),
        "chamfer_mm": _median([r.get("final_chamfer_mm") for r in ran]),
        "converged": frac(lambda r: r.get("stop_reason") == "converged", records),
        "converge_s": _median([r.get("converge_time_s") for r in ran]),
        "drift_px": _median([r.get("final_drift_px") for r in ran]),
        "rotation_deg": _median([abs(r["final_rotation_deg"]) if r.get("final_rotation_deg") is not None else None
                                 for r in ran]),
        "selection_ms": _median([r.get("selection_ms") for r in ran]),
        "found": frac(lambda r: r.get("found_hidden"), reach),
        "no_grasp": sum(1 for r in records if r.get("stop_reason") == "no_grasp"),
        "unstable": sum(1 for r in records if r.get("stop_reason") == "unstable"),
        "crashed": sum(1 for r in records if r.get("stop_reason") == "crashed"),
    }


@dataclass(frozen=True)
class RunSettings:
    """How a set of trials ran, from their records: each setting's distinct values, sorted.

    ``durations`` holds ``None`` for trials that do not record their duration
    (results written before records carried it).
    """

    tasks: int
    methods: tuple
    seeds: tuple
    backends: tuple
    durations: tuple
    max_regrasps: tuple = (MAX_REGRASPS,)
    regrasp_on: tuple = (REGRASP_ON,)
    error_window_mm: tuple = (ERROR_WINDOW_MM,)

    def mixed(self):
        """The names of the settings with more than one value."""
        return [name for name in ("seeds", "backends", "durations", "max_regrasps", "regrasp_on", "error_window_mm")
                if len(getattr(self, name)) > 1]


def _distinct(records, name, before=None):
    values = {r.get(name, before) for r in records}
    return tuple(sorted(values - {None})) + ((None,) if None in values else ())


def run_settings(records):
    """The :class:`RunSettings` of a list of records."""
    return RunSettings(tasks=len({r["task"] for r in records}), methods=tuple(_methods(records)),
                       seeds=_distinct(records, "seed"), backends=_distinct(records, "backend"),
                       durations=_distinct(records, "duration"), max_regrasps=_distinct(records, "max_regrasps"),
                       regrasp_on=_distinct(records, "regrasp_on", REGRASP_ON),  # (unrecorded: the only rule then)
                       error_window_mm=_distinct(records, "error_window_mm", ERROR_WINDOW_MM))


def _values(values):
    """One setting's values on a command line: ``a|b`` when they differ, ``?`` for unrecorded."""
    return "|".join("?" if v is None else f"{v:g}" if isinstance(v, float) else str(v) for v in values) or "?"


def bench_command(records, out, options=""):
    """The ``shapegrasp bench`` command line of the records' settings; `options`: the executor's (workers)."""
    s = run_settings(records)
    return " ".join(filter(None, [
        f"shapegrasp bench --tasks {s.tasks} --methods {','.join(s.methods)} --seed {_values(s.seeds)}",
        f"--backend {_values(s.backends)} --duration {_values(s.durations)}",
        "" if s.max_regrasps == (MAX_REGRASPS,) else f"--max-regrasps {_values(s.max_regrasps)}",
        "" if s.regrasp_on == (REGRASP_ON,) else f"--regrasp-on {_values(s.regrasp_on)}",
        "" if s.error_window_mm == (ERROR_WINDOW_MM,) else f"--error-window-mm {_values(s.error_window_mm)}", options,
        f"--out {shlex.quote(str(out))}"]))


def _settings_note(records):
    """A warning line when the trials ran with different or unrecorded settings, else None."""
    s = run_settings(records)
    unknown = sum(1 for r in records if r.get("duration") is None)
    label = {"seeds": "seed", "backends": "backend", "durations": "duration"}
    notes = [f"{label.get(name, name)} {_values(getattr(s, name))}" for name in s.mixed()]
    text = []
    if notes:
        text.append("the trials ran with different settings (" + "; ".join(notes) + "): their numbers are not "
                    "comparable")
    if unknown:
        text.append(f"{unknown} of {len(records)} trials do not record their duration (written by an older "
                    "shapegrasp): '?' on the command line")
    return ("**Note:** " + "; ".join(text) + ".") if text else None


def _fmt(key, value):
    if value is None:
        return "-"
    if key in ("success", "converged", "found"):
        return f"{100 * value:.0f}%"
    if key in ("trials", "no_grasp", "unstable", "crashed"):
        return str(int(value))
    if key in ("ratio", "iou"):
        return f"{value:.2f}"
    return f"{value:.1f}"


def _methods(records):
    present = {r["method"] for r in records}
    return [m for m in METHODS if m in present] + sorted(present - set(METHODS))


def markdown_table(records, by="method"):
    """Methods (or another field) x metrics as a Markdown table."""
    groups = _methods(records) if by == "method" else sorted({r[by] for r in records})
    lines = ["| " + by + " | " + " | ".join(title for _, title in COLUMNS) + " |",
             "|---" * (len(COLUMNS) + 1) + "|"]
    for g in groups:
        row = aggregate([r for r in records if r[by] == g])
        lines.append(f"| {g} | " + " | ".join(_fmt(k, row[k]) for k, _ in COLUMNS) + " |")
    return "\n".join(lines)


def _plots(records, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting import save_figure

    methods = _methods(records)
    fig, ax = plt.subplots(figsize=(7, 4))
    data = [[r["mse_ratio"] for r in records if r["method"] == m and r.get("mse_ratio")] or [np.nan]
            for m in methods]
    ax.boxplot(data, tick_labels=methods, showfliers=True)
    ax.axhline(SUCCESS_RATIO, color="tab:green", ls="--", lw=1, label=f"success (ratio {SUCCESS_RATIO:g})")
    ax.axhline(1.0, color="grey", ls=":", lw=1, label="unchanged")
    ax.set_yscale("log")
    ax.set_ylabel("final / initial global MSE")
    ax.set_title("Global error after shaping, per method")
    ax.legend(loc="upper left", fontsize=8)
    save_figure(fig, out / "ratio_by_method.png")

    families = sorted({r["target_family"] for r in records})
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / max(len(families), 1)
    x = np.arange(len(methods))
    for i, fam in enumerate(families):
        rates = [aggregate([r for r in records if r["method"] == m and r["target_family"] == fam])["success"] or 0.0
                 for m in methods]
        ax.bar(x + (i - (len(families) - 1) / 2) * width, 100 * np.array(rates), width, label=fam)
    ax.set_xticks(x, methods)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title("Success (final MSE <= half the initial) by target family")
    ax.legend(fontsize=8)
    save_figure(fig, out / "success_by_family.png")


def write_report(records, out, command=None, plots=True):
    """Write ``OUT/report.md`` (and its plots); returns its path."""
    out = Path(out)
    seconds = [r["wall_seconds"] for r in records if r.get("wall_seconds") is not None]
    text = ["# Shaping benchmark", ""]
    if command:
        text += [f"Command: `{command}`", ""]
    note = _settings_note(records)
    if note:
        text += [note, ""]
    tasks = {r["task"] for r in records}
    backends = sorted({r.get("backend", "?") for r in records})
    rtf = [r["real_time_factor"] for r in records if r.get("real_time_factor")]
    text += [f"{len(records)} trials, {len(tasks)} tasks, back end {', '.join(backends)}; "
             f"median wall time a trial {np.median(seconds) if seconds else 0:.2f} s "
             f"(total {sum(seconds):.0f} s of worker time); real-time factor of a worker's loop: median "
             f"{np.median(rtf) if rtf else 0:.2f}x (range {min(rtf, default=0):.2f}-{max(rtf, default=0):.2f}).", "",
             f"Success: final global MSE <= {SUCCESS_RATIO:g} x initial. 'found (a)': on reachable targets, every "
             f"finger direction within {FOUND_TOLERANCE_DEG:g} deg of the hidden grasp's. MSE ratio: the median "
             "final/initial over all trials (a trial with no grasp leaves the object as it was: 1); IoU, Chamfer, "
             "drift and rotation: medians over the trials that ran the loop; see `shapegrasp.bench.report`.", "",
             "## Methods", "", markdown_table(records), ""]
    swept = [r for r in records if r.get("sweep_chamfer_px") is not None]
    if swept:
        text += [f"Sweep mode: the projected contour against the rendered camera, on {len(swept)} trials: Chamfer "
                 f"mean {np.mean([r['sweep_chamfer_px'] for r in swept]):.2f} px (worst trial "
                 f"{max(r['sweep_chamfer_px'] for r in swept):.2f} px), IoU at least "
                 f"{min(r['sweep_iou_min'] for r in swept):.3f}.", ""]
    for fam in sorted({r["target_family"] for r in records}):
        text += [f"## Target family: {fam}", "", markdown_table([r for r in records if r["target_family"] == fam]),
                 ""]
    text += ["## Object families (all methods)", "", markdown_table(records, by="object_family"), ""]
    reasons = {}
    for r in records:
        reasons.setdefault(r["method"], {}).setdefault(r["stop_reason"], 0)
        reasons[r["method"]][r["stop_reason"]] += 1
    text += ["## Stop reasons", ""]
    for m in _methods(records):
        text.append(f"- {m}: " + ", ".join(f"{k} {v}" for k, v in sorted(reasons[m].items())))
    text.append("")
    if plots and records:
        _plots(records, out)
        text += ["## Plots", "", "![ratio](ratio_by_method.png)", "", "![success](success_by_family.png)", ""]
    path = out / "report.md"
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(text))
    return path
