"""WindFarmEnv and WindFarmVectorEnv against a real `actor serve-env`."""

import unittest

import grpc
import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import windfarm_gym
from support import address, env_config

# A short fixed-length episode: 12 steps of 10 s.
SHORT = {"duration_s": 120.0}


def rollout(env: gym.Env, seed: int, actions: np.ndarray) -> list:
    """Observations, rewards and farm powers of a seeded episode under fixed actions."""
    obs, info = env.reset(seed=seed)
    trace = [obs, info["conditions"]["ws_ms"]]
    for action in actions:
        obs, reward, _, truncated, info = env.step(action)
        trace += [obs, reward, info["farm_power_w"], info["baseline_power_w"]]
        if truncated:
            break
    return trace


class WindFarmEnvTest(unittest.TestCase):
    def make(self, **kwargs) -> gym.Env:
        env = gym.make("WindFarm-v0", address=address(), config=env_config(), **kwargs)
        self.addCleanup(env.close)
        return env

    def test_gymnasium_checker_passes(self):
        env = self.make()
        check_env(env.unwrapped)
        self.assertEqual(env.observation_space.shape, (24,))
        self.assertEqual(env.action_space.shape, (4,))

    def test_seeded_resets_reproduce_the_trajectory(self):
        env = self.make()
        actions = np.random.default_rng(0).uniform(-1, 1, size=(8, 4)).astype(np.float32)
        first = rollout(env, 42, actions)
        second = rollout(env, 42, actions)
        other = rollout(env, 43, actions)
        for a, b in zip(first, second):
            np.testing.assert_array_equal(a, b)
        self.assertNotEqual(first[1], other[1], "another seed draws another wind speed")
        # A second environment with the same seed replays it too.
        again = rollout(self.make(), 42, actions)
        for a, b in zip(first, again):
            np.testing.assert_array_equal(a, b)

    def test_episode_truncates_at_its_length_and_infos_are_complete(self):
        env = self.make(options=SHORT)
        obs, info = env.reset(seed=1, options={"ws_ms": 9.0, "wd_deg": 270.0, "box": "eval:0", "initial_yaw_deg": 5.0})
        self.assertEqual(info["conditions"]["episode_steps"], 12)
        np.testing.assert_array_equal(info["conditions"]["initial_yaw_deg"], [5.0] * 4)
        steps, truncated = 0, False
        while not truncated:
            obs, reward, terminated, truncated, info = env.step(np.full(4, 0.2, np.float32))
            self.assertFalse(terminated)
            steps += 1
        self.assertEqual(steps, 12)
        self.assertAlmostEqual(reward, info["farm_power_w"] / info["baseline_power_w"] - 1.0, places=12)
        for key in ("yaw_deg", "baseline_yaw_deg", "power_w", "ws_ms", "wd_deg"):
            self.assertEqual(info[key].shape, (4,), key)
        self.assertTrue(np.all(info["yaw_deg"] > 5.0), "positive actions turned the yaws")
        with self.assertRaises(windfarm_gym.ServiceError) as after_end:
            env.step(np.zeros(4, np.float32))
        self.assertEqual(after_end.exception.code, grpc.StatusCode.FAILED_PRECONDITION)
        self.assertIn("call Reset first", after_end.exception.details)

    def test_bad_actions_are_refused_clearly_while_another_client_is_served(self):
        bad, good = self.make(options=SHORT), self.make(options=SHORT)
        bad.reset(seed=5)
        good.reset(seed=6)
        cases = {
            "NaN": (np.array([0.0, np.nan, 0.0, 0.0], np.float32), "actions[1] (environment #0, turbine 1): is NaN"),
            "wrong length": (np.zeros(3, np.float32), "actions: has 3 values for 1 environments"),
            "out of range": (np.array([0.0, 0.0, 2.0, 0.0], np.float32), "lies outside [-1, 1]"),
        }
        for what, (action, message) in cases.items():
            with self.subTest(what), self.assertRaises(windfarm_gym.ServiceError) as refused:
                bad.step(action)
            self.assertEqual(refused.exception.code, grpc.StatusCode.INVALID_ARGUMENT, what)
            self.assertIn(message, refused.exception.details, what)
            good.step(good.action_space.sample())
        # The refused calls changed nothing: the bad client's episode is still at step 0.
        _, _, _, _, info = bad.step(np.zeros(4, np.float32))
        self.assertEqual(info["step"], 1)

    def test_bad_options_and_unknown_ids_name_the_fault(self):
        env = self.make()
        with self.assertRaises(windfarm_gym.ServiceError) as bad_box:
            env.reset(seed=1, options={"box": "eval:7"})
        self.assertEqual(bad_box.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("resets[0].options.box", bad_box.exception.details)
        with self.assertRaises(ValueError):
            env.reset(seed=1, options={"speed": 3.0})
        env.reset(seed=1, options=SHORT)
        with self.assertRaises(windfarm_gym.ServiceError) as policy:
            env.unwrapped.controller_action("policy")
        self.assertEqual(policy.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("policy is not a reference controller", policy.exception.details)
        client = env.unwrapped._client
        with self.assertRaises(windfarm_gym.ServiceError) as unknown:
            client.step([987654], np.zeros((1, 4)), 4)
        self.assertEqual(unknown.exception.code, grpc.StatusCode.NOT_FOUND)
        self.assertIn("environment 987654 is not open", unknown.exception.details)

    def test_a_bad_config_is_refused_with_its_field(self):
        with self.assertRaises(windfarm_gym.ServiceError) as refused:
            windfarm_gym.WindFarmEnv(address=address(), config="[yaw]\nmax_step_deg = -1.0\n")
        self.assertEqual(refused.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("yaw.max_step_deg", refused.exception.details)


class WindFarmVectorEnvTest(unittest.TestCase):
    def test_vector_steps_match_single_environments_and_autoreset(self):
        vector = gym.make_vec(
            "WindFarm-v0", num_envs=3, vectorization_mode="vector_entry_point",
            address=address(), config=env_config(), options={"duration_s": 30.0},
        )
        self.addCleanup(vector.close)
        self.assertEqual(vector.observation_space.shape, (3, 24))
        obs, infos = vector.reset(seed=10)
        single = windfarm_gym.WindFarmEnv(address=address(), config=env_config(), options={"duration_s": 30.0})
        self.addCleanup(single.close)
        single_obs, _ = single.reset(seed=11)
        np.testing.assert_array_equal(obs[1], single_obs, "vector env i is seeded seed + i")
        actions = np.zeros((3, 4), np.float32)
        for _ in range(3):
            obs, rewards, terminated, truncated, infos = vector.step(actions)
        self.assertTrue(truncated.all(), "3 steps of 10 s end a 30 s episode")
        self.assertEqual(infos["farm_power_w"].shape, (3,))
        obs, rewards, _, truncated, infos = vector.step(actions)
        self.assertFalse(truncated.any())
        np.testing.assert_array_equal(rewards, 0.0, "the step after the end resets")
        np.testing.assert_array_equal(infos["step"], 0)


if __name__ == "__main__":
    unittest.main()
