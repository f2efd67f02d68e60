"""Scripted policies (the paper's potential-field controller) and their evaluation.

from baselines import PotentialFieldPolicy
policy = PotentialFieldPolicy(env)     # the controller with the env's variants
actions = policy(obs)                  # {agent: np.ndarray(2,)} inside action_space
"""

from baselines.policies import VARIANTS, PotentialFieldPolicy, RandomPolicy, ZeroPolicy

__all__ = ["VARIANTS", "PotentialFieldPolicy", "RandomPolicy", "ZeroPolicy"]
