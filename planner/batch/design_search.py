"""A design search with Optuna (docs/contract.md, hand design): the design's axes as a search space,
its three objectives (coverage up, actuators down, epsilon_min up) told to Optuna's
multi-objective sampler (NSGA-II), trials evaluated on the batch layer in parallel.

Ask/tell in rounds of ``search.batch`` trials: a round's trials are asked, their evaluations run
as one set of batch tasks (every (trial, target) exactly, as a grid design's), and they are told
in the order they were asked, however they finished. The sampler is seeded, so a seed gives the
same trials, whatever the number of workers, and a resumed run (``--resume``) asks the same
trials again and finds their parts. A ``range`` axis is a float distribution (an int one when
both ends are integers), a ``values`` or ``linspace`` axis a categorical one over its points.
The tables are the grid's (:func:`planner.batch.design.design_rows`; the design index is the trial
number), the Pareto flags computed over every trial by the same rule.
"""

from __future__ import annotations

import json
from typing import Any

from .design import DesignSpec, RangeAxis, design_label, design_rows, split, tasks, write_evaluations

#: epsilon_min told to the sampler when nothing is covered (a number below every epsilon_l1)
NO_EPSILON = -1.0


def distributions(spec: DesignSpec) -> dict[str, Any]:
    """Optuna's distribution of each axis, named by its field."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    out: dict[str, Any] = {}
    for axis in spec.axes:
        if isinstance(axis, RangeAxis):
            lo, hi = axis.range
            if isinstance(lo, int) and isinstance(hi, int):
                out[axis.field] = IntDistribution(lo, hi)
            else:
                out[axis.field] = FloatDistribution(float(lo), float(hi))
        else:  # categorical: Optuna takes scalars, so list or dict values go as JSON text
            out[axis.field] = CategoricalDistribution([_choice(v) for v in axis.points()])
    return out


def _choice(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, (list, dict)) else value


def _value(axis: Any, value: Any) -> Any:
    if not isinstance(axis, RangeAxis) and isinstance(value, str) and any(isinstance(v, (list, dict))
                                                                         for v in axis.points()):
        return json.loads(value)
    return value


def objectives(row: dict[str, Any]) -> tuple[float, float, float]:
    """What the sampler is told of a design: (coverage, actuators, epsilon_min); a design with
    an error is the worst on every count."""
    if row.get("error") or row.get("coverage") is None:
        return 0.0, float(2 * 10 * 40), NO_EPSILON
    eps = row["epsilon_min"]
    return float(row["coverage"]), float(row["actuators"]), NO_EPSILON if eps is None else float(eps)


def run_search(spec: DesignSpec, output: str, **kw: Any):
    """The search as a batch job (planner.batch.runner.run_job options); the same two tables as a grid."""
    import optuna

    from .runner import Runner

    search = spec.search
    assert search is not None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.NSGAIISampler(seed=search.seed, population_size=max(2, search.batch))
    study = optuna.create_study(directions=["maximize", "minimize", "maximize"], sampler=sampler)
    space = distributions(spec)
    designs: list[tuple[int, list[Any]]] = []
    parts: list[list[dict[str, Any]]] = []
    with Runner("design", spec.model_dump(mode="json"), output, total=spec.design_count * spec.target_count,
                unit="evaluations", **kw) as runner:
        runner.catch_interrupts()  # Ctrl-C between rounds too
        first: dict[str, int] = {}  # a design's values (JSON) -> the trial that evaluated them first
        rows_of: dict[int, list[dict[str, Any]]] = {}
        for lo in range(0, search.trials, search.batch):
            asked = [study.ask(space) for _ in range(min(search.batch, search.trials - lo))]
            batch = [(t.number, [_value(a, t.params[a.field]) for a in spec.axes]) for t in asked]
            # a trial that repeats an earlier one's values (the sampler may) is not evaluated again
            fresh, repeats = [], []
            for d, values in batch:
                key = json.dumps(values, sort_keys=True)
                if key in first:
                    repeats.append((d, first[key]))
                else:
                    first[key] = d
                    fresh.append((d, values))
            got = runner.run(tasks(spec, fresh, prefix=f"t{lo:06d}-"))
            for r in split(got)[0]:
                rows_of.setdefault(r["design"], []).append(r)
            copies = [{**r, "design": d} for d, src in repeats for r in rows_of.get(src, [])]
            runner.bar.update(len(copies))
            for r in copies:
                rows_of.setdefault(r["design"], []).append(r)
            got.append(copies)
            evaluations, fractions = split(got)
            for trial, row in zip(asked, design_rows(spec, batch, evaluations, fractions), strict=True):
                study.tell(trial, objectives(row))
            designs += batch
            parts += got
        evaluations, fractions = split(parts)
        notes = write_evaluations(spec, output, evaluations)
        summary = runner.finish(design_rows(spec, designs, evaluations, fractions), design_label)
    summary.notes = notes
    return summary
