"""Environment steps per second from Python against a running `actor serve-env`:
one :class:`~windfarm_gym.WindFarmEnv`, and a :class:`~windfarm_gym.WindFarmVectorEnv` of 8.

    python -m windfarm_gym.bench --address 127.0.0.1:50052 --json
    {"steps_per_s_single": ..., "steps_per_s_vector8": ..., ...}

Episodes run on the default environment (the paper's farm and boxes) in one long episode, so that
resets stay out of the measurement; actions are uniform random.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from .env import WindFarmEnv
from .vector import WindFarmVectorEnv

VECTOR_ENVS = 8


def measure(env: WindFarmEnv | WindFarmVectorEnv, steps: int, warmup: int) -> float:
    """Steps per second of `env` (a single or a vector env) over `steps` calls after `warmup`,
    all within one episode."""
    options = {"duration_s": env.spaces.dt_env_s * (steps + warmup + 1)}
    env.reset(seed=0, options=options)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps + warmup)]
    for action in actions[:warmup]:
        env.step(action)
    start = time.perf_counter()
    for action in actions[warmup:]:
        env.step(action)
    elapsed = time.perf_counter() - start
    return steps * getattr(env, "num_envs", 1) / elapsed


def main() -> None:
    """Parses the command line, measures, prints."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--address", help="the service (default $WINDFARM_ENV_ADDRESS, else 127.0.0.1:50052)")
    parser.add_argument("--steps", type=int, default=1000, help="timed calls per measurement")
    parser.add_argument("--warmup", type=int, default=20, help="untimed calls first")
    parser.add_argument("--config", help="an environment config TOML file (default: the paper's)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    config = Path(args.config) if args.config else None
    single = WindFarmEnv(address=args.address, config=config)
    try:
        per_s_single = measure(single, args.steps, args.warmup)
    finally:
        single.close()
    vector = WindFarmVectorEnv(VECTOR_ENVS, address=args.address, config=config)
    try:
        per_s_vector = measure(vector, args.steps, args.warmup)
    finally:
        vector.close()
    result = {
        "steps_per_s_single": round(per_s_single, 1),
        "steps_per_s_vector8": round(per_s_vector, 1),
        "steps": args.steps,
        "load_1min": round(os.getloadavg()[0], 2),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"single environment: {per_s_single:.0f} steps/s; vector of {VECTOR_ENVS}: {per_s_vector:.0f} steps/s "
              f"(load {result['load_1min']})")


if __name__ == "__main__":
    main()
