"""One self-contained HTML page of a recorded run (``arm_bag_report --html``): nothing fetched at view time.

The page holds, with Plotly's JavaScript embedded (the ``plotly`` wheel carries
it; about 4.7 MB):

- a 3-D animation of the arm: the origins of the URDF's links (the recorded
  ``/robot_description``, else the generator's) from Pinocchio's forward
  kinematics at the recorded joint states, one frame per sample (at most
  :data:`MAX_FRAMES`, evenly spaced), with play / pause and a slider on the
  simulated time;
- the metrics table (``metrics.json``'s keys, per-joint values per joint);
- interactive time plots on simulated time: per joint the position y against
  the reference y_d, the errors y_d - y, the applied efforts and the
  controllers' commands, and for a supervised run the MRAC variant in force
  per joint and the supervisor's decisions (hover: the rule that fired).
"""
from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

MAX_FRAMES = 200
# The arm's colour in the 3-D view, used by nothing else on the page (the browser test looks for it).
ARM_COLOR = "#7b2cbf"
JOINT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")


def arm_points(urdf: str, positions: np.ndarray) -> np.ndarray:
    """(samples, links, 3): the world position of every URDF link's origin, in chain order, at each q."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    frames = [i for i, f in enumerate(model.frames) if str(f.type) == "BODY"]
    out = np.empty((len(positions), len(frames), 3))
    for k, q in enumerate(positions):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        out[k] = [data.oMf[i].translation for i in frames]
    return out


def arm_figure(urdf: str, log):
    """The 3-D animation of the arm over the run's samples."""
    import plotly.graph_objects as go

    rows = np.flatnonzero(np.all(np.isfinite(log.position), axis=1))
    shown = rows[np.unique(np.linspace(0, len(rows) - 1, min(MAX_FRAMES, len(rows))).round().astype(int))]
    points = arm_points(urdf, log.position[shown])

    def arm(p):
        return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines+markers", name="arm",
                            line={"color": ARM_COLOR, "width": 12}, marker={"color": ARM_COLOR, "size": 5})

    frames = [go.Frame(data=[arm(p)], name=f"{log.t[k]:.3f}") for k, p in zip(shown, points)]
    low, high = points.reshape(-1, 3).min(axis=0), points.reshape(-1, 3).max(axis=0)
    centre, half = (low + high) / 2, max(float((high - low).max()) / 2, 0.1) * 1.1
    axes = {f"{a}axis": {"range": [centre[i] - half, centre[i] + half], "title": f"{a} (m)"}
            for i, a in enumerate("xyz")}
    slider = {"steps": [{"label": f.name, "method": "animate",
                         "args": [[f.name], {"mode": "immediate", "frame": {"duration": 0, "redraw": True}}]}
                        for f in frames], "currentvalue": {"prefix": "t = ", "suffix": " s"}}
    play = {"type": "buttons", "showactive": False, "buttons": [
        {"label": "play", "method": "animate",
         "args": [None, {"frame": {"duration": 1000 * log.period * max(1, len(rows) // len(shown)), "redraw": True},
                         "fromcurrent": True}]},
        {"label": "pause", "method": "animate",
         "args": [[None], {"mode": "immediate", "frame": {"duration": 0, "redraw": False}}]}]}
    fig = go.Figure(data=[arm(points[0])], frames=frames)
    fig.update_layout(title="the arm, from the recorded joint states", height=620,
                      scene={**axes, "aspectmode": "cube"}, sliders=[slider], updatemenus=[play],
                      margin={"l": 0, "r": 0, "t": 40, "b": 0}, showlegend=False)
    return fig


def time_figure(log):
    """Positions against references, errors, efforts and commands, variants and decisions, on simulated time."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = list(log.joint_names)
    supervised = bool(log.decisions)
    titles = [f"{j}: position y and reference y_d" for j in names] + ["errors y_d - y", "efforts: applied and commanded"]
    if supervised:
        titles += ["MRAC variant in force", "supervisor decisions (hover: the rule that fired)"]
    fig = make_subplots(rows=len(titles), cols=1, shared_xaxes=True, subplot_titles=titles, vertical_spacing=0.03)
    t = log.t
    for i, j in enumerate(names):
        color = JOINT_COLORS[i % len(JOINT_COLORS)]
        fig.add_trace(go.Scatter(x=t, y=log.position[:, i], name=f"{j} y", line={"color": color}), row=i + 1, col=1)
        fig.add_trace(go.Scatter(x=t, y=log.ref_position[:, i], name=f"{j} y_d",
                                 line={"color": color, "dash": "dash"}), row=i + 1, col=1)
        fig.add_trace(go.Scatter(x=t, y=log.ref_position[:, i] - log.position[:, i], name=f"{j} error",
                                 line={"color": color}), row=len(names) + 1, col=1)
        fig.add_trace(go.Scatter(x=t, y=log.effort[:, i], name=f"{j} applied effort", line={"color": color}),
                      row=len(names) + 2, col=1)
        fig.add_trace(go.Scatter(x=t, y=log.command[:, i], name=f"{j} command",
                                 line={"color": color, "dash": "dot"}), row=len(names) + 2, col=1)
    if supervised:
        for i, j in enumerate(names):
            fig.add_trace(go.Scatter(x=t, y=log.variant[:, i], name=f"{j} variant", line={"shape": "hv",
                          "color": JOINT_COLORS[i % len(JOINT_COLORS)]}), row=len(names) + 3, col=1)
        for i, j in enumerate(names):
            mine = [d for d in log.decisions if d[1] == j]
            fig.add_trace(go.Scatter(x=[d[0] * log.period for d in mine], y=[d[2] for d in mine], mode="markers",
                                     name=f"{j} decisions", text=[f"{d[3]} (score {d[4]:.3g})" for d in mine],
                                     marker={"color": JOINT_COLORS[i % len(JOINT_COLORS)], "size": 6}),
                          row=len(names) + 4, col=1)
    fig.update_xaxes(title_text="t (s, simulated)", row=len(titles), col=1)
    fig.update_layout(height=260 * len(titles), hovermode="x unified", margin={"t": 40})
    return fig


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return html.escape("" if v is None else str(v))


def metrics_table(metrics: dict) -> str:
    """``metrics.json`` as an HTML table: one row per key, per-joint lists in one column per joint."""
    names = metrics.get("joint_names") or []
    head = "".join(f"<th>{html.escape(str(n))}</th>" for n in names)
    rows = []
    for key, value in metrics.items():
        if key == "joint_names":
            continue
        if isinstance(value, list) and len(value) == len(names):
            cells = "".join(f"<td>{_cell(v)}</td>" for v in value)
        else:
            cells = f'<td colspan="{max(len(names), 1)}">{_cell(value)}</td>'
        rows.append(f"<tr><th>{html.escape(key)}</th>{cells}</tr>")
    return f'<table id="metrics"><tr><th>metric</th>{head}</tr>{"".join(rows)}</table>'


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body {{ font-family: sans-serif; margin: 1em 2em; }} table {{ border-collapse: collapse; }}
th, td {{ border: 1px solid #ccc; padding: 2px 8px; text-align: right; }} th:first-child {{ text-align: left; }}</style>
<script type="text/javascript">{plotly}</script></head>
<body><h1>{title}</h1>
{arm}
<h2>metrics</h2>
{table}
<h2>time plots</h2>
{plots}
</body></html>
"""


def write_html(log, metrics: dict, urdf: str, path: str | Path, title: str) -> Path:
    """The page of one run at ``path``; Plotly's JavaScript embedded once, each figure a div of it."""
    from plotly.offline import get_plotlyjs

    def div(fig, name):
        return fig.to_html(full_html=False, include_plotlyjs=False, div_id=name, auto_play=False,
                           config={"displaylogo": False})

    path = Path(path)
    page = PAGE.format(title=html.escape(title), plotly=get_plotlyjs(), arm=div(arm_figure(urdf, log), "arm3d"),
                       table=metrics_table(json.loads(json.dumps(metrics))), plots=div(time_figure(log), "timeplots"))
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(page)
    tmp.replace(path)
    return path


SWEEP_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body {{ font-family: sans-serif; margin: 1em 2em; }} table {{ border-collapse: collapse; font-size: 80%; }}
th, td {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}</style>
<script type="text/javascript">{plotly}</script></head>
<body><h1>{title}</h1>
{plots}
<h2>runs</h2>
{table}
</body></html>
"""


def sweep_figure(sweep, rows: list[dict], metric: str):
    """``metric`` against each numeric axis (every finished run, its axis value on x; hover: the run),
    and, over repeats or noise seeds, a box per value of the first axis."""
    import math

    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from .sweep_spec import SEED_AXES

    used = [r for r in rows if r["status"] == "finished" and isinstance(r.get(metric), (int, float))
            and math.isfinite(r[metric])]
    axes = sweep.numeric_axes
    seeded = sweep.repeats > 1 or any(a in SEED_AXES for a in sweep.axes)
    titles = [f"{metric} vs {a}" for a in axes] + ([f"{metric} over repeats"] if seeded else [])
    fig = make_subplots(rows=max(len(titles), 1), cols=1, subplot_titles=titles or [metric])
    for i, axis in enumerate(axes):
        fig.add_trace(go.Scatter(x=[r[axis] for r in used], y=[r[metric] for r in used], mode="markers",
                                 name=f"runs vs {axis}", text=[f"run {r['run']} ({r['key']})" for r in used]),
                      row=i + 1, col=1)
        fig.update_xaxes(title_text=axis, row=i + 1, col=1)
    if seeded:
        others = [a for a in sweep.axes if a not in SEED_AXES]
        first = others[0] if others else None
        for g in sorted({r[first] for r in used}, key=str) if first else [None]:
            fig.add_trace(go.Box(y=[r[metric] for r in used if first is None or r[first] == g],
                                 name="all" if g is None else f"{first} = {g}"), row=len(titles), col=1)
    if not titles:
        fig.add_trace(go.Bar(x=[r["run"] for r in used], y=[r[metric] for r in used], name=metric))
    fig.update_yaxes(title_text=metric)
    fig.update_layout(height=380 * max(len(titles), 1), showlegend=False)
    return fig


def write_sweep_html(sweep, rows: list[dict], metric: str, path: str | Path) -> Path:
    """One self-contained page of a sweep: its plots (interactive) and its table, row per run."""
    from plotly.offline import get_plotlyjs

    columns = list(dict.fromkeys(key for row in rows for key in row))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{_cell(row.get(c))}</td>" for c in columns) + "</tr>" for row in rows)
    plots = sweep_figure(sweep, rows, metric).to_html(full_html=False, include_plotlyjs=False, div_id="sweepplots",
                                                       config={"displaylogo": False})
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(SWEEP_PAGE.format(title=html.escape(f"sweep {sweep.name}: {metric}"), plotly=get_plotlyjs(),
                                     plots=plots, table=f'<table id="runs"><tr>{head}</tr>{body}</table>'))
    tmp.replace(path)
    return path
