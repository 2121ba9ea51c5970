"""The trained NN classifier that replaces the rule base (Sec. 3.5.4) as a :class:`Supervisor`.

One MLP 11-11-20-1 per joint (:mod:`arm_networks.mlp`: a linear input
layer, two hidden layers of bipolar sigmoids (3.22), a linear output), trained
with the rule base as teacher (``arm_train_classifier``,
:mod:`arm_runtime.train_classifier`). At sample k every joint's net sees
the same 11 inputs (:func:`features`), scaled with the :class:`InputScaler`
stored with its weights::

    y_d(k+1), y'_d(k+1), y''_d(k+1) of joints 1, 2, 3   (9 values: positions, then velocities,
                                                         then accelerations, joint order)
    power status  1 motors energized, 0 power failure   (obs.power of sample k)
    load status   0 no load, 1 an unknown load grasped  (obs.load of sample k)

and its raw output ``score`` is the control to use, as a number: the teacher
signal was 1 for control 1 and 2 for control 2, so the decision is control 1
if ``score < threshold`` (1.5, the midpoint; stored in the weights file) and
control 2 otherwise, in force from sample k+1 like every supervisor decision.
``Decision.source`` is ``"classifier"`` and ``Decision.score`` the raw output.

Reading of the scan (Sec. 3.5.4, p. 134): "For a unique representation of each
different trajectory, the values of y, y' and y'' [OCR: "v, iJ and ii"] for
the first three joints of the manipulator were used as inputs", and Sec. 3.5
speaks of presenting "trajectories or portions of trajectories representing
component motions" to the net. The inputs represent the *trajectory*, so they
are read as the desired values, and at k+1, the sample the decision is for:
the rule base looks at the same look-ahead (Rule 2 and y* use y''_d(k+1)), the
values are known before the motion (no sensor noise, no acceleration to
differentiate from measured velocities), and the data set then does not depend
on the controller's numerics (only the teacher's labels do). Measured values
(y, y' at k and a backward-difference y'') were tried in an exploration with
the same settings and agreed with the rule base no better (training 86 / 98 /
97 %, composite 40 / 81 / 91 % on joints 1 / 2 / 3, against 85 / 98 / 95 % and
57 / 81 / 84 % for the desired values).

Selection (``selection``, the parameter file's top-level key it shares with
the rule base, or the node parameter): ``per_joint`` - each joint's net
decides its own control; ``common`` - one selection for all joints, as the
run of Figs. 3.20-3.21 makes it ("all three joints were required to make the
same selection of adaptive control algorithm at any given instant", OCR line
4085), combined as the rule base's common selection does (without its Rule 1
hold, which the net does not have): control 1 for every joint if any joint's
net asks for it, else control 2; the source names the joint that asked
(``classifier (joint_2)``), the scores stay each net's own.

The net has no memory: the rule base's Rule 1 (hold a control m_1 samples)
and the windows of Rules 2 and 3 and of the load rule depend on the past, which
the 11 inputs do not show (a power failure of 4 samples is followed by 12 more
of control 1 with ``power = 1``), so the net can only approximate them: the
agreement is measured, not assumed (``agreement`` in the weights file and
``docs/composite_report.md``). A non-finite score (only possible for
non-finite inputs) keeps the joint's current variant.

Evaluation. The three nets are evaluated together (the input scaled once when
they share a scaler, one matrix product per layer for all joints); the scores
equal :meth:`Mlp.forward` of each net to rounding (the products may sum in
another order). The in-process engine and the ``supervisor`` node run this
same code, so both paths take the same decisions bit for bit.
"""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from arm_interfaces.signals import Observation
from arm_interfaces.yaml_io import load_json

from .base import Decision, Supervisor
from arm_networks.mlp import INPUT_CLIP, Mlp

FORMAT = "nn_arm_control.classifier"
VERSION = 1
SIZES = (11, 11, 20, 1)
DEFAULT_THRESHOLD = 1.5
N_JOINTS = 3
CONTROL_1, CONTROL_2 = 1, 2
SELECTIONS = ("per_joint", "common")   # as the rule base's (rule_supervisor.rules.SELECTIONS)
SOURCE = "classifier"
# Parameter names the classifier reads from the ``supervisor`` node's section (no dot: the rule
# base ignores names without one, so both units can share one parameter file).
WEIGHTS_PARAM = "classifier_weights"
THRESHOLD_PARAM = "classifier_threshold"


def feature_names(joint_names=("joint_1", "joint_2", "joint_3")) -> list[str]:
    """The 11 inputs, in order: ``y_d``, ``dy_d``, ``ddy_d`` of every joint at k+1, then power and load."""
    return ([f"y_d[k+1].{j}" for j in joint_names] + [f"dy_d[k+1].{j}" for j in joint_names]
            + [f"ddy_d[k+1].{j}" for j in joint_names] + ["power", "load"])


def features(obs: Observation) -> np.ndarray:
    """The 11 inputs of sample k (see the module text): the reference at k+1, power and load status."""
    r = obs.reference_next
    return np.concatenate((r.position[:N_JOINTS], r.velocity[:N_JOINTS], r.acceleration[:N_JOINTS],
                           (1.0 if obs.power else 0.0, 1.0 if obs.load else 0.0)))


def default_weights_file() -> Path:
    """The bundled weights, ``rule_supervisor/config/classifier.json``."""
    return Path(str(resources.files("rule_supervisor") / "config" / "classifier.json"))


def load_document(path=None) -> dict:
    """The weights file as a dict (``path`` None: the bundled one); ValueError if it is not one."""
    path = default_weights_file() if path is None else Path(path)
    if not path.is_file():
        raise ValueError(f"classifier weights file {path} not found; regenerate it with arm_train_classifier")
    doc = load_json(path, "classifier weights file")
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise ValueError(f"{path}: not an {FORMAT} version {VERSION} file")
    return doc


class ClassifierSupervisor(Supervisor):
    """Per joint an MLP 11-11-20-1; control 1 if its output is below ``threshold``, else control 2."""

    name = "classifier"
    reads_state = False     # the sample index, the reference, power, load and the diagnostics

    def __init__(self, nets: dict, threshold: float = DEFAULT_THRESHOLD, period: float = 0.01,
                 selection: str = "per_joint"):
        if not nets:
            raise ValueError("the classifier needs the net of at least one joint")
        for joint, net in nets.items():
            if not isinstance(net, Mlp):
                raise ValueError(f"{joint}: expected an Mlp, got {type(net).__name__}")
            if net.sizes[0] != SIZES[0] or net.sizes[-1] != 1:
                raise ValueError(f"{joint}: the net must have {SIZES[0]} inputs and 1 output, got sizes {net.sizes}")
        if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not math.isfinite(threshold):
            raise ValueError(f"threshold must be a finite number, got {threshold!r}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        if selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {selection!r}")
        self.selection = selection
        self.nets = dict(nets)
        self.joint_names = tuple(nets)
        self.threshold = float(threshold)
        self.period = float(period)
        self.variants: dict[str, int] = {}
        self._compile()

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_document(cls, doc: dict, joint_names=None, threshold=None, period: float = 0.01,
                      selection: str = "per_joint"):
        """From a weights-file dict; ``joint_names`` (None: the file's) must all have a net.
        ValueError, never a KeyError, for a document that lacks or garbles a part: a run-time
        switch to ``classifier`` is refused with the reason, and the running unit stays."""
        nets = doc.get("nets")
        if not isinstance(nets, dict):
            raise ValueError(f"the classifier weights have no 'nets' mapping of joint to net, got {nets!r:.60}")
        if joint_names is None:
            joints = doc.get("joints")
            if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
                raise ValueError(f"the classifier weights have no 'joints' list of names, got {joints!r:.60}")
            joint_names = joints
        names = tuple(joint_names)
        missing = [j for j in names if j not in nets]
        if missing:
            raise ValueError(f"the classifier weights have no net for joint(s) {', '.join(missing)} "
                             f"(they have {', '.join(map(str, nets))})")
        built = {}
        for j in names:
            try:
                built[j] = Mlp.from_dict(nets[j])
            except (KeyError, TypeError, AttributeError, IndexError, ValueError) as exc:
                what = f"missing {exc}" if isinstance(exc, KeyError) else " ".join(str(exc).split())
                raise ValueError(f"the classifier net of {j} is malformed ({what})") from None
        return cls(built, doc.get("threshold", DEFAULT_THRESHOLD) if threshold is None else threshold, period,
                   selection)

    @classmethod
    def from_file(cls, path=None, joint_names=None, threshold=None, period: float = 0.01,
                  selection: str = "per_joint"):
        """From a weights file (None: the bundled ``config/classifier.json``)."""
        path = default_weights_file() if path is None else Path(path)
        try:
            return cls.from_document(load_document(path), joint_names, threshold, period, selection)
        except ValueError as exc:
            text = str(exc)
            raise ValueError(text if str(path) in text else f"classifier weights file {path}: {text}") from None

    @classmethod
    def from_parameters(cls, joint_names, period: float, values: dict) -> "ClassifierSupervisor":
        """Build as the ``supervisor`` node is configured: ``classifier_weights`` (a path; empty or
        absent: the bundled file), ``classifier_threshold`` (absent: the file's) and ``selection``
        (shared with the rule base; absent: per_joint). The rule base's ``<joint>.<field>`` values
        and ``mode`` are not the classifier's and are ignored."""
        path = values.get(WEIGHTS_PARAM) or None
        threshold = values.get(THRESHOLD_PARAM)
        if threshold is not None and (isinstance(threshold, bool) or not isinstance(threshold, (int, float))):
            raise ValueError(f"{THRESHOLD_PARAM} must be a number, got {threshold!r}")
        return cls.from_file(path, tuple(joint_names), threshold, period, values.get("selection", "per_joint"))

    def _compile(self) -> None:
        """Stack the nets' layers for one evaluation of all joints (see the module text): the first
        layers one above the other (they see the same input), the deeper ones block-diagonal."""
        nets = [self.nets[j] for j in self.joint_names]
        first = nets[0].scaler
        self._shared = all(n.scaler == first for n in nets) and all(n.sizes == nets[0].sizes for n in nets)
        if not self._shared:
            return
        self._offset, self._scale = first.offset, first.scale
        self._layers = []
        for l in range(len(nets[0].weights)):
            if l == 0:
                W = np.vstack([n.weights[0] for n in nets])
            else:
                rows = sum(n.weights[l].shape[0] for n in nets)
                cols = sum(n.weights[l].shape[1] for n in nets)
                W = np.zeros((rows, cols))
                r = c = 0
                for n in nets:
                    w = n.weights[l]
                    W[r:r + w.shape[0], c:c + w.shape[1]] = w
                    r, c = r + w.shape[0], c + w.shape[1]
            self._layers.append((np.ascontiguousarray(W), np.concatenate([n.biases[l] for n in nets])))
        self._last = len(self._layers) - 1

    # -- evaluation ---------------------------------------------------------------
    def scores(self, x) -> np.ndarray:
        """Raw outputs of every joint's net for one input ``(11,)`` -> ``(J,)`` or a batch
        ``(N, 11)`` -> ``(N, J)``, columns in :attr:`joint_names` order."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and x.shape[0] == SIZES[0]:
            return self._score(x) if self._shared else np.array(
                [self.nets[j].forward(x)[0] for j in self.joint_names])
        if x.ndim != 2 or x.shape[1] != SIZES[0]:
            raise ValueError(f"input must be ({SIZES[0]},) or (N, {SIZES[0]}), got shape {x.shape}")
        if not self._shared:
            return np.column_stack([self.nets[j].forward(x)[:, 0] for j in self.joint_names])
        return np.array([self._score(row) for row in x]).reshape(x.shape[0], len(self.joint_names))

    def _score(self, x: np.ndarray) -> np.ndarray:
        """One sample through the stacked layers (a batch goes row by row through here too, so a
        row of a batch and the single-sample call agree bit for bit)."""
        h = x - self._offset
        h /= self._scale
        np.minimum(h, INPUT_CLIP, out=h)
        np.maximum(h, -INPUT_CLIP, out=h)
        last = self._last
        for l, (W, b) in enumerate(self._layers):
            h = W @ h
            h += b
            if l != last:
                h *= 0.5
                np.tanh(h, out=h)                                                  # (3.22)
        return h

    def classify(self, scores) -> np.ndarray:
        """Control 1 where ``score < threshold``, control 2 elsewhere (for finite scores, as :meth:`decide`)."""
        return np.where(np.asarray(scores) < self.threshold, CONTROL_1, CONTROL_2)

    # -- the Supervisor interface -----------------------------------------------
    def reset(self, obs: Observation, variants: dict[str, int]) -> None:
        missing = [j for j in self.joint_names if j not in variants]
        if missing:
            raise ValueError(f"no start variant for joint(s) {', '.join(missing)}")
        if len(obs.reference_next.position) < N_JOINTS:
            raise ValueError(f"the classifier's inputs need {N_JOINTS} joints, the arm has "
                             f"{len(obs.reference_next.position)}")
        self.variants = {j: int(variants[j]) for j in self.joint_names}

    def decide(self, obs: Observation, diagnostics: dict[str, dict]) -> list[Decision]:
        if not self.variants:
            raise RuntimeError("ClassifierSupervisor.decide before reset")
        s = self.scores(features(obs))
        out = []
        for joint, score in zip(self.joint_names, s.tolist()):
            if score < self.threshold:
                variant = CONTROL_1
            elif score >= self.threshold:
                variant = CONTROL_2
            else:                       # NaN: keep the variant in force
                variant = self.variants[joint]
            self.variants[joint] = variant
            out.append(Decision(joint, variant, SOURCE, score))
        if self.selection == "common":
            asked = next((d for d in out if d.variant == CONTROL_1 and d.score < self.threshold), None)
            if asked is not None:
                out = [Decision(d.joint, CONTROL_1, f"{SOURCE} ({asked.joint})", d.score) for d in out]
            elif any(d.score >= self.threshold for d in out):
                out = [Decision(d.joint, CONTROL_2, SOURCE, d.score) for d in out]
            # else every score is NaN: each joint keeps its variant
            self.variants = {d.joint: d.variant for d in out}
        return out
