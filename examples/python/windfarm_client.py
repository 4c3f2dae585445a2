#!/usr/bin/env python3
"""An external simulator for the wind-farm learner, written against proto/windfarm/v1/learner.proto.

It shows how a simulator outside this project feeds a training run over gRPC:

1. generate the Python stubs from proto/ into a temporary folder (nothing generated is kept);
2. Register as an external simulator that does not run the policy itself (it calls Act);
3. loop on NextTask: Wait -> sleep and ask again, Shutdown -> exit 0, a collect_training task ->
   run one episode of the toy farm below, choosing every action with the learner's Act RPC;
4. stream the episode's transitions with PushTransitions (batches numbered from 0) and close the
   task with ReportEpisode.

The toy farm is not the project's DWM simulation: four turbines on a 2x2 grid, the front row's
wakes falling on the back row. A front turbine's yaw moves its wake sideways (by WAKE_DEFLECTION
degrees per degree of yaw) and costs it cos^3(yaw) of its own power, so the reward, the farm's
relative power gain over an unyawed farm in the same wind, rewards steering wakes off the back
row. Each turbine contributes six observation features scaled to [-1, 1].

Usage (needs `pip install grpcio grpcio-tools`; the learner started with an external-only config):

    learner train --config tests/configs/external.toml --listen 127.0.0.1:50051
    python examples/python/windfarm_client.py --learner 127.0.0.1:50051
"""

import argparse
import atexit
import importlib
import math
import os
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

PROTOCOL_VERSION = 1
PROTO_ROOT = Path(__file__).resolve().parents[2] / "proto"
PROTO_FILE = "windfarm/v1/learner.proto"

EPISODE_STEPS = 20
BATCH_STEPS = 8
FEATURES_PER_TURBINE = 6
RATED_POWER_W = 10.0e6
RATED_WS_MS = 11.4
MAX_YAW_DEG = 30.0
MAX_YAW_STEP_DEG = 3.0
WAKE_DEFICIT = 0.4
WAKE_WIDTH_DEG = 8.0
WAKE_DEFLECTION = 0.6
# Back-row turbine index -> the front-row turbine whose wake reaches it.
UPSTREAM = {2: 0, 3: 1}


def load_stubs(proto_root):
    """Compiles the contract with grpc_tools.protoc into a temporary folder; returns (pb2, grpc)."""
    from grpc_tools import protoc

    out_dir = tempfile.mkdtemp(prefix="windfarm-stubs-")
    atexit.register(shutil.rmtree, out_dir, ignore_errors=True)
    well_known = Path(protoc.__file__).parent / "_proto"
    status = protoc.main([
        "grpc_tools.protoc",
        f"-I{proto_root}",
        f"-I{well_known}",
        f"--python_out={out_dir}",
        f"--grpc_python_out={out_dir}",
        str(Path(proto_root) / PROTO_FILE),
    ])
    if status != 0:
        fail(f"protoc could not compile {Path(proto_root) / PROTO_FILE}")
    sys.path.insert(0, out_dir)
    pb2 = importlib.import_module("windfarm.v1.learner_pb2")
    pb2_grpc = importlib.import_module("windfarm.v1.learner_pb2_grpc")
    return pb2, pb2_grpc


def clip(x, lo=-1.0, hi=1.0):
    """x limited to [lo, hi]."""
    return max(lo, min(hi, x))


class ToyFarm:
    """Four yawing turbines in a wandering wind; one instance is one episode."""

    def __init__(self, seed, turbines):
        self.rng = random.Random(seed)
        self.turbines = turbines
        self.ws_ms = self.rng.uniform(7.0, 11.0)
        self.wd_offset_deg = self.rng.uniform(-10.0, 10.0)
        self.yaw_deg = [self.rng.uniform(-10.0, 10.0) for _ in range(turbines)]
        self.last_action = [0.0] * turbines
        self.step_index = 0

    def _turbine_powers_w(self, yaw_deg):
        """Power of each turbine for the given yaws in the current wind."""
        powers = []
        for i in range(self.turbines):
            ws = self.ws_ms
            if i in UPSTREAM:
                up = UPSTREAM[i]
                miss_deg = self.wd_offset_deg + WAKE_DEFLECTION * yaw_deg[up]
                ws *= 1.0 - WAKE_DEFICIT * math.exp(-((miss_deg / WAKE_WIDTH_DEG) ** 2))
            available = RATED_POWER_W * min(1.0, (ws / RATED_WS_MS) ** 3)
            powers.append(available * math.cos(math.radians(yaw_deg[i])) ** 3)
        return powers

    def farm_power_w(self):
        """Power of the yawed farm (W)."""
        return sum(self._turbine_powers_w(self.yaw_deg))

    def baseline_power_w(self):
        """Power of the same farm with every turbine facing the wind (W)."""
        return sum(self._turbine_powers_w([0.0] * self.turbines))

    def observation(self):
        """Per turbine: yaw, wind direction, wind speed, power, last action, episode progress."""
        powers = self._turbine_powers_w(self.yaw_deg)
        progress = 2.0 * self.step_index / EPISODE_STEPS - 1.0
        obs = []
        for i in range(self.turbines):
            obs += [
                self.yaw_deg[i] / MAX_YAW_DEG,
                clip(self.wd_offset_deg / 20.0),
                clip((self.ws_ms - 9.0) / 3.0),
                2.0 * powers[i] / RATED_POWER_W - 1.0,
                self.last_action[i],
                progress,
            ]
        return obs

    def step(self, action):
        """Applies one yaw step per turbine (action in [-1, 1]); returns (reward, truncated)."""
        for i, a in enumerate(action):
            a = clip(a)
            yaw_deg = self.yaw_deg[i] + MAX_YAW_STEP_DEG * a
            self.yaw_deg[i] = clip(yaw_deg, -MAX_YAW_DEG, MAX_YAW_DEG)
            self.last_action[i] = a
        self.wd_offset_deg = clip(self.wd_offset_deg + self.rng.gauss(0.0, 0.5), -20.0, 20.0)
        self.ws_ms = clip(self.ws_ms + self.rng.gauss(0.0, 0.05), 5.0, 12.0)
        self.step_index += 1
        reward = self.farm_power_w() / self.baseline_power_w() - 1.0
        return reward, self.step_index >= EPISODE_STEPS


class Client:
    """One registered connection to the learner."""

    def __init__(self, pb2, stub, name):
        self.pb2 = pb2
        self.stub = stub
        reply = stub.Register(pb2.RegisterRequest(
            actor_name=name,
            protocol_version=PROTOCOL_VERSION,
            capabilities=pb2.Capabilities(
                environments=1,
                runs_policy=False,
                controller_kinds=[],
                external_simulator=True,
                can_collect_expert=False,
            ),
        ))
        self.actor_id = reply.actor_id
        self.obs_dim = reply.observation_dim
        self.action_dim = reply.action_dim
        if self.obs_dim != FEATURES_PER_TURBINE * self.action_dim:
            fail(f"the run wants {self.obs_dim} observation values for {self.action_dim} "
                 f"turbines; this toy farm makes {FEATURES_PER_TURBINE} per turbine")
        log(f"registered as actor {self.actor_id} in run '{reply.run_name}' "
            f"(observation {self.obs_dim}, action {self.action_dim})")

    def next_task(self):
        """Asks for work, claiming the learner's current policy version (Act always uses it)."""
        # Status with our id is also a heartbeat that keeps our leases alive.
        version = self.stub.Status(self.pb2.StatusRequest(actor_id=self.actor_id)).policy_version
        return self.stub.NextTask(
            self.pb2.NextTaskRequest(actor_id=self.actor_id, policy_version=version))

    def act(self, obs):
        """A sampled action for one observation from the learner's policy; (action, version)."""
        reply = self.stub.Act(self.pb2.ActRequest(
            actor_id=self.actor_id,
            observation_dim=self.obs_dim,
            count=1,
            observations=obs,
            deterministic=False,
        ))
        return list(reply.actions), reply.policy_version

    def batch(self, task_id, sequence, version, rows):
        """A TransitionBatch from rows of (obs, action, reward, next_obs, truncated)."""
        return self.pb2.TransitionBatch(
            actor_id=self.actor_id,
            task_id=task_id,
            policy_version=version,
            sequence=sequence,
            observation_dim=self.obs_dim,
            action_dim=self.action_dim,
            count=len(rows),
            observations=[x for r in rows for x in r[0]],
            actions=[x for r in rows for x in r[1]],
            rewards=[r[2] for r in rows],
            next_observations=[x for r in rows for x in r[3]],
            truncated=[r[4] for r in rows],
            terminal=[False] * len(rows),
        )

    def run_episode(self, task):
        """Runs one training episode and reports it; returns the episode's return."""
        farm = ToyFarm(task.episode_seed, self.action_dim)
        obs = farm.observation()
        rows, batches, version = [], [], 0
        episode_return, farm_power_w, baseline_w = 0.0, 0.0, 0.0
        truncated = False
        while not truncated:
            action, version = self.act(obs)
            reward, truncated = farm.step(action)
            next_obs = farm.observation()
            rows.append((obs, action, reward, next_obs, truncated))
            episode_return += reward
            farm_power_w += farm.farm_power_w()
            baseline_w += farm.baseline_power_w()
            obs = next_obs
            if len(rows) == BATCH_STEPS or truncated:
                batches.append(self.batch(task.task_id, len(batches), version, rows))
                rows = []
        summary = self.stub.PushTransitions(iter(batches))
        if summary.batches_accepted != len(batches):
            raise RuntimeError(f"task {task.task_id}: learner accepted "
                               f"{summary.batches_accepted} of {len(batches)} batches")
        self.stub.ReportEpisode(self.pb2.EpisodeReport(
            actor_id=self.actor_id,
            task_id=task.task_id,
            policy_version=version,
            steps=farm.step_index,
            batches_sent=len(batches),
            episode_return=episode_return,
            mean_farm_power_w=farm_power_w / farm.step_index,
            mean_baseline_power_w=baseline_w / farm.step_index,
            ws_ms=farm.ws_ms,
            wd_deg=270.0 + farm.wd_offset_deg,
            ti=0.0,
            box_id="python-toy",
        ))
        return episode_return

    def check_malformed_batch_is_refused(self, task_id):
        """Pushes a batch with a NaN reward; the learner must answer INVALID_ARGUMENT."""
        import grpc

        farm = ToyFarm(0, self.action_dim)
        obs = farm.observation()
        bad = self.batch(task_id, 0, 0, [(obs, [0.0] * self.action_dim, math.nan, obs, False)])
        try:
            self.stub.PushTransitions(iter([bad]))
        except grpc.RpcError as error:
            if error.code() != grpc.StatusCode.INVALID_ARGUMENT:
                raise
            log(f"malformed batch refused as expected: {error.details()}")
            return
        raise RuntimeError("the learner accepted a batch with a NaN reward")


def fail(message):
    """Prints a one-line error and exits with status 2."""
    print(f"error: {message}", file=sys.stderr, flush=True)
    sys.exit(2)


def log(message):
    """A progress line on stderr."""
    print(f"windfarm_client: {message}", file=sys.stderr, flush=True)


def serve(client, max_episodes, send_malformed):
    """Runs tasks until Shutdown or max_episodes episodes."""
    episodes = 0
    while max_episodes is None or episodes < max_episodes:
        reply = client.next_task()
        kind = reply.WhichOneof("reply")
        if kind == "shutdown":
            log(f"learner says shut down ({reply.shutdown.reason}) after {episodes} episodes")
            return
        if kind == "wait":
            time.sleep(reply.wait.retry_after_s)
            continue
        task = reply.task
        if task.WhichOneof("work") != "collect_training":
            # This client registered without expert or evaluation abilities; never expected.
            raise RuntimeError(f"task {task.task_id}: cannot run {task.WhichOneof('work')}")
        if send_malformed:
            client.check_malformed_batch_is_refused(task.task_id)
            send_malformed = False
        episode_return = client.run_episode(task)
        episodes += 1
        log(f"episode {episodes} (task {task.task_id}): return {episode_return:+.4f}")
    log(f"stopping after {episodes} episodes (--max-episodes)")


def with_bearer_token(channel, token):
    """The channel, sending `authorization: Bearer <token>` on every call when a token is set
    (the learner requires it when it runs with WINDFARM_TOKEN)."""
    import grpc

    if not token:
        return channel

    class BearerToken(grpc.UnaryUnaryClientInterceptor, grpc.StreamUnaryClientInterceptor):
        def _with_token(self, details):
            metadata = list(details.metadata or []) + [("authorization", f"Bearer {token}")]
            return details._replace(metadata=metadata)

        def intercept_unary_unary(self, continuation, details, request):
            return continuation(self._with_token(details), request)

        def intercept_stream_unary(self, continuation, details, request_iterator):
            return continuation(self._with_token(details), request_iterator)

    return grpc.intercept_channel(channel, BearerToken())


def main():
    """Parses the command line, connects and serves."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--learner", required=True, metavar="HOST:PORT",
                        help="address of the learner's gRPC service")
    parser.add_argument("--max-episodes", type=int, metavar="N",
                        help="stop after N episodes (default: until the learner shuts down)")
    parser.add_argument("--name", default="python-toy-farm", help="actor name shown in logs")
    parser.add_argument("--proto-dir", type=Path, default=PROTO_ROOT,
                        help="folder holding windfarm/v1/learner.proto")
    parser.add_argument("--send-malformed-batch", action="store_true",
                        help="first push one NaN batch and check it is refused (for tests)")
    args = parser.parse_args()
    if args.max_episodes is not None and args.max_episodes < 1:
        parser.error("--max-episodes must be at least 1")

    import grpc

    pb2, pb2_grpc = load_stubs(args.proto_dir)
    with grpc.insecure_channel(args.learner) as plain:
        channel = with_bearer_token(plain, os.environ.get("WINDFARM_TOKEN", ""))
        try:
            grpc.channel_ready_future(channel).result(timeout=30)
        except grpc.FutureTimeoutError:
            fail(f"learner {args.learner} is not reachable")
        try:
            client = Client(pb2, pb2_grpc.LearnerStub(channel), args.name)
            serve(client, args.max_episodes, args.send_malformed_batch)
        except grpc.RpcError as error:
            fail(f"learner {args.learner}: {error.code().name}: {error.details()}")


if __name__ == "__main__":
    main()
