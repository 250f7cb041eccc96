"""``fuzzyslip compare-plants``: one scenario with several plants, side by side.

Each plant (one of our models, an FMU file, or an FMU with a plant map) runs the same
scenario as FMI co-simulation in its own process; the quality indices are read back from
each run's log, and one table, one overlay figure (paths and tracking errors) and a
markdown summary are written.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.parallel import map_in_processes
from ..cosim.scenario import MapEntry
from ..models.build import build_fmus
from ..models.catalogue import MODEL_NAMES
from ..paper.indices import ERROR_NAMES
from ..paper.scenarios import load_scenario, with_plant


@dataclass(frozen=True)
class PlantChoice:
    """``MODEL``, ``FILE.fmu`` or ``FILE.fmu,OURS=THEIRS[:UNIT],...`` as given on the command line."""

    text: str
    plant: str
    plant_map: tuple
    label: str

    @classmethod
    def parse(cls, text: str) -> PlantChoice:
        plant, *entries = [part.strip() for part in text.split(",")]
        if not plant.endswith(".fmu") and plant not in MODEL_NAMES:
            raise FuzzyslipError(
                f"plant {text!r}: neither an FMU file (.fmu) nor one of our models ({', '.join(MODEL_NAMES)})"
            )
        if plant.endswith(".fmu") and not Path(plant).is_file():
            raise FuzzyslipError(f"plant {text!r}: FMU file not found: {plant}")
        if entries and not plant.endswith(".fmu"):
            raise FuzzyslipError(f"plant {text!r}: a plant map applies to an FMU file, not to our model {plant}")
        plant_map = tuple(MapEntry.from_option(entry, "--plant-map") for entry in entries)
        return cls(text, plant, plant_map, Path(plant).stem)


def _unique_labels(choices: list) -> list:
    labels, seen = [], {}
    for choice in choices:
        seen[choice.label] = seen.get(choice.label, 0) + 1
        labels.append(choice.label if seen[choice.label] == 1 else f"{choice.label}_{seen[choice.label]}")
    return labels


def _run_one(task) -> dict:
    scenario_path, overrides, choice, label, log_path, fmu_dir = task
    from ..cosim.log_reader import read_log_metadata
    from ..paper.run import run_fmi

    scenario = with_plant(load_scenario(scenario_path), choice.plant, plant_map=choice.plant_map)
    scenario = scenario.with_overrides(**overrides)
    try:
        result = run_fmi(scenario, Path(log_path), Path(fmu_dir))
    except FuzzyslipError as exc:
        return {"label": label, "plant": choice.text, "error": str(exc)}
    notes = read_log_metadata(result.log_path).get("fuzzyslip.substitution", {})
    return {
        "label": label,
        "plant": choice.text,
        "log": str(result.log_path),
        "indices": result.indices,
        "notes": list(notes.values()),
    }


def compare_plants(
    scenario_path: Path,
    plants: list[str],
    out: Path,
    fmu_dir: Path,
    stop_time=None,
    workers: int | None = None,
    report=print,
) -> tuple[Path, list]:
    """Run ``scenario_path`` with every plant, write the table, figure and ``summary.md``; returns
    the summary's path and one dict per plant (``label``, ``plant``, ``log``, ``indices``, ``notes``)."""
    base = load_scenario(scenario_path)  # checks the file before anything runs
    choices = [PlantChoice.parse(p) for p in plants]
    for choice in choices:
        with_plant(base, choice.plant, plant_map=choice.plant_map)
    labels = _unique_labels(choices)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # our FMUs are built once here, not by the workers concurrently
    build_fmus(
        fmu_dir,
        sorted(
            {c.plant for c in choices if not c.plant.endswith(".fmu")}
            | {spec.model for spec in base.instances.values() if spec.model}
        ),
    )
    overrides = {"stop_time": stop_time}
    tasks = [
        (str(scenario_path), overrides, choice, label, str(out / f"{label}.mcap"), str(fmu_dir))
        for choice, label in zip(choices, labels)
    ]
    results = []
    for result in map_in_processes(_run_one, tasks, workers):
        results.append(result)
        if report:
            report(
                f"{result['label']}: " + (f"error: {result['error']}" if "error" in result else f"log {result['log']}")
            )
    table = comparison_table(results)
    if report:
        report(table)
    figure = overlay_figure([r for r in results if "log" in r], out)
    lines = [
        f"# {base.name} with {len(results)} plants",
        "",
        f"Scenario `{scenario_path}`"
        + (f", stopped at t = {stop_time} s" if stop_time else "")
        + "; every index read back from each run's MCAP log (e_x, e_y in m, e_phi in rad).",
        "",
        table,
        "",
    ]
    for result in results:
        for note in result.get("notes", []):
            lines.append(f"- {result['label']}: {note}")
        if "error" in result:
            lines.append(f"- {result['label']}: did not run: {result['error']}")
    if figure is not None:
        lines += ["", f"![Paths and tracking errors of every plant]({figure.name})"]
    summary = out / "summary.md"
    summary.write_text("\n".join(lines) + "\n")
    if any("error" in r for r in results):
        raise FuzzyslipError(
            f"{summary}: {sum('error' in r for r in results)} of {len(results)} plants did not run (see the summary)"
        )
    return summary, results


def comparison_table(results: list) -> str:
    head = "| plant | " + " | ".join(f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES) + " |"
    rows = [head, "|" + "---|" * 7]
    for r in results:
        if "error" in r:
            rows.append(f"| {r['label']} | " + " | ".join(["failed"] * 6) + " |")
        else:
            i = r["indices"]
            rows.append(
                f"| {r['label']} | " + " | ".join(f"{i[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES) + " |"
            )
    return "\n".join(rows)


def overlay_figure(results: list, out: Path) -> Path | None:
    """Paths over the reference, and e_x, e_y, e_phi over time, one line per plant."""
    if not results:
        return None
    from ..paper.report_figures import new_figure
    from ..paper.report_runs import load_run

    fig, ax = new_figure(2, 2, figsize=(12, 8))
    for k, result in enumerate(results):
        run = load_run(Path(result["log"]))
        if k == 0:
            ax[0, 0].plot(
                run.points(run.trajectory, "x_d"), run.points(run.trajectory, "y_d"), "k:", lw=2, label="reference"
            )
        ax[0, 0].plot(run.points(run.plant, "x"), run.points(run.plant, "y"), label=result["label"])
        for a, name in zip((ax[0, 1], ax[1, 0], ax[1, 1]), ERROR_NAMES):
            a.plot(*run.lines[name], label=result["label"])
            a.set(title=name, xlabel="t [s]", ylabel=f"{name} [{'rad' if name == 'e_phi' else 'm'}]")
    ax[0, 0].set(title="paths", xlabel="x [m]", ylabel="y [m]")
    ax[0, 0].set_aspect("equal", adjustable="datalim")  # a straight run keeps a readable panel
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("the same scenario with each plant")
    fig.tight_layout()
    path = out / "compare_plants.png"
    fig.savefig(path, dpi=100)
    return path
