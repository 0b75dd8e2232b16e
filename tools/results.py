"""The report's numbers: rows per run, groups, Wilson intervals, tables, plots.

A *group* is every run of a block with the same scenario label, method and
swept values: its seeds, layouts and killed guiders are its replicates.
Success is the summary's (every object inside the goal before ``max_time``);
the transport time is the simulated time of a successful run; escapes count
runs in which an object escaped; contacts sum robot-obstacle contacts.
Everything but the controller step timing follows from the runs' inputs and
the code, so the tables before the timing section come out the same, to the
byte, on any machine and cluster.
"""

from __future__ import annotations

import json
import math
import re
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_tools.batteryfile import Battery, BatteryRun

#: The standard normal's 97.5 % quantile: two-sided 95 % intervals.
Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927):
    centre (p + z^2 / 2n) / (1 + z^2 / n), half-width
    z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2). Unlike p +- z sqrt(p (1 - p) / n)
    it stays inside [0, 1] and is not empty at 0 or n successes."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got {successes} of {n}")
    p = successes / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z / d * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # at 0 or n successes the bound is 0 or 1 exactly (the formula leaves an ulp)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def report_row(run: BatteryRun, row: dict[str, Any]) -> dict[str, Any]:
    """One run's labels and outcome, as the report keeps it (``rows.json``)."""
    out: dict[str, Any] = {
        "block": run.block, "scenario": run.scenario, "case": run.case,
        "method": run.spec.method, "seed": run.spec.seed, "params": dict(run.params),
        "key": row.get("key"), "status": row["status"],
    }
    if row["status"] != "ran":
        return {**out, "reason": row.get("reason", "")}
    s = row["summary"]
    cpu = [v for v in (s.get("worst_step_cpu_ms") or {}).values() if v is not None]
    wall = [v for v in (s.get("worst_step_ms") or {}).values() if v is not None]
    return {**out, "success": bool(s["success"]), "outcome": s["reason"],
            "time_s": s["sim_time_s"], "escaped": bool(s["escaped"]),
            "contacts": int(s["robot_obstacle_contacts"]),
            "distances": [o["distance_to_goal"] for o in s["objects"]],
            "trajectory_sha256": s["trajectory_sha256"],
            "worst_step_cpu_ms": max(cpu, default=None),
            "worst_step_ms": max(wall, default=None), "wall_s": s.get("wall_time_s")}


@dataclass
class Stats:
    """What a table says about a set of runs."""

    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ran(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "ran"]

    def cells(self) -> list[str]:
        ran = self.ran
        n, ok = len(ran), sum(r["success"] for r in ran)
        times = sorted(r["time_s"] for r in ran if r["success"])
        not_run = len(self.rows) - n
        if n:
            lo, hi = wilson(ok, n)
            rate, ci = f"{100 * ok / n:.0f} %", f"{100 * lo:.0f}-{100 * hi:.0f} %"
        else:
            rate = ci = "-"
        return [str(n), str(ok), rate, ci,
                f"{statistics.median(times):.1f}" if times else "-",
                f"{times[-1]:.1f}" if times else "-",
                str(sum(r["escaped"] for r in ran)), str(sum(r["contacts"] for r in ran)),
                str(len({r["trajectory_sha256"] for r in ran})), str(not_run)]

    def timing(self) -> list[str]:
        cpu = [r["worst_step_cpu_ms"] for r in self.ran if r["worst_step_cpu_ms"] is not None]
        wall = [r["worst_step_ms"] for r in self.ran if r["worst_step_ms"] is not None]
        return [f"{max(cpu):.2f}" if cpu else "-", f"{max(wall):.2f}" if wall else "-"]


STAT_HEAD = ["runs", "ok", "rate", "95 % CI", "median s", "worst s", "escapes", "contacts",
             "distinct", "not run"]


def value_text(value: object) -> str:
    """A swept value as a cell: numbers as written, anything else as JSON."""
    if isinstance(value, str):
        return value
    if isinstance(value, float) and value.is_integer():
        return f"{value:g}"
    return json.dumps(value, separators=(", ", ": "))


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def md_table(head: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(_cell(h) for h in head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in body]
    return lines


def grouped(rows: Iterable[dict[str, Any]], *keys: str) -> dict[tuple[Any, ...], Stats]:
    """Rows by the values of ``keys`` (a row's own field, or ``params.NAME``), in first-seen
    order; a key a row lacks groups it under ``None``."""
    out: dict[tuple[Any, ...], Stats] = {}
    for r in rows:
        k = tuple(json.dumps(_get(r, key), sort_keys=True) for key in keys)
        out.setdefault(k, Stats()).rows.append(r)
    return out


def _get(row: dict[str, Any], key: str) -> Any:
    if key.startswith("params."):
        return row["params"].get(key[len("params."):])
    return row.get(key)


def block_params(rows: Iterable[dict[str, Any]]) -> list[str]:
    """The swept parameters of some rows, in first-seen order."""
    names: list[str] = []
    for r in rows:
        names += [p for p in r["params"] if p not in names]
    return names


def param_values(rows: Sequence[dict[str, Any]], name: str) -> list[Any]:
    """The values a parameter takes, sorted when they are all numbers."""
    seen: list[Any] = []
    for r in rows:
        if name in r["params"] and r["params"][name] not in seen:
            seen.append(r["params"][name])
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in seen):
        return sorted(seen)
    return seen


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "x"


# ---------------------------------------------------------------------------
# Plots

def _figure() -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.8), dpi=110)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def methods_of(rows: Iterable[dict[str, Any]]) -> list[str]:
    out: list[str] = []
    for r in rows:
        if r["method"] not in out:
            out.append(r["method"])
    return out


def plot_success(rows: Sequence[dict[str, Any]], name: str, path: Path) -> Path | None:
    """Success rate with Wilson 95 % bars against one swept parameter, a line per method."""
    from swarm_tools.figures import save_figure

    values = param_values(rows, name)
    numeric = all(isinstance(v, int | float) for v in values)
    fig, ax = _figure()
    methods = methods_of(rows)
    drawn = False
    for mi, method in enumerate(methods):
        xs, ys, lo, hi = [], [], [], []
        for vi, v in enumerate(values):
            ran = [r for r in rows if r["method"] == method and r["status"] == "ran"
                   and name in r["params"] and r["params"][name] == v]
            if not ran:
                continue
            ok = sum(r["success"] for r in ran)
            a, b = wilson(ok, len(ran))
            p = ok / len(ran)
            xs.append(float(v) if numeric else vi + 0.08 * (mi - (len(methods) - 1) / 2))
            ys.append(p)
            lo.append(p - a)
            hi.append(b - p)
        if xs:
            drawn = True
            ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=4, label=method)
    if not drawn:
        return None
    if not numeric:
        ax.set_xticks(range(len(values)), [value_text(v) for v in values])
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(name)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.grid(alpha=0.3)
    ax.legend(title="method")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_times(rows: Sequence[dict[str, Any]], blocks: Sequence[str], path: Path) -> Path | None:
    """Transport times of successful runs, a box per block and method."""
    from swarm_tools.figures import save_figure

    methods = methods_of(rows)
    fig, ax = _figure()
    colours = [f"C{i}" for i in range(len(methods))]
    ticks, labels = [], []
    for bi, block in enumerate(blocks):
        for mi, method in enumerate(methods):
            times = [r["time_s"] for r in rows if r["block"] == block and r["method"] == method
                     and r["status"] == "ran" and r["success"]]
            if not times:
                continue
            pos = bi * (len(methods) + 1) + mi
            box = ax.boxplot([times], positions=[pos], widths=0.7, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(colours[mi])
                patch.set_alpha(0.6)
        ticks.append(bi * (len(methods) + 1) + (len(methods) - 1) / 2)
        labels.append(block)
    if not any(r["status"] == "ran" and r["success"] for r in rows):
        return None
    ax.set_xticks(ticks, labels, rotation=20, ha="right")
    ax.set_ylabel("transport time of a success, simulated s")
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color=c, alpha=0.6, label=m) for c, m in zip(colours, methods,
                                                                          strict=True)],
              title="method")
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save_figure(fig, path)


# ---------------------------------------------------------------------------
# The page

_LEGEND = (
    "Success: every object inside the goal before the run's `max_time`; **rate** with its "
    "Wilson 95 % score interval; **median s** and **worst s**: transport times of the "
    "successful runs, simulated seconds; **escapes**: runs in which an object escaped; "
    "**contacts**: robot-obstacle contacts, summed; **distinct**: distinct trajectories "
    "(without sensor noise or radio loss a seed draws nothing, so such runs repeat one "
    "another and count as one); **not run**: invalid or failed runs, listed at the end.")
#: Failed cases listed under a block's table, at most.
SHOW_FAILED = 12


def _header(battery: Battery, rows: Sequence[dict[str, Any]], command: str,
            code: str) -> list[str]:
    out = [f"# Results: {battery.name}", ""]
    if battery.description:
        out += [battery.description + ".", ""]
    out += [f"Written by `{command}` from {len(rows)} runs (code version `{code}`); do not "
            "edit by hand, run the command again. " + _LEGEND, ""]
    return out


def _block_section(battery: Battery, block: str, rows: list[dict[str, Any]]) -> list[str]:
    params = block_params(rows)
    out = [f"## {block}", ""]
    fixed = battery.fixed.get(block) or {}
    if fixed:
        out += ["With " + ", ".join(f"`{k} = {value_text(v)}`" for k, v in fixed.items())
                + ".", ""]
    keys = ["scenario", *(f"params.{p}" for p in params), "method"]
    body = []
    for _, st in grouped(rows, *keys).items():
        first = st.rows[0]
        labels = [first["scenario"], *(value_text(first["params"].get(p, "-")) for p in params),
                  first["method"]]
        body.append(labels + st.cells())
    out += md_table(["scenario", *params, "method", *STAT_HEAD], body)
    failed = [r for r in rows if r["status"] == "ran" and not r["success"]]
    if failed:
        out += ["", f"Not successful ({len(failed)}):"]
        for r in failed[:SHOW_FAILED]:
            where = ", ".join([r["case"], f"seed {r['seed']}", r["method"],
                               *(f"{k} = {value_text(v)}" for k, v in r["params"].items())])
            dist = ", ".join("-" if d is None else f"{d:.2f}" for d in r["distances"])
            out.append(f"- {where}: {r['outcome']} (to goal: {dist} m)")
        if len(failed) > SHOW_FAILED:
            out.append(f"- and {len(failed) - SHOW_FAILED} more (`rows.json`)")
    return out + [""]


def _param_section(rows: Sequence[dict[str, Any]], figures: dict[str, str]) -> list[str]:
    out: list[str] = []
    for name in block_params(rows):
        with_it = [r for r in rows if name in r["params"]]
        out += [f"### {name}", ""]
        body = []
        for v in param_values(with_it, name):
            for method in methods_of(with_it):
                st = Stats([r for r in with_it if r["params"][name] == v
                            and r["method"] == method])
                if st.rows:
                    body.append([value_text(v), method, *st.cells()])
        out += md_table([name, "method", *STAT_HEAD], body) + [""]
        if name in figures:
            out += [f"![success rate against {name}]({figures[name]})", ""]
    return (["## Success against each swept parameter", "",
             "Over every block that sweeps it.", ""] + out) if out else []


def _not_run_section(rows: Sequence[dict[str, Any]]) -> list[str]:
    bad = [r for r in rows if r["status"] != "ran"]
    if not bad:
        return []
    out = ["## Runs that did not run", ""]
    for r in bad:
        out.append(f"- {r['block']}: {r['case']}, seed {r['seed']}, {r['method']}: "
                   f"{r['status']}: {r['reason']}")
    return out + [""]


TIMING_HEADING = "## Controller step timing (machine-dependent)"


def _timing_section(rows: Sequence[dict[str, Any]]) -> list[str]:
    body = []
    for _, st in grouped(rows, "block", "scenario", "method").items():
        first = st.rows[0]
        body.append([first["block"], first["scenario"], first["method"], *st.timing()])
    return [TIMING_HEADING, "",
            "The slowest single controller step of any robot in the group, in the step's own "
            "CPU time and in wall time, ms (the period is the scenario's `dt`, 50 ms by "
            "default). Unlike everything above it depends on the machine, its load and, for "
            "cached runs, on when they ran.", "",
            *md_table(["block", "scenario", "method", "worst step CPU ms", "worst step ms"],
                      body), ""]


def results_markdown(battery: Battery, rows: list[dict[str, Any]], command: str, code: str,
                     figures: dict[str, str]) -> str:
    """``results.md``: ``figures`` maps a parameter (and ``"times"``) to its picture's link."""
    out = _header(battery, rows, command, code)
    out += ["## By method", "", *md_table(
        ["method", *STAT_HEAD],
        ([st.rows[0]["method"], *st.cells()] for st in grouped(rows, "method").values())), ""]
    out += ["## By block", "", *md_table(
        ["block", "method", *STAT_HEAD],
        ([st.rows[0]["block"], st.rows[0]["method"], *st.cells()]
         for st in grouped(rows, "block", "method").values())), ""]
    for block in battery.blocks:
        out += _block_section(battery, block, [r for r in rows if r["block"] == block])
    out += _param_section(rows, figures)
    if "times" in figures:
        out += ["## Transport times", "",
                f"![transport times of the successful runs]({figures['times']})", ""]
    out += _not_run_section(rows)
    out += _timing_section(rows)
    return "\n".join(out)
