"""Stage ``plan``: one pump protocol that takes the ``[simulate]`` chain to chosen states.

Scene table::

    [plan]
    target = "01010"            # a state (chamber 1 rightmost), or a list visited in order:
                                # target = ["0110", "1001"]
    # tour = 16                 # or: a walk through at least 16 distinct states (plan_tour)
    rate = "0.06 mL/min"        # pump rate (a volume flow; bare numbers: m^3/s); optional
                                # when [graph] ran (its rate) or the [simulate] protocol pumps
                                # at one rate
    start = "rest"              # optional: "rest" (stress-free) or a state at rest
    strict = false              # true: an unreachable target or a failed verification
                                # fails the run (exit 1)
    workers = 1                 # optional: processes for the graph when it is built here

The chain is the ``[simulate]`` stage's (``ctx.value("simulate").chain``; the stage requires
``simulate``). When a ``[graph]`` stage ran at the same rate, its graph is reused; otherwise
the graph is built here (:func:`ogdenfit.transition_graph`). The plan
(:func:`ogdenfit.plan`, or :func:`~ogdenfit.analysis.input_planner.plan_tour` for ``tour``)
strings the graph's edges together and is verified by simulating the whole protocol from the
start. The section shows the protocol (:meth:`ogdenfit.Plan.table`), the verifying run
(stretches and states against time), whether it was verified and the simulated sequence of
rest states. An unreachable target or a failed verification is reported as such, with the
planner's reason, and never claimed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ogdenfit.core.formatting import fmt
from ogdenfit.core.warn import recorded_warnings
from ogdenfit.pipeline.scene import SceneInfo
from ogdenfit.pipeline.scene_reader import SceneError, TableReader
from ogdenfit.pipeline.stage import Stage, StageContext, StageError, scene_errors
from ogdenfit.pipeline.stages.graph_stage import protocol_rate, rate_text, read_rate
from ogdenfit.report.sections import Section, Table

__all__ = ["STAGE", "PlanConfig"]

#: rows of the protocol table
MAX_PLAN_ROWS = 120


@dataclass(frozen=True)
class PlanConfig:
    """Validated ``[plan]`` table (SI)."""

    targets: tuple[str, ...] | None  # states to visit in order, or None with tour
    tour: int | None  # distinct states of a plan_tour walk
    rate: float | None  # m^3/s; None: [graph]'s or the [simulate] protocol's
    start: str  # "rest" or a state
    strict: bool
    workers: int | None


def _binary(value: Any, where: Any) -> str:
    if not isinstance(value, str) or not value or set(value) - {"0", "1"}:
        raise where.error(
            "expected a binary state such as '0101' (one 0/1 per chamber, chamber 1 rightmost)",
            value,
        )
    return value


def _targets(reader: TableReader) -> tuple[str, ...]:
    raw = reader.raw("target")
    where = reader.where.at("target")
    items = raw if isinstance(raw, list) else [raw]
    if not items:
        raise where.error("expected a state or a non-empty list of states", raw)
    out = []
    for i, item in enumerate(items):
        at = where if not isinstance(raw, list) else reader.where.at(f"target[{i}]")
        out.append(_binary(item, at))
    if len({len(s) for s in out}) > 1:
        raise where.error("the states differ in length", raw)
    return tuple(out)


class PlanStage(Stage):
    """A planned pump protocol to target states, verified by simulation."""

    name = "plan"
    table = "plan"
    title = "Planned protocol"
    description = "one pump's protocol to chosen states (or a tour), verified by simulation"
    requires = ("simulate",)
    requires_reason = " (it plans for the [simulate] chain)"

    def configure(self, reader: TableReader | None, info: SceneInfo) -> PlanConfig:
        assert reader is not None
        if reader.has("target") and reader.has("tour"):
            raise reader.where.error("give 'target' (states to visit) or 'tour', not both")
        if reader.has("target"):
            targets: tuple[str, ...] | None = _targets(reader)
            tour = None
        elif reader.has("tour"):
            targets, tour = None, reader.integer("tour", minimum=1, maximum=1024)
        else:
            raise reader.missing("target", " (a state such as '0101', or tour = 16)")
        rate = read_rate(reader)
        start = reader.raw("start", default="rest")
        if start != "rest":
            start = _binary(start, reader.where.at("start"))
        strict = reader.boolean("strict", default=False)
        workers = reader.integer("workers", default=None, minimum=1, maximum=64)
        reader.finish()
        return PlanConfig(targets, tour, rate, start, strict, workers)

    def run(self, ctx: StageContext) -> Section:
        from ogdenfit.analysis.input_planner import plan, plan_tour

        cfg: PlanConfig = ctx.config
        sim = ctx.value("simulate")
        chain = sim.chain
        n = chain.n
        for key, states in (("target", cfg.targets or ()), ("start", (cfg.start,))):
            for s in states:
                if s != "rest" and len(s) != n:
                    raise SceneError(
                        f"[plan] {key} = {s!r}: expected {n} characters 0/1, one per chamber "
                        f"of the {n}-chamber chain"
                    )
        graph = ctx.value("graph") if ctx.has("graph") else None
        if cfg.rate is not None:
            rate = cfg.rate
        elif graph is not None:
            rate = graph.rate
        else:
            rate = protocol_rate(sim.protocol, "plan")
        G = graph.graph if graph is not None and graph.rate == rate else None
        kw: dict[str, Any] = {"rate": rate, "start": cfg.start, "graph": G}
        if G is None and cfg.workers is not None:
            kw["workers"] = cfg.workers
        with recorded_warnings() as caught, scene_errors("[plan]"):
            if cfg.tour is not None:
                p = plan_tour(chain, cfg.tour, **kw)
            else:
                assert cfg.targets is not None
                p = plan(chain, list(cfg.targets), **kw)
        if cfg.strict and not (p.reachable and p.verified):
            what = "unreachable" if not p.reachable else "not verified by simulation"
            raise StageError(self.name, f"strict: the plan is {what}: {p.reason}")
        notes = list(caught) + [w for w in p.warnings if w not in caught]
        return self._section(ctx, p, G is not None, notes)

    # ------------------------------------------------------------------ report
    def _section(self, ctx: StageContext, p: Any, reused: bool, notes: list[str]) -> Section:
        cfg: PlanConfig = ctx.config
        wanted = (
            f"a walk through {cfg.tour} distinct states"
            if cfg.tour is not None
            else " → ".join(cfg.targets or ())
        )
        facts = [
            ("asked for", f"{wanted}, from {cfg.start}"),
            ("pump rate", rate_text(p.rate)),
            ("graph", "the [graph] stage's" if reused else "built here"),
        ]
        figures, tables = [], []
        if not p.reachable:
            verdict = "UNREACHABLE"
            summary = f"No plan: {p.reason}"
            facts.append(("verdict", f"unreachable: {p.reason}"))
        else:
            verdict = "verified" if p.verified else "NOT VERIFIED"
            days = p.duration / 86400
            summary = (
                f"{len(p.steps)} pump steps with holds, {fmt(days, 4, style='report')} days "
                f"of pumping; simulated through {p.distinct_states} distinct rest states: "
                + ("verified by simulation." if p.verified else f"NOT verified: {p.reason}")
            )
            facts += [
                ("verdict", verdict + ("" if p.verified else f": {p.reason}")),
                ("distinct states", str(p.distinct_states)),
                ("duration", f"{fmt(days, 4, style='report')} days ({p.duration:.6g} s)"),
                ("re-planned", "yes, edge by edge from simulated states" if p.replanned else "no"),
            ]
            tables.append(self._protocol_table(p))
            if p.trajectory is not None:
                figures.append(self._figure(ctx, p))
        return self.section(
            summary=summary,
            figures=figures,
            tables=tables,
            facts=facts,
            notes=notes,
            provenance={"rate [m^3/s]": f"{p.rate:.6g}", "verdict": verdict},
            value=p,
            extra={
                "verdict": verdict,
                "expected": list(p.path) if p.reachable else [],
                "simulated": list(p.simulated_path),
            },
        )

    def _protocol_table(self, p: Any) -> Table:
        frame = p.table()
        rows = []
        for r in frame.head(MAX_PLAN_ROWS).itertuples(index=False):
            step, action, rate, dur, start, source, expected, simulated = r
            rows.append(
                (
                    str(step),
                    action,
                    f"{rate * 6e7:+.4g}" if rate else "0",
                    fmt(dur / 3600, 5, style="report"),
                    fmt(start / 3600, 5, style="report"),
                    source,
                    expected,
                    simulated or "?",
                )
            )
        hidden = len(frame) - len(rows)
        return Table(
            "protocol",
            "Planned protocol: each edge of the graph is a pump step and a hold",
            (
                "step",
                "action",
                "inflow [mL/min]",
                "duration [h]",
                "start [h]",
                "from",
                "expected",
                "simulated",
            ),
            rows,
            note="states at rest after the hold, chamber 1 rightmost"
            + (f"; {hidden} more rows not shown" if hidden else ""),
        )

    def _figure(self, ctx: StageContext, p: Any) -> Any:
        import numpy as np

        from ogdenfit import plots
        from ogdenfit.report.figures import new_figure

        traj = p.trajectory
        frame = traj.frame
        n = len(p.initial_stretch)
        t = frame["time"].to_numpy()
        ends = np.cumsum([d for _, d in p.pump_steps])[1::2]
        fig, axes = new_figure(
            7.2, 6.0, nrows=3, sharex=True, height_ratios=[0.8, 1.8, 0.35 + 0.12 * min(n, 20)]
        )
        plots.trajectories(
            t, frame["inflow"].to_numpy(), axes[0], scale=6e7, step=True,
            ylabel="inflow [mL/min]", time_unit="h",
        )  # fmt: skip
        lam = frame[[f"stretch_{i + 1}" for i in range(n)]].to_numpy()
        plots.trajectories(
            t,
            lam,
            axes[1],
            labels=[f"chamber {i + 1}" for i in range(n)] if n <= 10 else None,
            ylabel="stretch λ",
            time_unit="h",
            events=ends,
        )
        plots.state_raster(t, list(frame["state"]), axes[2], time_unit="h")
        for ax in axes[:-1]:
            ax.set_xlabel("")
        return ctx.embed(
            fig,
            "run",
            "The verifying simulation of the planned protocol: pump inflow, stretches λᵢ and "
            "the binary states (dark = big) against time; dotted lines: the ends of the holds, "
            "where the rest states are read.",
            alt="stretches and states of the planned run against time",
        )


STAGE = PlanStage()
