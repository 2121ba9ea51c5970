"""Static multilayer perceptron of Sec. 3.5.1 (Figs. 3.12-3.14), pure numpy.

Structure. ``sizes = (n_0, n_1, ..., n_L)``: a linear input layer of ``n_0``
nodes (it only distributes the, optionally scaled, inputs), ``L - 1`` hidden
layers of bipolar sigmoids and a linear output layer of ``n_L`` nodes. The
dissertation counts every layer, the input one included: ``(2, 6, 1)`` is its
"3-layer network", ``(2, 3, 3, 1)`` a 4-layer one, ``(11, 11, 20, 1)`` the
classifier of Sec. 3.5.4.

Node i of layer l (3.22)::

    alpha_i = sum_j w_ij x_j          (x_j the outputs of layer l-1)
    x_i     = f(alpha_i) = 2 / (1 + exp(-(alpha_i + theta_i))) - 1

so each neuron has its own bias theta_i, which enters like a weight on a
constant input 1. In this module the "linear sum" of a neuron is
``a_i = alpha_i + theta_i`` (what the sigmoid is applied to); its derivative is
(3.33) ``df/da = (1 - x^2) / 2``. ``f(a) = tanh(a / 2)`` exactly, which is how it
is evaluated: it cannot overflow for any ``a``. The output layer is linear,
``y_i = a_i`` (weights and a bias too).

State. ``Mlp`` keeps an immutable :class:`MlpConfig` (the sizes), the explicit
weights ``weights[l]`` of shape ``(n_{l+1}, n_l)`` (row i: the weights into node
i) and ``biases[l]`` of shape ``(n_{l+1},)``, and an :class:`InputScaler`
``x_scaled = (x - offset) / scale`` applied before the input layer and stored
with the weights. Nothing here mutates a net in place: training
(``arm_networks.training``) returns a new one.

Extreme inputs. Scaled inputs are clipped to ``+-INPUT_CLIP`` (1e6) before the
input layer so that any finite input gives a finite output (a finite product
``w * x`` cannot overflow and ``inf - inf`` cannot occur). For inputs of
ordinary size (the scaler maps the training data to [-1, 1]) the clip is
inactive and the net is exactly (3.22).

Serialization. :meth:`Mlp.to_dict` gives a JSON-able dict (Python floats,
whose ``repr``, which ``json`` writes, round-trips float64 exactly), and
:meth:`Mlp.from_dict` restores the same net to the last bit.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

FORMAT = "nn_arm_control.mlp"
VERSION = 1
INPUT_CLIP = 1e6


def bipolar_sigmoid(a):
    """(3.22) ``2 / (1 + exp(-a)) - 1`` (``a = alpha + theta``), computed as ``tanh(a/2)``; range (-1, 1)."""
    return np.tanh(0.5 * np.asarray(a, dtype=float))


def bipolar_sigmoid_derivative_from_output(x):
    """(3.33) ``f'(a) = (1 - x^2) / 2`` in terms of the node output ``x = f(a)``."""
    x = np.asarray(x, dtype=float)
    return 0.5 * (1.0 - x * x)


def _as_float_array(values, name: str) -> np.ndarray:
    arr = np.array(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


@dataclass(frozen=True)
class MlpConfig:
    """Layer sizes ``(n_0, ..., n_L)``: input, hidden layers (bipolar sigmoids), output (linear)."""

    sizes: tuple[int, ...]

    def __post_init__(self):
        sizes = tuple(int(n) for n in self.sizes)
        if len(sizes) < 2 or any(n < 1 for n in sizes) or any(int(n) != n for n in self.sizes):
            raise ValueError(f"sizes must be at least two positive layer sizes, got {self.sizes!r}")
        object.__setattr__(self, "sizes", sizes)

    @property
    def n_inputs(self) -> int:
        return self.sizes[0]

    @property
    def n_outputs(self) -> int:
        return self.sizes[-1]

    @property
    def n_layers(self) -> int:
        """Layers counted as in the dissertation, the input layer included."""
        return len(self.sizes)

    @property
    def n_params(self) -> int:
        """Number of weights and biases: ``sum_l (n_l + 1) n_{l+1}``."""
        return sum((a + 1) * b for a, b in zip(self.sizes[:-1], self.sizes[1:]))

    def weight_shapes(self) -> list[tuple[int, int]]:
        return [(b, a) for a, b in zip(self.sizes[:-1], self.sizes[1:])]


@dataclass(frozen=True, eq=False)
class InputScaler:
    """Per-feature affine map applied before the input layer: ``(x - offset) / scale``."""

    offset: np.ndarray
    scale: np.ndarray

    def __post_init__(self):
        offset = _as_float_array(self.offset, "scaler offset").reshape(-1)
        scale = _as_float_array(self.scale, "scaler scale").reshape(-1)
        if offset.shape != scale.shape:
            raise ValueError(f"offset and scale must have the same length, got {offset.shape} and {scale.shape}")
        if np.any(scale <= 0):
            raise ValueError("scaler scale must be positive")
        offset.setflags(write=False)
        scale.setflags(write=False)
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "scale", scale)

    @classmethod
    def identity(cls, n: int) -> "InputScaler":
        return cls(np.zeros(n), np.ones(n))

    @classmethod
    def fit(cls, X, method: str = "range") -> "InputScaler":
        """Scaler from data ``X`` (samples x features).

        ``range``: each feature's [min, max] onto [-1, 1]; ``std``: zero mean, unit
        standard deviation. A constant feature gets scale 1 (it is only shifted),
        so a binary status input that never changes in the data stays usable.
        """
        X = _as_float_array(X, "X")
        if X.ndim != 2 or X.shape[0] < 1:
            raise ValueError(f"X must be (samples, features), got shape {X.shape}")
        if method == "range":
            lo, hi = X.min(axis=0), X.max(axis=0)
            offset, scale = 0.5 * (lo + hi), 0.5 * (hi - lo)
        elif method == "std":
            offset, scale = X.mean(axis=0), X.std(axis=0)
        else:
            raise ValueError(f"method must be 'range' or 'std', got {method!r}")
        scale = np.where(scale > 1e-12 * np.maximum(1.0, np.abs(offset)), scale, 1.0)
        return cls(offset, scale)

    @property
    def n(self) -> int:
        return self.offset.shape[0]

    def apply(self, x) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.offset) / self.scale

    def to_dict(self) -> dict:
        return {"offset": self.offset.tolist(), "scale": self.scale.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "InputScaler":
        return cls(np.array(d["offset"], dtype=float), np.array(d["scale"], dtype=float))

    def __eq__(self, other) -> bool:
        return (isinstance(other, InputScaler) and np.array_equal(self.offset, other.offset)
                and np.array_equal(self.scale, other.scale))


class Mlp:
    """A feed-forward net: linear input layer, bipolar-sigmoid hidden layers (3.22), linear output.

    Build one with :meth:`create` (deterministic random weights from a seed) or
    from explicit ``weights`` / ``biases``. ``forward`` / ``predict`` take one
    sample ``(n_0,)`` -> ``(n_L,)`` or a batch ``(N, n_0)`` -> ``(N, n_L)``.
    """

    def __init__(self, config: MlpConfig | Sequence[int], weights: Sequence, biases: Sequence,
                 scaler: InputScaler | None = None):
        self.config = config if isinstance(config, MlpConfig) else MlpConfig(tuple(config))
        shapes = self.config.weight_shapes()
        if len(weights) != len(shapes) or len(biases) != len(shapes):
            raise ValueError(f"sizes {self.config.sizes} need {len(shapes)} weight matrices and bias vectors, "
                             f"got {len(weights)} and {len(biases)}")
        self.weights: list[np.ndarray] = []
        self.biases: list[np.ndarray] = []
        for l, ((r, c), w, b) in enumerate(zip(shapes, weights, biases)):
            w = _as_float_array(w, f"weights[{l}]")
            b = _as_float_array(b, f"biases[{l}]")
            if w.shape != (r, c) or b.shape != (r,):
                raise ValueError(f"layer {l}: weights must be {(r, c)} and biases {(r,)}, got {w.shape} and {b.shape}")
            self.weights.append(w)
            self.biases.append(b)
        self.scaler = InputScaler.identity(self.config.n_inputs) if scaler is None else scaler
        if self.scaler.n != self.config.n_inputs:
            raise ValueError(f"scaler has {self.scaler.n} features, the net {self.config.n_inputs} inputs")

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(cls, sizes: Sequence[int], seed: int = 0, init_range: float | None = None,
               scaler: InputScaler | None = None) -> "Mlp":
        """Random initial weights and biases (Step 1 of Sec. 3.5.2), deterministic from ``seed``.

        Every weight and bias of layer l is uniform in ``[-r_l, r_l]`` with
        ``r_l = init_range`` or, by default, ``2 / sqrt(n_l)`` (``n_l`` the
        number of inputs of the layer; inputs of order 1, as the scaler makes
        them): the usual ``1 / sqrt(n)`` range for a tanh unit, doubled because
        (3.22) is ``tanh(a / 2)``, so the sigmoids start neither saturated nor
        all in their linear range. Drawn layer by layer, weights then biases,
        from ``numpy.random.default_rng(seed)``.
        """
        config = MlpConfig(tuple(sizes))
        rng = np.random.default_rng(seed)
        weights, biases = [], []
        for r, c in config.weight_shapes():
            lim = float(init_range) if init_range is not None else 2.0 / np.sqrt(c)
            weights.append(rng.uniform(-lim, lim, size=(r, c)))
            biases.append(rng.uniform(-lim, lim, size=r))
        return cls(config, weights, biases, scaler)

    def copy(self) -> "Mlp":
        return Mlp(self.config, self.weights, self.biases, self.scaler)

    def with_params(self, weights: Sequence, biases: Sequence) -> "Mlp":
        """The same structure and scaler with other weights and biases."""
        return Mlp(self.config, weights, biases, self.scaler)

    def with_scaler(self, scaler: InputScaler) -> "Mlp":
        return Mlp(self.config, self.weights, self.biases, scaler)

    @property
    def sizes(self) -> tuple[int, ...]:
        return self.config.sizes

    @property
    def n_params(self) -> int:
        return self.config.n_params

    def flat_params(self) -> np.ndarray:
        """All weights and biases as one vector: layer by layer, ``weights[l]`` row-major then ``biases[l]``."""
        return np.concatenate([np.concatenate([w.ravel(), b]) for w, b in zip(self.weights, self.biases)])

    def with_flat_params(self, theta) -> "Mlp":
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_params,):
            raise ValueError(f"expected {self.n_params} parameters, got shape {theta.shape}")
        weights, biases, i = [], [], 0
        for r, c in self.config.weight_shapes():
            weights.append(theta[i:i + r * c].reshape(r, c))
            i += r * c
            biases.append(theta[i:i + r])
            i += r
        return self.with_params(weights, biases)

    # ------------------------------------------------------------------ evaluation
    def _check_input(self, x) -> tuple[np.ndarray, bool]:
        x = np.asarray(x, dtype=float)
        single = x.ndim == 1
        X = x[None, :] if single else x
        if X.ndim != 2 or X.shape[1] != self.config.n_inputs:
            raise ValueError(f"input must be ({self.config.n_inputs},) or (N, {self.config.n_inputs}), "
                             f"got shape {x.shape}")
        return X, single

    def activations(self, x) -> list[np.ndarray]:
        """Outputs of every layer for a batch ``(N, n_0)``: ``[x^0 (scaled, clipped input), x^1, ..., y]``."""
        X, _ = self._check_input(x)
        out = [np.clip(self.scaler.apply(X), -INPUT_CLIP, INPUT_CLIP)]
        last = len(self.weights) - 1
        for l, (w, b) in enumerate(zip(self.weights, self.biases)):
            a = out[-1] @ w.T + b
            out.append(a if l == last else bipolar_sigmoid(a))
        return out

    def forward(self, x) -> np.ndarray:
        """Net output for one sample ``(n_0,)`` -> ``(n_L,)`` or a batch ``(N, n_0)`` -> ``(N, n_L)``.

        A row of a batch agrees with the single-sample call to rounding (the
        matrix products may sum in another order), not necessarily bit for bit.
        """
        X, single = self._check_input(x)
        y = self.activations(X)[-1]
        return y[0] if single else y

    predict = forward
    __call__ = forward

    def mse(self, X, Y) -> float:
        """Mean over samples and outputs of ``(y_d - y)^2``."""
        Y = np.asarray(Y, dtype=float)
        Yhat = self.forward(np.asarray(X, dtype=float).reshape(-1, self.config.n_inputs))
        with np.errstate(over="ignore"):         # a diverged net has an infinite error, not a warning
            return float(np.mean((Y.reshape(Yhat.shape) - Yhat) ** 2))

    def deltas(self, xs: list[np.ndarray], error: np.ndarray) -> list[np.ndarray]:
        """Back-propagated errors (3.28)-(3.33) at each layer's linear sum, for a batch.

        ``xs`` from :meth:`activations`, ``error = y_d - y`` (N, n_L). Returns
        ``D[l]`` (N, n_{l+1}) for l = 0 .. L-1: ``D = y_d - y`` at the linear
        output layer (3.30), ``D_j = f'(a_j) sum_k D_k w_kj`` at a hidden node
        (3.32)-(3.33), ``f' = (1 - x_j^2)/2``. ``D_j = -dE/da_j`` with
        ``E = 1/2 sum (y_d - y)^2`` (3.24), which is the ``delta_j`` of (3.23)
        and the ``e_j`` of the RLS update (3.34).
        """
        D = [None] * len(self.weights)
        D[-1] = np.asarray(error, dtype=float)
        for l in range(len(self.weights) - 2, -1, -1):
            D[l] = bipolar_sigmoid_derivative_from_output(xs[l + 1]) * (D[l + 1] @ self.weights[l + 1])
        return D

    def gradient(self, x, y_d) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Gradient of ``E = 1/2 sum (y_d - y)^2`` (summed over a batch) w.r.t. weights and biases.

        ``dE/dw_ji = -D_j x_i`` and ``dE/dtheta_j = -D_j`` (3.27); back-propagation
        (3.23) steps along minus this.
        """
        X, _ = self._check_input(x)
        Yd = np.asarray(y_d, dtype=float).reshape(X.shape[0], self.config.n_outputs)
        xs = self.activations(X)
        D = self.deltas(xs, Yd - xs[-1])
        gw = [-(d.T @ xin) for d, xin in zip(D, xs[:-1])]
        gb = [-d.sum(axis=0) for d in D]
        return gw, gb

    # ------------------------------------------------------------------ serialization
    def to_dict(self) -> dict:
        """JSON-able dict; ``from_dict(json.loads(json.dumps(d)))`` restores the net exactly."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "sizes": list(self.config.sizes),
            "activation": "bipolar_sigmoid 2/(1+exp(-(alpha+theta)))-1 (3.22); linear input and output layers",
            "weights": [w.tolist() for w in self.weights],
            "biases": [b.tolist() for b in self.biases],
            "scaler": self.scaler.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Mlp":
        if d.get("format") != FORMAT or d.get("version") != VERSION:
            raise ValueError(f"not an {FORMAT} version {VERSION} dict: format={d.get('format')!r}, "
                             f"version={d.get('version')!r}")
        config = MlpConfig(tuple(d["sizes"]))
        weights = [np.array(w, dtype=float).reshape(s) for w, s in zip(d["weights"], config.weight_shapes())]
        return cls(config, weights, [np.array(b, dtype=float) for b in d["biases"]],
                   InputScaler.from_dict(d["scaler"]))

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict()) + "\n")

    @classmethod
    def load(cls, path) -> "Mlp":
        return cls.from_dict(json.loads(Path(path).read_text()))

    def __eq__(self, other) -> bool:
        return (isinstance(other, Mlp) and self.config == other.config and self.scaler == other.scaler
                and all(np.array_equal(a, b) for a, b in zip(self.weights, other.weights))
                and all(np.array_equal(a, b) for a, b in zip(self.biases, other.biases)))

    def __repr__(self) -> str:
        return f"Mlp(sizes={self.config.sizes}, n_params={self.n_params})"
