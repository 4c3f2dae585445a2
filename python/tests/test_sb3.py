"""stable-baselines3's SAC trains on WindFarm-v0 for a few thousand steps."""

import math
import os
import unittest

import gymnasium as gym

import windfarm_gym  # noqa: F401  (registers WindFarm-v0)
from support import address, env_config

TOTAL_STEPS = int(os.environ.get("WINDFARM_SB3_STEPS", "2000"))


class StableBaselinesTest(unittest.TestCase):
    def test_sac_trains_a_few_thousand_steps(self):
        import torch
        from stable_baselines3 import SAC
        from stable_baselines3.common.monitor import Monitor

        torch.set_num_threads(1)
        env = Monitor(gym.make("WindFarm-v0", address=address(), config=env_config()))
        self.addCleanup(env.close)
        model = SAC(
            "MlpPolicy", env, policy_kwargs={"net_arch": [32, 32]}, batch_size=64,
            learning_starts=200, train_freq=4, gradient_steps=1, seed=0, device="cpu", verbose=0,
        )
        model.learn(total_timesteps=TOTAL_STEPS)
        self.assertEqual(model.num_timesteps, TOTAL_STEPS)
        self.assertGreater(model._n_updates, 0, "SAC never updated")
        returns = env.get_episode_rewards()
        self.assertGreater(len(returns), 10, "episodes of 30 steps")
        self.assertTrue(all(math.isfinite(r) for r in returns))
        obs, _ = env.reset(seed=3)
        action, _ = model.predict(obs, deterministic=True)
        self.assertEqual(action.shape, (4,))
        print(f"SAC: {model.num_timesteps} steps, {model._n_updates} updates, {len(returns)} episodes, "
              f"last return {returns[-1]:+.4f}")


if __name__ == "__main__":
    unittest.main()
