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
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from arm_networks.dynamical import DynamicalNetwork
from arm_networks.mlp import INPUT_CLIP, InputScaler, Mlp
from arm_interfaces.yaml_io import MAX_JSON_BYTES, load_json_text, read_text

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
    per-call overhead costs about 15 us, this about 1 us (code unrolled for the layer sizes,
    :func:`_fast_source`). Equal to :meth:`Mlp.predict` to rounding (the sums run in another order),
    and always the same bits for the same input."""

    def __init__(self, net: Mlp):
        if net.config.n_outputs != 1:
            raise ValueError("NN_p has one output")
        self.offset = [float(x) for x in net.scaler.offset]
        self.scale = [float(x) for x in net.scaler.scale]
        self.layers = [([[float(x) for x in row] for row in w], [float(x) for x in b])
                       for w, b in zip(net.weights, net.biases)]
        sizes = (len(self.offset),) + tuple(len(b) for _, b in self.layers)
        self._params = tuple(self.offset + self.scale + [v for w, b in self.layers for row in w for v in row]
                             + [v for _, b in self.layers for v in b])
        self.forward = _baked_kernel(sizes, self._params)   # ``forward(x)``: what a call does, one call less

    def __call__(self, x) -> float:
        return self.forward(x)

    # The kernel is generated code (not picklable): a pickled net carries its parameters and rebuilds it.
    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "forward"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.forward = _baked_kernel((len(self.offset),) + tuple(len(b) for _, b in self.layers), self._params)


def _fast_source(sizes: tuple[int, ...]) -> str:
    """Source of the forward pass for layer ``sizes``: the inputs scaled and clipped to +-INPUT_CLIP (NaN
    passes through), then per layer ``a = bias + w_0 h_0 + w_1 h_1 + ...`` left to right and
    ``tanh(a / 2)`` (3.22) on the hidden layers; the parameters come flat, in ``FastNet._params`` order."""
    n0 = sizes[0]
    names = [f"o{j}" for j in range(n0)] + [f"s{j}" for j in range(n0)]
    for l in range(1, len(sizes)):
        names += [f"w{l}_{i}_{j}" for i in range(sizes[l]) for j in range(sizes[l - 1])]
    for l in range(1, len(sizes)):
        names += [f"b{l}_{i}" for i in range(sizes[l])]
    L = ["def forward(x, P):", "    " + ", ".join(names) + ", = P",
         "    " + ", ".join(f"x{j}" for j in range(n0)) + ", = x"]
    for j in range(n0):
        L += [f"    h0_{j} = (x{j} - o{j}) / s{j}",
              f"    h0_{j} = CLIP if h0_{j} > CLIP else (-CLIP if h0_{j} < -CLIP else h0_{j})"]
    last = len(sizes) - 1
    for l in range(1, len(sizes)):
        for i in range(sizes[l]):
            a = f"b{l}_{i} + " + " + ".join(f"w{l}_{i}_{j} * h{l - 1}_{j}" for j in range(sizes[l - 1]))
            L.append(f"    h{l}_{i} = {a}" if l == last else f"    h{l}_{i} = tanh(0.5 * ({a}))")
    L.append(f"    return h{last}_0")
    return "\n".join(L) + "\n"


@lru_cache(maxsize=256)
def _baked_kernel(sizes: tuple[int, ...], params: tuple[float, ...]):
    """``forward(x)``: :func:`_fast_source`'s pass with the parameters written in as constants (each
    ``repr``, parenthesized: the same floats), not unpacked per call; cached per net (a sweep's runs
    reuse it)."""
    lines = _fast_source(sizes).split("\n")
    names = [n.strip() for n in lines[1].strip()[:-len(", = P")].split(",")]
    values = dict(zip(names, params))
    body = [lines[0].replace("def forward(x, P):", "def forward(x):")] + lines[2:]
    src = re.sub(r"\b(o\d+|s\d+|w\d+_\d+_\d+|b\d+_\d+)\b", lambda mt: f"({values[mt.group(1)]!r})", "\n".join(body))
    scope = {"CLIP": INPUT_CLIP, "tanh": math.tanh}
    exec(compile(src, f"<NN_p forward {sizes}, weights compiled in>", "exec"), scope)
    return scope["forward"]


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


@lru_cache(maxsize=1)      # package data: where it is does not change within a process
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
    """The per-joint NN_p nets of ``path`` (default: the bundled file); ValueError if unreadable.
    The file is read every time; the nets of a text already read are copies of those built from it
    then (:data:`_BUILT`)."""
    p = bundled_path() if path in (None, "") else Path(path)
    try:
        text = read_text(p, "NN_p weights file", MAX_JSON_BYTES)
    except ValueError as exc:
        raise ValueError(f"cannot read NN_p weights {p}: {exc}") from None
    built = _BUILT.get(text)
    if built is None:
        built = _build_networks(p, text)
        if len(_BUILT) >= 16:
            _BUILT.clear()
        _BUILT[text] = built
    return {name: _copy(net) for name, net in built.items()}


# The nets built from a weight file's text, per process (a sweep builds each run's laws anew); only
# ever handed out as copies, so never changed.
_BUILT: dict[str, dict] = {}


def _copy(net):
    if isinstance(net, DynamicalNnP):
        return DynamicalNnP(net.net.copy(), net.scaler, net.out_scale)
    return net.copy()


def _build_networks(p: Path, text: str) -> dict:
    try:
        doc = load_json_text(text, f"NN_p weights file {p}")
    except ValueError as exc:
        raise ValueError(f"cannot read NN_p weights {p}: {exc}") from None
    if doc.get("format") != FORMAT or doc.get("features") != list(FEATURES):
        raise ValueError(f"{p} is not an NN_p weight file of this version (format {FORMAT}, features {FEATURES})")
    return {name: DynamicalNnP.from_dict(d) if d.get("kind") == DynamicalNnP.kind else Mlp.from_dict(d)
            for name, d in doc["networks"].items()}