"""Training learned teams: a single-team VecEnv adapter for stable-baselines3, training and comparison runs.

Everything here but :mod:`policies.training.adapter`'s game core needs the ``train`` extra
(``pip install -e '.[train]'``: stable-baselines3, torch, tensorboard).
"""
