"""The Python environment's gains for the expert and LUT controllers equal `actor episode`'s."""

import json
import subprocess
import unittest

import numpy as np

import windfarm_gym
from support import actor_binary, address, box_cache, env_config

# (controller, wind speed m/s, direction deg) on evaluation box 0; 300 s episodes (30 steps).
CASES = [("expert", 8.0, 270.0), ("lut", 10.0, 275.0), ("expert", 11.0, 265.0), ("lut", 8.0, 265.0)]
DURATION_S = 300.0


def python_gain(env: windfarm_gym.WindFarmEnv, controller: str, ws: float, wd: float) -> tuple[float, int]:
    """Mean % farm power gain over an episode driven by the service's reference controller."""
    env.reset(seed=1, options={"ws_ms": ws, "wd_deg": wd, "box": "eval:0", "initial_yaw_deg": 0.0, "duration_s": DURATION_S})
    gains, truncated = [], False
    while not truncated:
        _, _, _, truncated, info = env.step(env.controller_action(controller))
        if info["baseline_power_w"] > 0.0:
            gains.append(100.0 * (info["farm_power_w"] / info["baseline_power_w"] - 1.0))
    return float(np.sum(gains) / max(len(gains), 1)), info["step"]


def episode_gain(controller: str, ws: float, wd: float) -> dict:
    """`actor episode --json` on the same case."""
    out = subprocess.run(
        [actor_binary(), "episode", "--controller", controller, "--ws", str(ws), "--wd", str(wd),
         "--box", "eval:0", "--duration", str(DURATION_S), "--config", str(env_config()), "--seed", "1", "--box-cache", box_cache(), "--json"],
        check=True, capture_output=True, text=True, timeout=300,
    )
    return json.loads(out.stdout)


class ControllerGainTest(unittest.TestCase):
    def test_expert_and_lut_gains_equal_actor_episode(self):
        env = windfarm_gym.WindFarmEnv(address=address(), config=env_config())
        self.addCleanup(env.close)
        for controller, ws, wd in CASES:
            with self.subTest(controller=controller, ws=ws, wd=wd):
                gain, steps = python_gain(env, controller, ws, wd)
                reference = episode_gain(controller, ws, wd)
                self.assertEqual(steps, reference["steps"])
                self.assertAlmostEqual(gain, reference["gain_pct"], places=9)
                print(f"{controller} U={ws} wd={wd}: gain {gain:+.4f} % (actor episode {reference['gain_pct']:+.4f} %)")

    def test_greedy_holds_the_yaws(self):
        env = windfarm_gym.WindFarmEnv(address=address(), config=env_config(), options={"duration_s": 30.0})
        self.addCleanup(env.close)
        env.reset(seed=2, options={"initial_yaw_deg": 4.0})
        np.testing.assert_array_equal(env.controller_action("greedy"), np.zeros(4))


if __name__ == "__main__":
    unittest.main()
