#!/usr/bin/env python3
"""An external simulator for the wind-farm learner, written as a user of windfarm_gym.ExternalSimulator.

The simulator below is a toy farm of its own (not the project's DWM simulation): four turbines on a
2x2 grid, the front row's wakes falling on the back row. A front turbine's yaw moves its wake
sideways (by WAKE_DEFLECTION degrees per degree of yaw) and costs it cos^3(yaw) of its own power, so
the reward, the farm's relative power gain over an unyawed farm in the same wind, rewards steering
wakes off the back row. Each turbine contributes six observation features scaled to [-1, 1].

All the gRPC work (registration, tasks, Act or a local copy of the policy, transition batches,
episode reports, heartbeats while a slow reset runs, registering again after the learner forgot
us, the WINDFARM_TOKEN bearer token, TLS with --tls-ca or WINDFARM_TLS_CA) is done by the
ExternalSimulator base class; this file only says how to reset and step the farm.

Usage (needs `pip install ./python`, or runs from the checkout; the learner started with an
external-only config):

    learner train --config tests/configs/external.toml --listen 127.0.0.1:50051
    python examples/python/windfarm_client.py --learner 127.0.0.1:50051
"""

import argparse
import logging
import math
import random
import sys
import time
from pathlib import Path

try:
    import windfarm_gym
except ImportError:  # running from a checkout without the package installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
    import windfarm_gym

EPISODE_STEPS = 20
RATED_POWER_W = 10.0e6
RATED_WS_MS = 11.4
MAX_YAW_DEG = 30.0
MAX_YAW_STEP_DEG = 3.0
WAKE_DEFICIT = 0.4
WAKE_WIDTH_DEG = 8.0
WAKE_DEFLECTION = 0.6
# Back-row turbine index -> the front-row turbine whose wake reaches it.
UPSTREAM = {2: 0, 3: 1}


def clip(x, lo=-1.0, hi=1.0):
    """x limited to [lo, hi]."""
    return max(lo, min(hi, x))


class ToyFarm(windfarm_gym.ExternalSimulator):
    """Four yawing turbines in a wandering wind; each reset starts a new episode."""

    name = "python-toy-farm"
    batch_steps = 8

    def __init__(self, first_reset_delay_s=0.0):
        self.turbines = 4
        self.first_reset_delay_s = first_reset_delay_s

    def reset(self, seed):
        """A new episode drawn from `seed`; the first one may take `first_reset_delay_s` longer,
        like a simulator that loads its model on first use."""
        if self.first_reset_delay_s > 0.0:
            time.sleep(self.first_reset_delay_s)
            self.first_reset_delay_s = 0.0
        self.rng = random.Random(seed)
        self.ws_ms = self.rng.uniform(7.0, 11.0)
        self.wd_offset_deg = self.rng.uniform(-10.0, 10.0)
        self.yaw_deg = [self.rng.uniform(-10.0, 10.0) for _ in range(self.turbines)]
        self.last_action = [0.0] * self.turbines
        self.step_index = 0
        return self.observation()

    def step(self, action):
        """One yaw step per turbine; the wind wanders; reward = relative gain over an unyawed farm."""
        for i, a in enumerate(action):
            a = clip(float(a))
            self.yaw_deg[i] = clip(self.yaw_deg[i] + MAX_YAW_STEP_DEG * a, -MAX_YAW_DEG, MAX_YAW_DEG)
            self.last_action[i] = a
        self.wd_offset_deg = clip(self.wd_offset_deg + self.rng.gauss(0.0, 0.5), -20.0, 20.0)
        self.ws_ms = clip(self.ws_ms + self.rng.gauss(0.0, 0.05), 5.0, 12.0)
        self.step_index += 1
        farm_w = sum(self._turbine_powers_w(self.yaw_deg))
        baseline_w = sum(self._turbine_powers_w([0.0] * self.turbines))
        info = {"farm_power_w": farm_w, "baseline_power_w": baseline_w}
        return self.observation(), farm_w / baseline_w - 1.0, False, self.step_index >= EPISODE_STEPS, info

    def episode_conditions(self):
        """The conditions the learner records with each episode."""
        return {"ws_ms": self.ws_ms, "wd_deg": 270.0 + self.wd_offset_deg, "ti": 0.0, "box_id": "python-toy"}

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

    def _turbine_powers_w(self, yaw_deg):
        """Power of each turbine for the given yaws in the current wind."""
        powers = []
        for i in range(self.turbines):
            ws = self.ws_ms
            if i in UPSTREAM:
                miss_deg = self.wd_offset_deg + WAKE_DEFLECTION * yaw_deg[UPSTREAM[i]]
                ws *= 1.0 - WAKE_DEFICIT * math.exp(-((miss_deg / WAKE_WIDTH_DEG) ** 2))
            available = RATED_POWER_W * min(1.0, (ws / RATED_WS_MS) ** 3)
            powers.append(available * math.cos(math.radians(yaw_deg[i])) ** 3)
        return powers


def main():
    """Parses the command line and feeds the learner until it shuts down."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--learner", required=True, metavar="HOST:PORT", help="address of the learner's gRPC service")
    parser.add_argument("--max-episodes", type=int, metavar="N", help="stop after N episodes (default: until the run ends)")
    parser.add_argument("--local-policy", action="store_true",
                        help="run the broadcast policy here (numpy) instead of calling Act for every action")
    parser.add_argument("--first-reset-delay-s", type=float, default=0.0, metavar="S",
                        help="make the first reset S seconds slower (a simulator loading its model)")
    parser.add_argument("--tls-ca", metavar="FILE",
                        help="talk TLS, trusting this CA (PEM) for the learner's certificate (default $WINDFARM_TLS_CA)")
    parser.add_argument("--no-heartbeats", action="store_true",
                        help="switch the background heartbeat off (to watch the learner forget a slow simulator)")
    args = parser.parse_args()
    if args.max_episodes is not None and args.max_episodes < 1:
        parser.error("--max-episodes must be at least 1")
    logging.basicConfig(level=logging.INFO, format="windfarm_client: %(message)s", stream=sys.stderr)
    farm = ToyFarm(args.first_reset_delay_s)
    try:
        episodes = farm.run(args.learner, local_policy=args.local_policy, max_episodes=args.max_episodes,
                            heartbeats=not args.no_heartbeats, tls_ca=args.tls_ca)
    except (windfarm_gym.ServiceError, ConnectionError) as error:
        print(f"error: learner {args.learner}: {error}", file=sys.stderr)
        sys.exit(2)
    logging.info("done after %d episodes", episodes)


if __name__ == "__main__":
    main()
