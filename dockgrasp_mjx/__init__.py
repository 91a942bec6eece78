"""dockgrasp_mjx: MuJoCo-MJX + JAX SAC for grasping a cube from a dock on a wave-driven USV.

No imports here: the CLIs and tests set XLA flags (xla_flags.py) before jax is imported.
"""
