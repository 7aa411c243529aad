"""The campaign SPEC file (TOML), read into frozen, validated models; errors name the file, the
dotted key and the reason, as every config file's do (rps_gcs.config).

    name = "delay_vs_estimate_error"
    base = "../case2.toml"              # relative to this file, or a packaged name (configs/case2.toml)
    seed = 13                           # the campaign seed (scenario seeds: scenarios.py)
    set = ["sim.duration_s=20"]         # fixed overrides, as rps-sim --set
    draws = 1                           # Monte Carlo draws per grid point

    [[axis]]                            # a grid axis: values = [...] or start/stop/num
    key = "total_delay_s"               # a dotted config key, or a helper name (no dot) used by ties
    start = 0.2
    stop = 1.0
    num = 5

    [[axis]]                            # a Monte Carlo axis: drawn per scenario
    key = "uncertainty.delta_lift"
    distribution = "uniform"            # uniform (low, high) | normal (mean, std) | choice (values)
    low = -0.1
    high = 0.1

    [tie]                               # derived keys: arithmetic over axis keys (expr.py)
    "link.uplink_delay_s" = "total_delay_s / 2"

    [plot]                              # rps-sim plot's IAE colour scale (default: 0 to the largest cell)
    iae_vmin = 0.5
    iae_vmax = 0.6

The keys are checked against the base case when the spec is read: every fixed override, every
grid value, each Monte Carlo axis's bounds (a normal draw's tails are checked per scenario: an
out-of-range draw is that scenario's error row) and the ties at the first grid point.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator

from rps_gcs.config import ConfigError, build, load_toml
from rps_gcs.config.model import ConfigModel
from rps_gcs.config.packaged import SIM_PACKAGE, resolve_config
from rps_sim.campaign.expr import MAX_ABS_VALUE, ExprError, Tie

KEY_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$"
RESERVED = ("scenario", "seed", "status", "error")  # the table's own columns
MAX_SCENARIOS = 1_000_000
# Read before the TOML is parsed (a spec of megabytes took long and a lot of memory to parse);
# the largest packaged spec is about 2 KiB, so this leaves a hundred times that.
MAX_SPEC_BYTES = 256 << 10
MAX_GRID_VALUES = 1_000  # values = [...] of one axis: each is checked against the base case, at a cost
FINITE = {"allow_inf_nan": False}  # TOML has inf and nan; no axis bound may be one
Value = bool | int | float | str


class Axis(ConfigModel):
    """One axis: a grid (``values`` or ``start``/``stop``/``num``) or a Monte Carlo distribution."""

    key: str = Field(pattern=KEY_PATTERN, description="a dotted config key (section.key) or a helper name")
    values: list[Value] | None = Field(None, max_length=MAX_GRID_VALUES,
                                       description="grid values; with distribution = 'choice': the choices")
    start: float | None = Field(None, **FINITE)
    stop: float | None = Field(None, **FINITE)
    num: int | None = Field(None, ge=1, le=100_000, description="grid points from start to stop, both included")
    distribution: Literal["uniform", "normal", "choice"] | None = Field(
        None, description="Monte Carlo: drawn per scenario from the scenario's seed")
    low: float | None = Field(None, **FINITE)
    high: float | None = Field(None, **FINITE)
    mean: float | None = Field(None, **FINITE)
    std: float | None = Field(None, ge=0, **FINITE)

    @field_validator("values")
    @classmethod
    def _values_in_range(cls, values):
        """A grid value or choice: a number within +-MAX_ABS_VALUE (not inf, nan or a 4 000-digit
        integer, which broke the ties' arithmetic and formatting), a string of one line's length."""
        for j, v in enumerate(values or ()):
            if isinstance(v, (int, float)) and not isinstance(v, bool) and not -MAX_ABS_VALUE <= v <= MAX_ABS_VALUE:
                raise ValueError(f"values[{j}]: out of range (a finite number of at most {MAX_ABS_VALUE:g} "
                                 "in magnitude)")
            if isinstance(v, str) and len(v) > 500:
                raise ValueError(f"values[{j}]: a string of {len(v)} characters (at most 500)")
        return values

    @property
    def is_grid(self) -> bool:
        return self.distribution is None

    @property
    def is_config_key(self) -> bool:
        return "." in self.key

    def problem(self) -> tuple[str, str] | None:
        """(field, reason) when the axis mixes or misses its form's parameters."""
        given = {f for f in ("values", "start", "stop", "num", "low", "high", "mean", "std")
                 if getattr(self, f) is not None}
        wanted = {None: None, "uniform": {"low", "high"}, "normal": {"mean", "std"}, "choice": {"values"}}
        if self.distribution is None:
            if given == {"values"} or given == {"start", "stop", "num"}:
                return ("values", "must not be empty") if self.values == [] else None
            return ("values", "a grid axis takes values = [...] or start, stop and num"
                              f" (got {', '.join(sorted(given)) or 'none'})")
        need = wanted[self.distribution]
        if given != need:
            field = sorted((need - given) or (given - need))[0]
            return (field, f"distribution = {self.distribution!r} takes {', '.join(sorted(need))}"
                           f" (got {', '.join(sorted(given)) or 'none'})")
        if self.distribution == "uniform" and self.low > self.high:
            return ("high", f"must be >= low ({self.low:g}), got {self.high:g}")
        if self.distribution == "choice" and not self.values:
            return ("values", "must not be empty")
        return None

    def grid_values(self) -> list[Value]:
        """The grid points, numbers as floats when any is a float (one column type)."""
        if self.values is None:
            return [round(float(v), 12) for v in np.linspace(self.start, self.stop, self.num)]
        return _one_type(self.values)

    def draw(self, rng: np.random.Generator) -> Value:
        if self.distribution == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.distribution == "normal":
            return float(rng.normal(self.mean, self.std))
        return _one_type(self.values)[int(rng.integers(len(self.values)))]

    def checked_values(self) -> list[tuple[str, Value]]:
        """(field, value) pairs to check against the base case: the grid, the bounds, the choices."""
        if self.is_grid and self.values is not None:
            return [(f"values[{j}]", v) for j, v in enumerate(self.grid_values())]
        if self.is_grid:
            last = self.num - 1
            return [("start" if j == 0 else "stop" if j == last else f"num (grid point {j})", v)
                    for j, v in enumerate(self.grid_values())]
        if self.distribution == "uniform":
            return [("low", self.low), ("high", self.high)]
        if self.distribution == "normal":
            return [("mean", self.mean)]
        return [(f"values[{j}]", v) for j, v in enumerate(_one_type(self.values))]

    def first_value(self) -> Value:
        return self.checked_values()[0][1]


def _one_type(values: list[Value]) -> list[Value]:
    numeric = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(numeric) == len(values) and any(isinstance(v, float) for v in values):
        return [float(v) for v in values]
    return list(values)


class PlotScales(ConfigModel):
    """[plot]: fixed colour scales of rps-sim plot's heatmaps. Not part of the spec's hash: a new
    scale is drawn from the results already there (rps-sim campaign again rewrites the table's
    metadata, runs nothing, and rps-sim plot reads it)."""

    iae_vmin: float | None = Field(None, ge=0, **FINITE, description="the IAE heatmap's lowest colour [rad s] "
                                   "(default 0)")
    iae_vmax: float | None = Field(None, gt=0, **FINITE, description="the IAE heatmap's highest colour [rad s] "
                                   "(default: the largest cell)")


class CampaignSpec(ConfigModel):
    """A campaign SPEC file (configs/campaigns/*.toml, docs/campaigns.md)."""

    name: str = ""
    description: str = ""
    base: str = Field(min_length=1, description="the case file: relative to this file, or a packaged name")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="the campaign seed (numpy SeedSequence entropy)")
    set: list[str] = Field(default_factory=list, description="fixed overrides, section.key=value as rps-sim --set")
    draws: int = Field(1, ge=1, le=MAX_SCENARIOS, description="Monte Carlo draws per grid point")
    axis: list[Axis] = Field(default_factory=list)
    tie: dict[str, str] = Field(default_factory=dict, description="derived keys: arithmetic over axis keys")
    plot: PlotScales = Field(default_factory=PlotScales, description="the figures' colour scales")


@dataclass(frozen=True)
class LoadedSpec:
    """A validated spec with what it refers to: the base case file and the parsed ties."""

    path: Path
    spec: CampaignSpec
    base_path: Path
    ties: dict[str, Tie]
    spec_hash: str  # sha256 of the normalised spec and the base file's bytes (resume refuses another)

    @property
    def grid_axes(self) -> list[Axis]:
        return [a for a in self.spec.axis if a.is_grid]

    @property
    def mc_axes(self) -> list[Axis]:
        return [a for a in self.spec.axis if not a.is_grid]

    @property
    def scenario_count(self) -> int:
        return math.prod(len(a.grid_values()) for a in self.grid_axes) * self.spec.draws

    def normalised(self) -> dict[str, Any]:
        return self.spec.model_dump(mode="json")


def toml_value(v: Value) -> str:
    """A value as the right-hand side of a ``--set`` override."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v)  # a TOML basic string


def load_spec(path: str | Path, extra_set: list[str] = ()) -> LoadedSpec:
    """Read and check a SPEC file; a ConfigError names the file, the key and the reason.
    ``extra_set`` (rps-sim campaign --set) is appended to the spec's ``set``: part of the spec,
    so of its hash too."""
    path = Path(path)
    _check_size(path)
    table = load_toml(path)
    if extra_set:
        table["set"] = [*table.get("set", []), *extra_set] if isinstance(table.get("set", []), list) else table["set"]
    spec = build(CampaignSpec, table, path)
    for i, axis in enumerate(spec.axis):
        _check_axis_form(path, spec, i, axis)
    ties = _parse_ties(path, spec)
    if (n := math.prod(len(a.grid_values()) for a in spec.axis if a.is_grid) * spec.draws) > MAX_SCENARIOS:
        raise ConfigError(path, "draws", f"{n} scenarios: more than {MAX_SCENARIOS}")
    lo, hi = spec.plot.iae_vmin, spec.plot.iae_vmax
    if lo is not None and hi is not None and not hi > lo:
        raise ConfigError(path, "plot.iae_vmax", f"must be > plot.iae_vmin ({lo:g}), got {hi:g}")
    base = _resolve_base(path, spec.base)
    _check_against_base(path, spec, base, ties)
    digest = hashlib.sha256(json.dumps({"spec": spec.model_dump(mode="json", exclude={"plot"}),
                                        "base_sha256": hashlib.sha256(base.read_bytes()).hexdigest()},
                                       sort_keys=True).encode()).hexdigest()
    return LoadedSpec(path, spec, base, ties, digest)


def _check_size(path: Path) -> None:
    try:
        size = path.stat().st_size
    except OSError:
        return  # load_toml says what is wrong with it
    if size > MAX_SPEC_BYTES:
        raise ConfigError(path, "<file>", f"{size} bytes: a campaign spec may have at most {MAX_SPEC_BYTES} "
                                          "(a grid axis takes start/stop/num, not a long list)")


def _check_axis_form(path: Path, spec: CampaignSpec, i: int, axis: Axis) -> None:
    if (p := axis.problem()) is not None:
        raise ConfigError(path, f"axis[{i}].{p[0]}", p[1])
    earlier = [a.key for a in spec.axis[:i]]
    if axis.key in earlier:
        raise ConfigError(path, f"axis[{i}].key", f"{axis.key!r} is already axis[{earlier.index(axis.key)}]")
    if axis.key in RESERVED:
        raise ConfigError(path, f"axis[{i}].key", f"{axis.key!r} is a column of the table ({', '.join(RESERVED)})")
    if axis.key == "sim.seed":
        raise ConfigError(path, f"axis[{i}].key", "sim.seed is set from each scenario's seed (the spec's seed)")


def _parse_ties(path: Path, spec: CampaignSpec) -> dict[str, Tie]:
    axes = [a.key for a in spec.axis]
    ties = {}
    for key, text in spec.tie.items():
        where = f'tie."{key}"'
        if not _is_dotted_key(key):
            raise ConfigError(path, where, "a tied key must be a dotted config key (section.key)")
        if key in axes or key == "sim.seed":
            raise ConfigError(path, where, f"{key} is {'an axis' if key in axes else 'set from the scenario seed'}")
        try:
            ties[key] = Tie.parse(text)
        except ExprError as exc:
            raise ConfigError(path, where, str(exc)) from None
        if unknown := sorted(ties[key].names - set(axes)):
            raise ConfigError(path, where, f"unknown name {unknown[0]!r} (the axes: {', '.join(axes) or 'none'})")
    return ties


def _is_dotted_key(key: str) -> bool:
    return "." in key and re.fullmatch(KEY_PATTERN, key) is not None


def _resolve_base(path: Path, base: str) -> Path:
    beside = path.parent / base
    found = beside if beside.is_file() else resolve_config(base, SIM_PACKAGE, "case2.toml", "rps-sim campaign")
    if not found.is_file():
        raise ConfigError(path, "base", f"{base!r}: no such case file (next to the spec, here, or packaged)")
    return found.resolve()


def _check_against_base(path: Path, spec: CampaignSpec, base: Path, ties: dict[str, Tie]) -> None:
    from rps_sim.config import load_sim_config

    def fails(overrides: list[str]) -> ConfigError | None:
        try:
            load_sim_config(base, overrides)
        except ConfigError as exc:
            return exc
        return None

    for j, text in enumerate(spec.set):
        if text.partition("=")[0].strip() == "sim.seed":
            raise ConfigError(path, f"set[{j}]", "sim.seed is set from each scenario's seed (the spec's seed)")
        if exc := fails([text]):
            raise ConfigError(path, f"set[{j}]", f"{exc.key}: {exc.reason}")
    for i, axis in enumerate(spec.axis):
        for field, v in axis.checked_values() if axis.is_config_key else ():
            if exc := fails(spec.set + [f"{axis.key}={toml_value(v)}"]):
                raise ConfigError(path, f"axis[{i}].{field}", f"{exc.key}: {exc.reason}")
    env = {a.key: a.first_value() for a in spec.axis}
    for key, tie in ties.items():
        try:
            v = tie.evaluate(env)
        except (ExprError, ZeroDivisionError) as exc:
            raise ConfigError(path, f'tie."{key}"', f"at the first grid point: {exc}") from None
        if exc := fails(spec.set + [f"{key}={toml_value(v)}"]):
            raise ConfigError(path, f'tie."{key}"', f"at the first grid point ({v!r}): {exc.key}: {exc.reason}")
