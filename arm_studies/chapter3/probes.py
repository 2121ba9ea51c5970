"""The probes of the Chapter 3 comparison (never used for a verdict): event timing, settling at finer bands, the
error around the events, the estimators' prediction errors, the forgetting and noise variations and the
learning-signal probe of claim (d). Every window and variation from the ledger."""
from __future__ import annotations

import numpy as np

from arm_graph.sweep_study import metrics_or_raise, run_studies
from stanford_arm_sim.metrics import ee_error, tracking_metrics
from stanford_arm_sim.scenario import Scenario

from .claims import claim_d, evaluate_claims, index
from .readings import LEDGER
from .runs import compact, probe_metrics, study_runs


def event_time(scenario: Scenario) -> float | None:
    """The first event of the motion (grasp, power failure, or the instant a ``step`` segment jumps), in seconds;
    None for a motion without one."""
    times = [float(ev["time"]) for ev in scenario.events_spec]
    t0 = scenario.preamble
    for seg in scenario.segments:
        if seg["type"] == "step":
            times.append(t0 + float(seg["args"].get("at", 0.0)))
        t0 += seg["duration"]
    times = [t for t in times if t <= scenario.duration]
    return min(times) if times else None


def zoom_interval(scenario: Scenario, ledger=LEDGER) -> tuple[float, float, str]:
    """(t0, t1, what) of the magnified panel: the transient after the event if the motion has one (``zoom``
    around it), else the learning phase, the first ``learning_window`` seconds."""
    te = event_time(scenario)
    if te is None:
        t1 = min(ledger.value("learning_window"), scenario.duration)
        return 0.0, t1, (f"learning: the first {t1:g} s ({ledger.value('learning_signal'):g} s learning signal, "
                         "then the start of the motion)")
    kind = scenario.events_spec[0]["type"].replace("_", " ") if scenario.events_spec else "step"
    before, after = ledger.value("zoom")
    t0, t1 = max(0.0, te - before), min(scenario.duration, te + after)
    return t0, t1, f"transient after the {kind} at {te:g} s ({t0:g}-{t1:g} s)"


def learning_times(log, bands) -> dict:
    """{band in mm (str): learning time or None} of one log."""
    return {f"{1e3 * b:g}": tracking_metrics(log.t, log.position, log.ref_position, band=b)["learning_time"]
            for b in bands}


def _window_rms(log, t0: float, t1: float) -> float | None:
    e = ee_error(log.position, log.ref_position)
    mask = (log.t >= t0 - 1e-9) & (log.t < t1 - 1e-9) & np.isfinite(e)
    return float(np.sqrt(np.mean(e[mask] ** 2))) if mask.any() else None


def event_windows(log, scenario: Scenario, ledger=LEDGER) -> dict | None:
    """RMS end-effector error before the event, over its transient and after."""
    te = event_time(scenario)
    if te is None:
        return None
    t_end, transient = scenario.duration + 1e-6, ledger.value("event_transient")
    return {"event_time": te,
            "before": _window_rms(log, 0.0, te),
            "transient": _window_rms(log, te, te + transient),
            "after": _window_rms(log, te + transient, t_end)}


def estimator_windows(recorders, period: float, ledger=LEDGER) -> dict:
    """Peak over joints of |a-priori prediction error| (rad/s or m/s) in each of ``estimator_windows``."""
    eps = np.abs(np.array([r.prediction_error for r in recorders], dtype=float)).T
    t = np.arange(len(eps)) * period
    out = {}
    for a, b in ledger.value("estimator_windows"):
        mask = (t >= a - 1e-9) & (t < b - 1e-9)
        out[f"{a:g}-{b:g}"] = float(np.nanmax(eps[mask])) if mask.any() else None
    return out


def window_probes(scenarios, adaptive, duration, ledger=LEDGER, workers: int | None = None) -> dict:
    """Claim (d) on the learning signal alone (runs cut at its end) under ``window_probes``."""
    out = {}
    names = [s.name for s in scenarios if s.preamble > 0]
    for key, label, extra, noise in ledger.value("window_probes"):
        work = study_runs([(s, c) for s in names for c in adaptive], duration, ledger, extra=extra, noise=noise, cut=True)
        ms = metrics_or_raise(run_studies(work, serial=not workers or workers == 1, workers=workers))
        out[key] = {"label": label, "runs": ms, "claim": claim_d(index(ms), ledger=ledger)}
    return out


def setting_probes(scenarios, controllers, default: list[dict], ledger=LEDGER, done=None) -> dict:
    """The forgetting and noise variations on the probes' reading, against its runs ``default``: MRAC parameter
    variations rerun the three controls only, the noise probes every controller."""
    adaptive = [c for c in controllers if c in ledger.value("adaptive")]
    order = {(s.name, c): i for i, (s, c) in enumerate((s, c) for s in scenarios for c in controllers)}
    settings = {}
    for key, label, extra, noise in ledger.value("probes"):
        rerun = controllers if noise else adaptive
        out = [m for m in default if m["controller"] not in rerun]
        out += [compact(m) for m in probe_metrics(extra, noise, scenarios, rerun, ledger, done)]
        out.sort(key=lambda m: order[(m["scenario"], m["controller"])])
        settings[key] = {"label": label, "overrides": extra, "noise": noise, "runs": out,
                         "claims": evaluate_claims(out, ledger)}
    return settings


def band_probe(runs: list[dict], lt_times: dict, ledger=LEDGER) -> dict:
    """Settling after events at the finer ``learning_bands``, and (d) at each band, judged on the settling times
    at that band."""
    bands = [f"{1e3 * b:g}" for b in ledger.value("learning_bands")]
    adaptive, claims_at = ledger.value("adaptive"), {}
    for b, bval in zip(bands, ledger.value("learning_bands")):
        ms = [dict(compact(m), learning_time=lt_times[m["scenario"]][m["controller"]][b], learning_band=bval)
              for m in runs if m["controller"] in adaptive]
        claims_at[b] = claim_d(index(ms), "learning_time", ledger)
    return {"bands": bands, "times": lt_times, "claims": claims_at}


def convergence_medians(convergence: dict) -> dict:
    """Per control and window, the median over the motions of the peak prediction error."""
    return {c: {w: float(np.median([v[w] for v in rows if v[w] is not None])) for w in rows[0]}
            for c, rows in convergence.items() if rows}
