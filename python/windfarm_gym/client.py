"""A thin client of the environment service (proto/windfarm/v1/env.proto, `actor serve-env`),
shared by :class:`~windfarm_gym.WindFarmEnv` and :class:`~windfarm_gym.WindFarmVectorEnv`: numpy
in, numpy out, one call for any number of environments."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence, Union

import numpy as np

from . import _stubs
from .connection import call, open_channel

PROTOCOL_VERSION = 1
"""The environment service's protocol version this package speaks."""

DEFAULT_ADDRESS = "127.0.0.1:50052"
"""Where `actor serve-env` listens by default."""

ADDRESS_ENV = "WINDFARM_ENV_ADDRESS"
"""The environment variable naming the service's address when none is given."""

Config = Union[str, os.PathLike, None]
"""An environment config: TOML text, a path to a TOML file, or None for the defaults (the paper)."""

RESET_OPTION_KEYS = ("ws_ms", "wd_deg", "ti", "box", "initial_yaw_deg", "duration_s", "evaluation_case")
"""The keys a reset's ``options`` may hold (see ResetOptions in env.proto)."""


def default_address(address: str | None) -> str:
    """``address``, else ``$WINDFARM_ENV_ADDRESS``, else :data:`DEFAULT_ADDRESS`."""
    return address or os.environ.get(ADDRESS_ENV) or DEFAULT_ADDRESS


def config_text(config: Config) -> str:
    """The TOML text of ``config`` (a path is read; a string is taken as TOML)."""
    if config is None:
        return ""
    if isinstance(config, os.PathLike):
        return Path(config).read_text()
    return str(config)


@dataclass(frozen=True)
class Spaces:
    """The shapes the service reported for a set of environments."""

    observation_dim: int
    observation_names: tuple[str, ...]
    action_dim: int
    low: float
    high: float
    dt_env_s: float


@dataclass
class Batch:
    """What a reset or step of several environments gave, one row per environment."""

    observations: np.ndarray
    rewards: np.ndarray
    truncated: np.ndarray
    infos: list[dict[str, Any]]


class EnvClient:
    """One channel to the environment service."""

    def __init__(self, address: str | None = None, token: str | None = None, timeout_s: float = 300.0) -> None:
        """Connects to ``address`` (see :func:`default_address`), sending ``token`` (default
        ``$WINDFARM_TOKEN``); ``timeout_s`` bounds every call (a reset may generate a turbulence box)."""
        self.address = default_address(address)
        self.stubs = _stubs.load()
        self.channel = open_channel(self.address, token)
        self.stub = self.stubs.env_grpc.EnvironmentStub(self.channel)
        self.timeout_s = timeout_s

    def create(self, config: Config, count: int) -> tuple[list[int], Spaces, str]:
        """Opens ``count`` environments of ``config``; returns their ids, spaces and the config in force."""
        reply = call(
            "Create",
            self.stub.Create,
            self.stubs.env_pb2.CreateRequest(
                env_config_toml=config_text(config), count=count, protocol_version=PROTOCOL_VERSION
            ),
            self.timeout_s,
        )
        s = reply.spaces
        spaces = Spaces(
            observation_dim=s.observation_dim,
            observation_names=tuple(s.observation_names),
            action_dim=s.action_dim,
            low=s.low,
            high=s.high,
            dt_env_s=s.dt_env_s,
        )
        return list(reply.env_ids), spaces, reply.env_config_toml

    def reset(self, env_ids: Sequence[int], seeds: Sequence[int], options: Sequence[Mapping[str, Any] | None]) -> Batch:
        """Starts an episode in each environment with its seed and options."""
        pb2 = self.stubs.env_pb2
        resets = [
            pb2.EnvReset(env_id=env_id, seed=seed, options=self._options(o))
            for env_id, seed, o in zip(env_ids, seeds, options)
        ]
        reply = call("Reset", self.stub.Reset, pb2.ResetRequest(resets=resets), self.timeout_s)
        infos = [info_dict(i) for i in reply.infos]
        for info, conditions in zip(infos, reply.conditions):
            info["conditions"] = {
                "ws_ms": conditions.ws_ms,
                "wd_deg": conditions.wd_deg,
                "ti": conditions.ti,
                "box": conditions.box,
                "initial_yaw_deg": np.array(conditions.initial_yaw_deg),
                "episode_steps": conditions.episode_steps,
            }
        n = len(resets)
        return Batch(
            observations=_rows(reply.observations, n, reply.observation_dim),
            rewards=np.zeros(n),
            truncated=np.zeros(n, dtype=bool),
            infos=infos,
        )

    def step(self, env_ids: Sequence[int], actions: np.ndarray, action_dim: int) -> Batch:
        """One step of each environment; ``actions`` holds one row per environment."""
        flat = np.asarray(actions, dtype=np.float32).reshape(-1).tolist()
        request = self.stubs.env_pb2.StepRequest(env_ids=env_ids, action_dim=action_dim, actions=flat)
        reply = call("Step", self.stub.Step, request, self.timeout_s)
        n = len(env_ids)
        return Batch(
            observations=_rows(reply.observations, n, reply.observation_dim),
            rewards=np.array(reply.rewards, dtype=np.float64),
            truncated=np.array(reply.truncated, dtype=bool),
            infos=[info_dict(i) for i in reply.infos],
        )

    def controller_actions(self, env_ids: Sequence[int], controller: str) -> np.ndarray:
        """The next action of the reference ``controller`` ("greedy", "lut", "expert") per environment."""
        request = self.stubs.env_pb2.ControllerActionsRequest(env_ids=env_ids, controller=self._controller(controller))
        reply = call("ControllerActions", self.stub.ControllerActions, request, self.timeout_s)
        return _rows(reply.actions, len(env_ids), reply.action_dim)

    def close_envs(self, env_ids: Sequence[int]) -> None:
        """Closes the environments."""
        request = self.stubs.env_pb2.CloseRequest(env_ids=env_ids)
        call("Close", self.stub.Close, request, self.timeout_s)

    def info(self) -> Any:
        """The service's InfoReply (version, limits, environments open)."""
        return call("Info", self.stub.Info, self.stubs.env_pb2.InfoRequest(), self.timeout_s)

    def close(self) -> None:
        """Closes the channel."""
        self.channel.close()

    def _controller(self, name: str) -> int:
        """The wire value of the controller called `name`."""
        try:
            return self.stubs.learner_pb2.Controller.Value(f"CONTROLLER_{name.upper()}")
        except ValueError:
            raise ValueError(f"controller {name!r}: expected greedy, lut or expert") from None

    def _options(self, options: Mapping[str, Any] | None) -> Any:
        """A ResetOptions message from a gymnasium ``options`` dict."""
        pb2 = self.stubs.env_pb2
        if not options:
            return pb2.ResetOptions()
        unknown = sorted(set(options) - set(RESET_OPTION_KEYS))
        if unknown:
            raise ValueError(f"reset options: unknown keys {unknown}; expected some of {list(RESET_OPTION_KEYS)}")
        fields = dict(options)
        yaws = fields.pop("initial_yaw_deg", None)
        if yaws is not None:
            fields["initial_yaw_deg"] = [float(y) for y in np.atleast_1d(yaws)]
        return pb2.ResetOptions(**fields)


def info_dict(info: Any) -> dict[str, Any]:
    """A gymnasium info dict from a StepInfo message (fresh arrays on every call)."""
    return {
        "time_s": info.time_s,
        "step": info.step,
        "episode_steps": info.episode_steps,
        "farm_power_w": info.farm_power_w,
        "baseline_power_w": info.baseline_power_w,
        "yaw_deg": np.array(info.yaw_deg),
        "baseline_yaw_deg": np.array(info.baseline_yaw_deg),
        "power_w": np.array(info.power_w),
        "ws_ms": np.array(info.ws_ms),
        "wd_deg": np.array(info.wd_deg),
    }


def _rows(values: Sequence[float], rows: int, columns: int) -> np.ndarray:
    return np.array(values, dtype=np.float32).reshape(rows, columns)
