"""The plants and inputs of Examples 4.1-4.5, under the readings of :mod:`.readings`.

``r_k`` has three readings of the OCR's ``r_k = 4~ k`` (:data:`R_READINGS`), Example 4.1's
input two forms of its last term (:data:`INPUT_FORMS_41`); :func:`input_evidence` measures,
per reading, what the arguments for and against it rest on (components above the Nyquist
frequency, components that vanish at the samples, distinct values, the period of the input).
"""
from __future__ import annotations

import math

import numpy as np

R_READINGS = {
    "pi k/4": math.pi / 4.0,      # "4~" as pi/4
    "pi k/100": math.pi / 100.0,
    "k/100": 1.0 / 100.0,
}
INPUT_FORMS_41 = ("product", "six terms")
TOL = 1e-12                       # two sampled input values closer than this are the same value

# Components (name, amplitude sign, function of omega r, omega) of the inputs, so that evidence can be per term.
_TERMS_41 = [("sin(0.03 pi r)", 1.0, np.sin, 0.03 * math.pi), ("cos(0.4 r)", -1.0, np.cos, 0.4),
             ("sin^2(0.5 r)", 1.0, lambda x: np.sin(x) ** 2, 0.5), ("cos^3(0.8 r)", -1.0, lambda x: np.cos(x) ** 3, 0.8)]
_TERMS_44 = [("sin(0.5 r)", 1.0, np.sin, 0.5), ("cos(2 r)", 1.0, np.cos, 2.0),
             ("sin^2(3 r)", 1.0, lambda x: np.sin(x) ** 2, 3.0), ("cos^3(4 r)", 1.0, lambda x: np.cos(x) ** 3, 4.0),
             ("cos(5 r)", 1.0, np.cos, 5.0), ("sin(20 r)", 1.0, np.sin, 20.0)]
REFERENCES_43 = {"u1": lambda r: 0.25 * np.sin(0.5 * r) + 0.3 * np.cos(1.1 * r),
                 "u2": lambda r: 0.3 * np.sin(0.4 * r) + 0.2 * np.cos(1.2 * r)}


def _check(reading: str, form: str | None = None) -> None:
    if reading not in R_READINGS:
        raise ValueError(f"reading must be one of {tuple(R_READINGS)}, got {reading!r}")
    if form is not None and form not in INPUT_FORMS_41:
        raise ValueError(f"form must be one of {INPUT_FORMS_41}, got {form!r}")


def r_k(k, reading: str = "pi k/4") -> np.ndarray:
    """``r_k`` under a reading of the OCR's ``r_k = 4~ k``."""
    _check(reading)
    return R_READINGS[reading] * np.asarray(k, dtype=float)


def _terms_41(form: str):
    if form == "product":
        return _TERMS_41 + [("cos(1.2 r) sin(4.1 r)", -1.0, None, (1.2, 4.1))]
    return _TERMS_41 + [("cos(1.2 r)", -1.0, np.cos, 1.2), ("sin(4.1 r)", -1.0, np.sin, 4.1)]


def _term_values(term, r: np.ndarray) -> np.ndarray:
    _, sign, f, w = term
    if f is None:     # the product reading's last term
        return sign * np.cos(w[0] * r) * np.sin(w[1] * r)
    return sign * f(w * r)


def input_41(reading: str = "pi k/4", form: str = "product", K: int = 400) -> np.ndarray:
    """Example 4.1's u(k), k = 1 .. K: ``0.1 [sin(0.03 pi r) - cos(0.4 r) + sin^2(0.5 r) - cos^3(0.8 r) - ...]``.

    ``form="product"``: the last term ``- cos(1.2 r) sin(4.1 r)``; ``"six terms"``: ``- cos(1.2 r) - sin(4.1 r)``.
    """
    _check(reading, form)
    r = r_k(np.arange(1, K + 1), reading)
    return 0.1 * sum(_term_values(t, r) for t in _terms_41(form))


def input_44(reading: str = "pi k/4", K: int = 400) -> np.ndarray:
    """Example 4.4's u(k) = 0.2 [sin(0.5 r) + cos(2 r) + sin^2(3 r) + cos^3(4 r) + cos(5 r) + sin(20 r)]."""
    _check(reading)
    r = r_k(np.arange(1, K + 1), reading)
    return 0.2 * sum(_term_values(t, r) for t in _TERMS_44)


def _period(u: np.ndarray) -> int | None:
    """Smallest P <= len(u) / 2 with u(k + P) = u(k) for all k (within TOL); None: no repetition."""
    for p in range(1, len(u) // 2 + 1):
        if np.max(np.abs(u[p:] - u[:-p])) < TOL:
            return p
    return None


def input_evidence(example: str, reading: str, form: str = "product", K: int = 400) -> dict:
    """What the sampled input is under a reading: aliased and vanishing terms, distinct values, period.

    ``example``: ``"4.1"`` or ``"4.4"``. A term is *above Nyquist* if one of its frequencies ``omega``
    (the harmonics of ``sin^2`` and ``cos^3`` included: ``2 omega``, ``3 omega``) has ``omega dr > pi``;
    it *vanishes* if its sampled values are all below ``TOL``. ``span`` is the range of ``r_k``.
    """
    _check(reading, form if example == "4.1" else None)
    if example not in ("4.1", "4.4"):
        raise ValueError(f"example must be '4.1' or '4.4', got {example!r}")
    terms = _terms_41(form) if example == "4.1" else _TERMS_44
    dr = R_READINGS[reading]
    r = r_k(np.arange(1, K + 1), reading)
    above, vanishing = [], []
    for t in terms:
        name, _, f, w = t
        harmonic = 2 if name.startswith("sin^2") else 3 if name.startswith("cos^3") else 1
        omegas = (w[0] + w[1],) if f is None else (harmonic * w,)
        if any(o * dr > math.pi for o in omegas):
            above.append(name)
        if np.max(np.abs(_term_values(t, r))) < TOL:
            vanishing.append(name)
    u = input_41(reading, form, K) if example == "4.1" else input_44(reading, K)
    distinct = len(np.unique(np.round(u / TOL) * TOL))
    return {"example": example, "reading": reading, "form": form if example == "4.1" else None,
            "dr": dr, "span": [float(r[0]), float(r[-1])], "above_nyquist": above, "vanishing": vanishing,
            "distinct_values": int(distinct), "period": _period(u)}


# -- the plants ------------------------------------------------------------------------------------
def plant_414(y: float, y1: float, u: float, gain: float) -> float:
    """(4.14): ``y(k+1) = 0.2 [sin y(k) + cos y(k-1) + y(k) y(k-1)] + gain u(k)``."""
    return 0.2 * (math.sin(y) + math.cos(y1) + y * y1) + gain * u


def plant_chen(y: float, u: float) -> float:
    """Example 4.4 (Chen 1990): ``y(k+1) = 0.8 sin(2 y(k)) + 1.2 u(k)``."""
    return 0.8 * math.sin(2.0 * y) + 1.2 * u


def record_414(u: np.ndarray, gain: float, y0: float = 0.0) -> np.ndarray:
    y = np.zeros(len(u))
    y[0] = y0
    prev = y0
    for k in range(len(u) - 1):
        y[k + 1] = plant_414(y[k], prev, u[k], gain)
        prev = y[k]
    return y


def record_chen(u: np.ndarray) -> np.ndarray:
    y = np.zeros(len(u))
    for k in range(len(u) - 1):
        y[k + 1] = plant_chen(y[k], u[k])
    return y


def f_417(x: np.ndarray, u: float) -> np.ndarray:
    """The reading of (4.17): ``y'' = -5 y' - 4 cos y + 2 sin(8 y^2) + (1 + |y|) u``; ``x = (y, y')``."""
    y, v = x
    return np.array([v, -5.0 * v - 4.0 * math.cos(y) + 2.0 * math.sin(8.0 * y * y) + (1.0 + abs(y)) * u])


def rk4_417(x: np.ndarray, u: float, h: float) -> np.ndarray:
    """One RK4 step of (4.17) with u held over the step."""
    k1 = f_417(x, u)
    k2 = f_417(x + 0.5 * h * k1, u)
    k3 = f_417(x + 0.5 * h * k2, u)
    k4 = f_417(x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def reference_42(t: np.ndarray, omegas) -> np.ndarray:
    """The PD loop's reference ``0.25 sum sin(w t)`` for the identification record of Example 4.2."""
    w1, w2, w3, w4 = omegas
    return 0.25 * (np.sin(w1 * t) + np.sin(w2 * t) + np.sin(w3 * t) + np.sin(w4 * t))


def record_417(K: int, h: float, pd, omegas) -> tuple[np.ndarray, np.ndarray]:
    """(y, y') samples and inputs of the PD loop ``u = kp (r - y) - kd y'`` from rest."""
    kp, kd = pd
    t = np.arange(K) * h
    r = reference_42(t, omegas)
    x = np.zeros(2)
    X, U = np.zeros((K, 2)), np.zeros(K)
    for k in range(K):
        X[k] = x
        U[k] = kp * (r[k] - x[0]) - kd * x[1]
        x = rk4_417(x, U[k], h)
    return X, U


def sampling_zero(a: float, h: float) -> float:
    """Zero of the zero-order-hold discretization of ``1 / (s (s + a))`` with period ``h``."""
    e = math.exp(-a * h)
    return -(1.0 - e - a * h * e) / (a * h - 1.0 + e)
