"""The report's pictures, drawn with matplotlib's Agg canvas (no display, no pyplot state).

- `tasks_gantt.png`: one panel per group, one bar per task (waiting, then execution).
- `subtasks_gantt.png`: one row per robot, one bar per subtask, coloured by skill.
- `trajectories.png`: the plant map with features and every robot's path, by group.
- `automata.png`: each mission's distance to acceptance over time, violations marked.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

STATUS_COLOURS = {
    "completed": "#2e8b57",
    "failed": "#c0392b",
    "executing": "#e6a23c",
    "found": "#9aa5b1",
}
# task categories are the domain's: the k-th category met takes the k-th style
CATEGORY_STYLES = (("^", "#d35400"), ("P", "#8e44ad"), ("D", "#16a085"), ("s", "#2c3e50"),
                   ("v", "#2471a3"), ("X", "#7d6608"), ("h", "#a93226"), ("p", "#117864"))


def _save(figure: Figure, path: Path) -> Path:
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=90)
    return path


def _end_time(data: Any) -> float:
    times = [float(data.meta.get("duration_s", 0.0))]
    times += [t.ended_at or t.found_at for t in data.tasks]
    times += [s.end or s.start for s in data.subtasks]
    return max([*times, 1.0])


def draw_tasks_gantt(data: Any, path: Path) -> Path:
    """Task Gantt chart, one panel per group."""
    groups = sorted({t.group or "unallocated" for t in data.tasks}) or ["none"]
    end = _end_time(data)
    heights = [max(1, sum((t.group or "unallocated") == g for t in data.tasks)) for g in groups]
    figure = Figure(figsize=(11, 1.2 + 0.28 * sum(heights) + 0.5 * len(groups)))
    axes = figure.subplots(
        len(groups), 1, squeeze=False, sharex=True, gridspec_kw={"height_ratios": heights}
    )[:, 0]
    for ax, group in zip(axes, groups, strict=True):
        spans = sorted(
            (t for t in data.tasks if (t.group or "unallocated") == group), key=lambda t: t.found_at
        )
        for row, span in enumerate(spans):
            start = span.started_at if span.started_at is not None else span.found_at
            stop = span.ended_at if span.ended_at is not None else end
            if start > span.found_at:
                ax.barh(row, start - span.found_at, left=span.found_at, color="#dfe6ee")
            ax.barh(
                row,
                max(stop - start, end * 0.003),
                left=start,
                color=STATUS_COLOURS.get(span.status, "#999"),
            )
        ax.set_yticks(range(len(spans)), [f"{s.task_id} {s.type}"[:34] for s in spans], fontsize=6)
        ax.set_ylabel(group, rotation=0, ha="right", fontsize=9)
        ax.invert_yaxis()
    axes[-1].set_xlabel("mission time (s)")
    axes[-1].set_xlim(0, end)
    figure.suptitle("Tasks per group (grey: waiting; green done, red failed, amber running)")
    figure.tight_layout()
    return _save(figure, path)


def draw_subtasks_gantt(data: Any, path: Path) -> Path:
    """Subtask Gantt chart, one row per robot."""
    robots = sorted({s.robot_id for s in data.subtasks} | set(data.robots)) or ["none"]
    skills = sorted({s.skill for s in data.subtasks})
    colours = _skill_colours(skills)
    end = _end_time(data)
    figure = Figure(figsize=(11, 1.5 + 0.22 * len(robots)))
    ax = figure.subplots()
    index = {r: i for i, r in enumerate(robots)}
    for span in data.subtasks:
        stop = span.end if span.end is not None else end
        ax.barh(
            index[span.robot_id],
            max(stop - span.start, end * 0.002),
            left=span.start,
            color=colours[span.skill],
            edgecolor="#c0392b" if span.ok is False else "none",
            linewidth=1.2,
        )
    ax.set_yticks(range(len(robots)), robots, fontsize=6)
    ax.invert_yaxis()
    ax.set_xlim(0, end)
    ax.set_xlabel("mission time (s)")
    if skills:
        from matplotlib.patches import Patch

        ax.legend(
            handles=[Patch(color=colours[s], label=s) for s in skills],
            fontsize=6,
            ncol=4,
            loc="upper right",
        )
    ax.set_title("Subtasks per robot (red edge: failed)")
    figure.tight_layout()
    return _save(figure, path)


def _skill_colours(skills: list[str]) -> dict[str, Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    return {skill: cmap(i % 20) for i, skill in enumerate(skills)}


def draw_trajectories(data: Any, path: Path) -> Path:
    """Robot paths on the plant map, with the features of the world snapshot."""
    size = data.world.get("size_m") or data.meta.get("size_m") or [1000.0, 1000.0]
    figure = Figure(figsize=(8, 8))
    ax = figure.subplots()
    features = data.world.get("features", [])
    resources = [f for f in features if f.get("kind") == "resource"]
    if resources:
        ax.scatter(
            [f["x"] for f in resources],
            [f["y"] for f in resources],
            s=6,
            color="#b0b8c0",
            label="resource",
        )
    categories = data.world.get("categories", {})
    names = sorted(set(categories.values()))
    for index, category in enumerate(names):
        marker, colour = CATEGORY_STYLES[index % len(CATEGORY_STYLES)]
        chosen = [
            f
            for f in features
            if f.get("kind") == "task" and categories.get(f.get("type")) == category
        ]
        if chosen:
            ax.scatter(
                [f["x"] for f in chosen],
                [f["y"] for f in chosen],
                marker=marker,
                s=40,
                color=colour,
                edgecolor="black",
                linewidth=0.4,
                label=category,
            )
    others = [f for f in features if f.get("kind") == "task" and f.get("type") not in categories]
    if others:
        ax.scatter(
            [f["x"] for f in others],
            [f["y"] for f in others],
            marker="*",
            s=50,
            color="#d35400",
            label="task",
        )
    groups = sorted({v.get("group", "") for v in data.robots.values()})
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for robot, points in data.trajectories.items():
        group = data.robots.get(robot, {}).get("group", "")
        path_colour: Any = cmap(groups.index(group) % 10) if group in groups else "#555"
        ax.plot(
            [p[1] for p in points], [p[2] for p in points], linewidth=0.8, color=path_colour,
            alpha=0.8,
        )
    for i, group in enumerate(groups):
        ax.plot([], [], color=cmap(i % 10), label=f"group {group}")
    ax.set_xlim(0, size[0])
    ax.set_ylim(0, size[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    ax.set_title("Trajectories on the plant map")
    figure.tight_layout()
    return _save(figure, path)


def draw_automata(data: Any, path: Path) -> Path:
    """Distance to acceptance per mission over time (0 = satisfied)."""
    figure = Figure(figsize=(10, 4))
    ax = figure.subplots()
    for mission, points in sorted(data.automata.items()):
        finite = [(t, d) for t, d, _ in points if d < 1e300]
        if finite:
            ax.step([t for t, _ in finite], [d for _, d in finite], where="post", label=mission)
    for violation in data.violations:
        ax.axvline(violation["time"], color="#c0392b", linestyle="--", linewidth=1)
    if data.violations:
        ax.plot([], [], color="#c0392b", linestyle="--", label="LTL violation")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("distance to acceptance")
    ax.set_xlim(0, _end_time(data))
    ax.set_title("Automaton progress per mission")
    if data.automata or data.violations:
        ax.legend(fontsize=7, ncol=3)
    figure.tight_layout()
    return _save(figure, path)


def draw_all(data: Any, out: Path) -> dict[str, Path]:
    """All four pictures into `out`; returns name -> path."""
    return {
        "tasks_gantt": draw_tasks_gantt(data, out / "tasks_gantt.png"),
        "subtasks_gantt": draw_subtasks_gantt(data, out / "subtasks_gantt.png"),
        "trajectories": draw_trajectories(data, out / "trajectories.png"),
        "automata": draw_automata(data, out / "automata.png"),
    }
