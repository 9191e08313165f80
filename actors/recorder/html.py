"""The run report as one self-contained HTML page: tables and the pictures inlined."""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def _rows(pairs: Mapping[str, Any]) -> str:
    return "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>"
        for k, v in pairs.items()
    )


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) or "—"
    return "—" if value is None else str(value)


def render_html(summary: dict[str, Any], pictures: Mapping[str, Path]) -> str:
    tasks, ops, msgs = summary["tasks"], summary["operator"], summary["messages"]
    headline = {
        "tasks found": tasks["found"],
        "completed": tasks["completed"],
        "failed": tasks["failed"],
        "success rate": tasks["success_rate"],
        "failure causes": tasks["failed_causes"],
        "subtasks": summary["subtasks"]["total"],
        "LTL violations": summary["ltl"]["violations"],
        "operator interactions": ops["interactions"],
        "answered by": ops["by"],
        "messages sent": msgs["sent"],
        "messages rejected": msgs["rejected"],
        "reliable delivery": {
            k: v for k, v in msgs.get("delivery", {}).items() if k != "by_actor"
        },
        "rejections": msgs["rejected_by_reason"],
    }
    modules = "".join(
        f"<tr><th>{html.escape(n)}</th><td>{m['invocations']}</td><td>{m['mean_s']:.3g}</td></tr>"
        for n, m in summary["modules"].items()
    )
    images = "".join(
        f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,"
        f"{base64.b64encode(path.read_bytes()).decode()}'><figcaption>{html.escape(name)}"
        "</figcaption></figure>"
        for name, path in pictures.items()
    )
    missions = "".join(
        f"<tr><th>{html.escape(m['name'])}</th><td>{html.escape(m['verdict'])}</td>"
        f"<td>{html.escape(_fmt(m['bindings']))}</td><td>{len(m['violations'])}</td>"
        f"<td><code>{html.escape(m['formula'][:400])}</code></td></tr>"
        + "".join(f"<tr><td></td><td colspan='4'>{html.escape(v['detail'])}: "
                  + html.escape(", ".join(f"{e['time']:.1f} {e['event']} {e['task']}"
                                          for e in v["prefix"])) + "</td></tr>"
                  for v in m["violations"][:20])
        for m in summary["ltl"].get("missions", ())
    )
    title = html.escape(f"ltlswarm report — {summary['meta'].get('scenario', 'run')}")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1200px}}
table{{border-collapse:collapse;margin:1em 0}}th,td{{border:1px solid #ccc;padding:4px 8px;
text-align:left}}img{{max-width:100%}}figure{{margin:1em 0}}</style></head><body>
<h1>{title}</h1>
<table>{_rows(summary["meta"])}</table>
<h2>Outcome</h2><table>{_rows(headline)}</table>
<h2>Declared missions (judged on the global trace)</h2>
<table><tr><th>mission</th><th>verdict</th><th>bindings</th><th>violations</th>
<th>formula</th></tr>{missions}</table>
<h2>Events by kind</h2><table>{_rows(summary["events"]["by_kind"])}</table>
<h2>Module invocations</h2><table><tr><th>module</th><th>calls</th><th>mean s</th></tr>
{modules}</table>
<h2>Charts</h2>{images}
</body></html>
"""
