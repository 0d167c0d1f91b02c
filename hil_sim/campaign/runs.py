"""A campaign expanded into runs: each a scenario document, a controller configuration and a
seed, with a stable id; every run is reproducible from the campaign file alone.

Expansion order: the standard's cells, then the base scenarios; for each, every point of the
grid axes (their product, in file order); for each point, ``samples`` draws of the random
axes. A run's seed is derived from the campaign seed, the base, the grid point and the
sample number (SHA-256), never from the order in which runs happen to be executed; the
random axes are drawn from ``random.Random(seed)``, and with random axes the radar's own
seed (``radar.seed``) is the run's seed too, unless an axis sets it. A SUMO traffic base
(``[traffic]``) gets the run's seed as its traffic's seed (``traffic.seed``) unless an axis
sets it: each sample is other traffic.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_sim.campaign.docs import scenario_doc, with_overrides
from hil_sim.campaign.spec import Axis, CampaignError, CampaignSpec, Scalar
from hil_sim.campaign.standards import STANDARDS, Standard
from hil_sim.scenario import Scenario, parse_scenario
from hil_sim.spawn import controller_config
from hil_sim.toml_fields import ScenarioError


@dataclass(frozen=True, slots=True)
class RunSpec:
    index: int
    run_id: str
    grid: str  # the standard's grid ("CCRs") or "" for a base scenario
    cell: str  # the cell's label or the base scenario's name
    cell_index: int  # index in the standard's cells, -1 for a base scenario
    standard: str | None
    params: tuple[tuple[str, Scalar], ...]  # grid axes first, then random axes
    grid_params: tuple[tuple[str, Scalar], ...]  # the grid point alone
    seed: int
    sample: int
    scenario_doc: dict[str, Any]
    controller_doc: dict[str, Any]
    vehicle: str | None = None  # a car profile (name or file); None: the ICD bus

    def scenario(self) -> Scenario:
        return parse_scenario(self.scenario_doc, self.scenario_doc.get("name", self.cell))


def column(prefix: str, key: str) -> str:
    """A column name usable unquoted in SQL: ``p_aebd_algorithm_ttc_brake_s``."""
    return prefix + re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_")


def derive_seed(campaign_seed: int, *parts: object) -> int:
    text = "/".join(str(p) for p in (campaign_seed, *parts))
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "big") & 0x7FFFFFFF


def _draw(axis: Axis, rng: random.Random) -> Scalar:
    if axis.dist == "uniform":
        return rng.uniform(axis.low, axis.high)
    if axis.dist == "randint":
        return rng.randint(int(axis.low), int(axis.high))
    if axis.dist == "choice":
        return rng.choice(axis.values)
    value = rng.gauss(axis.mean, axis.sd)
    return min(max(value, axis.low), axis.high)


def _bases(
    spec: CampaignSpec,
) -> list[tuple[str, str, int, dict[str, Any]]]:
    """(grid, label, cell index, scenario document) of every base of the campaign."""
    out: list[tuple[str, str, int, dict[str, Any]]] = []
    if spec.standard is not None:
        std: Standard = STANDARDS[spec.standard]()
        wanted = set(spec.cells)
        out += [
            (c.grid, c.label, i, c.doc)
            for i, c in enumerate(std.cells)
            if not wanted or c.grid in wanted or c.label in wanted
        ]
    for name in spec.scenarios:
        try:
            label, doc = scenario_doc(name, Path(spec.base_dir))
        except ScenarioError as e:
            raise CampaignError(f"{spec.source}: scenarios: {e}") from None
        out.append(("", label, -1, doc))
    return out


def expand(spec: CampaignSpec) -> list[RunSpec]:
    """Every run of the campaign, validated (a bad override is a one-line CampaignError)."""
    grid_axes = [a for a in spec.axes if not a.random]
    rand_axes = [a for a in spec.axes if a.random]
    sets_seed = any(a.key == "radar.seed" for a in spec.axes)
    sets_traffic_seed = any(a.key == "traffic.seed" for a in spec.axes)
    points = list(itertools.product(*(a.values for a in grid_axes)))
    runs: list[RunSpec] = []
    seen: dict[str, str] = {}
    for grid, label, cell_index, base_doc in _bases(spec):
        for gi, point in enumerate(points):
            for sample in range(spec.samples):
                seed = derive_seed(spec.seed, label, gi, sample)
                rng = random.Random(seed)
                params: dict[str, Scalar] = {
                    a.key: v for a, v in zip(grid_axes, point, strict=True)
                }
                params.update({a.key: _draw(a, rng) for a in rand_axes})
                overrides: dict[str, object] = dict(params)
                if rand_axes and not sets_seed:
                    overrides["radar.seed"] = seed
                if "traffic" in base_doc and not sets_traffic_seed:
                    overrides["traffic.seed"] = seed
                where = f"{label} {json.dumps(params)}" if params else label
                try:
                    doc = with_overrides(base_doc, overrides)
                    sc = parse_scenario(doc, doc.get("name", label))
                except ScenarioError as e:
                    raise CampaignError(f"{spec.source}: {where}: {e}") from None
                ctl = controller_config(sc, spec.aebd, spec.vehicle is None)
                ident: list[object] = [label, params, seed]
                if spec.vehicle is not None:  # ICD runs keep the ids they always had
                    ident.append(spec.vehicle)
                key = json.dumps(ident, sort_keys=True)
                run_id = hashlib.sha256(key.encode()).hexdigest()[:16]
                if run_id in seen:
                    raise CampaignError(
                        f"{spec.source}: {where}: the same run twice (base listed twice?)"
                    )
                seen[run_id] = where
                runs.append(
                    RunSpec(
                        index=len(runs),
                        run_id=run_id,
                        grid=grid,
                        cell=label,
                        cell_index=cell_index,
                        standard=spec.standard if cell_index >= 0 else None,
                        params=tuple(params.items()),
                        grid_params=tuple(zip((a.key for a in grid_axes), point, strict=True)),
                        seed=seed,
                        sample=sample,
                        scenario_doc=doc,
                        controller_doc=ctl,
                        vehicle=spec.vehicle,
                    )
                )
    return runs
