"""`ExternalSimulator`: a simulator of your own feeding a training run of the project's learner.

Subclass it with the two methods of your simulator, then call :meth:`ExternalSimulator.run`::

    class MyFarm(ExternalSimulator):
        def reset(self, seed):            # -> first observation (observation_dim values)
            ...
        def step(self, action):           # -> observation, reward, terminated, truncated, info
            ...

    MyFarm().run("127.0.0.1:50051")

Any gymnasium environment can be wrapped with :meth:`ExternalSimulator.from_gymnasium`. The base
class registers as an external simulator, asks for training tasks, chooses every action with the
learner's `Act` or with the newest broadcast policy run locally in numpy, streams the transitions
in batches, closes each episode with `ReportEpisode`, keeps its leases alive with heartbeats from a
background thread while your reset or step is busy, registers again if the learner forgot it, and
sends `$WINDFARM_TOKEN` (or the `token` given).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .learner_session import Forgotten, LearnerSession, RunInfo, TaskLost

log = logging.getLogger("windfarm_gym.external")


@dataclass(frozen=True)
class Task:
    """A training episode leased by the learner."""

    task_id: int
    episode_seed: int
    lease_s: float
    min_policy_version: int
    agent: int = 0


@dataclass
class _Episode:
    """Transitions of the running task not yet sent, and the totals for its report."""

    task: Task
    rows: list[tuple[Any, ...]] = field(default_factory=list)
    batches_sent: int = 0
    steps: int = 0
    episode_return: float = 0.0
    farm_power_w: float = 0.0
    baseline_power_w: float = 0.0
    policy_version: int = 0


class ExternalSimulator:
    """Base class of a simulator that feeds the learner; override :meth:`reset` and :meth:`step`.

    Attributes:
        name: the actor name shown in the learner's logs.
        batch_steps: transitions per PushTransitions batch.
    """

    name = "python-external-simulator"
    batch_steps = 64

    def reset(self, seed: int) -> Sequence[float]:
        """Starts an episode of your simulator with `seed`; returns the first observation."""
        raise NotImplementedError("subclass ExternalSimulator and implement reset(seed)")

    def step(self, action: np.ndarray) -> tuple[Sequence[float], float, bool, bool, dict[str, Any]]:
        """Applies `action` (values in [-1, 1]); returns (observation, reward, terminated, truncated,
        info). Infos with `farm_power_w` and `baseline_power_w` feed the episode report."""
        raise NotImplementedError("subclass ExternalSimulator and implement step(action)")

    def episode_conditions(self) -> dict[str, Any]:
        """The finished episode's conditions for its report (`ws_ms`, `wd_deg`, `ti`, `box_id`)."""
        return {}

    @staticmethod
    def from_gymnasium(env: Any, name: str | None = None) -> "ExternalSimulator":
        """An ExternalSimulator stepping a gymnasium environment (its observation and action
        spaces must match the run's dimensions; actions arrive in [-1, 1])."""
        return _GymnasiumSimulator(env, name)

    def run(
        self,
        learner: str,
        *,
        local_policy: bool = False,
        max_episodes: int | None = None,
        token: str | None = None,
        heartbeats: bool = True,
        tls_ca: str | None = None,
    ) -> int:
        """Serves training tasks of the learner at `learner` (``host:port``) until it says the run is
        over or `max_episodes` episodes are done; returns the number of episodes reported.

        `local_policy` runs the broadcast policy in numpy instead of calling `Act` for each action.
        `heartbeats=False` switches the background heartbeat off (only to watch the learner forget
        a slow simulator and this class register again). `tls_ca` (default ``$WINDFARM_TLS_CA``)
        is the CA file that signed a TLS learner's certificate.
        """
        session = LearnerSession(learner, self.name, local_policy, token, heartbeats, tls_ca)
        rng = np.random.default_rng()
        episodes = 0
        try:
            run = session.register()
            while max_episodes is None or episodes < max_episodes:
                reply = self._next_task(session)
                if reply is None:
                    run = session.register()
                    continue
                kind = reply.WhichOneof("reply")
                if kind == "shutdown":
                    log.info("the learner says shut down (%s) after %d episodes", reply.shutdown.reason, episodes)
                    break
                if kind == "wait":
                    time.sleep(reply.wait.retry_after_s)
                    continue
                task = self._task(reply.task)
                try:
                    self._run_episode(session, run, task, rng)
                except Forgotten as why:
                    log.warning("task %d abandoned (%s); registering again", task.task_id, why)
                    run = session.register()
                    continue
                except TaskLost as why:
                    log.warning("task %d abandoned (%s)", task.task_id, why)
                    continue
                episodes += 1
        finally:
            session.close()
        return episodes

    # ---------------------------------------------------------------- the loop's parts

    def _next_task(self, session: LearnerSession) -> Any:
        """The learner's NextTask reply, claiming the newest policy version we can use; None if
        the learner forgot us."""
        pb2 = session.pb2
        try:
            if session.local_policy:
                version = session.held_version()
            else:
                version = session.call("Status", pb2.StatusRequest(actor_id=session.actor_id)).policy_version
            return session.call("NextTask", pb2.NextTaskRequest(actor_id=session.actor_id, policy_version=version))
        except Forgotten:
            return None

    @staticmethod
    def _task(task: Any) -> Task:
        work = task.WhichOneof("work")
        if work != "collect_training":
            raise RuntimeError(f"task {task.task_id}: an external simulator runs training tasks only, got {work}")
        return Task(
            task.task_id, task.episode_seed, task.lease_s, task.collect_training.min_policy_version, task.agent
        )

    def _run_episode(self, session: LearnerSession, run: RunInfo, task: Task, rng: np.random.Generator) -> None:
        episode = _Episode(task)
        obs = self._checked(self.reset(task.episode_seed), run.observation_dim, "reset(seed)")
        done = False
        while not done:
            session.check()
            action, episode.policy_version = self._act(session, run, task, obs, rng)
            next_obs, reward, terminated, truncated, info = self.step(action)
            next_obs = self._checked(next_obs, run.observation_dim, "step(action)")
            done = bool(terminated or truncated)
            episode.rows.append((obs, action, float(reward), next_obs, bool(truncated), bool(terminated)))
            episode.steps += 1
            episode.episode_return += float(reward)
            episode.farm_power_w += float(info.get("farm_power_w", 0.0))
            episode.baseline_power_w += float(info.get("baseline_power_w", 0.0))
            if len(episode.rows) == self.batch_steps or done:
                self._push(session, run, episode)
            obs = next_obs
        self._report(session, episode)

    def _act(
        self, session: LearnerSession, run: RunInfo, task: Task, obs: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, int]:
        """A sampled action for `obs` and the policy version that chose it."""
        if session.local_policy:
            policy = session.wait_for_policy(task.min_policy_version, task.agent)
            return policy.act(obs, rng).astype(np.float32), policy.version
        reply = session.call(
            "Act",
            session.pb2.ActRequest(
                actor_id=run.actor_id, observation_dim=run.observation_dim, count=1,
                observations=obs.tolist(), deterministic=False, agent=task.agent,
            ),
        )
        return np.array(reply.actions, dtype=np.float32), reply.policy_version

    def _push(self, session: LearnerSession, run: RunInfo, episode: _Episode) -> None:
        rows, pb2 = episode.rows, session.pb2
        batch = pb2.TransitionBatch(
            actor_id=run.actor_id,
            task_id=episode.task.task_id,
            policy_version=episode.policy_version,
            sequence=episode.batches_sent,
            agent=episode.task.agent,
            observation_dim=run.observation_dim,
            action_dim=run.action_dim,
            count=len(rows),
            observations=np.concatenate([r[0] for r in rows]).tolist(),
            actions=np.concatenate([r[1] for r in rows]).tolist(),
            rewards=[r[2] for r in rows],
            next_observations=np.concatenate([r[3] for r in rows]).tolist(),
            truncated=[r[4] for r in rows],
            terminal=[r[5] for r in rows],
        )
        summary = session.call("PushTransitions", iter([batch]))
        if summary.batches_accepted + summary.batches_duplicate != 1:
            raise RuntimeError(f"task {episode.task.task_id}: batch {episode.batches_sent} was not accepted")
        episode.batches_sent += 1
        episode.rows = []

    def _report(self, session: LearnerSession, episode: _Episode) -> None:
        c = self.episode_conditions()
        session.call(
            "ReportEpisode",
            session.pb2.EpisodeReport(
                actor_id=session.actor_id,
                task_id=episode.task.task_id,
                policy_version=episode.policy_version,
                steps=episode.steps,
                batches_sent=episode.batches_sent,
                episode_return=episode.episode_return,
                mean_farm_power_w=episode.farm_power_w / episode.steps,
                mean_baseline_power_w=episode.baseline_power_w / episode.steps,
                ws_ms=float(c.get("ws_ms", 0.0)),
                wd_deg=float(c.get("wd_deg", 0.0)),
                ti=float(c.get("ti", 0.0)),
                box_id=str(c.get("box_id", "")),
            ),
        )
        log.info("episode of task %d reported: %d steps, return %+.4f", episode.task.task_id, episode.steps, episode.episode_return)

    @staticmethod
    def _checked(obs: Sequence[float], dim: int, where: str) -> np.ndarray:
        array = np.asarray(obs, dtype=np.float32).reshape(-1)
        if array.shape[0] != dim:
            raise ValueError(f"{where} returned {array.shape[0]} observation values; the run expects {dim}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{where} returned a non-finite observation value")
        return array


class _GymnasiumSimulator(ExternalSimulator):
    """An ExternalSimulator over a gymnasium environment."""

    def __init__(self, env: Any, name: str | None) -> None:
        self.env = env
        if name:
            self.name = name

    def reset(self, seed: int) -> Sequence[float]:
        obs, _ = self.env.reset(seed=int(seed % 2**32))
        return obs

    def step(self, action: np.ndarray) -> tuple[Sequence[float], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward), bool(terminated), bool(truncated), dict(info)
