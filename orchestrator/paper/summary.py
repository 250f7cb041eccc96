"""What ran, in one shape for ``run --json``, ``run FILE.ssp --json`` and ``metrics --json``.

Keys: ``scenario, mode, log, samples, start_time, stop_time, overrides, plant, rmse, max,
paper_case`` (docs/cli.md). ``plant`` is ``{"instance", "model", "swapped"}`` (model: the FMU's modelName) or None
for a system without a plant role; ``rmse``, ``max`` and ``samples`` are None for a system
without plant and trajectory roles (no quality indices).
"""

from __future__ import annotations

import json
from pathlib import Path

from .indices import PAPER_TABLES


def paper_case_of_log(scenario_record: dict) -> int | None:
    """``[report].paper_case`` of a logged run (its ``fuzzyslip.scenario`` metadata record;
    logs of 0.1 kept it in a key of its own)."""
    if "report" in scenario_record:
        return json.loads(scenario_record["report"]).get("paper_case")
    return int(scenario_record["paper_case"]) if scenario_record.get("paper_case") else None


def plant_swapped_in_log(scenario_record: dict) -> bool:
    """Whether the logged run's plant-role instance ran another model than its scenario file named."""
    if "substituted" in scenario_record:
        plant = json.loads(scenario_record.get("roles", "{}")).get("plant")
        return plant in json.loads(scenario_record["substituted"])
    return json.loads(scenario_record.get("plant_swapped", "false"))


PAPER_SPAN = (0.0, 23.0)
KEYS = (
    "scenario",
    "mode",
    "log",
    "samples",
    "start_time",
    "stop_time",
    "overrides",
    "plant",
    "rmse",
    "max",
    "paper_case",
)


def summary(
    scenario: str,
    mode: str,
    log,
    indices: dict | None,
    start_time: float,
    stop_time: float,
    overrides,
    plant: dict | None,
    paper_case: int | None,
) -> dict:
    return {
        "scenario": scenario,
        "mode": mode,
        "log": None if log is None else str(log),
        "samples": None if indices is None else indices["samples"],
        "start_time": start_time,
        "stop_time": stop_time,
        "overrides": {key: value for key, value in overrides},
        "plant": plant,
        "rmse": None if indices is None else indices["rmse"],
        "max": None if indices is None else indices["max"],
        "paper_case": paper_case,
    }


def mode_of(source, fmus: dict) -> str:
    """``fmi-ssp`` for an SSP archive, ``fmi3`` when every FMU was FMI 3.0, else ``fmi``
    (``fmus``: the run's FMU records, from the run or from its log)."""
    if Path(source).suffix == ".ssp":
        return "fmi-ssp"
    versions = {record.get("fmiVersion", "2.0") for record in fmus.values()}
    return "fmi3" if versions == {"3.0"} else "fmi"


def summary_of_run(scenario, mode: str | None, log, indices, fmus: dict | None = None) -> dict:
    """The summary of a run just made (``fmus``: the FMU records of an FMI run, whose mode
    ``None`` takes from them as :func:`summary_of_log` does)."""
    from .scenarios import paper_case, plant_substituted  # a run has loaded them; a log's summary needs neither

    if mode is None:
        mode = mode_of(scenario.source, fmus or {})
    name = scenario.role("plant")
    plant = None
    if name is not None:
        model = (fmus or {}).get(name, {}).get("modelName") or scenario.instances[name].model
        plant = {"instance": name, "model": model, "swapped": plant_substituted(scenario)}
    return summary(
        scenario.name,
        mode,
        log,
        indices,
        scenario.start_time,
        scenario.stop_time,
        scenario.overrides,
        plant,
        paper_case(scenario),
    )


def summary_of_log(path, indices: dict | None, metadata: dict) -> dict:
    """The same summary from a log's metadata (what ``metrics`` prints)."""
    meta = metadata["fuzzyslip.scenario"]
    roles = json.loads(meta.get("roles", "{}"))
    fmus = {k: json.loads(v) for k, v in metadata.get("fuzzyslip.fmus", {}).items()}
    plant = None
    if "plant" in roles:
        name = roles["plant"]
        plant = {"instance": name, "model": fmus.get(name, {}).get("modelName"), "swapped": plant_swapped_in_log(meta)}
    case = paper_case_of_log(meta)
    return summary(
        meta["name"],
        mode_of(meta.get("file", ""), fmus),
        path,
        indices,
        float(meta["start_time"]),
        float(meta["stop_time"]),
        json.loads(meta.get("overrides", "[]")),
        plant,
        case,
    )


def paper_row_reason(info: dict) -> str | None:
    """Why the paper's row is not printed beside this run, or None when it is comparable."""
    if info["paper_case"] not in PAPER_TABLES:
        return "not a paper case"
    reasons = []
    if (info["start_time"], info["stop_time"]) != PAPER_SPAN:
        reasons.append(
            f"it covers t = {info['start_time']:g}..{info['stop_time']:g} s, the paper's run "
            f"{PAPER_SPAN[0]:g}..{PAPER_SPAN[1]:g} s"
        )
    if info["plant"] is not None and info["plant"]["swapped"]:
        reasons.append(f"its plant is swapped ({info['plant']['model']})")
    changed = [key for key in info["overrides"] if key not in ("stop_time",)]
    if changed:
        reasons.append("it overrides " + ", ".join(changed))
    return "; ".join(reasons) or None
