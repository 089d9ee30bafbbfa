"""Sweep specs into cases: a folder of scenario files, a generator with its seeds, or a base scenario with a grid.

Every case has an identity, its name plus a hash of its scenario mapping, so that a re-run can tell
the cases already solved from those that are new or changed.
"""
from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import os
import re
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modelgen.errors import ScenarioError
from modelgen.scenarios import generators
from modelgen.trajectory.scenario import parse, resolve

SCENARIO_SUFFIXES = (".toml", ".json")


@dataclass(frozen=True)
class Case:
    """One scenario of a sweep: its name, raw mapping (None when unreadable) and where it came from.

    ``parameters`` are the values that vary over the sweep (generator parameters, grid fields) and
    the number of vehicles; ``error`` says why the case cannot run; ``digest`` hashes its content.
    """

    name: str
    raw: dict[str, Any] | None
    source: str
    parameters: dict[str, Any]
    digest: str
    error: str | None = None

    @property
    def identity(self) -> str:
        return f"{self.name}-{self.digest}"


def load_cases(spec: str | os.PathLike) -> list[Case]:
    """The cases of a spec: a folder of scenario files, or a sweep file (``[generator]`` or ``base`` + ``[grid]``)."""
    path = Path(spec)
    if path.is_dir():
        cases = _folder_cases(path)
    else:
        table = _read(path)
        unknown = set(table) - {"generator", "base", "grid"}
        if unknown:
            raise ScenarioError(f"{path}: unknown field(s) {', '.join(sorted(unknown))} (known: generator, base, grid)")
        grid = _grid(path, table.get("grid", {}))
        if ("generator" in table) == ("base" in table):
            raise ScenarioError(f"{path}: a sweep file has either a [generator] table or a base scenario")
        bases = _generator_cases(path, table["generator"]) if "generator" in table else [_base_case(path, table["base"])]
        cases = [case for base in bases for case in _grid_cases(base, grid)]
    names = Counter(case.name for case in cases)
    twice = sorted(name for name, count in names.items() if count > 1)
    if twice:
        raise ScenarioError(f"{path}: case names must be unique; repeated: {', '.join(twice[:5])}")
    return [_validated(case) for case in cases]


def _read(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
        return json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from exc


def _folder_cases(folder: Path) -> list[Case]:
    files = sorted(p for p in folder.iterdir() if p.suffix in SCENARIO_SUFFIXES and p.is_file())
    if not files:
        raise ScenarioError(f"{folder}: no scenario files (*.toml, *.json)")
    cases = []
    for file in files:
        name = _safe_name(file.stem)
        try:
            raw = _read(file)
        except ScenarioError as exc:
            digest = hashlib.sha256(file.read_bytes()).hexdigest()[:12]
            cases.append(Case(name, None, str(file), {}, digest, str(exc)))
            continue
        cases.append(_case(name, raw, str(file), {}))
    return cases


def _generator_cases(path: Path, table: Any) -> list[Case]:
    """One case per combination of the generator's seeds and list-valued parameters."""
    if not isinstance(table, dict) or "kind" not in table:
        raise ScenarioError(f"{path}: generator: must be a table with a kind ({', '.join(generators.GENERATORS)})")
    kind = table["kind"]
    if kind not in generators.GENERATORS:
        raise ScenarioError(f"{path}: generator.kind: unknown generator {kind!r}; known: "
                            f"{', '.join(sorted(generators.GENERATORS))}")
    _check_parameters(path, kind, [key for key in table if key != "kind"])
    params = {("seed" if key == "seeds" else key): _values(path, f"generator.{key}", value, scalar=key != "seeds")
              for key, value in table.items() if key != "kind"}
    varying = [key for key, values in params.items() if len(values) > 1 and key != "seed"]
    cases = []
    for combination in itertools.product(*params.values()):
        chosen = dict(zip(params, combination))
        source = f"{kind}({', '.join(f'{key}={value!r}' for key, value in chosen.items())})"
        try:
            raw = generators.generate(kind, **chosen)
        except (ScenarioError, ValueError) as exc:
            name = _safe_name("_".join([kind, *(_label(key, value) for key, value in chosen.items())]))
            digest = _digest({"kind": kind, **chosen})
            cases.append(Case(name, None, source, {"kind": kind, **chosen}, digest, f"{source}: {exc}"))
            continue
        name = _safe_name("_".join([raw["name"], *(_label(key, chosen[key]) for key in varying)]))
        cases.append(_case(name, raw, source, {"kind": kind, **chosen}))
    return cases


def _check_parameters(path: Path, kind: str, keys: list[str]) -> None:
    """Unknown and missing generator parameters are the sweep file's error, before any case is made
    (the sweep file names the seed parameter ``seeds``, a list)."""
    signature = inspect.signature(generators.GENERATORS[kind]).parameters
    known = {("seeds" if name == "seed" else name): parameter for name, parameter in signature.items()}
    listing = ", ".join(known)
    unknown = [key for key in keys if key not in known]
    if unknown:
        raise ScenarioError(f"{path}: generator.{unknown[0]}: generator {kind!r} has no parameter {unknown[0]!r}; "
                            f"its parameters: {listing}")
    missing = [key for key, parameter in known.items() if parameter.default is inspect.Parameter.empty
               and key not in keys]
    if missing:
        raise ScenarioError(f"{path}: generator: generator {kind!r} needs {', '.join(missing)} "
                            f"(its parameters: {listing})")


def _base_case(path: Path, base: Any) -> Case:
    if not isinstance(base, str):
        raise ScenarioError(f"{path}: base: must be a bundled scenario's name or a path, got {base!r}")
    beside = path.parent / base
    file = beside if beside.suffix in SCENARIO_SUFFIXES and beside.is_file() else resolve(base)
    raw = _read(file)
    return _case(_safe_name(str(raw.get("name") or file.stem)), raw, str(file), {})


def _grid(path: Path, grid: Any) -> dict[str, list[Any]]:
    if not isinstance(grid, dict):
        raise ScenarioError(f"{path}: grid: must be a table of field path = [values]")
    return {key: _values(path, f"grid.{key!r}", value, scalar=False) for key, value in grid.items()}


def _values(path: Path, where: str, value: Any, scalar: bool) -> list[Any]:
    """A list, a range table ``{start, stop[, step]}``, or (where allowed) one value."""
    if isinstance(value, list):
        if not value:
            raise ScenarioError(f"{path}: {where}: the list of values is empty")
        return value
    if isinstance(value, dict) and set(value) <= {"start", "stop", "step"} and {"start", "stop"} <= set(value):
        bounds = [value["start"], value["stop"], value.get("step", 1)]
        if not all(isinstance(b, int) and not isinstance(b, bool) for b in bounds) or bounds[2] == 0:
            raise ScenarioError(f"{path}: {where}: a range needs integers start, stop and a non-zero step")
        return list(range(*bounds))
    if scalar:
        return [value]
    raise ScenarioError(f"{path}: {where}: must be a list of values or a range {{start = .., stop = ..}}")


def _grid_cases(base: Case, grid: dict[str, list[Any]]) -> list[Case]:
    """The product of the grid's lists applied to ``base``'s raw mapping (``base`` itself without a grid)."""
    if not grid or base.raw is None:
        return [base]
    varying = [key for key, values in grid.items() if len(values) > 1]
    cases = []
    for combination in itertools.product(*grid.values()):
        chosen = dict(zip(grid, combination))
        raw = json.loads(json.dumps(base.raw))
        try:
            for key, value in chosen.items():
                _assign(raw, key, value)
        except ScenarioError as exc:
            return [Case(base.name, None, base.source, base.parameters, base.digest, f"{base.source}: {exc}")]
        name = _safe_name("_".join([base.name, *(_label(key, chosen[key]) for key in varying)]))
        source = f"{base.source} with " + ", ".join(f"{key}={value!r}" for key, value in chosen.items())
        cases.append(_case(name, raw, source, {**base.parameters, **chosen}))
    return cases


def _assign(raw: dict[str, Any], path: str, value: Any) -> None:
    """Set the dotted field ``path`` (list indices as numbers) of a raw scenario mapping."""
    parts = path.split(".")
    node: Any = raw
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            key: Any = int(part)
        elif isinstance(node, dict):
            key = part
        else:
            raise ScenarioError(f"grid field {path!r}: {'.'.join(parts[:depth]) or 'the scenario'} is not a table")
        if last:
            node[key] = value
        else:
            if isinstance(node, dict) and key not in node:
                node[key] = {}
            node = node[key]


def _case(name: str, raw: dict[str, Any], source: str, parameters: dict[str, Any]) -> Case:
    raw = {**raw, "name": name}
    vehicles = raw.get("vehicles")
    count = len(vehicles) if isinstance(vehicles, list) else None
    return Case(name, raw, source, {**parameters, "vehicles": count}, _digest(raw))


def _validated(case: Case) -> Case:
    """The case, with the validation error of its scenario mapping when there is one."""
    if case.error is None:
        try:
            parse(case.raw, case.source, case.name)
        except ScenarioError as exc:
            return Case(case.name, case.raw, case.source, case.parameters, case.digest, str(exc))
    return case


def _digest(content: Any) -> str:
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _label(key: str, value: Any) -> str:
    return f"{key.split('.')[-1]}_{value}"


def _safe_name(text: str) -> str:
    """A scenario name (letters, digits, underscores; not starting with a digit)."""
    name = re.sub(r"\W", "_", text)
    return name if re.match(r"[A-Za-z_]", name) else f"case_{name}"
