"""`WindFarmVectorEnv`: K environments of `actor serve-env` stepped in one call."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .client import Batch, Config, EnvClient
from .env import SEED_BOUND, boxes


class WindFarmVectorEnv(VectorEnv):
    """`num_envs` wind-farm environments on one service, reset and stepped together: one gRPC call
    per vector step, the service stepping the environments in parallel.

    Autoreset follows gymnasium's default (next step): the step after an environment's episode
    ended resets that environment (reward 0) instead of stepping it. Infos are gymnasium's vector
    infos (a key per field, an array over environments, with a `_key` mask).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        address: str | None = None,
        config: Config = None,
        token: str | None = None,
        options: dict[str, Any] | None = None,
    ) -> None:
        """Opens `num_envs` environments (arguments as for :class:`~windfarm_gym.WindFarmEnv`)."""
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self._client = EnvClient(address, token)
        self._closed = False
        self.env_ids, self.spaces, self.config_toml = self._client.create(config, num_envs)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = boxes(self.spaces)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.default_options = dict(options or {})
        self._rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(num_envs)]
        self._needs_reset = np.ones(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every environment; an int seed seeds environment i with `seed + i`."""
        seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else seed
        if seeds is not None:
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
            self._rngs = [np.random.default_rng(s) if s is not None else r for s, r in zip(seeds, self._rngs)]
        batch = self._reset_some(range(self.num_envs), options)
        self._needs_reset[:] = False
        return batch.observations, self._vector_info(batch.infos, range(self.num_envs))

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every environment (resetting those whose episode ended at the previous step)."""
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, self.spaces.action_dim)
        observations = np.empty((self.num_envs, self.spaces.observation_dim), dtype=np.float32)
        rewards = np.zeros(self.num_envs)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any] | None] = [None] * self.num_envs
        stepping = np.flatnonzero(~self._needs_reset)
        resetting = np.flatnonzero(self._needs_reset)
        if len(stepping):
            batch = self._client.step([self.env_ids[i] for i in stepping], actions[stepping], self.spaces.action_dim)
            observations[stepping], rewards[stepping], truncated[stepping] = (
                batch.observations, batch.rewards, batch.truncated)
            for i, info in zip(stepping, batch.infos):
                infos[i] = info
        if len(resetting):
            batch = self._reset_some(resetting, None)
            observations[resetting] = batch.observations
            for i, info in zip(resetting, batch.infos):
                infos[i] = info
        self._needs_reset = truncated.copy()
        terminated = np.zeros(self.num_envs, dtype=bool)
        return observations, rewards, terminated, truncated, self._vector_info(infos, range(self.num_envs))

    def controller_actions(self, controller: str = "expert") -> np.ndarray:
        """The next action of the reference `controller` in every environment (one row each)."""
        return self._client.controller_actions(self.env_ids, controller)

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the environments on the service and the channel."""
        if self._closed:
            return
        self._closed = True
        try:
            self._client.close_envs(self.env_ids)
        finally:
            self._client.close()

    def _reset_some(self, indices: Sequence[int], options: dict[str, Any] | None) -> Batch:
        merged = {**self.default_options, **(options or {})}
        seeds = [int(self._rngs[i].integers(0, SEED_BOUND)) for i in indices]
        return self._client.reset([self.env_ids[i] for i in indices], seeds, [merged] * len(indices))

    def _vector_info(self, infos: Sequence[dict[str, Any] | None], indices: Sequence[int]) -> dict[str, Any]:
        vector: dict[str, Any] = {}
        for i in indices:
            info = infos[i]
            if info is not None:
                vector = self._add_info(vector, info, i)
        return vector
