"""One registration with the project's learner (proto/windfarm/v1/learner.proto), as an external
simulator sees it: Register, heartbeats from a background thread, the newest policy weights from
WatchWeights (for a local policy), and registering again once the learner has forgotten us."""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Any

import grpc

from . import _stubs
from .connection import ServiceError, call, open_channel
from .policy import NumpyPolicy

PROTOCOL_VERSION = 1
"""The learner protocol version this package speaks."""

log = logging.getLogger("windfarm_gym.external")


@dataclass(frozen=True)
class RunInfo:
    """What the learner told us at registration."""

    actor_id: int
    run_name: str
    observation_dim: int
    action_dim: int
    lease_s: float


class Forgotten(Exception):
    """The learner no longer knows our actor id (silent past its lease): register again."""


class TaskLost(Exception):
    """The learner took the running task back (its lease expired): drop it and ask for another."""


class LearnerSession:
    """A channel to the learner and our current registration on it."""

    def __init__(
        self,
        address: str,
        name: str,
        local_policy: bool,
        token: str | None = None,
        heartbeats: bool = True,
        tls_ca: str | None = None,
    ) -> None:
        """Connects to `address` (``host:port``; TLS trusting the CA file `tls_ca`, default
        ``$WINDFARM_TLS_CA``); `local_policy` registers as running the policy itself (weights
        followed from WatchWeights) instead of calling Act; `heartbeats` runs the background
        heartbeat."""
        self.pb2 = _stubs.load().learner_pb2
        self.channel = open_channel(address, token, tls_ca=tls_ca)
        self.stub = _stubs.load().learner_grpc.LearnerStub(self.channel)
        self.name = name
        self.local_policy = local_policy
        self.heartbeats = heartbeats
        self.run: RunInfo | None = None
        # The newest policy of each agent (one agent unless the learner trains a population).
        self.policies: dict[int, NumpyPolicy] = {}
        self._policy_changed = threading.Condition()
        self._agents = 1
        self._stop = threading.Event()
        self._forgotten = threading.Event()
        self._threads: list[threading.Thread] = []
        self._watch: Any = None
        self._weights_error: Exception | None = None

    def register(self) -> RunInfo:
        """Registers (again) and starts the heartbeat and, for a local policy, the weight watcher."""
        self._stop_threads()
        capabilities = self.pb2.Capabilities(
            environments=1,
            runs_policy=self.local_policy,
            external_simulator=True,
            can_collect_expert=False,
        )
        reply = call(
            "Register",
            self.stub.Register,
            self.pb2.RegisterRequest(actor_name=self.name, protocol_version=PROTOCOL_VERSION, capabilities=capabilities),
        )
        self.run = RunInfo(reply.actor_id, reply.run_name, reply.observation_dim, reply.action_dim, reply.lease_duration_s)
        self._stop.clear()
        self._forgotten.clear()
        if self.heartbeats:
            self._start(self._beat, "heartbeat")
        if self.local_policy:
            self._start(self._follow_weights, "weights")
        log.info("registered as actor %d in run '%s'", self.run.actor_id, self.run.run_name)
        return self.run

    def check(self) -> None:
        """Raises :class:`Forgotten` if a heartbeat found that the learner forgot us."""
        if self._forgotten.is_set():
            raise Forgotten(f"the learner forgot actor {self.actor_id}")

    @property
    def actor_id(self) -> int:
        """Our current actor id."""
        assert self.run is not None, "register first"
        return self.run.actor_id

    def call(self, method: str, request: Any) -> Any:
        """A learner call; FAILED_PRECONDITION about our registration raises :class:`Forgotten`,
        about a task no longer leased to us :class:`TaskLost`."""
        try:
            return call(method, getattr(self.stub, method), request)
        except ServiceError as error:
            if error.code == grpc.StatusCode.FAILED_PRECONDITION:
                if "register" in error.details.lower():
                    self._forgotten.set()
                    raise Forgotten(error.details) from error
                if "not leased" in error.details:
                    raise TaskLost(error.details) from error
            raise

    @property
    def policy(self) -> NumpyPolicy | None:
        """The local policy of agent 0 (the only one unless the learner trains a population)."""
        return self.policies.get(0)

    def held_version(self) -> int:
        """What NextTask claims: the lowest of the agents' newest versions (0 until every agent's
        policy has arrived)."""
        with self._policy_changed:
            held = [self.policies.get(agent) for agent in range(self._agents)]
            return min(p.version if p else 0 for p in held)

    def wait_for_policy(self, min_version: int, agent: int = 0) -> NumpyPolicy:
        """The local policy of `agent`, once one of at least `min_version` has arrived."""
        with self._policy_changed:
            while agent not in self.policies or self.policies[agent].version < min_version:
                self.check()
                if self._weights_error is not None:
                    raise RuntimeError(f"cannot run the broadcast policy: {self._weights_error}")
                self._policy_changed.wait(timeout=0.5)
            return self.policies[agent]

    def close(self) -> None:
        """Stops the background threads and closes the channel."""
        self._stop_threads()
        self.channel.close()

    # ---------------------------------------------------------------- background threads

    def _start(self, target: Any, what: str) -> None:
        thread = threading.Thread(target=target, name=f"windfarm-{what}", daemon=True)
        thread.start()
        self._threads.append(thread)

    def _stop_threads(self) -> None:
        self._stop.set()
        if self._watch is not None:
            self._watch.cancel()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._threads.clear()
        self._watch = None

    def _beat(self) -> None:
        """Status calls with our id every lease/3: they keep our leases alive while the user's
        simulator is busy in a slow reset or step."""
        assert self.run is not None
        period_s = max(self.run.lease_s / 3.0, 0.05)
        request = self.pb2.StatusRequest(actor_id=self.run.actor_id)
        while not self._stop.wait(period_s):
            try:
                self.call("Status", request)
            except Forgotten:
                log.warning("the learner forgot actor %d; registering again", request.actor_id)
                return
            except ServiceError as error:
                log.warning("heartbeat failed: %s", error)

    def _follow_weights(self) -> None:
        """Keeps the newest broadcast policy in :attr:`policy`."""
        assert self.run is not None
        self._watch = self.stub.WatchWeights(self.pb2.WatchWeightsRequest(actor_id=self.run.actor_id))
        try:
            for weights in self._watch:
                policy = NumpyPolicy(weights.weights, weights.version)
                with self._policy_changed:
                    self.policies[weights.agent] = policy
                    self._agents = max(1, weights.agents)
                    self._policy_changed.notify_all()
        except ValueError as error:
            log.error("broadcast weights cannot be read: %s", error)
            self._weights_error = error
        except grpc.RpcError as error:
            if error.code() != grpc.StatusCode.CANCELLED:
                log.warning("weight stream ended: %s", error.details())
