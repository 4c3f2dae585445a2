"""`WindFarmEnv`: one environment of `actor serve-env` as a gymnasium environment."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .client import Config, EnvClient, Spaces

SEED_BOUND = 2**63
"""Episode seeds sent to the service are drawn from [0, SEED_BOUND)."""


def boxes(spaces: Spaces) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The observation and action boxes of one environment."""
    observation = gym.spaces.Box(spaces.low, spaces.high, (spaces.observation_dim,), np.float32)
    action = gym.spaces.Box(spaces.low, spaces.high, (spaces.action_dim,), np.float32)
    return observation, action


class WindFarmEnv(gym.Env[np.ndarray, np.ndarray]):
    """The project's wind-farm environment, simulated by an `actor serve-env` service.

    Each step applies one yaw change per turbine (action in [-1, 1]^N, ±1 = ± the config's
    `yaw.max_step_deg`) and returns the scaled measurements of the agent farm and the reward
    `P_agent / P_baseline - 1` against a baseline farm in the same inflow. Episodes are truncated at
    their length and never terminate.

    `reset(seed=...)` reseeds the environment's generator; every reset draws the episode seed from
    it, so a seeded reset replays the same episode bit for bit. `options` fixes conditions instead
    of drawing them: `ws_ms`, `wd_deg`, `ti`, `box` ("uniform", "train:I", "eval:I"),
    `initial_yaw_deg` (one value or one per turbine), `duration_s`, `evaluation_case`.

    Infos hold `farm_power_w`, `baseline_power_w`, per-turbine `yaw_deg`, `baseline_yaw_deg`,
    `power_w`, `ws_ms`, `wd_deg`, plus `time_s`, `step`, `episode_steps`; a reset's info also
    holds the episode's `conditions`.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        address: str | None = None,
        config: Config = None,
        token: str | None = None,
        options: dict[str, Any] | None = None,
    ) -> None:
        """Opens an environment on the service at `address` (default `$WINDFARM_ENV_ADDRESS`, else
        127.0.0.1:50052) with `config` (TOML text, a path to a TOML file, or None for the paper's
        defaults); `token` defaults to `$WINDFARM_TOKEN`; `options` are the default reset options."""
        self._client = EnvClient(address, token)
        self._closed = False
        ids, self.spaces, self.config_toml = self._client.create(config, 1)
        self.env_id = ids[0]
        self.observation_space, self.action_space = boxes(self.spaces)
        self.default_options = dict(options or {})

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; returns the first observation and the info."""
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(0, SEED_BOUND))
        merged = {**self.default_options, **(options or {})}
        batch = self._client.reset([self.env_id], [episode_seed], [merged])
        return batch.observations[0], batch.infos[0]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Applies `action`; returns observation, reward, terminated (always False), truncated, info."""
        batch = self._client.step([self.env_id], action, self.spaces.action_dim)
        return batch.observations[0], float(batch.rewards[0]), False, bool(batch.truncated[0]), batch.infos[0]

    def controller_action(self, controller: str = "expert") -> np.ndarray:
        """The action the reference `controller` ("greedy", "lut" or "expert") would take now.

        The controller starts with the episode and keeps its state, so call this once before each
        step (e.g. to collect demonstrations or to measure a baseline's gain).
        """
        return self._client.controller_actions([self.env_id], controller)[0]

    def close(self) -> None:
        """Closes the environment on the service and the channel; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            self._client.close_envs([self.env_id])
        finally:
            self._client.close()
