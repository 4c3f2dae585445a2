"""The learner's SAC policy network run in numpy, from the project's policy weight format: the
safetensors bytes of `PolicyWeights.weights` (documented in common/src/policy/weights.rs), read here
without the safetensors package.

Hidden layers `h <- relu(W h + b)` from the observation, then a mean head `mu = W_mu h + b_mu` and a
log standard deviation head clamped to `log_std_bounds`; actions are `tanh(mu)` (deterministic) or
`tanh(mu + sigma * eps)`, `eps ~ N(0, I)` (stochastic), in [-1, 1]; an optional `action_dead_band`
tensor sends the actions smaller than it in magnitude as 0.
"""

from __future__ import annotations

import json
import struct

import numpy as np

FORMAT = "windfarm-rl policy"
"""The `format` metadata of every policy file."""
FORMAT_VERSION = "2"
"""The `format_version` metadata this package reads."""


def read_tensors(data: bytes) -> dict[str, np.ndarray]:
    """The named float32 tensors of a policy file (safetensors, format version 2).

    Raises:
        ValueError: the bytes are not such a file (the message says what is wrong).
    """
    if data[:8] == b"WFPOLICY":
        raise ValueError("policy weights: a retired version-1 file; this package reads format version 2")
    try:
        (header_len,) = struct.unpack_from("<Q", data, 0)
        header = json.loads(data[8 : 8 + header_len])
    except (struct.error, ValueError) as error:
        raise ValueError(f"policy weights: not a safetensors file ({error})") from None
    metadata = header.pop("__metadata__", {}) or {}
    if metadata.get("format") != FORMAT or metadata.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"policy weights: metadata {metadata} is not {FORMAT!r} version {FORMAT_VERSION}")
    body = memoryview(data)[8 + header_len :]
    tensors = {}
    for name, info in header.items():
        if info.get("dtype") != "F32":
            raise ValueError(f"policy weights: tensor {name} is {info.get('dtype')}, expected F32")
        begin, end = info["data_offsets"]
        if end > len(body):
            raise ValueError(f"policy weights: tensor {name} runs past the end of the data")
        values = np.frombuffer(body[begin:end], dtype="<f4")
        tensors[name] = values.reshape(info["shape"]).astype(np.float32)
    return tensors


class NumpyPolicy:
    """The squashed-Gaussian SAC actor of one weight file."""

    def __init__(self, data: bytes, version: int = 0) -> None:
        """Reads the network from `data` (a weight file's bytes); `version` is the policy version."""
        tensors = read_tensors(data)
        self.version = version
        self.hidden: list[tuple[np.ndarray, np.ndarray]] = []
        k = 0
        while f"hidden.{k}.weight" in tensors:
            self.hidden.append((tensors[f"hidden.{k}.weight"], tensors[f"hidden.{k}.bias"]))
            k += 1
        try:
            self.mean = (tensors["mean.weight"], tensors["mean.bias"])
            self.log_std = (tensors["log_std.weight"], tensors["log_std.bias"])
            self.log_std_min, self.log_std_max = (float(v) for v in tensors["log_std_bounds"])
        except KeyError as missing:
            raise ValueError(f"policy weights: tensor {missing} is missing") from None
        # Optional: actions smaller than this in magnitude are sent as 0 (the learner's
        # `[sac] action_dead_band`), as the Rust actor does.
        self.dead_band = float(tensors.get("action_dead_band", np.zeros(1, np.float32))[0])

    @property
    def observation_dim(self) -> int:
        """Length of one observation."""
        first = self.hidden[0][0] if self.hidden else self.mean[0]
        return int(first.shape[1])

    @property
    def action_dim(self) -> int:
        """Length of one action."""
        return int(self.mean[0].shape[0])

    def act(self, observation: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """`tanh(mu)`, or a sample `tanh(mu + sigma eps)` when `rng` is given."""
        h = np.asarray(observation, dtype=np.float32)
        for weight, bias in self.hidden:
            h = np.maximum(weight @ h + bias, 0.0)
        mu = self.mean[0] @ h + self.mean[1]
        if rng is None:
            action = np.tanh(mu)
        else:
            log_std = np.clip(self.log_std[0] @ h + self.log_std[1], self.log_std_min, self.log_std_max)
            action = np.tanh(mu + np.exp(log_std) * rng.standard_normal(mu.shape).astype(np.float32))
        return np.where(np.abs(action) < self.dead_band, np.float32(0.0), action)
