"""The learner's SAC actor network run in numpy, from the project's policy weight format (the
bytes of `PolicyWeights.weights`; the format is documented in common/src/policy/weights.rs).

Hidden layers `h <- relu(W h + b)` from the observation, then a mean head `mu = W_mu h + b_mu` and a
log standard deviation head clamped to `log_std_bounds`; actions are `tanh(mu)` (deterministic) or
`tanh(mu + sigma * eps)`, `eps ~ N(0, I)` (stochastic), in [-1, 1].
"""

from __future__ import annotations

import struct

import numpy as np

MAGIC = b"WFPOLICY"
FORMAT_VERSION = 1


def read_tensors(data: bytes) -> dict[str, np.ndarray]:
    """The named float32 tensors of a version-1 weight file.

    Raises:
        ValueError: the bytes are not a version-1 weight file (the message says where it breaks).
    """
    if data[:8] != MAGIC:
        raise ValueError("policy weights: the data does not start with WFPOLICY")
    version, count = struct.unpack_from("<II", data, 8)
    if version != FORMAT_VERSION:
        raise ValueError(f"policy weights: format version {version}, this package reads {FORMAT_VERSION}")
    offset, tensors = 16, {}
    try:
        for _ in range(count):
            (name_len,) = struct.unpack_from("<I", data, offset)
            name = data[offset + 4 : offset + 4 + name_len].decode()
            offset += 4 + name_len
            (ndim,) = struct.unpack_from("<I", data, offset)
            shape = struct.unpack_from(f"<{ndim}Q", data, offset + 4)
            offset += 4 + 8 * ndim
            size = int(np.prod(shape)) if shape else 1
            values = np.frombuffer(data, dtype="<f4", count=size, offset=offset)
            tensors[name] = values.reshape(shape).astype(np.float32)
            offset += 4 * size
    except (struct.error, ValueError) as error:
        raise ValueError(f"policy weights: truncated after {len(tensors)} of {count} tensors ({error})") from None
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
            return np.tanh(mu)
        log_std = np.clip(self.log_std[0] @ h + self.log_std[1], self.log_std_min, self.log_std_max)
        return np.tanh(mu + np.exp(log_std) * rng.standard_normal(mu.shape).astype(np.float32))
