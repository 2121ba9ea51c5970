"""NN_p of Sec. 5.3.3 and 5.5.2: the network that gives the switching term of the sliding-mode law.

In (5.7) the switching term is ``p sgn(s)``, a signed number. NN_p outputs that
signed number, ``w`` in ``[-p_max, p_max]`` (the scan: "values of p_i in the
range [-p_imax, +p_imax]"), after a hard limiter, from the state of the joint's
sliding motion and the line parameters; the law then uses ``w`` in place of
``p sgn(s)``. The reaching condition is "relaxed" (the scan): w need not have
the sign of s.

Inputs (:data:`FEATURES`), per joint at sample k:

* ``s(k)``, the surface value;
* ``r(k) = (s(k) - s(k-1)) / T + w(k-1)``: the rate of s the last command
  produced, plus that command. With ``s' = -w + v`` (the law's model error,
  the coupling and an unknown load in ``v``), ``r`` is the disturbance ``v`` as
  seen over the last sample;
* ``y_d(k)``, the desired rate of s: the reaching law's ``-p sgn(s)`` with the
  gain in force (p, or p_line / p_max of the schedule);
* the slope ``c`` (or ``2 lambda``) of the current surface.

NN_p is the inverse of the "plant" ``w -> s'``: given the state and the
desired rate it gives the w that produces it. Two networks, trained by
:mod:`arm_runtime.train_vsc` with the general-then-specialized scheme of Fig. 5.6:
a static MLP (:mod:`arm_networks.mlp`, the Chapter 3 network; the bundled
``vsc_nn_p.json``) and the dynamical network of Chapter 4 that the text
specifies (:class:`DynamicalNnP`, ``vsc_nn_p_dyn.json``). A weight file's
networks say which they are.

A finite input always gives an output in ``[-p_max, p_max]``: the MLP clips
its scaled inputs (any finite input gives a finite output) and the hard
limiter clips the output; a non-finite output (impossible for finite inputs,
but inputs may not be finite) is reported as None so that the law falls back
to ``p sgn(s)``.
"""
from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from arm_networks.dynamical import DynamicalNetwork
from arm_networks.mlp import INPUT_CLIP, InputScaler, Mlp
from arm_interfaces.yaml_io import load_json

FEATURES = ("s", "residual", "desired_rate", "slope")
INPUT_CLIP_DYN = 5.0     # standardized inputs beyond 5 sigma (the pushes, the grasp) saturate the dynamical net's input
FORMAT = "nn_arm_control.vsc_nn_p"
BUNDLED_FILE = "vsc_nn_p.json"


def hard_limit(w: float, p_max: float) -> float:
    """The hard limiter after NN_p: ``w`` clipped to ``[-p_max, p_max]``."""
    return p_max if w > p_max else (-p_max if w < -p_max else w)


def nn_p_output(net: Mlp, x, p_max: float) -> float | None:
    """NN_p's switching term for input ``x`` (:data:`FEATURES`), hard-limited; None if not finite."""
    with np.errstate(over="ignore", invalid="ignore"):
        y = float(net.predict(np.asarray(x, dtype=float))[0])
    if not math.isfinite(y):
        return None
    return hard_limit(y, p_max)


class FastNet:
    """The same net evaluated on Python floats, for the control loop: a 4-8-1 net through numpy's
    per-call overhead costs about 15 us, this about 3 us. Equal to :meth:`Mlp.predict` to rounding
    (the sums run in another order), and always the same bits for the same input."""

    def __init__(self, net: Mlp):
        if net.config.n_outputs != 1:
            raise ValueError("NN_p has one output")
        self.offset = [float(x) for x in net.scaler.offset]
        self.scale = [float(x) for x in net.scaler.scale]
        self.layers = [([[float(x) for x in row] for row in w], [float(x) for x in b])
                       for w, b in zip(net.weights, net.biases)]

    def __call__(self, x) -> float:
        clip = INPUT_CLIP
        h = []
        for xi, o, sc in zip(x, self.offset, self.scale):
            v = (xi - o) / sc
            h.append(clip if v > clip else (-clip if v < -clip else v))   # NaN passes through
        last = len(self.layers) - 1
        for l, (w, b) in enumerate(self.layers):
            out = []
            for row, bias in zip(w, b):
                a = bias
                for wi, hi in zip(row, h):
                    a += wi * hi
                out.append(a if l == last else math.tanh(0.5 * a))
            h = out
        return h[0]


class DynamicalNnP:
    """NN_p as the dynamical network of Chapter 4 (Sec. 4.2, (4.2)-(4.5); the text: "a multilayer dynamical
    neural network is used to generate the required control signals"): the features standardized by
    ``scaler`` and clipped to [-INPUT_CLIP_DYN, INPUT_CLIP_DYN], a constant 1 appended (the network has no
    biases), and the output ``y = c^T g(u*)`` times ``out_scale``. The hidden state relaxes from the
    previous sample's equilibrium (:class:`arm_networks.dynamical.Equilibrium`), so the net has state:
    :meth:`reset` at the start of every run."""

    kind = "dynamical"

    def __init__(self, net: DynamicalNetwork, scaler: InputScaler, out_scale: float):
        if net.config.n_inputs != len(FEATURES) + 1:
            raise ValueError(f"a dynamical NN_p has {len(FEATURES)} features and a constant input")
        self.net, self.scaler, self.out_scale = net, scaler, float(out_scale)
        self.offset = [float(x) for x in scaler.offset]
        self.scale = [float(x) for x in scaler.scale]
        self.reset()

    def reset(self) -> None:
        self.eq = self.net.equilibrium()

    def inputs(self, x) -> list[float]:
        z = []
        for xi, o, sc in zip(x, self.offset, self.scale):
            v = (xi - o) / sc
            z.append(INPUT_CLIP_DYN if v > INPUT_CLIP_DYN else (-INPUT_CLIP_DYN if v < -INPUT_CLIP_DYN else v))
        return z + [1.0]

    def __call__(self, x) -> float:
        return self.out_scale * self.net.output(self.inputs(x), self.eq)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "net": self.net.to_dict(), "scaler": self.scaler.to_dict(),
                "out_scale": self.out_scale}

    @classmethod
    def from_dict(cls, d: dict) -> "DynamicalNnP":
        return cls(DynamicalNetwork.from_dict(d["net"]), InputScaler.from_dict(d["scaler"]), d["out_scale"])


def fast_output(net: FastNet, x, p_max: float) -> float | None:
    """:func:`nn_p_output` on a :class:`FastNet`."""
    try:
        y = net(x)
    except OverflowError:
        return None
    if not math.isfinite(y):
        return None
    return hard_limit(y, p_max)


def bundled_path() -> Path:
    return Path(str(resources.files("nn_controllers").joinpath("config", BUNDLED_FILE)))


def save_networks(path, nets: dict, meta: dict) -> str:
    """Write the per-joint NN_p nets (and how they were made) as JSON; returns the text written."""
    doc = {"format": FORMAT, "version": 1, "features": list(FEATURES), "meta": meta,
           "networks": {name: net.to_dict() for name, net in sorted(nets.items())}}
    text = json.dumps(doc, indent=1, sort_keys=True) + "\n"
    Path(path).write_text(text)
    return text


def load_networks(path=None) -> dict[str, "Mlp | DynamicalNnP"]:
    """The per-joint NN_p nets of ``path`` (default: the bundled file); ValueError if unreadable."""
    p = bundled_path() if path in (None, "") else Path(path)
    try:
        doc = load_json(p, "NN_p weights file")
    except ValueError as exc:
        raise ValueError(f"cannot read NN_p weights {p}: {exc}") from None
    if doc.get("format") != FORMAT or doc.get("features") != list(FEATURES):
        raise ValueError(f"{p} is not an NN_p weight file of this version (format {FORMAT}, features {FEATURES})")
    return {name: DynamicalNnP.from_dict(d) if d.get("kind") == DynamicalNnP.kind else Mlp.from_dict(d)
            for name, d in doc["networks"].items()}
