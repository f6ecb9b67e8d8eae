"""The TORA sensor: what the controller measures of the plant's nine signals.

Per channel (q1 q2 q3 dq1 dq2 dq3 ddq1 ddq2 ddq3) a transport delay in whole
communication steps, a bias, additive Gaussian noise, a quantization step and a
first-order low-pass; all zero by default, which is the identity bit for bit.  The
noise comes from a counter-based generator written out here (SplitMix64 finalizer,
Box-Muller), a pure function of (seed, channel, point): the same seed gives the same
stream after an FMU state restore, in any master, and in the native twin
(fmus/ToraSensorNative/torasensor_native.c), which computes the same bits.

Standard library only: this module ships inside the ToraSensor FMU under this name.
"""

from __future__ import annotations

import math
from dataclasses import field, fields, make_dataclass

__all__ = [
    "CHANNELS",
    "INPUT_SIGNALS",
    "MAX_DELAY",
    "OUTPUT_DEPENDENCIES",
    "OUTPUT_SIGNALS",
    "Sensor",
    "SensorParameters",
    "round_half_even",
    "standard_normal",
    "uniform_pair",
]

FIXED = "fixed"
#: The largest transport delay, in communication steps.
MAX_DELAY = 1000
#: (name, description, unit): the plant's outputs of the same names, in this order.
CHANNELS = (
    ("q1", "beam angle from the vertical", "rad"),
    ("q2", "dial angle relative to the beam", "rad"),
    ("q3", "cart position", "m"),
    ("dq1", "beam angular velocity", "rad/s"),
    ("dq2", "dial angular velocity", "rad/s"),
    ("dq3", "cart velocity", "m/s"),
    ("ddq1", "beam angular acceleration", "rad/s2"),
    ("ddq2", "dial angular acceleration", "rad/s2"),
    ("ddq3", "cart acceleration", "m/s2"),
)
CHANNEL_NAMES = tuple(name for name, _, _ in CHANNELS)
#: The inputs (the true values): (name, description, unit, start).
INPUT_SIGNALS = [(name, f"true {text}", unit, 0.0) for name, text, unit in CHANNELS]
#: The outputs (what the controller reads): (name, description, unit).
OUTPUT_SIGNALS = [(f"{name}_measured", f"measured {text}", unit) for name, text, unit in CHANNELS]
#: Each output depends on its own input only (ModelStructure dependencies).
OUTPUT_DEPENDENCIES = {f"{name}_measured": (name,) for name in CHANNEL_NAMES}

#: The kinds of per-channel parameter, in value-reference order: (prefix, type, text, unit or None for the channel's).
PARAMETER_KINDS = (
    ("sigma", "float", "standard deviation of the additive Gaussian noise on", None),
    ("bias", "float", "constant bias added to", None),
    ("quantum", "float", "quantization step (0: off) of", None),
    ("delay", "int", "transport delay in whole communication steps (0..1000) of", ""),
    ("tau", "float", "time constant of the first-order low-pass (0: off) on", "s"),
)


def _param(default, description: str, unit: str):
    return field(default=default, metadata={"description": description, "unit": unit, "variability": FIXED})


def _parameter_fields() -> list[tuple[str, str, object]]:
    rows = [("seed", "int", _param(0, "seed of the noise generator (>= 0)", ""))]
    for prefix, kind, text, unit in PARAMETER_KINDS:
        for name, _, channel_unit in CHANNELS:
            default = 0 if kind == "int" else 0.0
            rows.append((f"{prefix}_{name}", kind, _param(default, f"{text} {name}", channel_unit if unit is None else unit)))
    return rows


def _problems(self) -> list[str]:
    """Every out-of-range value, each as 'name = value: allowed range'."""
    found = [
        f"{f.name} = {getattr(self, f.name)!r}: must be finite"
        for f in fields(self)
        if f.type == "float" and not math.isfinite(getattr(self, f.name))
    ]
    if found:
        return found
    if not self.seed >= 0:
        found.append(f"seed = {self.seed!r}: must be >= 0")
    for prefix in ("sigma", "quantum", "tau"):
        for name in CHANNEL_NAMES:
            value = getattr(self, f"{prefix}_{name}")
            if not value >= 0.0:
                found.append(f"{prefix}_{name} = {value!r}: must be >= 0")
    for name in CHANNEL_NAMES:
        value = getattr(self, f"delay_{name}")
        if not 0 <= value <= MAX_DELAY:
            found.append(f"delay_{name} = {value!r}: must be in 0..{MAX_DELAY}")
    return found


def _channel(self, prefix: str) -> list:
    """The nine values of one kind of parameter, in channel order."""
    return [getattr(self, f"{prefix}_{name}") for name in CHANNEL_NAMES]


#: seed, then sigma_*, bias_*, quantum_*, delay_*, tau_* per channel; all zero: the identity.
SensorParameters = make_dataclass(
    "SensorParameters",
    _parameter_fields(),
    namespace={"problems": _problems, "channel": _channel, "__module__": __name__},
)

# -- the noise generator --------------------------------------------------------------------
MASK = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15  # SplitMix64's increment, 2^64 / golden ratio
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
TWO_PI = 6.283185307179586  # math.tau
UNIT = 2.0 ** -53


def mix64(z: int) -> int:
    """SplitMix64's finalizer: a bijection of 64-bit words."""
    z = ((z ^ (z >> 30)) * MIX1) & MASK
    z = ((z ^ (z >> 27)) * MIX2) & MASK
    return z ^ (z >> 31)


def stream_key(seed: int, channel: int) -> int:
    """The key of one channel's stream: distinct for every (seed, channel 0..8)."""
    return mix64(((16 * seed + channel + 1) * GOLDEN) & MASK)


def uniform_pair(key: int, n: int) -> tuple[float, float]:
    """Draws 2n+1 and 2n+2 of the SplitMix64 sequence from ``key``, as u1 in (0, 1] and u2 in [0, 1)."""
    a = mix64((key + (2 * n + 1) * GOLDEN) & MASK)
    b = mix64((key + (2 * n + 2) * GOLDEN) & MASK)
    return ((a >> 11) + 1) * UNIT, (b >> 11) * UNIT


def standard_normal(key: int, n: int) -> float:
    """z(seed, channel, n): Box-Muller, cosine branch."""
    u1, u2 = uniform_pair(key, n)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(TWO_PI * u2)


def round_half_even(x: float) -> float:
    """To the nearest integer, ties to even, keeping the sign (-0.3 -> -0.0) and
    passing infinities and NaN through, as C's round-based py_round does."""
    if not math.isfinite(x):
        return x
    return math.copysign(float(round(x)), x)


# -- the sensor -----------------------------------------------------------------------------
class Sensor:
    """The nine channels over the communication points n = 0, 1, 2, ...

    ``outputs(x)`` is what the sensor reads at point n for the true values x (set at
    that point), from the state committed at n - 1; ``commit(x, y, h)`` makes point n's
    samples and filter states the past and moves to n + 1, with h the step size of
    the step that starts at n (it sets the low-pass's factor at n + 1).

    The FMU's rule on top of these: ``read(x)`` is a get at point n (its inputs and
    outputs are remembered as point n's last evaluation), ``advance(x, h)`` a doStep
    with the inputs x set now, which commits the last evaluation at n, not x (x only
    when there was no read at n).  A master that sets the inputs of point n + 1 before
    the doStep at n (Gauss-Seidel, the sensor after the plant) thus still records the
    sample it read at n.
    """

    def __init__(self, params) -> None:
        self.params = params
        self.seed = params.seed
        self.sigma = params.channel("sigma")
        self.bias = params.channel("bias")
        self.quantum = params.channel("quantum")
        self.delay = params.channel("delay")
        self.tau = params.channel("tau")
        self.keys = [stream_key(self.seed, c) for c in range(len(CHANNELS))]
        self.n = 0
        #: Per channel with a delay d: x[k] at k mod d (the last d committed samples).
        self.history = [[0.0] * d for d in self.delay]
        self.filtered = [0.0] * len(CHANNELS)  # y[n - 1]
        self.step = 0.0  # h of the last committed step
        #: (inputs, outputs) of the last read at point n; None: no read since the last commit.
        self.evaluation: tuple[list[float], list[float]] | None = None

    def _sample(self, c: int, x: float) -> float:
        d = self.delay[c]
        if d == 0:
            return x
        k = self.n - d
        if k >= 0:
            return self.history[c][k % d]
        return x if self.n == 0 else self.history[c][0]  # x before the first sample is x[0]

    def outputs(self, x) -> list[float]:
        """The measured values at point n (nothing is changed)."""
        n = self.n
        result = []
        for c in range(len(CHANNELS)):
            v = self._sample(c, x[c])
            if self.bias[c] != 0.0:
                v = v + self.bias[c]
            if self.sigma[c] > 0.0:
                v = v + self.sigma[c] * standard_normal(self.keys[c], n)
            q = self.quantum[c]
            if q > 0.0:
                v = q * round_half_even(v / q)
            tau = self.tau[c]
            if tau > 0.0 and n > 0:
                previous = self.filtered[c]
                v = previous + (1.0 - math.exp(-self.step / tau)) * (v - previous)
            result.append(v)
        return result

    def read(self, x) -> list[float]:
        """The measured values at point n for the inputs x, remembered as point n's last evaluation."""
        y = self.outputs(x)
        self.evaluation = (list(x), list(y))
        return y

    def committed_inputs(self, x) -> list[float]:
        """The inputs a doStep at point n commits when x is set now: the last read's, else x."""
        return list(self.evaluation[0] if self.evaluation is not None else x)

    def advance(self, x, step: float) -> None:
        """doStep at point n with the inputs x set now: commit the last evaluation at n
        (evaluate x first if there was no read at n), then n + 1."""
        if self.evaluation is None:
            self.read(x)
        inputs, outputs = self.evaluation
        self.commit(inputs, outputs, step)

    def commit(self, x, y, step: float) -> None:
        """Point n done: its inputs x and outputs y become the past; n + 1 next."""
        for c, d in enumerate(self.delay):
            if d:
                self.history[c][self.n % d] = x[c]
        self.filtered = list(y)
        self.step = step
        self.n += 1
        self.evaluation = None

    def snapshot(self) -> dict:
        evaluation = None if self.evaluation is None else [list(v) for v in self.evaluation]
        return {"n": self.n, "history": [list(h) for h in self.history], "filtered": list(self.filtered),
                "step": self.step, "evaluation": evaluation}

    def restore(self, snapshot: dict) -> None:
        self.n = snapshot["n"]
        self.history = [list(h) for h in snapshot["history"]]
        self.filtered = list(snapshot["filtered"])
        self.step = snapshot["step"]
        evaluation = snapshot["evaluation"]
        self.evaluation = None if evaluation is None else (list(evaluation[0]), list(evaluation[1]))
