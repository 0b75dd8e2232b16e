"""Battery files (``swarm report BATTERY.toml``): runs declared as blocks of products.

The format is ``docs/report.md``'s. :func:`load_battery` reads a file,
validates every field (a bad one raises :class:`BatteryError`:
``<file>: <field>: <problem>``), and expands each block into its runs, in a
fixed order: scenario (or layout), guider kill, swept values (the last field
fastest), method, seed. Each run carries the labels the report groups by:
its block, its scenario's label (a built-in's name, a file's stem, or
``random <kind>`` for a drawn layout), the case (the layout, the killed
guider), its method and seed, and its swept values.
"""

from __future__ import annotations

import itertools
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeGuard

from swarm_tools.engine import DEFAULT_METHOD, RunSpec

from world_server.scenario import ScenarioError, builtin_names, load_scenario, unknown_field

FORMAT = 1
#: A battery beyond this many runs is a typo in a product, not a plan.
MAX_RUNS = 100_000
#: The parameter a ``guider_kills`` block sweeps, as the report names it.
KILL_PARAM = "guider killed at (s)"

_TOP = ("format", "name", "description", "methods", "seeds", "set", "block")
_BLOCK = ("name", "scenarios", "layouts", "seeds", "methods", "set", "sweep", "guider_kills")
_LAYOUTS = ("seed", "count", "kinds", "mirror")
_SEEDS = ("start", "count")
_METHOD = re.compile(r"[a-z0-9][a-z0-9-]*")


class BatteryError(Exception):
    """A battery file that cannot be run. ``str()`` is the one-line user message."""

    def __init__(self, source: str, field_name: str, problem: str) -> None:
        super().__init__(f"{source}: {field_name}: {problem}")


@dataclass(frozen=True)
class BatteryRun:
    """One run of a battery, with its labels."""

    spec: RunSpec
    block: str
    scenario: str
    """The scenario's label in the tables: a built-in's name, a file's stem,
    ``random <kind>`` for a drawn layout."""
    case: str
    """What makes this run one of several of its group: the layout, the killed guider."""
    params: tuple[tuple[str, object], ...]
    """The swept fields' values (and the kill time), the group's columns."""


@dataclass(frozen=True)
class Battery:
    name: str
    description: str
    source: str
    blocks: tuple[str, ...]
    """Block names, in file order."""
    fixed: Mapping[str, Mapping[str, object]]
    """Each block's fixed overrides (``set``), for its heading."""
    runs: tuple[BatteryRun, ...]


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{faults = {radio_loss = 0.1}}`` and ``{"faults.radio_loss" = 0.1}`` alike."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(_flatten(value, path))
        else:
            out[path] = value
    return out


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, problem: str) -> BatteryError:
        return BatteryError(self.source, where, problem)

    def keys(self, table: Mapping[str, Any], where: str, known: Sequence[str]) -> None:
        unknown = unknown_field(table, where, known)
        if unknown is not None:
            raise self.fail(*unknown)

    def string(self, table: Mapping[str, Any], where: str, key: str,
               default: str | None = None) -> str:
        value = table.get(key, default)
        if value is None:
            raise self.fail(f"{where}{key}", "missing (a string)")
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"{where}{key}", f"expected a non-empty string, got {value!r}")
        return value

    def seeds(self, value: Any, where: str) -> tuple[int | None, ...]:
        if isinstance(value, dict):
            self.keys(value, where, _SEEDS)
            start, count = value.get("start", 0), value.get("count")
            if not _is_int(start) or start < 0 or not _is_int(count) or count < 1:
                raise self.fail(where, "expected { start = S >= 0, count = N >= 1 }")
            return tuple(range(start, start + count))
        if not isinstance(value, list) or not value:
            raise self.fail(where, "expected a non-empty array of seeds or "
                                   "{ start = S, count = N }")
        for s in value:
            if not _is_int(s) or s < 0:
                raise self.fail(where, f"a seed is an integer >= 0, got {s!r}")
        if len(set(value)) != len(value):
            raise self.fail(where, "a seed is listed twice")
        return tuple(value)

    def methods(self, value: Any, where: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not value:
            raise self.fail(where, "expected a non-empty array of method names")
        for m in value:
            if not isinstance(m, str) or not _METHOD.fullmatch(m):
                raise self.fail(where, f"a method is a name like {DEFAULT_METHOD!r}, got {m!r}")
        if len(set(value)) != len(value):
            raise self.fail(where, "a method is listed twice")
        return tuple(value)

    def table(self, value: Any, where: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, "expected a table of dotted field = value")
        return _flatten(value)

    def sweep(self, value: Any, where: str) -> dict[str, list[Any]]:
        fields = self.table(value, where)
        for path, values in fields.items():
            if not isinstance(values, list) or not values:
                raise self.fail(f"{where}.{path}",
                                "expected a non-empty array of the values to try")
        return fields

    def kill_times(self, value: Any, where: str) -> tuple[float, ...]:
        if not isinstance(value, list) or not value:
            raise self.fail(where, "expected a non-empty array of times (s)")
        for t in value:
            if isinstance(t, bool) or not isinstance(t, int | float) or not 0 <= t < 1e6:
                raise self.fail(where, f"a kill time is a number of seconds >= 0, got {t!r}")
        return tuple(float(t) for t in value)


def _is_int(value: Any) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool)


def _scenario_path(name: Any, base: Path, reader: _Reader, where: str) -> str:
    """A built-in's name as it is, a path relative to the battery's directory."""
    if not isinstance(name, str) or not name:
        raise reader.fail(where, f"expected a scenario name or path, got {name!r}")
    path = base / name
    if path.exists():
        return str(path)
    if name in builtin_names():
        return name
    raise reader.fail(where, f"{name!r} is no file (relative to {base}) and not a built-in "
                             f"scenario (built-ins: {', '.join(builtin_names())})")


@dataclass(frozen=True)
class _Case:
    """One scenario of a block, before sweeps, methods and seeds."""

    scenario: str
    text: str | None
    label: str
    case: str
    overrides: Mapping[str, object]
    params: tuple[tuple[str, object], ...] = ()


def _layout_cases(value: Any, where: str, reader: _Reader) -> list[_Case]:
    from swarm_tools.layouts import KINDS, LayoutError, generate, parse_kinds, render

    if not isinstance(value, dict):
        raise reader.fail(where, "expected { seed = S, count = N, kinds = [...], mirror = bool }")
    reader.keys(value, where, _LAYOUTS)
    seed, count = value.get("seed", 0), value.get("count")
    if not _is_int(seed) or seed < 0:
        raise reader.fail(f"{where}.seed", f"expected an integer >= 0, got {seed!r}")
    if not _is_int(count) or not 1 <= count <= 10_000:
        raise reader.fail(f"{where}.count", f"expected an integer from 1 to 10000, got {count!r}")
    mirrored = value.get("mirror", False)
    if not isinstance(mirrored, bool):
        raise reader.fail(f"{where}.mirror", f"expected true or false, got {mirrored!r}")
    try:
        kinds = parse_kinds(value["kinds"]) if "kinds" in value else KINDS
        drawn = generate(seed, count, kinds, mirrored=mirrored)
    except (LayoutError, TypeError) as exc:
        raise reader.fail(f"{where}.kinds", str(exc)) from None
    return [_Case(lay.name, render(lay), f"random {lay.kind}", lay.name, {}) for lay in drawn]


def _file_cases(value: Any, where: str, base: Path, reader: _Reader) -> list[_Case]:
    if not isinstance(value, list) or not value:
        raise reader.fail(where, "expected a non-empty array of scenario names or paths")
    cases = []
    for j, name in enumerate(value):
        path = _scenario_path(name, base, reader, f"{where}[{j}]")
        label = path if path in builtin_names() else Path(path).stem
        cases.append(_Case(path, None, label, label, {}))
    return cases


def _with_kills(cases: list[_Case], times: tuple[float, ...], fixed: Mapping[str, object],
                where: str, reader: _Reader) -> list[_Case]:
    """Every case once per kill time per guider: that guider's controller dies then."""
    from world_server.scenario import load_scenario_text

    out = []
    for c in cases:
        try:
            sc = (load_scenario(c.scenario, overrides=fixed) if c.text is None
                  else load_scenario_text(c.text, c.scenario, fixed))
        except ScenarioError as exc:
            raise reader.fail(where, f"cannot list the guiders: {exc}") from None
        guiders = [r.id for r in sc.robots if r.role == "guider"]
        for t in times:
            for g in guiders:
                kill = [{"robot": g, "at": t}]
                out.append(_Case(c.scenario, c.text, c.label, f"{c.case}, {g} killed",
                                 {**c.overrides, "faults.kill": kill},
                                 (*c.params, (KILL_PARAM, t))))
    return out


def _block_runs(block: Any, i: int, defaults: dict[str, Any], base: Path,
                reader: _Reader) -> tuple[str, dict[str, object], list[BatteryRun]]:
    where = f"block[{i}]"
    if not isinstance(block, dict):
        raise reader.fail(where, "expected a table ([[block]])")
    reader.keys(block, where, _BLOCK)
    name = reader.string(block, f"{where}.", "name")
    if ("scenarios" in block) == ("layouts" in block):
        raise reader.fail(where, "give either scenarios = [...] or layouts = {...}")
    seeds = (reader.seeds(block["seeds"], f"{where}.seeds") if "seeds" in block
             else defaults["seeds"])
    methods = (reader.methods(block["methods"], f"{where}.methods") if "methods" in block
               else defaults["methods"])
    fixed = {**defaults["set"], **reader.table(block.get("set", {}), f"{where}.set")}
    sweep = reader.sweep(block.get("sweep", {}), f"{where}.sweep")
    cases = (_layout_cases(block["layouts"], f"{where}.layouts", reader) if "layouts" in block
             else _file_cases(block["scenarios"], f"{where}.scenarios", base, reader))
    if "guider_kills" in block:
        times = reader.kill_times(block["guider_kills"], f"{where}.guider_kills")
        cases = _with_kills(cases, times, fixed, f"{where}.guider_kills", reader)
    fields = list(sweep)
    runs = []
    for c in cases:
        for combo in itertools.product(*(sweep[f] for f in fields)):
            swept = dict(zip(fields, combo, strict=True))
            for method in methods:
                for seed in seeds:
                    spec = RunSpec(c.scenario, {**fixed, **c.overrides, **swept}, seed=seed,
                                   method=method, text=c.text)
                    runs.append(BatteryRun(spec, name, c.label, c.case,
                                           (*tuple(swept.items()), *c.params)))
    return name, fixed, runs


def load_battery(path: str | Path) -> Battery:
    """Read, validate and expand a battery file."""
    source = str(path)
    reader = _Reader(source)
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise reader.fail("file", f"cannot read it: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise reader.fail("toml", f"not UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise reader.fail("toml", str(exc)) from None
    reader.keys(data, "", _TOP)
    if data.get("format") != FORMAT:
        raise reader.fail("format", f"expected format = {FORMAT}, got {data.get('format')!r}")
    defaults = {
        "seeds": reader.seeds(data["seeds"], "seeds") if "seeds" in data else (None,),
        "methods": (reader.methods(data["methods"], "methods") if "methods" in data
                    else (DEFAULT_METHOD,)),
        "set": reader.table(data.get("set", {}), "set"),
    }
    blocks = data.get("block")
    if not isinstance(blocks, list) or not blocks:
        raise reader.fail("block", "expected at least one [[block]]")
    names: list[str] = []
    fixed: dict[str, Mapping[str, object]] = {}
    runs: list[BatteryRun] = []
    for i, block in enumerate(blocks):
        name, block_fixed, block_runs = _block_runs(block, i, defaults, Path(path).parent,
                                                    reader)
        if name in names:
            raise reader.fail(f"block[{i}].name", f"{name!r} names an earlier block too")
        names.append(name)
        fixed[name] = block_fixed
        runs.extend(block_runs)
        if len(runs) > MAX_RUNS:
            raise reader.fail(f"block[{i}]", f"more than {MAX_RUNS} runs: a product too large")
    return Battery(name=reader.string(data, "", "name"),
                   description=str(data.get("description", "")), source=source,
                   blocks=tuple(names), fixed=fixed, runs=tuple(runs))
